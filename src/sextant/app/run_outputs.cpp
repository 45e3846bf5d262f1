#include "sextant/app/run_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "sextant/app/run_directory.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/app/summary_table.hpp"
#include "sextant/interchange/hdf5_writer.hpp"
#include "sextant/interchange/openpmd.hpp"
#include "sextant/io/output.hpp"
#include "sextant/run/result_tables.hpp"

namespace sextant {

namespace {
// summary.json's map object (map mode only): the maps' settings, builds, cost and domain
// check.
nlohmann::json map_json(const RunOutcome& run) {
  const MapStats& m = *run.result.map;
  const Settings& st = run.scenario.settings();
  return {{"order", st.tracking.map.order},
          {"form", static_cast<const std::string&>(st.tracking.map.form)},
          {"knob_nodes", st.tracking.map.knob_nodes},
          {"segments", m.segments},
          {"elements_tracked", m.elements_tracked},
          {"builds", m.builds},
          {"rebuilds_knob", m.rebuilds_knob},
          {"rebuilds_ring", m.rebuilds_ring},
          {"build_seconds", m.build_seconds},
          {"tolerance", st.tracking.map.tolerance},
          {"domain",
           {{"shadows", m.domain.shadows},
            {"turns", m.domain.turns},
            {"spin_rate_error", number_or_null(m.domain.spin_rate_error)},
            {"vertical_rate_error", number_or_null(m.domain.vertical_rate_error)},
            {"orbit_error", number_or_null(m.domain.orbit_error)},
            {"passed", m.domain.passed},
            {"amplitude_x", number_or_null(m.domain.amplitude_x)},
            {"amplitude_y", number_or_null(m.domain.amplitude_y)},
            {"ptau", number_or_null(m.domain.ptau)}}},
          {"outside_domain", m.outside_domain},
          {"near_aperture", m.near_aperture},
          {"build_numerics",
           {{"nonconverged_steps", m.numerics.nonconverged_steps},
            {"stalled_steps", m.numerics.stalled_steps},
            {"newton_fallbacks", m.numerics.newton_fallbacks}}}};
}
}  // namespace

std::string map_summary_json(const RunOutcome& run) { return run.result.map ? map_json(run).dump() : ""; }

void write_run_outputs(const std::string& dir, const RunOutcome& run) {
  const Scenario& sc = run.scenario;
  const Ring& ring = run.ring;
  const RunResult& r = run.result;
  const RunSummary& sm = run.summary;
  make_dir(dir);
  nlohmann::json s;
  // The scalars (app/summary_table.hpp), each with its unit in `units`.
  s["units"] = nlohmann::json::object();
  for (const auto& c : summary_columns()) {
    if (c.present && !c.present(run)) continue;
    s[c.name] = json_cell(c, run);
    if (*c.unit) s["units"][c.name] = c.unit;
  }
  // Per beam (beam.direction: cw, ccw or both), every vertical quantity in the lab frame
  // (y and s_y up); the top-level fields are the first beam's (cw when it is stored).
  s["beams"] = nlohmann::json::object();
  for (const BeamResult* b : r.beams()) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& c : beam_columns()) j[c.name] = json_cell(c, *b);
    s["beams"][b->name] = j;
  }
  for (const auto& c : beam_columns())
    if (*c.unit && c.kind == ColumnKind::Real) s["units"][std::string("beams.*.") + c.name] = c.unit;
  if (const TwoBeamFigures two = two_beam_figures(r); two.cw && two.ccw) {
    // At every monitor: the per-turn mean y of each beam averaged over the turns, cw - ccw.
    nlohmann::json mons = nlohmann::json::array();
    auto average = [](const std::vector<double>& v) {
      double a = 0;
      for (double x : v) a += x;
      return v.empty() ? std::numeric_limits<double>::quiet_NaN() : a / static_cast<double>(v.size());
    };
    for (const auto& m : two.cw->monitors)
      for (const auto& o : two.ccw->monitors)
        if (o.name == m.name)
          mons.push_back({{"name", m.name},
                          {"cw_y", number_or_null(average(m.y))},
                          {"ccw_y", number_or_null(average(o.y))},
                          {"separation", number_or_null(average(m.y) - average(o.y))}});
    if (!mons.empty()) s["vertical_orbit_separation_at_monitors"] = mons;
  }
  // The nested entries.
  s["rate_vs_delta"] = {{"c0", sm.rate_vs_delta.c[0]},
                        {"slope", sm.rate_vs_delta.c[1]},
                        {"curvature", sm.rate_vs_delta.c[2]},
                        {"r2", sm.rate_vs_delta.r2}};
  s["units"]["rate_vs_delta"] = "rad/s, rad/s per unit delta, rad/s per unit delta^2";
  if (run.control) {
    nlohmann::json fams = nlohmann::json::array();
    for (std::size_t f = 0; f < run.control->families().size(); ++f)
      fams.push_back({{"knob", run.control->families()[f].knob},
                      {"enabled", run.control->families()[f].enabled},
                      {"final_applied", run.control->applied(f)}});
    s["families"] = fams;
  }
  s["numerics"] = {{"nonconverged_steps", r.numerics.nonconverged_steps},
                   {"stalled_steps", r.numerics.stalled_steps},
                   {"newton_fallbacks", r.numerics.newton_fallbacks}};
  s["units"]["numerics"] = "integrator steps, counted per particle";
  if (r.map) s["map"] = map_json(run);
  s["warnings"] = run.warnings;
  s["spin_rate_definition"] =
      "least-squares slope of the unwrapped in-plane angle atan2(s_x, s_s) at the polarimeter vs the particle's "
      "arrival time (rate_fit = synchrotron: with tau as a second regressor, removing the synchrotron oscillation); "
      "s_x radially outward, Jackson's T-BMT sign (the paper's rates compare as printed: its inward s_x and its "
      "printed T-BMT sign cancel)";

  std::ostringstream p;
  p.precision(12);
  // The particle table (run/result_tables.hpp) between the row index and the beam's name.
  p << "index";
  for (const auto& c : particle_columns()) p << ',' << c.name;
  p << ",beam\n";
  std::size_t row = 0;
  for (const BeamResult* b : r.beams())
    for (const auto& q : b->particles) {
      p << row++;
      for (const auto& c : particle_columns()) {
        p << ',';
        write_cell(p, c, q);
      }
      p << ',' << b->name << '\n';
    }
  write_file_atomic(dir + "/particles.csv", p.str());

  std::ostringstream t;
  t.precision(12);
  // The control table (run/result_tables.hpp, control_cells).
  const auto cells = control_cells(run.control.get());
  for (std::size_t k = 0; k < cells.size(); ++k) t << (k ? "," : "") << cells[k].name;
  t << '\n';
  if (run.control)
    for (const auto& x : run.control->samples()) {
      for (std::size_t k = 0; k < cells.size(); ++k) {
        if (k) t << ',';
        write_cell(t, *cells[k].column, x, cells[k].family);
      }
      t << '\n';
    }
  write_file_atomic(dir + "/timeseries.csv", t.str());

  if (run.snapshots) {
    const auto& rs = sc.settings().ring;
    OpenPmdMeta meta;
    const auto& beam = sc.settings().beam;
    if (beam.intensity > 0) meta.particles_per_macro = beam.intensity / static_cast<double>(beam.particles);
    const std::string lattice = rs.preset == "file" ? rs.lattice_file : rs.preset;
    const std::string version = std::string(sextant_version()) + " (" + sextant_git_revision() + ")";
    if (sc.settings().output.openpmd_encoding == "file") {
      meta.file_format = "beam_%T.h5";
      for (const BeamSnapshot& snap : run.snapshots->snapshots())
        write_openpmd_beam(dir + "/beam_" + std::to_string(snap.turn) + ".h5", {snap}, ring.reference,
                           ring.revolution_period(), lattice, version, meta);
    } else {
      write_openpmd_beam(dir + "/beam.h5", run.snapshots->snapshots(), ring.reference, ring.revolution_period(),
                         lattice, version, meta);
    }
  }
  if (sc.settings().output.hdf5) {
    Hdf5File h(dir + "/run.h5");
    h.attribute("/", "program", std::string("sextant ") + sextant_version() + " (" + sextant_git_revision() + ")");
    h.attribute("/", "s_x_sign",
                "s_x radially outward, Jackson's T-BMT sign (the paper's s_x values compare as printed: its inward "
                "s_x and its printed T-BMT sign cancel)");
    h.attribute("/", "revolution_period", ring.revolution_period());
    // One 1-D dataset from a field of each row.
    auto column = [&h](const std::string& name, const auto& rows, auto field, const std::string& unit) {
      std::vector<double> v;
      v.reserve(rows.size());
      for (const auto& x : rows) v.push_back(field(x));
      h.write(name, v, v.size(), 1, unit);
    };
    // One beam's groups under `root` ("" for the first beam, "/ccw" for the second of two).
    auto write_beam = [&](const std::string& root, const BeamResult& b) {
      if (!root.empty()) {
        h.group(root);
        h.attribute(root, "direction", b.direction);
      }
      h.group(root + "/turn");
      h.attribute(root + "/turn", "stride", b.turn_stride);
      h.attribute(root + "/turn", "stride_doc",
                  std::string("turns between samples: 1 up to 2^20 turns, then the smallest that keeps at most 2^20"));
      for (const auto& c : turn_columns())
        h.write(root + "/turn/" + c.name, column_values(c, b.turn_means), b.turn_means.size(), 1, c.unit);
      h.group(root + "/particles");
      const std::size_t n = b.particles.size();
      using PR = ParticleResult;
      column(
          root + "/particles/delta0", b.particles, [](const PR& q) { return q.delta; }, "1");
      column(
          root + "/particles/spin_rate", b.particles, [](const PR& q) { return q.spin_rate; }, "rad/s");
      // The particle table (run/result_tables.hpp), every number column, with its unit.
      h.group(root + "/particle_results");
      for (const auto& c : particle_columns())
        if (c.kind != ColumnKind::Text)
          h.write(root + "/particle_results/" + c.name, column_values(c, b.particles), n, 1, c.unit);
      const auto& rec = b.record;
      if (rec.stride > 0) {
        h.write(root + "/particles/turns", rec.turns, "turn");
        h.write(root + "/particles/sx", rec.sx, rec.turns.size(), n, "1", true);
        h.write(root + "/particles/ss", rec.ss, rec.turns.size(), n, "1", true);
        h.write(root + "/particles/x", rec.x, rec.turns.size(), n, "m", true);
        h.write(root + "/particles/delta", rec.delta, rec.turns.size(), n, "1", true);
        h.attribute(root + "/particles/sx", "layout", "rows: recorded turns (/particles/turns), columns: particles");
      }
      if (!b.monitors.empty()) {
        h.group(root + "/monitors");
        for (const auto& m : b.monitors) {
          const std::string g = root + "/monitors/" + m.name;
          h.group(g);
          h.attribute(g, "element_index", static_cast<double>(m.element));
          for (const auto& c : monitor_columns()) {
            const std::vector<double>& v = c.values(m);
            h.write(g + "/" + c.name, v, v.size(), 1, c.unit);
          }
        }
      }
    };
    std::string names, directions;
    for (const BeamResult* b : r.beams()) {
      names += (names.empty() ? "" : ",") + b->name;
      directions += (directions.empty() ? "" : ",") + b->direction;
    }
    // The first beam's groups are at the root, each further beam's under /NAME.
    h.attribute("/", "beam_directions", directions);
    h.attribute("/", "beam_names", names);
    for (const BeamResult* b : r.beams()) write_beam(b == &r ? std::string() : "/" + b->name, *b);
    if (run.control) {
      h.group("/control");
      const auto& cs = run.control->samples();
      for (const auto& c : control_cells(run.control.get()))
        h.write("/control/" + c.name, column_values(*c.column, cs, c.family), cs.size(), 1, c.column->unit);
    }
    h.close();
  }
  save_run_scenario(dir, sc);
  write_file_atomic(dir + "/provenance.json", provenance(sc, r.threads).dump(2) + "\n");
  // Last: a summary.json exists only when every other file was written, and says
  // complete only for a run that tracked to its end with finite results.
  write_file_atomic(dir + "/summary.json", s.dump(2) + "\n");
}

