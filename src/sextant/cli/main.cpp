// sextant: beam and spin dynamics in frozen-spin storage rings.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sextant/app/map_check.hpp"
#include "sextant/app/optimize.hpp"
#include "sextant/app/resources.hpp"
#include "sextant/app/run_directory.hpp"
#include "sextant/app/run_outputs.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/app/summary_table.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/signals.hpp"
#include "sextant/interchange/lattice_export.hpp"
#include "sextant/interchange/pals.hpp"
#include "sextant/interchange/tfs.hpp"
#include "sextant/io/output.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/optics/spin_optimize.hpp"
#include "sextant/parallel/comm.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/tracking/ibs_kicks.hpp"
#include "sextant/tracking/rf_noise.hpp"
#include "sextant/tracking/gas_scattering.hpp"
#ifdef _OPENMP
#include <omp.h>
#endif

using namespace sextant;

namespace {

bool g_quiet = false;  // --quiet: no progress bar

std::function<void(double)> progress_bar() {
  if (g_quiet || !::isatty(STDERR_FILENO)) return {};
  auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [start](double f) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
    const int w = 40, k = static_cast<int>(f * w);
    std::fprintf(stderr, "\r[%s%s] %5.1f%%  %6.1f s left ", std::string(k, '#').c_str(),
                 std::string(w - k, '.').c_str(), 100 * f, f > 0 ? el * (1 - f) / f : 0.0);
    if (f >= 1.0) std::fprintf(stderr, "\n");
  };
}

int cmd_plot(const std::string& dir);

// The standard figures of a finished run or scan (output.figures): a missing matplotlib
// is a warning, never a failed run.
void draw_figures(const Scenario& sc, const std::string& dir) {
  const Settings& s = sc.settings();
  if (!s.output.figures) return;
  int rc = 0;
  try {
    rc = cmd_plot(dir);
  } catch (const InputError& e) {  // no plotting script: the run itself is complete
    std::fprintf(stderr, "sextant: warning: %s\n", e.what());
    rc = 2;
  }
  if (rc != 0)
    std::fprintf(stderr,
                 "sextant: warning: figures not drawn (needs /usr/bin/python3 with matplotlib); the data are "
                 "in %s/, retry with: sextant plot %s\n",
                 dir.c_str(), dir.c_str());
}

std::atomic<int>& g_stop = pending_signal();
extern "C" void on_signal(int sig) { g_stop.store(sig); }

int cmd_run(const std::string& file, const std::vector<std::string>& sets, const std::string& out_arg,
            const std::string& resume_dir) {
  // Signals from the start: a long set-up can be interrupted too (run_scenario checks).
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::string out = out_arg;
  std::string blob;
  Scenario sc;
  const Comm& comm = Comm::world();
  std::unique_ptr<RunDirectory> dir;
  auto warn = [](const std::string& w) { std::fprintf(stderr, "sextant: warning: %s\n", w.c_str()); };
  if (!resume_dir.empty() && comm.root()) dir = std::make_unique<RunDirectory>(resume_dir, RunDirectory::Mode::Resume);
  if (!resume_dir.empty()) {
    if (!file.empty() || !sets.empty())
      throw InputError("--resume DIR continues DIR/scenario.yaml as it was: give no scenario file or --set");
    // The checkpoint: a regular file with content (an empty one, or a directory, would
    // otherwise read as "no checkpoint" and restart from turn 0 without a word).
    const std::string ck = resume_dir + "/checkpoint.bin";
    struct stat st {};
    if (::stat(ck.c_str(), &st) != 0) throw InputError(ck + ": cannot open (no checkpoint to resume from)");
    if (!S_ISREG(st.st_mode)) throw InputError(ck + ": not a regular file (no checkpoint to resume from)");
    std::ifstream in(ck, std::ios::binary);
    if (!in) throw InputError(ck + ": cannot open (no checkpoint to resume from)");
    std::stringstream b;
    b << in.rdbuf();
    blob = b.str();
    if (blob.empty())
      throw InputError(ck + ": empty (a checkpoint whose write never finished): nothing to resume from");
    sc = load_scenario(resume_dir + "/scenario.yaml", {});
    out = resume_dir;
  } else {
    sc = load_scenario(file, sets);
    if (comm.root()) {
      // Locked, checked writable and holding the scenario (and the files it names)
      // before any tracking.
      dir = std::make_unique<RunDirectory>(out, RunDirectory::Mode::Fresh, warn);
      save_run_scenario(out, sc);
    }
  }
  RunOptions opt;
  opt.progress = progress_bar();
  opt.warn = warn;
  opt.comm = &comm;
  if (!comm.root()) opt.progress = {};
  opt.checkpoint_dir = out;
  opt.stop = &g_stop;
  if (!blob.empty()) opt.resume = &blob;
  RunOutcome run = run_scenario(sc, opt);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!comm.root()) return run.result.interrupted ? 128 + g_stop.load() : 0;  // rank 0 writes and reports
  write_run_outputs(out, run);
  if (run.result.interrupted && comm.size() > 1) {
    std::fprintf(stderr,
                 "sextant: interrupted at turn %lld of %lld: partial outputs in %s/ (runs on several MPI ranks write "
                 "no checkpoint: run again to continue)\n",
                 static_cast<long long>(run.result.turns), static_cast<long long>(turns_for(sc, run.ring)),
                 out.c_str());
    return 128 + g_stop.load();
  }
  if (run.result.interrupted) {
    std::fprintf(stderr,
                 "sextant: interrupted at turn %lld of %lld: checkpoint and partial outputs in %s/; "
                 "continue with: sextant run --resume %s\n",
                 static_cast<long long>(run.result.turns), static_cast<long long>(turns_for(sc, run.ring)), out.c_str(),
                 out.c_str());
    return 128 + g_stop.load();
  }
  std::remove((out + "/checkpoint.bin").c_str());  // complete: nothing to resume
  const RunResult& r = run.result;
  std::printf("sextant run: %zu particles, %lld turns (%.6g s of storage) in %.2f s wall on %d threads x %d ranks\n",
              r.particles.size(), static_cast<long long>(r.turns), r.duration, r.wall_seconds, r.threads, comm.size());
  if (run.control->active())
    std::printf("  PID (K_P = %g, K_I = %g, K_D = %g, tau = %.4g s): final k_s %.6g T/m^2 (+k_s at QF)\n",
                sc.settings().control.pid.kp, sc.settings().control.pid.ki, sc.settings().control.pid.kd,
                run.control->period(), r.final_sextupole_strength);
  std::printf(
      "  spin rate (d theta/dt, theta = atan2(s_x, s_s), %s fit from t = %.4g s): mean %.6e rad/s, rms %.6e "
      "rad/s\n",
      run.summary.rate_fit.c_str(), run.summary.fit_start_time, r.spin_rate_mean, r.spin_rate_rms);
  std::printf("  d<s_x>/dt over the fit window %.4e rad/s; spin coherence time (1 rad / rms) %.6g s; lost %zu\n",
              run.summary.sx_drift, r.spin_coherence_time, r.lost);
  std::printf("  outputs in %s/\n", out.c_str());
  if (r.nonfinite > 0) {
    std::fprintf(stderr,
                 "sextant: error: %zu particle(s) ended with coordinates or spins that are not finite: the results are "
                 "not valid (summary.json says complete: false); check the scenario's values (sextant check)\n",
                 r.nonfinite);
    return 2;
  }
  draw_figures(sc, out);
  if (r.lost == r.particles.size()) {
    const ParticleResult* first = &r.particles.front();
    for (const auto& p : r.particles)
      if (p.lost_turn < first->lost_turn) first = &p;
    std::fprintf(stderr,
                 "sextant: error: all %zu particles lost (the first at turn %lld in %s, the last k_s %.6g T/m^2); "
                 "the partial run is in %s/\n",
                 r.particles.size(), static_cast<long long>(first->lost_turn), first->lost_element.c_str(),
                 r.final_sextupole_strength, out.c_str());
    return 2;
  }
  return 0;
}

