#include "sextant/io/output.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sextant/core/error.hpp"

namespace sextant {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot write (" + std::strerror(errno) + ")");
    out << text;
    out.flush();
    if (!out) throw InputError(path + ": write failed (" + std::strerror(errno) + ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError(path + ": cannot rename into place (" + std::strerror(errno) + ")");
  }
}

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json provenance(const Scenario& sc, int threads) {
  const std::time_t now = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return {{"program", "sextant"},
          {"version", SEXTANT_VERSION},
          {"git_revision", SEXTANT_GIT_REVISION},
          {"seed", sc.integer("beam.seed")},
          {"threads", threads},
          {"scenario_file", sc.source_file},
          {"created", buf}};
}

void write_run_outputs(const std::string& dir, const Scenario& sc, const Ring& ring, const RunResult& r) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create output folder (" + ec.message() + ")");
  nlohmann::json s;
  s["spin_rate_mean"] = r.spin_rate_mean;
  s["spin_rate_rms"] = r.spin_rate_rms;
  s["spin_coherence_time"] = number_or_null(r.spin_coherence_time);
  s["final_sextupole_strength"] = r.final_sextupole_strength;
  s["turns"] = r.turns;
  s["duration"] = r.duration;
  s["wall_seconds"] = r.wall_seconds;
  s["threads"] = r.threads;
  s["particles"] = r.particles.size();
  s["lost"] = r.lost;
  s["polarization"] = r.polarization;
  s["inplane_polarization"] = r.inplane_polarization;
  s["revolution_frequency"] = ring.revolution_frequency();
  s["units"] = {{"spin_rate_mean", "rad/s"},           {"spin_rate_rms", "rad/s"}, {"spin_coherence_time", "s"},
                {"final_sextupole_strength", "T/m^2"}, {"duration", "s"},          {"wall_seconds", "s"}};
  s["spin_rate_definition"] =
      "least-squares slope of the unwrapped in-plane angle atan2(s_x, s_s) at the polarimeter vs the particle's "
      "arrival time; s_x radially outward (the paper's s_x points inward)";
  write_file_atomic(dir + "/summary.json", s.dump(2) + "\n");

  std::ostringstream p;
  p.precision(12);
  p << "index,delta,x0,px0,y0,py0,spin_rate,spin_rate_error,sx_rate,sx,sy,ss,lost,lost_turn,lost_element\n";
  for (std::size_t i = 0; i < r.particles.size(); ++i) {
    const auto& q = r.particles[i];
    p << i << ',' << q.delta << ',' << q.x0 << ',' << q.px0 << ',' << q.y0 << ',' << q.py0 << ',' << q.spin_rate << ','
      << q.spin_rate_error << ',' << q.sx_rate << ',' << q.sx << ',' << q.sy << ',' << q.ss << ',' << (q.lost ? 1 : 0)
      << ',' << q.lost_turn << ',' << q.lost_element << '\n';
  }
  write_file_atomic(dir + "/particles.csv", p.str());

  std::ostringstream t;
  t.precision(12);
  t << "time,mean_sx,mean_sy,mean_ss,polarization\n";
  for (const auto& x : r.series)
    t << x.time << ',' << x.mean_sx << ',' << x.mean_sy << ',' << x.mean_ss << ',' << x.polarization << '\n';
  write_file_atomic(dir + "/timeseries.csv", t.str());
  write_file_atomic(dir + "/scenario.yaml", sc.to_yaml(true));
  write_file_atomic(dir + "/provenance.json", provenance(sc, r.threads).dump(2) + "\n");
}
}  // namespace sextant
