// Python bindings (pybind11) over the C++ core: scenarios, runs, scans, optics, rings
// built element by element, beams as numpy views, tracking. The pure-Python package
// python/sextant wraps this module (_sextant); nothing here re-implements physics.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <memory>
#include <sstream>

#include "sextant/app/optimize.hpp"
#include "sextant/app/resources.hpp"
#include "sextant/app/run_directory.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/app/summary_table.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/simd.hpp"
#include "sextant/core/signals.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/app/run_outputs.hpp"
#include "sextant/diagnostics/beam_snapshots.hpp"
#include "sextant/interchange/lattice_export.hpp"
#include "sextant/interchange/openpmd.hpp"
#include "sextant/interchange/pals.hpp"
#include "sextant/interchange/tfs.hpp"
#include "sextant/io/output.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/parallel/comm.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/run/result_tables.hpp"
#include "sextant/tracking/tracker.hpp"

namespace py = pybind11;
using namespace sextant;

namespace {
class PythonStop;
std::function<void(double)> python_progress(py::object cb, PythonStop& stop);

// A numpy array that views a std::vector<double> owned by `owner` (zero copy).
py::array_t<double> view(std::vector<double>& v, py::handle owner, std::vector<py::ssize_t> shape = {}) {
  if (shape.empty()) shape = {static_cast<py::ssize_t>(v.size())};
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t s = sizeof(double);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = s;
    s *= shape[i];
  }
  return py::array_t<double>(shape, strides, v.data(), owner);
}
template <class T, class F>
py::array_t<double> column(const std::vector<T>& rows, F f) {
  py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
  auto m = a.mutable_unchecked<1>();
  for (std::size_t i = 0; i < rows.size(); ++i) m(static_cast<py::ssize_t>(i)) = f(rows[i]);
  return a;
}
// A beam's frame by its name, "cw" or "ccw" (`where` names the caller in the error).
Frame frame_named(const std::string& direction, const char* where) {
  if (direction != "cw" && direction != "ccw")
    throw InputError(std::string(where) + ": direction '" + direction + "' (cw or ccw)");
  return direction == "ccw" ? Frame::ccw() : Frame::cw();
}
// One beam's spin optics as TABLES["spin_optics"]'s dict (NaN where the table has none).
py::dict spin_optics_dict(const BeamSpinOptics& b) {
  py::dict d;
  for (const auto& c : spin_optics_columns()) {
    if (c.kind == ColumnKind::Text)
      d[c.name] = c.text(b);
    else if (c.kind == ColumnKind::Integer)
      d[c.name] = static_cast<int64_t>(c.value(b, 0));
    else
      d[c.name] = c.value(b, 0);
  }
  return d;
}
// The beam of a run named `name` ("": the first).
const BeamResult& beam_named(const RunResult& r, const std::string& name) {
  for (const BeamResult* b : r.beams())
    if (name.empty() || b->name == name) return *b;
  std::string names;
  for (const BeamResult* b : r.beams()) names += " " + b->name;
  throw InputError("no beam '" + name + "' (the run's beams:" + names + ")");
}

// The columns of a table as (name, unit, meaning) tuples.
template <class C>
py::list table_of(const std::vector<C>& cols) {
  py::list l;
  for (const auto& c : cols) l.append(py::make_tuple(c.name, c.unit, c.meaning));
  return l;
}

// A summary scalar as Python: int, bool, str or float.
py::object summary_cell(const Column<RunOutcome>& c, const RunOutcome& r) {
  switch (c.kind) {
    case ColumnKind::Text:
      return py::str(c.text(r));
    case ColumnKind::Integer:
      return py::int_(static_cast<int64_t>(c.value(r, 0)));
    case ColumnKind::Boolean:
      return py::bool_(c.value(r, 0) != 0.0);
    case ColumnKind::Real:
      break;
  }
  return py::float_(c.value(r, 0));
}