void write_scan_outputs(const std::string& dir, const Scenario& base, const ScanResult& scan) {
  make_dir(dir);
  std::ostringstream c;
  c.precision(12);
  std::string column = scan.key;  // several keys (a fixed-ratio sweep): "a+b", a valid CSV name
  std::replace(column.begin(), column.end(), ',', '+');
  // The scan table (scan_columns), its first column named after the key.
  const auto& cols = scan_columns();
  for (std::size_t k = 0; k < cols.size(); ++k) c << (k ? "," : "") << (k ? std::string(cols[k].name) : column);
  c << '\n';
  for (const auto& r : scan.rows) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (k) c << ',';
      write_cell(c, cols[k], r);
    }
    c << '\n';
  }
  write_file_atomic(dir + "/scan.csv", c.str());
  nlohmann::json j = {{"parameter", scan.key},
                      {"column", column},
                      {"points", scan.rows.size()},
                      {"fitted_points", scan.fitted_points},
                      {"fit", {{"intercept", scan.fit.c[0]}, {"slope", scan.fit.c[1]}, {"r2", scan.fit.r2}}},
                      {"zero_crossing", number_or_null(scan.zero_crossing)},
                      {"wall_seconds", scan.wall_seconds},
                      {"threads", scan.threads},
                      {"columns",
                       {{"slope", "d(spin_rate)/d(delta) of a quadratic fit over the particles, rad/s"},
                        {"curvature", "d2(spin_rate)/d(delta)^2 / 2 of that fit, rad/s"},
                        {"spin_coherence_time", "1 rad / spin_rate_rms, s (-1 = infinite)"}}}};
  save_run_scenario(dir, base);
  write_file_atomic(dir + "/provenance.json", provenance(base, scan.threads).dump(2) + "\n");
  write_file_atomic(dir + "/scan.json", j.dump(2) + "\n");  // last, as summary.json of a run
}
}  // namespace sextant