int cmd_scan(const std::string& file, const std::vector<std::string>& sets, const std::string& key,
             const std::string& values, const std::string& out) {
  Scenario sc = load_scenario(file, sets);
  const std::vector<std::string> v = parse_scan_values(values);
  const Comm& comm = Comm::world();
  scan_points(sc, key, v);  // bad input leaves no folder behind
  std::unique_ptr<RunDirectory> dir;
  if (comm.root()) dir = std::make_unique<RunDirectory>(out, RunDirectory::Mode::Fresh);
  // SIGINT/SIGTERM: the running points stop after their turn, exit 128 + N (Interrupted).
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ScanResult scan = run_scan(sc, key, v, out, static_cast<int>(sc.settings().tracking.threads),
                             comm.root() ? progress_bar() : std::function<void(double)>{}, &comm, &g_stop);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!comm.root()) return 0;
  write_scan_outputs(out, sc, scan);
  std::printf("sextant scan: %s over %zu points in %.2f s wall on %d threads x %d ranks\n", key.c_str(),
              scan.rows.size(), scan.wall_seconds, scan.threads, comm.size());
  std::printf("  %-22s %-14s %-14s %-14s\n", key.c_str(), "rate_mean", "rate_rms", "SCT");
  for (const auto& r : scan.rows)
    std::printf("  %-22.8g %-14.6e %-14.6e %-14.6g\n", r.value, r.spin_rate_mean, r.spin_rate_rms, r.sct);
  std::printf("  linear fit: rate_mean = %.6e + %.6e * %s (R^2 = %.6f); zero crossing at %.6g\n", scan.fit.c[0],
              scan.fit.c[1], key.c_str(), scan.fit.r2, scan.zero_crossing);
  std::printf("  outputs in %s/ (scan.csv, scan.json, points/)\n", out.c_str());
  draw_figures(sc, out);
  return 0;
}

// The plotting script: PREFIX/share/sextant/plot.py beside an installed binary
// (PREFIX/bin/sextant, located through /proc/self/exe, so a moved prefix still works),
// else the source tree's (a binary in build/). Neither: an error that says where it looked.
std::string plot_script() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  std::vector<std::string> tried;
  if (!ec) {
    const std::filesystem::path installed = exe.parent_path().parent_path() / "share" / "sextant" / "plot.py";
    if (std::filesystem::is_regular_file(installed, ec)) return installed.string();
    tried.push_back(installed.string());
    // pip install: the binary is PACKAGE/bin/sextant beside PACKAGE/plot.py
    const std::filesystem::path package = exe.parent_path().parent_path() / "plot.py";
    if (std::filesystem::is_regular_file(package, ec)) return package.string();
    tried.push_back(package.string());
  }
  const std::string source = std::string(SEXTANT_PYTHON_DIR) + "/sextant/plot.py";
  if (std::filesystem::is_regular_file(source, ec)) return source;
  tried.push_back(source);
  std::string where;
  for (const auto& t : tried) where += (where.empty() ? "" : ", ") + t;
  throw InputError("plot: the plotting script is not installed (looked for " + where +
                   "; install with cmake --install BUILD --prefix PREFIX)");
}

// The interpreter sextant's Python parts run under: /usr/bin/python3, or $SEXTANT_PYTHON.
std::string python_program() {
  const char* e = std::getenv("SEXTANT_PYTHON");
  return e && *e ? e : "/usr/bin/python3";
}

int cmd_plot(const std::string& dir) {
  const std::string py = python_program();
  const std::string script = plot_script();
  std::vector<std::string> args = {py, script, dir};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "sextant: error: cannot run %s (set SEXTANT_PYTHON)\n", py.c_str());
    ::_exit(2);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 1;
}