std::vector<std::string> to_sets(const std::map<std::string, py::object>& sets) {
  std::vector<std::string> out;
  for (const auto& [k, v] : sets) {
    std::string text;
    if (py::isinstance<py::bool_>(v))
      text = v.cast<bool>() ? "true" : "false";
    else if (py::isinstance<py::float_>(v)) {
      std::ostringstream o;
      o.precision(17);
      o << v.cast<double>();
      text = o.str();
    } else
      text = py::str(v).cast<std::string>();
    out.push_back(k + "=" + text);
  }
  return out;
}
// Ctrl-C, and Python exceptions from callbacks, while C++ tracks with the GIL released.
// Python's own SIGINT handler only marks the signal for the main thread to act on when it
// next runs Python code, which it does not do during a run (and the OpenMP thread that
// runs observers need not be the main thread). So, for the length of a run, scan or
// track, a C handler takes SIGINT: it sets `flag()`, which the tracker reads every turn
// (the run ends after the current turn and keeps its partial outputs) and a scan before
// each point. Python's handler is then put back and the signal handed to it
// (PyErr_SetInterruptEx), so that what it raises (KeyboardInterrupt by default) is
// raised. An exception from a progress callback, or KeyboardInterrupt inside a controller,
// is kept the same way (the first one): the runs stop, and it is raised once they have
// returned -- never thrown through an OpenMP region (a scan's progress update did that:
// SIGABRT).
class PythonStop {
 public:
  PythonStop() {
    if (depth_++ == 0) {
      pending_signal().store(0);
      previous_ = PyOS_setsig(SIGINT, &PythonStop::on_signal);
    }
  }
  ~PythonStop() { restore(); }
  PythonStop(const PythonStop&) = delete;
  PythonStop& operator=(const PythonStop&) = delete;
  // The process's stop flag (core/signals.hpp): the tracker reads it every turn, run_scan
  // before each point, a beam-file read in a child process while it waits.
  const std::atomic<int>* flag() const { return &pending_signal(); }
  bool stopped() const { return pending_signal().load() != 0; }
  // With the GIL held, inside the catch of `e`.
  void keep(py::error_already_set& e) {
    if (!error_) error_ = std::make_unique<py::error_already_set>(std::move(e));
    pending_signal().store(SIGINT);
  }
  // With the GIL held, after the run has returned (or thrown): Python's handler back, then
  // the kept exception, or the signal handed to Python's handler, is raised.
  void raise_if_stopped() {
    const bool signalled = signalled_ || (stopped() && !error_);
    restore();
    if (error_) {
      auto e = std::move(error_);
      throw std::move(*e);
    }
    if (signalled) {
      PyErr_SetInterruptEx(SIGINT);
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
  }

 private:
  static void on_signal(int sig) { pending_signal().store(sig); }
  void restore() {
    if (restored_) return;
    restored_ = true;
    signalled_ = stopped() && !error_;
    if (--depth_ == 0) {
      PyOS_setsig(SIGINT, previous_);
      pending_signal().store(0);
    }
  }
  static inline int depth_ = 0;
  static inline PyOS_sighandler_t previous_ = nullptr;
  bool restored_ = false, signalled_ = false;
  std::unique_ptr<py::error_already_set> error_;
};

// A Python callable as a progress report (fraction done, 0..1), called from the tracking
// thread: it takes the GIL for the call; what it raises is kept by `stop` (the run or scan
// stops and raises it). None: no report.
std::function<void(double)> python_progress(py::object cb, PythonStop& stop) {
  if (cb.is_none()) return {};
  PythonStop* st = &stop;
  return [cb, st](double f) {
    py::gil_scoped_acquire gil;
    if (st->stopped()) return;
    try {
      cb(f);
    } catch (py::error_already_set& e) {
      st->keep(e);
    }
  };
}

// A Python ring is prepared again before it is tracked or its optics computed when its
// elements changed (lazily, as Ring.prepare(): constants, then the RF stable phase).
void prepare_ring(Ring& r) {
  r.prepare();
  bool has_rf = false;
  for (const auto& e : r.elements) has_rf = has_rf || std::holds_alternative<RFCavity>(e);
  if (has_rf) r.set_rf_stable_phase(slip_factor(r));
}
void ensure_prepared(Ring& r) {
  if (r.elements.size() <= 1) throw InputError("Ring: no elements (append some before tracking)");
  if (!r.stale(0, r.elements.size()).empty()) prepare_ring(r);
}

// Tracks `beam` in place on `ring` under `st` (its observers, plus Ctrl-C), the GIL
// released; each particle's delta from its ptau. The Python entry points that track a
// beam of their own (track, track_record) go through here.
// Refused before tracking: fewer than one turn (a negative count failed in
// vector::reserve), an empty beam, and a particle the ring cannot start that is not
// already lost (a zero spin, NaN, a momentum offset <= -1; setup/build.hpp unstartable).
RunResult track_in_place(Ring& ring, Particles& beam, RunSettings st, py::object progress = py::none()) {
  ensure_prepared(ring);
  if (st.turns < 1) throw InputError("track: num_turns must be >= 1 (got " + std::to_string(st.turns) + ")");
  if (beam.size() == 0) throw InputError("track: the beam has no particles");
  std::vector<double> d;
  const Kinematics k = ring.kinematics();
  for (std::size_t i = 0; i < beam.size(); ++i) {
    d.push_back(delta_from_ptau(k, beam.ptau[i]));
    if (beam.lost[i]) continue;
    const std::string why = unstartable(ring, beam.get(i), d.back());
    if (!why.empty()) throw InputError("track: particle " + std::to_string(i) + ": " + why);
  }
  PythonStop stop;
  st.stop = stop.flag();
  st.progress = python_progress(progress, stop);
  RunResult r;
  {
    py::gil_scoped_release release;
    r = run_beam(ring, beam, d, st);
  }
  stop.raise_if_stopped();
  return r;
}

// Python value of a parameter (bool, choice name or float) and back.
py::object param_to_py(const ParamSpec& p, double v) {
  if (p.kind == ParamSpec::Boolean) return py::bool_(v != 0.0);
  if (p.kind == ParamSpec::Choice) return py::str(p.choices.at(static_cast<std::size_t>(v)));
  if (p.kind == ParamSpec::Integer) return py::int_(static_cast<long long>(v));
  return py::float_(v);
}
double param_from_py(const ParamSpec& p, py::handle o) {
  if (p.kind == ParamSpec::Choice) {
    const std::string t = py::str(o).cast<std::string>();
    for (std::size_t j = 0; j < p.choices.size(); ++j)
      if (p.choices[j] == t) return static_cast<double>(j);
    std::string list;
    for (const auto& c : p.choices) list += " " + c;
    throw InputError("parameter '" + p.name + "' expects one of" + list + ", got '" + t + "'");
  }
  if (p.kind == ParamSpec::Boolean) return o.cast<bool>() ? 1.0 : 0.0;
  return o.cast<double>();
}
std::string param_doc(const ParamSpec& p) {
  std::string d = p.doc;
  if (!p.unit.empty() && p.unit != "1") d += " [" + p.unit + "]";
  return d;
}

// One element type as a Python class: T(name, **parameters), a property per parameter.
template <class T>
void bind_element(py::module_& m) {
  std::string cls;
  for (const char* c = T::kind; *c; ++c) {
    if (*c == '_') continue;
    cls += (cls.empty() || *(c - 1) == '_') ? static_cast<char>(std::toupper(*c)) : *c;
  }
  if (cls == "RfCavity") cls = "RFCavity";
  std::string doc = std::string(T::doc) + ".\n\nParameters (keywords):";
  for (const auto& p : T::params()) doc += "\n  " + p.spec.name + ": " + param_doc(p.spec);
  auto c = py::class_<T>(m, cls.c_str(), doc.c_str());
  c.def(py::init([](const std::string& name, py::kwargs kw) {
          Element e = make_element(T::kind, name);
          for (auto item : kw) {
            const std::string k = py::str(item.first).cast<std::string>();
            double v = 0;
            bool found = false;
            for (const auto& p : T::params())
              if (p.spec.name == k) {
                v = param_from_py(p.spec, item.second);
                found = true;
              }
            if (!found) (void)get_param(e, k);  // InputError listing the parameters
            set_param(e, k, v);
          }
          for (const auto& p : T::params())
            if (p.spec.required && !kw.contains(p.spec.name.c_str()))
              throw InputError(std::string(T::kind) + " '" + name + "' needs '" + p.spec.name + "'");
          const std::string why = element_problem(e);
          if (!why.empty()) throw InputError(why);
          return std::get<T>(e);
        }),
        py::arg("name"));
  c.def_readonly("name", &T::name);
  c.def_property_readonly_static("kind", [](py::object) { return std::string(T::kind); });
  for (std::size_t j = 0; j < T::params().size(); ++j) {
    const ParamSpec spec = T::params()[j].spec;
    c.def_property(
        spec.name.c_str(), [j](const T& e) { return param_to_py(T::params()[j].spec, T::params()[j].get(e)); },
        [j](T& e, py::handle v) {
          Element x = e;
          set_param(x, T::params()[j].spec.name, param_from_py(T::params()[j].spec, v));
          e = std::get<T>(x);
        },
        param_doc(spec).c_str());
  }
}
}  // namespace

// One module per instruction-set level (_sextant_x86_64_v4, ...: CMake's SEXTANT_LEVELS);
// the package loads the one for this CPU (sextant/_level.py).
PYBIND11_MODULE(SEXTANT_MODULE_NAME, m) {
  m.doc() = "sextant C++ core (use the sextant package)";
  m.attr("__version__") = sextant_version();
  m.attr("__level__") = sextant_build_level();
  m.attr("simd_lanes") = kLanes;
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);

  py::class_<Scenario>(m, "Scenario", "A resolved scenario: every key of `sextant config` with a value.")
      .def(py::init([](const std::string& path, const std::map<std::string, py::object>& sets) {
             return load_scenario(path, to_sets(sets), "set");
           }),
           py::arg("path") = "", py::arg("sets") = std::map<std::string, py::object>{})
      .def(
          "get", [](const Scenario& s, const std::string& k) { return s.str(k); }, "value of a key as text")
      .def("real", &Scenario::real)
      .def("integer", &Scenario::integer)
      .def("boolean", &Scenario::boolean)
      .def("origin", &Scenario::origin, "where a key's value came from (default, FILE:LINE, --set)")
      .def(
          "set",
          [](Scenario& s, const std::string& k, py::object v) {
            const auto kv = to_sets({{k, v}}).front();
            s.set(k, kv.substr(k.size() + 1), "python");
          },
          "set a key (validated like --set)")
      .def("to_yaml", &Scenario::to_yaml, py::arg("with_comments") = true);

  auto run_outcome = py::class_<RunOutcome>(m, "RunOutcome");
  run_outcome
      .def_property_readonly(
          "beams",
          [](const RunOutcome& r) {
            py::dict d;
            for (const BeamResult* b : r.result.beams()) {
              py::dict x;
              for (const auto& c : beam_columns()) {
                const double v = c.value(*b, 0);
                if (c.kind == ColumnKind::Integer)
                  x[c.name] = static_cast<int64_t>(v);
                else
                  x[c.name] = v;
              }
              x["direction"] = b->direction;
              d[py::str(b->name)] = x;
            }
            return d;
          },
          "per beam (cw, ccw): the summary.json beams entries (rad/s, s, m; lab frame, y and s_y up)")
      .def_property_readonly("turn_stride", [](const RunOutcome& r) { return r.result.turn_stride; },
                             "turns between the samples of turn_column (1 up to 2^20 turns)")
      .def_property_readonly(
          "map",
          [](const RunOutcome& r) -> py::object {
            if (!r.result.map) return py::none();
            return py::module_::import("json").attr("loads")(map_summary_json(r));
          },
          "map mode (tracking.mode = map): summary.json's map object as a dict (order, form, the builds and their "
          "cost, the domain check, outside_domain); None in element mode")
      .def_property_readonly("rate_vs_delta", [](const RunOutcome& r) { return r.summary.rate_vs_delta.c; })
      .def_property_readonly("warnings", [](const RunOutcome& r) { return r.warnings; })
      .def_property_readonly("scenario", [](const RunOutcome& r) { return r.scenario; })
      .def(
          "particle_column",
          [](const RunOutcome& r, const std::string& name) -> py::object {
            // Every beam's particles in particles.csv's order (run/result_tables.hpp),
            // with the file's two row columns: index and beam.
            std::vector<const ParticleResult*> rows;
            std::vector<std::string> beam;
            for (const BeamResult* b : r.result.beams())
              for (const auto& q : b->particles) {
                rows.push_back(&q);
                beam.push_back(b->name);
              }
            if (name == "beam") return py::cast(beam);
            if (name == "index") {
              py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
              for (std::size_t i = 0; i < rows.size(); ++i) a.mutable_at(static_cast<py::ssize_t>(i)) = double(i);
              return a;
            }
            const auto* c = find_column(particle_columns(), name);
            if (!c) throw InputError("no particle column '" + name + "'");
            if (c->kind == ColumnKind::Text) {
              std::vector<std::string> t;
              for (const auto* q : rows) t.push_back(c->text(*q));
              return py::cast(t);
            }
            py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
            for (std::size_t i = 0; i < rows.size(); ++i)
              a.mutable_at(static_cast<py::ssize_t>(i)) = c->value(*rows[i], 0);
            return a;
          },
          "one column of the particle table over every beam (particles.csv's rows), by name")
      .def(
          "turn_column",
          [](const RunOutcome& r, const std::string& name, const std::string& beam) {
            const auto* c = find_column(turn_columns(), name);
            if (!c) throw InputError("no turn column '" + name + "'");
            return column(beam_named(r.result, beam).turn_means,
                          [c](const TurnSample& t) { return c->value(t, 0); });
          },
          py::arg("name"), py::arg("beam") = "", "one column of a beam's turn table (the first beam by default)")
      .def(
          "monitor_names",
          [](const RunOutcome& r, const std::string& beam) {
            std::vector<std::string> n;
            for (const auto& m : beam_named(r.result, beam).monitors) n.push_back(m.name);
            return n;
          },
          py::arg("beam") = "")
      .def(
          "monitor_column",
          [](const RunOutcome& r, const std::string& monitor, const std::string& name, const std::string& beam) {
            for (const auto& m : beam_named(r.result, beam).monitors)
              if (m.name == monitor)
                for (const auto& c : monitor_columns())
                  if (name == c.name) {
                    const std::vector<double>& v = c.values(m);
                    py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
                    std::copy(v.begin(), v.end(), a.mutable_data());
                    return a;
                  }
            throw InputError("no monitor '" + monitor + "' with a column '" + name + "'");
          },
          py::arg("monitor"), py::arg("name"), py::arg("beam") = "")
      .def(
          "control_column",
          [](const RunOutcome& r, const std::string& name) {
            // NAME for the first family, NAME_2, ... for the per-family columns of the others.
            const auto& samples = r.control->samples();
            for (const auto& c : control_cells(r.control.get()))
              if (c.name == name)
                return column(samples, [&c](const ControlSample& x) { return c.column->value(x, c.family); });
            throw InputError("no control column '" + name + "'");
          })
      .def("control_column_names",
           [](const RunOutcome& r) {
             std::vector<std::string> n;
             for (const auto& c : control_cells(r.control.get())) n.push_back(c.name);
             return n;
           })
      .def(
          "record",
          [](py::object self, const std::string& name) {
            auto& r = self.cast<RunOutcome&>();
            auto& rec = r.result.record;
            const auto rows = static_cast<py::ssize_t>(rec.turns.size());
            const auto cols = static_cast<py::ssize_t>(r.result.particles.size());
            std::vector<double>* v = name == "sx"      ? &rec.sx
                                     : name == "ss"    ? &rec.ss
                                     : name == "x"     ? &rec.x
                                     : name == "delta" ? &rec.delta
                                                       : nullptr;
            if (!v) throw InputError("no recorded quantity '" + name + "' (sx, ss, x, delta)");
            return view(*v, self, {rows, cols});
          },
          "per-turn per-particle data (turns x particles), a view into the run (no copy)")
      .def_property_readonly("record_turns", [](const RunOutcome& r) { return r.result.record.turns; })
      .def(
          "write", [](const RunOutcome& r, const std::string& dir) { write_run_outputs(dir, r); },
          "write the run directory (the same files as `sextant run -o DIR`)");
  // summary.json's scalars (app/summary_table.hpp): one property each, with its unit and
  // meaning as the docstring (an optional scalar absent from summary.json reads as its
  // placeholder: NaN, or -1 for resumed_from_turn), and `summary` as summary.json has them.
  static std::deque<std::string> summary_docs;  // alive as long as the module
  for (const Column<RunOutcome>& c : summary_columns()) {
    summary_docs.push_back(std::string(c.meaning) + (*c.unit ? std::string(" (") + c.unit + ")" : std::string()));
    run_outcome.def_property_readonly(
        c.name, [&c](const RunOutcome& r) { return summary_cell(c, r); }, summary_docs.back().c_str());
  }
  run_outcome.def_property_readonly(
      "summary",
      [](const RunOutcome& r) {
        py::dict d;
        for (const Column<RunOutcome>& c : summary_columns())
          if (!c.present || c.present(r)) d[c.name] = summary_cell(c, r);
        return d;
      },
      "summary.json's scalars as a dict (the optional ones only where summary.json has them)");

  m.def(
      "run",
      [](const Scenario& sc, int threads, bool record, const std::string& output, py::object controller,
         bool mpi, py::object progress) {
        RunOptions o;
        o.threads = threads;
        o.record = record;
        if (mpi) o.comm = &Comm::world();
        const bool writes = !output.empty() && (!o.comm || o.comm->root());
        // The output folder is locked, checked writable and given the scenario before any
        // tracking, as by the command line (it was opened after the run: a busy or
        // unwritable folder lost the whole run, and a finished run was replaced without
        // the warning).
        std::unique_ptr<RunDirectory> dir;
        if (writes) {
          dir = std::make_unique<RunDirectory>(output, RunDirectory::Mode::Fresh, [](const std::string& w) {
            py::module_::import("warnings").attr("warn")(py::str(w));
          });
          save_run_scenario(output, sc);
        }
        PythonStop stop;
        o.stop = stop.flag();
        o.progress = python_progress(progress, stop);
        if (!controller.is_none()) {
          // Called from the tracking thread with the GIL released: take it for the call.
          // What the controller raises (its own exception, the adapter's InputError for a
          // return value that names no knob or is not a number, KeyboardInterrupt from
          // Ctrl-C while it runs) stops the run as Ctrl-C during tracking does: the knobs
          // hold, the partial outputs are written (complete: false), and the exception is
          // raised again with its own type and traceback (it used to come back as an
          // InputError with the traceback pasted into its message).
          PythonStop* st = &stop;
          o.controller = [controller, st](const ControllerInput& in) {
            py::gil_scoped_acquire gil;
            try {
              py::dict knobs;
              for (std::size_t f = 0; f < in.knobs.size(); ++f) knobs[py::str(in.knobs[f])] = in.knob_values[f];
              py::dict d;
              d["time"] = in.time;
              d["mean_sx"] = in.mean_sx;
              d["window_sx"] = in.window_sx;
              d["measured"] = in.measured;
              d["noise"] = in.noise;
              d["measured_error"] = in.measured_error;
              d["period"] = in.period;
              d["knobs"] = knobs;
              // control.scheme = response_matrix: each signal measured (the beam's, the pilot's).
              d["signals"] = in.signals;
              d["targets"] = in.targets;
              d["response"] = in.response;
              py::dict ring_knobs;
              for (const auto& [name, value] : in.ring_knobs) ring_knobs[py::str(name)] = value;
              d["ring_knobs"] = ring_knobs;
              // The adapter's answer: (the families' values, [(ring knob, value), ...]).
              py::tuple r = controller(d);
              ControllerOutput out;
              out.knobs = r[0].cast<std::vector<double>>();
              out.ring = r[1].cast<std::vector<std::pair<std::string, double>>>();
              return out;
            } catch (py::error_already_set& e) {
              st->keep(e);
              return ControllerOutput{in.knob_values, {}};
            } catch (const py::cast_error&) {
              throw InputError("controller: must return a list of floats, one per sextupole family");
            }
          };
        }
        RunOutcome r;
        try {
          py::gil_scoped_release release;
          r = run_scenario(sc, o);
        } catch (const SignalStop&) {
          stop.raise_if_stopped();  // stopped during set-up: nothing tracked, nothing written
          throw;
        }
        if (stop.stopped()) r.result.interrupted = true;
        if (writes) write_run_outputs(output, r);
        stop.raise_if_stopped();
        return r;
      },
      py::arg("scenario"), py::arg("threads") = -1, py::arg("record") = true, py::arg("output") = "",
      py::arg("controller") = py::none(), py::arg("mpi") = false, py::arg("progress") = py::none());
  m.def(
      "mpi_init",
      []() {
        static bool done = false;
        if (!done) {
          Comm::init(nullptr, nullptr);
          done = true;
          py::module_::import("atexit").attr("register")(py::cpp_function([]() { Comm::finalize(); }));
        }
        return std::make_pair(Comm::world().rank(), Comm::world().size());
      },
      "initialise MPI when started by a launcher (mpirun); returns (rank, size)");
  m.attr("built_with_mpi") = Comm::built_with_mpi();

  {
    // A scan row's attributes: the columns of the scan table (scan.csv's).
    py::class_<ScanRow> row(m, "ScanRow");
    for (const auto& c : scan_columns()) {
      const auto* col = &c;
      row.def_property_readonly(c.name, [col](const ScanRow& r) -> py::object {
        const double v = col->value(r, 0);
        if (col->kind == ColumnKind::Integer) return py::int_(static_cast<int64_t>(v));
        return py::float_(v);
      });
    }
  }
  py::class_<ScanResult>(m, "ScanResult")
      .def_readonly("key", &ScanResult::key)
      .def_readonly("rows", &ScanResult::rows)
      .def_property_readonly("fit",
                             [](const ScanResult& s) {
                               return std::vector<double>{s.fit.c[0], s.fit.c[1]};
                             })
      .def_property_readonly("r2", [](const ScanResult& s) { return s.fit.r2; })
      .def_readonly("zero_crossing", &ScanResult::zero_crossing)
      .def_readonly("wall_seconds", &ScanResult::wall_seconds);
  m.def(
      "scan",
      [](const Scenario& sc, const std::string& key, const std::vector<std::string>& values, const std::string& out,
         int threads, py::object progress) {
        // Every point checked, then the folder locked (as by the command line), before any runs.
        scan_points(sc, key, values);
        std::unique_ptr<RunDirectory> dir;
        if (!out.empty()) dir = std::make_unique<RunDirectory>(out, RunDirectory::Mode::Fresh);
        PythonStop stop;
        const auto report = python_progress(progress, stop);
        ScanResult r;
        try {
          py::gil_scoped_release release;
          r = run_scan(sc, key, values, out, threads, report, nullptr, stop.flag());
        } catch (const SignalStop&) {
          stop.raise_if_stopped();
          throw;
        }
        stop.raise_if_stopped();
        if (!out.empty()) write_scan_outputs(out, sc, r);
        return r;
      },
      py::arg("scenario"), py::arg("key"), py::arg("values"), py::arg("output") = "", py::arg("threads") = 0,
      py::arg("progress") = py::none());
  m.def("parse_scan_values", &parse_scan_values);
  m.def(
      "tables",
      []() {
        py::dict d;
        d["particles"] = table_of(particle_columns());
        d["turns"] = table_of(turn_columns());
        d["control"] = table_of(control_columns());
        d["polarimeter_counts"] = table_of(counting_columns());
        d["beams"] = table_of(beam_columns());
        d["monitors"] = table_of(monitor_columns());
        d["spin_optics"] = table_of(spin_optics_columns());
        d["scan"] = table_of(scan_columns());
        d["summary"] = table_of(summary_columns());
        return d;
      },
      "the result tables (run/result_tables.hpp): per table, its columns as (name, unit, meaning)");

  // Rings element by element: one Python class per element type, its constructor
  // keywords and properties generated from the type's parameter table (units in the
  // docstrings), every value validated as in ring files.
  for_each_element_type([&](auto tag) { bind_element<decltype(tag)>(m); });

  py::class_<Ring>(m, "Ring", "A ring: reference, elements (s = 0 at the polarimeter), stray fields, knobs.")
      .def(py::init([](const std::string& species, double p0_MeV) {
             const Species* known = find_species(species);
             if (!known)
               throw InputError("Ring: species '" + species + "' is not known (" + known_species_names() +
                                "; other species through a scenario's species.name = custom)");
             const Species sp = *known;
             Ring r;
             r.reference = p0_MeV > 0 ? Reference::with_momentum(sp, p0_MeV) : Reference::magic(sp);
             r.elements.push_back(Marker{"polarimeter"});
             add_standard_knobs(r);
             r.prepare();
             return r;
           }),
           py::arg("species") = "proton", py::arg("momentum") = 0.0)
      .def_static(
          "from_scenario", [](const Scenario& sc) { return build_ring(sc); }, "the ring of a scenario")
      .def(
          "append",
          [](Ring& r, py::object e) {
            bool done = false;
            for_each_element_type([&](auto tag) {
              using T = decltype(tag);
              if (!done && py::isinstance<T>(e)) {
                r.elements.emplace_back(e.cast<T>());
                done = true;
              }
            });
            if (!done) {
              std::string kinds;
              for (const auto& k : element_kinds()) kinds += " " + k;
              throw InputError("Ring.append: not an element (types:" + kinds + ")");
            }
          },
          "add an element at the end (the ring is prepared again before it is next tracked)")
      .def(
          "prepare",
          [](Ring& r) { prepare_ring(r); },
          "compute cached constants (and the RF stable phase); call after editing")
      .def_property_readonly("circumference", &Ring::circumference, "m")
      .def_property_readonly(
          "beta0", [](const Ring& r) { return r.reference.beta0; }, "the reference particle's v/c")
      .def_property_readonly(
          "gamma0", [](const Ring& r) { return r.reference.gamma0; }, "the reference particle's Lorentz factor")
      .def_property_readonly("revolution_frequency", &Ring::revolution_frequency, "Hz")
      .def_property_readonly("element_names",
                             [](const Ring& r) {
                               std::vector<std::string> n;
                               for (const auto& e : r.elements) n.push_back(element_name(e));
                               return n;
                             })
      .def_property(
          "vertical_field", [](const Ring& r) { return r.vertical_field; },
          [](Ring& r, double v) { r.set_knob("imperfections.vertical_field", v); }, "uniform B_y, T")
      .def("set_knob", &Ring::set_knob)
      .def("counter_rotating", &Ring::counter_rotating,
           "the ring as the counter-clockwise beam sees it, in its own frame (x out, y down): elements reversed, "
           "magnetic strengths, vertical offsets, rolls and tilts negated, knobs mirrored (docs/theory.md, Two beams)")
      .def("knob", &Ring::knob)
      .def_property_readonly("knobs",
                             [](const Ring& r) {
                               std::vector<std::string> n;
                               for (const auto& k : r.knobs()) n.push_back(k.name);
                               return n;
                             })
      .def(
          "optics",
          [](Ring& r) {
            ensure_prepared(r);
            const OpticsResult o = compute_optics(r, false);
            py::dict d;
            d["qx"] = o.qx;
            d["qy"] = o.qy;
            d["chromaticity_x"] = o.chromaticity_x;
            d["chromaticity_y"] = o.chromaticity_y;
            d["slip_factor"] = o.slip_factor;
            d["circumference"] = o.circumference;
            d["revolution_frequency"] = o.revolution_frequency;
            d["synchrotron_tune"] = o.synchrotron_tune;
            return d;
          },
          "linear optics from the tracker's own one-turn map")
      .def(
          "closed_orbit",
          [](Ring& r, double delta) {
            ensure_prepared(r);
            return closed_orbit(r, delta);
          },
          py::arg("delta"),
          "(x, px, y, py, tau, ptau) at s = 0, RF off");

  py::class_<Particles>(m, "Particles", "A beam as arrays (struct of arrays); columns are numpy views.")
      .def(py::init([](std::size_t n) {
             Particles p;
             p.resize(n);
             return p;
           }),
           py::arg("n"))
      .def_static("from_scenario",
                  [](const Scenario& sc, const Ring& ring) {
                    std::vector<double> d;
                    return build_beam(sc, ring, d);
                  })
      .def("__len__", &Particles::size)
      .def_property_readonly(
          "x", [](py::object s) { return view(s.cast<Particles&>().x, s); }, "m")
      .def_property_readonly(
          "px", [](py::object s) { return view(s.cast<Particles&>().px, s); }, "P_x/p0")
      .def_property_readonly(
          "y", [](py::object s) { return view(s.cast<Particles&>().y, s); }, "m")
      .def_property_readonly(
          "py", [](py::object s) { return view(s.cast<Particles&>().py, s); }, "P_y/p0")
      .def_property_readonly(
          "tau", [](py::object s) { return view(s.cast<Particles&>().tau, s); }, "m")
      .def_property_readonly(
          "ptau", [](py::object s) { return view(s.cast<Particles&>().ptau, s); }, "(E_total - E0)/(p0 c)")
      .def_property_readonly("sx", [](py::object s) { return view(s.cast<Particles&>().sx, s); })
      .def_property_readonly("sy", [](py::object s) { return view(s.cast<Particles&>().sy, s); })
      .def_property_readonly("ss", [](py::object s) { return view(s.cast<Particles&>().ss, s); })
      .def_property_readonly("lost",
                             [](const Particles& p) { return std::vector<bool>(p.lost.begin(), p.lost.end()); });

  m.def(
      "track",
      [](Ring& ring, Particles& beam, int64_t turns, int threads) {
        RunSettings st;
        st.turns = turns;
        st.threads = threads;
        const RunResult r = track_in_place(ring, beam, st);
        py::dict out;
        out["spin_rate_mean"] = r.spin_rate_mean;
        out["spin_rate_rms"] = r.spin_rate_rms;
        out["turns"] = r.turns;
        out["spin_rate"] = column(r.particles, [](const ParticleResult& q) { return q.spin_rate; });
        return out;
      },
      py::arg("ring"), py::arg("beam"), py::arg("turns"), py::arg("threads") = 0,
      "track the beam in place for `turns` turns (linear spin-rate fit); returns the rates");
  m.def(
      "track_record",
      [](Ring& ring, Particles& beam, int64_t turns, int64_t every, int threads, py::object progress,
         const std::string& mode, int map_order, const std::string& map_form, double map_tolerance) {
        if (turns < 1) throw InputError("track: num_turns must be >= 1 (got " + std::to_string(turns) + ")");
        if (every < 1) throw InputError("track: monitor_every must be >= 1");
        if (mode != "element" && mode != "map")
          throw InputError("track: mode must be element or map (got " + mode + ")");
        if (map_form != "taylor" && map_form != "symplectic")
          throw InputError("track: map_form must be taylor or symplectic (got " + map_form + ")");
        const double records = static_cast<double>(turns / every) + 2.0;
        check_held_record(records, beam.size(), 80.0, "track", "records", "raise monitor_every");
        RunSettings st;
        st.turns = turns;
        st.threads = threads;
        // Map mode with its own checks (the shadow check stops a beam outside what the
        // maps reproduce: InputError).
        MapSettings ms;
        ms.order = map_order;
        ms.symplectic = map_form == "symplectic";
        if (!(map_tolerance > 0.0)) throw InputError("track: map_tolerance must be > 0");
        ms.tolerance = map_tolerance;
        if (mode == "map") st.map = &ms;
        BeamSnapshots snaps(every, {});
        st.observers.push_back(&snaps);
        const RunResult r = track_in_place(ring, beam, st, progress);
        const auto& sn = snaps.snapshots();
        const auto rows = static_cast<py::ssize_t>(sn.size()), cols = static_cast<py::ssize_t>(beam.size());
        py::dict out;
        py::array_t<int64_t> t(rows);
        py::array_t<double> time(rows);
        for (py::ssize_t i = 0; i < rows; ++i) {
          t.mutable_at(i) = sn[static_cast<std::size_t>(i)].turn;
          time.mutable_at(i) = sn[static_cast<std::size_t>(i)].time;
        }
        out["turn"] = t;
        out["time"] = time;
        auto grid = [&](auto field) {
          py::array_t<double> a({rows, cols});
          auto m = a.mutable_unchecked<2>();
          for (py::ssize_t i = 0; i < rows; ++i)
            for (py::ssize_t j = 0; j < cols; ++j) m(i, j) = field(sn[static_cast<std::size_t>(i)].beam)[static_cast<std::size_t>(j)];
          return a;
        };
        out["x"] = grid([](const Particles& b) -> const std::vector<double>& { return b.x; });
        out["px"] = grid([](const Particles& b) -> const std::vector<double>& { return b.px; });
        out["y"] = grid([](const Particles& b) -> const std::vector<double>& { return b.y; });
        out["py"] = grid([](const Particles& b) -> const std::vector<double>& { return b.py; });
        out["tau"] = grid([](const Particles& b) -> const std::vector<double>& { return b.tau; });
        out["ptau"] = grid([](const Particles& b) -> const std::vector<double>& { return b.ptau; });
        out["sx"] = grid([](const Particles& b) -> const std::vector<double>& { return b.sx; });
        out["sy"] = grid([](const Particles& b) -> const std::vector<double>& { return b.sy; });
        out["ss"] = grid([](const Particles& b) -> const std::vector<double>& { return b.ss; });
        py::array_t<bool> lost({rows, cols});
        auto lm = lost.mutable_unchecked<2>();
        for (py::ssize_t i = 0; i < rows; ++i)
          for (py::ssize_t j = 0; j < cols; ++j)
            lm(i, j) = sn[static_cast<std::size_t>(i)].beam.lost[static_cast<std::size_t>(j)] != 0;
        out["lost"] = lost;
        out["spin_rate"] = column(r.particles, [](const ParticleResult& q) { return q.spin_rate; });
        out["turns"] = r.turns;
        return out;
      },
      py::arg("ring"), py::arg("beam"), py::arg("turns"), py::arg("every") = 1, py::arg("threads") = 0,
      py::arg("progress") = py::none(), py::arg("mode") = "element", py::arg("map_order") = 3,
      py::arg("map_form") = "symplectic", py::arg("map_tolerance") = 1e-7,
      "track the beam in place; the beam at turn 0, every `every` turns and at the end (records x particles)");
  m.def(
      "twiss_table",
      [](Ring& ring, bool spin) {
        ensure_prepared(ring);
        const OpticsResult o = compute_optics(ring, true);
        py::dict d;
        if (spin) {
          // The closed spin solution along the ring (Xsuite's spin_x, spin_y, spin_z: the
          // beam's frame x radial, y vertical, z along s), NaN with the reason where n0 has
          // no direction, and the spin optics' scalars.
          BeamSpinOptics b;
          SpinAlong along;
          {
            py::gil_scoped_release release;
            b = beam_spin_optics(ring, Frame::cw(), 3, nullptr);
            along = spin_along(ring, b.so.tracked);
          }
          const double nan = std::numeric_limits<double>::quiet_NaN();
          for (int c = 0; c < 3; ++c) {
            std::vector<double> v(o.twiss.size(), nan);
            for (std::size_t i = 0; i < v.size() && i < along.n0.size(); ++i) v[i] = along.n0[i][c];
            d[c == 0 ? "spin_x" : c == 1 ? "spin_y" : "spin_z"] = py::array(py::cast(v));
          }
          d["spin_tune"] = b.so.tracked.spin_tune();
          d["spin_axis_undefined"] = along.why;
          d["spin_optics"] = spin_optics_dict(b);
        }
        // One column per TwissPoint member, in Python's (Xsuite's) names.
        static const std::pair<const char*, double TwissPoint::*> columns[] = {
            {"s", &TwissPoint::s},         {"betx", &TwissPoint::beta_x}, {"alfx", &TwissPoint::alpha_x},
            {"mux", &TwissPoint::mu_x},    {"bety", &TwissPoint::beta_y}, {"alfy", &TwissPoint::alpha_y},
            {"muy", &TwissPoint::mu_y},    {"dx", &TwissPoint::dx},       {"dpx", &TwissPoint::dpx},
            {"dy", &TwissPoint::dy},       {"dpy", &TwissPoint::dpy},     {"x", &TwissPoint::x_co},
            {"px", &TwissPoint::px_co},    {"y", &TwissPoint::y_co},      {"py", &TwissPoint::py_co}};
        for (const auto& [key, member] : columns) {
          std::vector<double> v;
          v.reserve(o.twiss.size());
          for (const auto& p : o.twiss) v.push_back(p.*member);
          d[key] = py::array(py::cast(v));
        }
        d["name"] = unique_row_names(o.twiss);
        d["qx"] = o.qx;
        d["qy"] = o.qy;
        d["dqx"] = o.chromaticity_x;
        d["dqy"] = o.chromaticity_y;
        d["slip_factor"] = o.slip_factor;
        d["gamma_transition"] = o.gamma_transition;
        d["circumference"] = o.circumference;
        d["synchrotron_tune"] = o.synchrotron_tune;
        d["tfs"] = tfs_twiss(ring, o);
        return d;
      },
      py::arg("ring"), py::arg("spin") = false,
      "the Twiss table at every element exit (s = 0 first) with the optics scalars and its TFS text; spin: the "
      "closed spin solution's columns and the spin optics");
  m.def(
      "write_ring",
      [](Ring& ring, const std::string& path, const std::string& format) {
        ensure_prepared(ring);
        const StepperSettings defaults{3, 1};  // the scenario's default integrator settings
        std::string text;
        if (format == "pals")
          text = write_pals(ring, defaults, defaults, "python");
        else if (format == "bmad")
          text = write_bmad(ring, "python");
        else if (format == "madx")
          text = write_madx(ring, "python");
        else
          throw InputError("Ring.to_file: format '" + format + "' (pals, bmad or madx)");
        write_file_atomic(path, text);
      },
      py::arg("ring"), py::arg("path"), py::arg("format") = "pals",
      "write the ring as `sextant lattice export` does (pals reads back to the same bits)");
  m.def(
      "closed_orbit_spin",
      [](Ring& ring, double delta, const std::string& direction) {
        const Frame f = frame_named(direction, "spin_tune_vs");
        ensure_prepared(ring);
        ClosedOrbitSpin c;
        {
          py::gil_scoped_release release;
          c = closed_orbit_spin(f.counter_rotating ? ring.counter_rotating() : ring, delta);
        }
        py::dict d;
        d["spin_tune"] = c.spin_tune();
        d["in_plane_rate"] = c.in_plane_rate();
        d["vertical_rate"] = f.vertical(c.vertical_rate());
        d["turn_time"] = c.turn_time;
        return d;
      },
      py::arg("ring"), py::arg("delta"), py::arg("direction") = "cw",
      "spin on the closed orbit at delta (RF off, element tracking): spin_tune, in_plane_rate, vertical_rate "
      "(rad/s, lab frame), turn_time (s)");
  m.def(
      "invariant_spin_field",
      [](Ring& ring, double delta, py::array_t<double, py::array::c_style | py::array::forcecast> points, int turns,
         int order, const std::string& direction) {
        const Frame f = frame_named(direction, "invariant_spin_field");
        if (points.ndim() != 2 || points.shape(1) != 4)
          throw InputError("invariant_spin_field: the points are an (n, 4) array of (x, px, y, py)");
        std::vector<std::array<double, 4>> pts(static_cast<std::size_t>(points.shape(0)));
        auto in = points.unchecked<2>();
        for (std::size_t i = 0; i < pts.size(); ++i)
          for (int k = 0; k < 4; ++k) pts[i][k] = in(static_cast<py::ssize_t>(i), k);
        ensure_prepared(ring);
        InvariantSpinField isf;
        {
          py::gil_scoped_release release;
          const Ring& r = f.counter_rotating ? ring.counter_rotating() : ring;
          // order 0: element tracking (a reference for the maps, or a ring without them)
          const OneTurnMaps maps = order == 0 ? OneTurnMaps{} : build_one_turn_maps(r, order);
          isf = invariant_spin_field(r, maps, delta, pts, turns);
        }
        const py::ssize_t n = static_cast<py::ssize_t>(pts.size());
        auto vectors = [&](const std::vector<Vector3>& v) {
          py::array_t<double> a({n, py::ssize_t{3}});
          auto w = a.mutable_unchecked<2>();
          for (py::ssize_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k) w(i, k) = v[static_cast<std::size_t>(i)][k];
          return a;
        };
        py::array_t<double> coef({py::ssize_t{3}, py::ssize_t{4}});
        auto cw = coef.mutable_unchecked<2>();
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 4; ++k) cw(r, k) = isf.coefficients[r][k];
        py::dict d;
        d["n"] = vectors(isf.stroboscopic);
        d["n_error"] = py::array_t<double>(n, isf.error.data());
        d["n_linear"] = vectors(isf.linear);
        d["n_linear_error"] = py::array_t<double>(n, isf.linear_error.data());
        py::array_t<bool> lost(n);
        for (py::ssize_t i = 0; i < n; ++i) lost.mutable_at(i) = isf.lost[static_cast<std::size_t>(i)] != 0;
        d["lost"] = lost;
        d["linear_coefficients"] = coef;
        d["n0"] = py::make_tuple(isf.closed.n0.axis[0], isf.closed.n0.axis[1], isf.closed.n0.axis[2]);
        d["closed_orbit"] = py::make_tuple(isf.closed.orbit[0], isf.closed.orbit[1], isf.closed.orbit[2],
                                           isf.closed.orbit[3]);
        d["spin_tune"] = isf.closed.spin_tune();
        d["tune_x"] = isf.tune_x;
        d["tune_y"] = isf.tune_y;
        d["resonance_distance"] = isf.resonance_distance;
        d["map_spin_error"] = isf.map_spin_error;
        d["map_orbit_error"] = isf.map_orbit_error;
        d["turns"] = isf.turns;
        d["maps"] = isf.maps;
        d["why"] = isf.why;
        d["linear_why"] = isf.linear_why;
        d["undefined"] = isf.undefined;
        return d;
      },
      py::arg("ring"), py::arg("delta"), py::arg("points"), py::arg("turns") = 4096, py::arg("order") = 3,
      py::arg("direction") = "cw",
      "the invariant spin field at s = 0 (RF off) at points (x, px, y, py): stroboscopic average on the maps of "
      "`order` (0: element tracking) and the first-order solution");
  m.def(
      "read_beam",
      [](const std::string& path, const Ring& ring, int64_t iteration) {
        std::vector<double> d;
        // Any count whose records fit in this machine's memory (about 200 bytes per particle read).
        PythonStop stop;  // Ctrl-C ends the read (in its child process) within a second
        Particles b;
        try {
          b = read_openpmd_beam(path, iteration, ring.reference, d, 0,
                                static_cast<std::size_t>(std::min(1e9, default_memory_limit_bytes() / 200.0)));
        } catch (const InputError&) {
          stop.raise_if_stopped();
          throw;
        }
        stop.raise_if_stopped();
        return b;
      },
      py::arg("path"), py::arg("ring"), py::arg("iteration") = -1,
      "the particles of an openPMD (BeamPhysics) file, iteration -1 = the last, in the coordinates of `ring`'s "
      "reference (x, y in m; px, py = P/p0; tau in m; ptau = (E - E0)/(p0 c); unit spin)");
  m.def(
      "write_beam",
      [](const std::string& path, const Ring& ring, const Particles& beam, int64_t turn) {
        const double t = static_cast<double>(turn) * ring.revolution_period();
        write_openpmd_beam(path, {BeamSnapshot{turn, t, beam, {}}}, ring.reference, ring.revolution_period(),
                           "python", "python module");
      },
      py::arg("path"), py::arg("ring"), py::arg("beam"), py::arg("turn") = 0,
      "write `beam` as openPMD 2.0 (BeamPhysics) to `path`, one iteration `turn` (its time turn * T_rev, s)");
  m.def(
      "spin_optics",
      [](Ring& ring, int order, double step, const std::string& direction, const Particles* beam, bool track_average) {
        const Frame f = frame_named(direction, "spin_optics");
        ensure_prepared(ring);
        BeamSpinOptics b;
        {
          py::gil_scoped_release release;
          b = beam_spin_optics(ring, f, order, beam, step, track_average);
        }
        py::dict d = spin_optics_dict(b);
        if (beam) d["predicted_rates"] = py::array_t<double>(b.predicted.rate.size(), b.predicted.rate.data());
        return d;
      },
      py::arg("ring"), py::arg("order") = 3, py::arg("step") = 1e-4, py::arg("direction") = "cw",
      py::arg("beam") = nullptr, py::arg("track_average") = true,
      "spin on the closed orbit (TABLES['spin_optics']); with a beam its predicted rates");
  m.def(
      "optimize",
      [](const Scenario& sc, const std::string& knobs, const std::string& objective, int max_evaluations,
         double confirm_duration) {
        OptimizeRequest req{knobs, objective, max_evaluations, confirm_duration};
        std::vector<std::string> warnings;
        OptimizeOutcome o;
        PythonStop stop;  // Ctrl-C ends the confirming run after its current turn
        try {
          py::gil_scoped_release release;
          o = optimize_scenario(sc, req, {}, [&](const std::string& w) { warnings.push_back(w); });
        } catch (const InputError&) {
          stop.raise_if_stopped();
          throw;
        }
        stop.raise_if_stopped();
        nlohmann::json j = o.to_json();
        j["warnings"] = warnings;
        return j.dump();
      },
      py::arg("scenario"), py::arg("knobs"), py::arg("objective") = "sct", py::arg("max_evaluations") = 200,
      py::arg("confirm_duration") = -1.0, "sextant optimize --json, as text");
  m.def("ptau_from_delta", [](const Ring& r, double d) { return ptau_from_delta(r.kinematics(), d); });
  m.def("delta_from_ptau", [](const Ring& r, double p) { return delta_from_ptau(r.kinematics(), p); });
}