// sextant serve: the Tango device server of sextant/serve.py, run by /usr/bin/python3 (or
// $SEXTANT_PYTHON) with the package this binary belongs to on PYTHONPATH: build/python
// beside a build tree's build/sextant, or the site folder of a pip install's
// PACKAGE/bin/sextant.
int cmd_serve(const std::string& file, const std::vector<std::string>& sets, const std::string& pace, int port,
              const std::string& out, bool lock_step) {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  std::string root;
  if (!ec)
    for (const std::filesystem::path& c : {exe.parent_path() / "python", exe.parent_path().parent_path().parent_path()})
      if (std::filesystem::is_regular_file(c / "sextant" / "serve.py", ec)) {
        root = c.string();
        break;
      }
  if (root.empty())
    throw InputError("serve: the sextant Python package is not beside this program (build it, or pip install it)");
  const std::string py = python_program();
  std::vector<std::string> args = {py, "-m", "sextant.serve", "--port", std::to_string(port)};
  if (!pace.empty()) {
    args.push_back("--pace");
    args.push_back(pace);
  }
  if (!out.empty()) {
    args.push_back("--output");
    args.push_back(out);
  }
  if (lock_step) args.push_back("--lock-step");
  if (!file.empty()) args.push_back(file);
  for (const auto& kv : sets) {
    args.push_back("--set");
    args.push_back(kv);
  }
  const char* old = std::getenv("PYTHONPATH");
  const std::string path = root + (old && *old ? std::string(":") + old : std::string());
  ::setenv("PYTHONPATH", path.c_str(), 1);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  ::execvp(argv[0], argv.data());
  throw InputError("serve: cannot run " + py + " (" + std::strerror(errno) + "; set SEXTANT_PYTHON)");
}

int cmd_lattice_export(const std::string& file, const std::vector<std::string>& sets, const std::string& format,
                       const std::string& out) {
  Scenario sc = load_scenario(file, sets);
  Ring ring = build_ring(sc);
  const Settings& s = sc.settings();
  const StepperSettings defl{static_cast<int>(s.integrator.stages), static_cast<int>(s.integrator.deflector_steps)};
  const StepperSettings mag{static_cast<int>(s.integrator.stages), static_cast<int>(s.integrator.magnet_steps)};
  const std::string origin = file.empty() ? std::string("the built-in default scenario") : file;
  std::string text;
  if (format == "pals")
    text = write_pals(ring, defl, mag, origin);
  else if (format == "bmad")
    text = write_bmad(ring, origin);
  else
    text = write_madx(ring, origin);
  write_file_atomic(out, text);
  return 0;
}

// Spin on the closed orbit of each stored beam (optics --spin), each with the scenario's
// beam (that direction's) and its rates predicted; a warning where the averaged formula
// is off.
std::vector<BeamSpinOptics> stored_beams_spin_optics(const Ring& cw_ring, const Scenario& sc) {
  const auto& direction = sc.settings().beam.direction;
  const int order = static_cast<int>(sc.settings().tracking.map.order);
  std::vector<BeamSpinOptics> out;
  for (const Frame frame : {Frame::cw(), Frame::ccw()}) {
    if (direction != "both" && (direction == "ccw") != frame.counter_rotating) continue;
    std::vector<double> deltas;
    const Particles beam =
        build_beam(sc, frame.counter_rotating ? cw_ring.counter_rotating() : cw_ring, deltas, frame);
    out.push_back(beam_spin_optics(cw_ring, frame, order, &beam, 1e-4, true));
    if (const std::string off = out.back().so.averaged_disagreement(frame); !off.empty())
      std::fprintf(stderr, "sextant: warning: spin optics (%s): the synchrotron-averaged formula is off: %s\n",
                   frame.direction(), off.c_str());
  }
  return out;
}

// Their columns from spin_optics_columns(): JSON by beam name, or text.
nlohmann::json spin_optics_report(const std::vector<BeamSpinOptics>& beams, bool print) {
  nlohmann::json all = nlohmann::json::object();
  for (const BeamSpinOptics& b : beams) {
    nlohmann::json& j = all[b.frame.direction()];
    if (print)
      std::printf("spin on the closed orbit (%s), delta = 0, RF off, by element tracking:\n", b.frame.direction());
    for (const auto& c : spin_optics_columns()) {
      j[c.name] = json_cell(c, b);
      if (!print) continue;
      if (c.kind == ColumnKind::Text) {
        if (!c.text(b).empty()) std::printf("  %-44s %s\n", c.name, c.text(b).c_str());
      } else if (c.kind == ColumnKind::Integer) {
        std::printf("  %-44s %d\n", c.name, static_cast<int>(c.value(b, 0)));
      } else {
        std::printf("  %-44s % .9e %s\n", c.name, c.value(b, 0), std::string(c.unit) == "1" ? "" : c.unit);
      }
    }
  }
  return all;
}

// The TFS file's spin part (optics --spin --tfs): the spin-optics table's columns of the
// beam `ring` is (upper-case, non-finite ones named in SPIN_NOT_FINITE), and n0 along it.
TfsSpin tfs_spin(const Ring& ring, const BeamSpinOptics& b) {
  TfsSpin t;
  std::string not_finite;
  for (const auto& c : spin_optics_columns()) {
    std::string key = c.name;
    for (char& ch : key) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    if (c.kind == ColumnKind::Text) {
      std::string v = c.text(b);  // TFS strings cannot hold a double quote or a line break
      for (char& ch : v) ch = ch == '"' ? '\'' : ch == '\n' || ch == '\r' ? ' ' : ch;
      if (!v.empty()) t.strings.emplace_back(key, v);
    } else if (const double v = c.value(b, 0); std::isfinite(v)) {
      t.numbers.emplace_back(key, v);
    } else {
      not_finite += (not_finite.empty() ? "" : " ") + key;
    }
  }
  if (!not_finite.empty()) t.strings.emplace_back("SPIN_NOT_FINITE", not_finite);
  const SpinAlong along = spin_along(ring, b.so.tracked);
  if (along.n0.empty()) t.strings.emplace_back("SPIN_AXIS_UNDEFINED", along.why);
  for (const Vector3& n : along.n0) t.n0.push_back(n);
  return t;
}

int cmd_optics(const std::string& file, const std::vector<std::string>& sets, bool json, const std::string& twiss,
               const std::string& tfs, bool spin) {
  Scenario sc = load_scenario(file, sets);
  Ring ring = build_ring(sc);
  const Ring cw_ring = ring;
  // beam.direction = ccw: the optics the counter-clockwise beam sees (its own frame for
  // s and the Twiss functions; the closed orbit's y in the lab frame, up).
  const auto& direction = sc.settings().beam.direction;
  const Frame frame = direction == "ccw" ? Frame::ccw() : Frame::cw();
  if (frame.counter_rotating) ring = ring.counter_rotating();
  const OpticsResult o = compute_optics(ring, true);
  double y_rms = 0, y_max = 0, x_rms = 0, x_max = 0;
  for (const auto& p : o.twiss) {
    y_rms += p.y_co * p.y_co;
    x_rms += p.x_co * p.x_co;
    y_max = std::max(y_max, std::abs(p.y_co));
    x_max = std::max(x_max, std::abs(p.x_co));
  }
  y_rms = std::sqrt(y_rms / static_cast<double>(o.twiss.size()));
  x_rms = std::sqrt(x_rms / static_cast<double>(o.twiss.size()));
  if (!twiss.empty()) {
    std::ostringstream t;
    t.precision(10);
    t << "s,name,beta_x,alpha_x,beta_y,alpha_y,mu_x,mu_y,dx,dpx,x_co,y_co\n";
    for (const auto& p : o.twiss)
      t << p.s << ',' << csv_field(p.name) << ',' << p.beta_x << ',' << p.alpha_x << ',' << p.beta_y << ',' << p.alpha_y
        << ',' << p.mu_x << ',' << p.mu_y << ',' << p.dx << ',' << p.dpx << ',' << p.x_co << ','
        << frame.vertical(p.y_co) << '\n';
    write_file_atomic(twiss, t.str());
  }
  std::vector<BeamSpinOptics> spin_beams;
  if (spin) spin_beams = stored_beams_spin_optics(cw_ring, sc);
  if (!tfs.empty()) {
    // With --spin: the spin part of this direction's beam (cw when both are stored).
    const BeamSpinOptics* b = nullptr;
    for (const BeamSpinOptics& x : spin_beams)
      if (!b && x.frame.counter_rotating == frame.counter_rotating) b = &x;
    const TfsSpin ts = b ? tfs_spin(ring, *b) : TfsSpin{};
    write_file_atomic(tfs, tfs_twiss(ring, o, b ? &ts : nullptr));
  }
  if (json) {
    nlohmann::json j = {{"qx", o.qx},
                        {"qy", o.qy},
                        {"chromaticity_x", o.chromaticity_x},
                        {"chromaticity_y", o.chromaticity_y},
                        {"slip_factor", o.slip_factor},
                        {"gamma_transition", number_or_null(o.gamma_transition)},
                        {"circumference", o.circumference},
                        {"revolution_frequency", o.revolution_frequency},
                        {"synchrotron_tune", o.synchrotron_tune},
                        {"rf_stable_phase", o.rf_stable_phase},
                        {"beta_gamma", ring.reference.beta_gamma()},
                        {"gamma", ring.reference.gamma0},
                        {"p0_MeV", ring.reference.p0_MeV},
                        {"direction", frame.direction()},
                        {"closed_orbit",
                         {{"x0", o.twiss.front().x_co},
                          {"y0", frame.vertical(o.twiss.front().y_co)},
                          {"x_rms", x_rms},
                          {"x_max", x_max},
                          {"y_rms", y_rms},
                          {"y_max", y_max}}}};
    if (spin) j["spin"] = spin_optics_report(spin_beams, false);
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("circumference        %.6f m\n", o.circumference);
  std::printf("revolution frequency %.6f Hz\n", o.revolution_frequency);
  std::printf("reference            p0 = %.6f MeV/c, gamma = %.9f, beta = %.9f\n", ring.reference.p0_MeV,
              ring.reference.gamma0, ring.reference.beta0);
  std::printf("tunes                Qx = %.6f, Qy = %.6f\n", o.qx, o.qy);
  std::printf("chromaticities       dQx/ddelta = %.5f, dQy/ddelta = %.5f\n", o.chromaticity_x, o.chromaticity_y);
  std::printf("slip factor          eta = %.6f (dT/T = eta delta)\n", o.slip_factor);
  std::printf("synchrotron tune     Qs = %.6e (RF phase %.4f rad)\n", o.synchrotron_tune, o.rf_stable_phase);
  std::printf("closed orbit (%s)   x0 = %.4e m, y0 = %.4e m (lab, y up); rms x %.3e m, y %.3e m; max |y| %.3e m\n",
              frame.direction(), o.twiss.front().x_co, frame.vertical(o.twiss.front().y_co), x_rms, y_rms, y_max);
  if (spin) spin_optics_report(spin_beams, true);
  return 0;
}

// sextant optimize: the knobs from the spin optics, then a tracked run at the optimum.
int cmd_optimize(const std::string& file, const std::vector<std::string>& sets, const OptimizeRequest& req, bool json) {
  const Scenario sc = load_scenario(file, sets);
  std::size_t shown = 0;
  auto progress = [&](const SpinOptimizeStep& st) {
    if (json || g_quiet) return;
    if (shown++ == 0) std::printf("  eval  knobs%*s  predicted mean (rad/s)  rms (rad/s)     SCT (s)\n", 20, "");
    std::string k;
    for (double v : st.knobs) {
      char b[32];
      std::snprintf(b, sizeof b, " % .8e", v);
      k += b;
    }
    std::printf("  %4zu %-26s  % .6e  %.6e  %.6g\n", shown, k.c_str(), st.figures().mean, st.figures().rms,
                st.figures().sct);
    std::fflush(stdout);
  };
  auto warn = [](const std::string& w) { std::fprintf(stderr, "sextant: warning: %s\n", w.c_str()); };
  if (!json) {
    std::printf("optimize: objective %s over", req.objective.c_str());
    std::printf(" %s (NLopt BOBYQA, bounded, from the spin optics; no tracking)\n", req.knobs.c_str());
  }
  const OptimizeOutcome o = optimize_scenario(sc, req, progress, warn);
  if (json) {
    std::cout << o.to_json().dump(2) << "\n";
    return 0;
  }
  for (std::size_t k = 0; k < o.frames.size(); ++k) {
    const PredictedFigures a = predicted_figures(o.result.start_optics[k].predicted);
    const PredictedFigures b = predicted_figures(o.result.optimum_optics[k].predicted);
    const char* d = o.frames[k].direction();
    std::printf("start    %-3s predicted mean % .6e rad/s, rms %.6e rad/s, SCT %.6g s\n", d, a.mean, a.rms, a.sct);
    std::printf("optimum  %-3s predicted mean % .6e rad/s, rms %.6e rad/s, SCT %.6g +- %.2g s\n", d, b.mean, b.rms,
                b.sct, b.sct_error);
  }
  std::printf("         %zu evaluations in %.3g s (%s)\n", o.result.history.size(), o.seconds, o.result.stop.c_str());
  std::printf("         --set \"ring.knobs=%s\"\n", o.ring_knobs.c_str());
  if (o.confirm) {
    const std::vector<const BeamResult*> tracked = o.confirm->result.beams();
    for (std::size_t k = 0; k < tracked.size() && k < o.frames.size(); ++k) {
      const BeamResult& r = *tracked[k];
      std::printf("confirm  %-3s tracked %.6g s (%s mode, loops off) in %.3g s: mean % .6e rad/s, rms %.6e rad/s, SCT "
                  "%.6g s, %.3g synchrotron periods, lost %zu\n",
                  o.frames[k].direction(), o.confirm->result.duration,
                  o.confirm_scenario.settings().tracking.mode.str().c_str(), o.confirm_seconds, r.spin_rate_mean,
                  r.spin_rate_rms, r.spin_coherence_time, r.fit_synchrotron_periods, r.lost);
    }
    if (o.confirmed) std::printf("         %s\n", o.verdict.c_str());
  }
  if (!o.result.converged) std::printf("warning: the minimiser did not converge: %s\n", o.result.stop.c_str());
  return 0;
}

int cmd_bench(bool json, int64_t turns, int repeats, const std::vector<std::string>& sets, double check_duration) {
  Scenario sc = load_scenario("", sets);
  const Settings& s = sc.settings();
  Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles beam0 = build_beam(sc, ring, deltas);
  int max_threads = 1;
#ifdef _OPENMP
  max_threads = omp_get_max_threads();
#endif
  // Map mode: the maps of the ring as it is (no loop here), built in each run; the rate
  // counts the tracking only and the build time is reported beside it.
  const bool map_mode = s.tracking.mode == "map";
  // 0: the default, 1000 turns, or 20000 in map mode (a map turn costs 1/25 of an element
  // turn): each measurement then lasts 0.2-0.4 s, long against a shared machine's hiccups.
  if (turns == 0) turns = map_mode ? 20000 : 1000;
  const MapSettings ms = map_settings(sc);
  double build_seconds = 0;
  // Each thread count `repeats` times; the median is reported (the machine may be shared).
  nlohmann::json runs = nlohmann::json::array();
  double best = 0;
  // 1 thread, all threads, and the default (0: all, or 1 where that is faster, chosen
  // as the run goes: ThreadChooser), each fixed count as asked; with tracking.threads = N
  // set, N alone (it was ignored).
  const int asked = static_cast<int>(s.tracking.threads);
  std::vector<int> counts = {1, max_threads, 0};
  if (asked > 0) counts = {asked};
  if (asked == 0 && max_threads == 1) counts = {1};
  double storage_rate = 0;  // the rate seconds_per_storage_second_74 is from: the default's
  for (int th : counts) {
    std::vector<double> rates, walls;
    std::string used;
    for (int rep = 0; rep < repeats; ++rep) {
      Particles beam = beam0;
      RunSettings st;
      st.turns = turns;
      st.threads = th;
      if (map_mode) st.map = &ms;
      const RunResult r = run_beam(ring, beam, deltas, st);
      const double build = r.map ? r.map->build_seconds : 0.0;
      build_seconds = build;
      used = r.threads_used;
      rates.push_back(static_cast<double>(beam.size()) * static_cast<double>(turns) / (r.wall_seconds - build));
      walls.push_back(r.wall_seconds);
    }
    std::vector<double> sorted = rates;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    runs.push_back({{"threads", th == 0 ? nlohmann::json("auto") : nlohmann::json(th)},
                    {"particle_turns_per_second", median},
                    {"samples_particle_turns_per_second", rates},
                    {"samples_wall_seconds", walls},
                    {"threads_used", used}});
    if (th == (asked > 0 ? asked : max_threads)) best = median;
    if (th == 0 || asked > 0 || counts.size() == 1) storage_rate = median;
  }
  const double f0 = ring.revolution_frequency();
  // The accuracy these settings give: the spin rate of delta = +-1e-4 closed-orbit
  // particles (RF off) against a tightly converged ring (3 stages, 8 steps everywhere).
  std::vector<std::string> tight = sets;
  for (const char* k : {"integrator.stages=3", "integrator.deflector_steps=8", "integrator.magnet_steps=8"})
    tight.push_back(k);
  const Ring fine = build_ring(load_scenario("", tight));
  const double rp = closed_orbit_rate(ring, 1e-4), rm = closed_orbit_rate(ring, -1e-4);
  const double fp = closed_orbit_rate(fine, 1e-4), fm = closed_orbit_rate(fine, -1e-4);
  const nlohmann::json accuracy = {{"delta", 1e-4},
                                   {"spin_rate", rp},
                                   {"reference_spin_rate", fp},
                                   {"odd_part_relative_error", std::abs((rp - rm) - (fp - fm)) / std::abs(fp - fm)},
                                   {"even_part_error", std::abs(0.5 * (rp + rm) - 0.5 * (fp + fm))},
                                   {"reference", "integrator.stages = 3, deflector_steps = 8, magnet_steps = 8"},
                                   {"units", "rad/s; odd part relative"}};
  nlohmann::json j = {{"particle_turns_per_second", best},
                      {"accuracy", accuracy},
                      {"threads", asked > 0 ? asked : max_threads},
                      // What a run with these settings takes: the default thread count (or
                      // the one asked), not the all-cores rate (2.7 times slower than one
                      // thread on a machine where another job holds a core).
                      {"seconds_per_storage_second_74", 74.0 * f0 / storage_rate},
                      {"seconds_per_storage_second_74_threads", asked > 0            ? nlohmann::json(asked)
                                                                : counts.size() == 1 ? nlohmann::json(1)
                                                                                     : nlohmann::json("auto")},
                      {"particles", beam0.size()},
                      {"turns", turns},
                      {"repeats", repeats},
                      {"lanes", kLanes},
                      {"build_level", sextant_build_level()},
                      {"spin", true},
                      {"integrator",
                       {{"stages", s.integrator.stages},
                        {"deflector_steps", s.integrator.deflector_steps},
                        {"magnet_steps", s.integrator.magnet_steps}}},
                      {"runs", runs}};
  j["tracking_mode"] = map_mode ? "map" : "element";
  // The real-time factor of whole runs, as `sextant run` reports it (the scenario's PID
  // loop, records and observers included; the maps' build and checks left out): storage
  // seconds per wall second for 16, 74 and 296 particles, `turns` turns each, on the
  // threads asked (tracking.threads; 0 = the adaptive default). Median of `repeats`.
  {
    nlohmann::json rt = nlohmann::json::array();
    const double duration = static_cast<double>(turns) / f0;
    for (const int n : {16, 74, 296}) {
      std::vector<std::string> run_sets = sets;
      for (const std::string& k : {"beam.particles=" + std::to_string(n), "tracking.duration=" + std::to_string(duration),
                                   std::string("tracking.pace=as_fast_as_possible")})
        run_sets.push_back(k);
      const Scenario rs = load_scenario("", run_sets);
      std::vector<double> factors;
      for (int rep = 0; rep < repeats; ++rep) factors.push_back(run_scenario(rs).pacer->real_time_factor());
      std::vector<double> sorted = factors;
      std::sort(sorted.begin(), sorted.end());
      rt.push_back({{"particles", n}, {"real_time_factor", sorted[sorted.size() / 2]}, {"samples", factors}});
    }
    j["real_time"] = {{"runs", rt},
                      {"threads", asked > 0 ? nlohmann::json(asked) : nlohmann::json("auto")},
                      {"turns", turns},
                      {"units", "storage seconds per wall second of the turn loop (>= 1: as fast as the beam)"}};
  }
  if (map_mode) {
    j["map"] = {{"order", ms.order},
                {"form", ms.symplectic ? "symplectic" : "taylor"},
                {"knob_nodes", ms.knob_nodes},
                {"build_seconds", build_seconds}};
    // The proof: the default study (its PID on) for check_duration s, element by element
    // and with maps, same beam, same threads.
    if (check_duration > 0) {
      const MapAccuracy a = compare_map_to_elements(sc, check_duration, max_threads);
      j["map_accuracy"] = {{"duration", a.duration},
                           {"particles", a.particles},
                           {"element_wall_seconds", a.element_wall_seconds},
                           {"map_wall_seconds", a.map_wall_seconds},
                           {"map_build_seconds", a.map_build_seconds},
                           {"speedup_whole_run", a.element_wall_seconds / a.map_wall_seconds},
                           {"spin_rate_max_error", a.spin_rate_max_error},
                           {"vertical_rate_max_error", a.vertical_rate_max_error},
                           {"odd_part_error", a.odd_part_error},
                           {"even_part_error", a.even_part_error},
                           {"delta_rms", a.delta_rms},
                           {"spin_rate_mean_element", a.spin_rate_mean_element},
                           {"spin_rate_mean_map", a.spin_rate_mean_map},
                           {"final_ks_element", a.final_ks_element},
                           {"final_ks_map", a.final_ks_map},
                           {"final_ks_relative_error", a.final_ks_relative_error},
                           {"mean_sx_max_error", a.mean_sx_max_error},
                           {"mean_sx_max", a.mean_sx_max},
                           {"action_x_max_relative_error", a.action_x_max_relative_error},
                           {"action_y_max_relative_error", a.action_y_max_relative_error},
                           {"lost_element", a.lost_element},
                           {"lost_map", a.lost_map},
                           {"shadow_passed", a.shadow_passed},
                           {"shadow_spin_rate_error", number_or_null(a.shadow_spin_rate_error)},
                           {"outside_domain", a.outside_domain},
                           {"units",
                            "s; rad/s for the spin rates (odd part: c1 delta_rms, even: |dc0| + |dc2| delta_rms^2 "
                            "of the rate-vs-delta fit); T/m^2; rad for <s_x>; actions relative"}};
    }
  }
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    for (const auto& r : runs) {
      const std::string th = r["threads"].is_string() ? r["threads"].get<std::string>() : r["threads"].dump();
      std::printf("%s thread(s): %.4g particle-turns/s (median of %d; %s, %d SIMD lanes)\n", th.c_str(),
                  r["particle_turns_per_second"].get<double>(), repeats, sextant_build_level(), kLanes);
    }
    std::printf("1 s of storage, 74 particles: %.1f s wall\n", 74.0 * f0 / best);
    for (const auto& r : j["real_time"]["runs"])
      std::printf("real-time factor, whole run with %d particles: %.3g (storage s per wall s)\n",
                  r["particles"].get<int>(), r["real_time_factor"].get<double>());
    if (j.contains("map_accuracy")) {
      const auto& a = j["map_accuracy"];
      std::printf(
          "map (order %d) against element tracking over %g s with the PID: spin rates %.2e rad/s (odd %.2e, even "
          "%.2e), final k_s %.2e relative, <s_x> %.2e rad, actions %.2e / %.2e relative\n",
          ms.order, a["duration"].get<double>(), a["spin_rate_max_error"].get<double>(),
          a["odd_part_error"].get<double>(), a["even_part_error"].get<double>(),
          a["final_ks_relative_error"].get<double>(), a["mean_sx_max_error"].get<double>(),
          a["action_x_max_relative_error"].get<double>(), a["action_y_max_relative_error"].get<double>());
    }
    std::printf(
        "accuracy (delta = +-1e-4 closed orbits vs 3 stages, 8 steps): odd part %.2e relative, even part "
        "%.2e rad/s\n",
        accuracy["odd_part_relative_error"].get<double>(), accuracy["even_part_error"].get<double>());
  }
  return 0;
}
}  // namespace

int run_main(int argc, char** argv);

int main(int argc, char** argv) {
  // A file-size limit (ulimit -f) makes a write fail with EFBIG, reported like a full disk,
  // instead of killing the process with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  Comm::init(&argc, &argv);
  const int rc = run_main(argc, argv);
  Comm::finalize();
  return rc;
}

int run_main(int argc, char** argv) {
  CLI::App app{"sextant: beam and spin dynamics in frozen-spin storage rings"};
  app.set_version_flag("--version", std::string("sextant ") + sextant_version() + " (" + sextant_git_revision() + "; " +
                                        sextant_build_level() + ", " + std::to_string(kLanes) +
                                        " SIMD lanes)");
  app.require_subcommand(1);
  std::string file, out = "sextant-run", twiss, tfs, scan_key, scan_values, plot_dir;
  std::vector<std::string> sets;
  bool json = false;
  bool spin = false;
  int64_t bench_turns = 0;
  int bench_repeats = 3;
  double bench_check = 1.0;

  auto* run = app.add_subcommand("run", "track a beam for tracking.duration and write the run directory");
  run->add_option("scenario", file, "scenario YAML (default: the built-in default scenario)");
  run->add_option("--set", sets, "override a key: --set a.b.c=value (repeatable)");
  run->add_option("-o,--output", out, "output directory")->capture_default_str();
  std::string resume_dir;
  run->add_option("--resume", resume_dir, "continue the interrupted or killed run in this directory");
  run->add_flag("-q,--quiet", g_quiet, "no progress bar (there is none when stderr is not a terminal either)");

  auto* scan = app.add_subcommand("scan", "run a scenario for each value of one key; scan.csv, scan.json, points/");
  scan->add_option("scenario", file, "scenario YAML")->required();
  scan->add_option("--param", scan_key, "the key to scan (any scenario key)")->required();
  scan->add_option("--values", scan_values, "v1,v2,... or start:stop:count")->required();
  scan->add_option("--set", sets, "override a key (repeatable)");
  scan->add_option("-o,--output", out, "output directory")->capture_default_str();
  scan->add_flag("-q,--quiet", g_quiet, "no progress bar (there is none when stderr is not a terminal either)");

  auto* plot = app.add_subcommand("plot", "render the standard figures of a run or scan directory to PNG");
  plot->add_option("dir", plot_dir, "run or scan directory")->required();

  std::string serve_pace;  // empty: the --set tracking.pace, else real_time
  int serve_port = 45450;
  auto* serve = app.add_subcommand("serve", "the ring as a Tango device that control-room software drives (python3-tango)");
  serve->add_option("scenario", file, "scenario YAML");
  serve->add_option("--set", sets, "override a key (repeatable)");
  serve->add_option("--pace", serve_pace, "tracking.pace of the served run (default: the --set one, else real_time)");
  serve->add_option("--port", serve_port, "the device server's port (no Tango database)")->check(CLI::Range(1, 65535));
  std::string serve_out;
  bool serve_lock_step = false;
  serve->add_option("-o,--output", serve_out, "the run directory the served run writes (default: none)");
  serve->add_flag("--lock-step", serve_lock_step,
                  "each controller period waits for the client's Step (an outside loop, bit for bit)");

  auto* optics = app.add_subcommand("optics", "linear optics from the tracker's one-turn map");
  optics->add_option("scenario", file, "scenario YAML");
  optics->add_option("--set", sets, "override a key (repeatable)");
  optics->add_flag("--json", json, "print JSON");
  optics->add_option("--twiss", twiss, "write Twiss and dispersion along s to this CSV file");
  optics->add_flag("--spin", spin,
                   "spin on the closed orbit of each beam: spin tune, n0, precession rates and their delta derivatives "
                   "(element tracking, the maps beside it)");
  optics->add_option("--tfs", tfs,
                     "write the Twiss table as a MAD-X TFS file (header Q1, Q2, DQ1, DQ2, ALFA, GAMMATR, LENGTH...)");

  OptimizeRequest opt_req;
  auto* optimize = app.add_subcommand(
      "optimize", "knobs (e.g. sextupole families) that maximise the spin coherence time predicted from the spin optics");
  optimize->add_option("scenario", file, "scenario YAML (default: the built-in default)");
  optimize->add_option("--set", sets, "override a key (repeatable)");
  optimize
      ->add_option("--knobs", opt_req.knobs,
                   "KNOB[=LOWER:UPPER],...: the knobs and their bounds (a T/m^2 knob without bounds: its start "
                   "+- 0.01), e.g. sextupole.qf,sextupole.qd")
      ->required();
  optimize
      ->add_option("--objective", opt_req.objective,
                   "sct (maximise the predicted SCT), mean_rate (zero the predicted beam-mean rate) or "
                   "zero:NAME,... (zero those columns of the spin optics, e.g. "
                   "zero:averaged_in_plane_rate_per_delta_hat2,averaged_in_plane_rate_per_jy)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            return v == "sct" || v == "mean_rate" || v.rfind("zero:", 0) == 0 ? "" : "sct, mean_rate or zero:NAME,...";
          },
          "OBJECTIVE"));
  optimize->add_option("--max-evaluations", opt_req.max_evaluations, "limit on the spin-optics evaluations")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  optimize
      ->add_option("--confirm-duration", opt_req.confirm_duration,
                   "seconds of the tracked run at the optimum (loops off); default the scenario's tracking.duration, "
                   "0 none")
      ->check(CLI::Range(0.0, 1e6));
  optimize->add_flag("--json", json, "print JSON (every evaluation, the start and the optimum, the tracked run)");
  optimize->add_flag("-q,--quiet", g_quiet, "no table of evaluations");

  auto* lattice = app.add_subcommand("lattice", "the resolved ring in other codes' formats");
  lattice->require_subcommand(1);
  auto* lexport = lattice->add_subcommand(
      "export",
      "write the resolved ring as PALS (exact: it reads back to the same bits), Bmad or MAD-X (see its header)");
  std::string lattice_format, lattice_out;
  lexport->add_option("scenario", file, "scenario YAML (default: the built-in default)");
  lexport->add_option("--set", sets, "override a key (repeatable)");
  lexport->add_option("--format", lattice_format, "pals, bmad or madx")
      ->required()
      ->check(CLI::IsMember({"pals", "bmad", "madx"}));
  lexport->add_option("-o,--output", lattice_out, "file to write")->required();

  auto* config = app.add_subcommand("config", "print the fully resolved scenario as YAML, with units");
  config->add_option("scenario", file, "scenario YAML (default: the built-in default)");
  config->add_option("--set", sets, "override a key (repeatable)");

  auto* check = app.add_subcommand("check", "validate a scenario (and its ring) without running");
  check->add_option("scenario", file, "scenario YAML")->required();
  check->add_option("--set", sets, "override a key (repeatable)");

  auto* elements = app.add_subcommand("elements", "list every element type and its parameters (the ring-file keys)");

  auto* bench = app.add_subcommand("bench", "measure tracking throughput with spin on the default ring");
  bench->add_flag("--json", json, "print JSON");
  bench->add_option("--turns", bench_turns, "turns per measurement (0: 1000, or 20000 in map mode)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{0}, int64_t{1000000000}));
  bench->add_option("--repeat", bench_repeats, "measurements per thread count (the median is reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  bench
      ->add_option("--check-duration", bench_check,
                   "map mode: seconds of storage of the default study (PID on) tracked both ways to measure the "
                   "map's error (0: skip)")
      ->check(CLI::Range(0.0, 1e4));
  bench->add_option("--set", sets, "override a key, e.g. integrator.deflector_steps=2 (repeatable)");

  // An unknown command is an error even beside --help (`sextant nosuch --help` printed the
  // general help with exit 0, as if nosuch existed).
  bool known_command = argc < 2 || argv[1][0] == '-';
  std::string known;
  for (const auto* c : app.get_subcommands({})) {
    known += (known.empty() ? "" : ", ") + c->get_name();
    known_command = known_command || c->get_name() == argv[1];
  }
  if (!known_command) {
    std::fprintf(stderr, "sextant: error: unknown command '%s' (the commands: %s; sextant --help)\n", argv[1],
                 known.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    if (*run) return cmd_run(file, sets, out, resume_dir);
    if (*scan) return cmd_scan(file, sets, scan_key, scan_values, out);
    if (*plot) return cmd_plot(plot_dir);
    if (*serve) return cmd_serve(file, sets, serve_pace, serve_port, serve_out, serve_lock_step);
    if (*lexport) return cmd_lattice_export(file, sets, lattice_format, lattice_out);
    if (*optics) return cmd_optics(file, sets, json, twiss, tfs, spin);
    if (*optimize) return cmd_optimize(file, sets, opt_req, json);
    if (*config) {
      std::cout << load_scenario(file, sets).to_yaml(true);
      return 0;
    }
    if (*check) {
      Scenario sc = load_scenario(file, sets);
      Ring ring = build_ring(sc);
      const auto control = build_control(sc, ring);
      // What the run would need, before anything is built for the beam (a beam too large
      // to fit is refused at once, not after it is drawn).
      const ResourceEstimate est =
          checked_run_resources(sc, ring, static_cast<int>(sc.settings().tracking.threads));
      // The loop's sign, as run checks it before tracking (the same warning).
      const std::string pol = polarimeter_beam(sc);
      if (control->active() && sc.settings().control.pid.check_sign) {
        const auto& direction = sc.settings().beam.direction;
        const Ring first = direction == "ccw" ? ring.counter_rotating() : ring;
        const std::unique_ptr<Ring> counter =
            direction == "both" ? std::make_unique<Ring>(ring.counter_rotating()) : nullptr;
        const LoopSign ls = check_loop_sign(sc, first, counter.get(), pol, *control);
        if (!ls.warning.empty()) std::fprintf(stderr, "sextant: warning: %s\n", ls.warning.c_str());
      }
      // The files a run reads, read as the run reads them (a missing ramp file or a beam
      // file's NaN spin passed as "OK").
      build_ramp(sc, ring, *control);
      // The stochastic effects' set-up, refused as run refuses it (a gas it does not know,
      // noise without a cavity, scattering of a bunch with no emittance).
      build_stochastic(sc, ring);
      std::vector<double> deltas;
      build_beam(sc, ring, deltas);
      const OpticsResult o = compute_optics(ring, false);
      std::printf("%s: OK (Qx = %.4f, Qy = %.4f, %zu elements, %.3f m)\n  needs %s\n", file.c_str(), o.qx, o.qy,
                  ring.elements.size(), ring.circumference(), est.describe().c_str());
      return 0;
    }
    if (*elements) {
      // From the parameter tables: what a ring file (and Python) accepts.
      for (const auto& kind : element_kinds()) {
        const Element e = make_element(kind, "");
        std::printf("%s\n", kind.c_str());
        for (const auto& p : element_params(e)) {
          std::string range;
          if (p.kind == ParamSpec::Choice) {
            for (const auto& c : p.choices) range += (range.empty() ? "" : "|") + c;
            range += ", default " + p.choices.at(static_cast<std::size_t>(p.def));
          } else if (p.kind == ParamSpec::Boolean) {
            range = std::string("true|false, default ") + (p.def != 0 ? "true" : "false");
          } else {
            char b[160];
            std::snprintf(b, sizeof b, "%s%s%.6g .. %.6g%s", p.required ? "required, " : "",
                          p.min_exclusive ? "(" : "[", p.min, p.max, "]");
            range = b;
            if (!p.required) {
              if (std::isnan(p.def)) {
                range += ", default automatic";
              } else {
                std::snprintf(b, sizeof b, ", default %.6g", p.def);
                range += b;
              }
            }
          }
          std::printf("  %-16s %-6s %s (%s)\n", p.name.c_str(), p.unit.c_str(), p.doc.c_str(), range.c_str());
        }
      }
      return 0;
    }
    if (*bench) return cmd_bench(json, std::max<int64_t>(0, bench_turns), bench_repeats, sets, bench_check);
  } catch (const OutputError& e) {
    std::fprintf(stderr, "sextant: error: output not written: %s\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "sextant: error: %s\n", e.what());
    return 2;
  } catch (const SignalStop& e) {  // the run's Interrupted, or a beam-file read a signal ended
    std::fprintf(stderr, "sextant: %s\n", e.what());
    return 128 + e.signal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sextant: internal error: %s\n", e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "sextant: internal error\n");
    return 1;
  }
  return 1;
}
