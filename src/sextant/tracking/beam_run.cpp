#include "sextant/tracking/beam_run.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "sextant/core/constants.hpp"
#include "sextant/diagnostics/linear_fit.hpp"
#include "sextant/tracking/tracker.hpp"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace sextant {

double spin_coherence_time(const std::vector<double>& rates) {
  if (rates.size() < 2) return std::numeric_limits<double>::infinity();
  double m = 0;
  for (double r : rates) m += r;
  m /= static_cast<double>(rates.size());
  double v = 0;
  for (double r : rates) v += (r - m) * (r - m);
  const double rms = std::sqrt(v / static_cast<double>(rates.size()));
  return rms > 0 ? 1.0 / rms : std::numeric_limits<double>::infinity();
}

RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& st) {
  const std::size_t n = beam.size();
  RunResult res;
  res.turns = st.turns;
  const double T0 = ring.revolution_period();
  res.duration = static_cast<double>(st.turns) * T0;
  res.particles.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& pr = res.particles[i];
    pr.delta = deltas[i];
    pr.x0 = beam.x[i];
    pr.px0 = beam.px[i];
    pr.y0 = beam.y[i];
    pr.py0 = beam.py[i];
  }
  std::vector<OnlineLinearFit> angle_fit(n), sx_fit(n);
  std::vector<double> angle(n), tau0(n);
  for (std::size_t i = 0; i < n; ++i) {
    angle[i] = std::atan2(beam.sx[i], beam.ss[i]);
    tau0[i] = beam.tau[i];
  }
  const TrackOptions opt{true, true};
  int threads = st.threads;
#ifdef _OPENMP
  if (threads <= 0) threads = omp_get_max_threads();
#else
  threads = 1;
#endif
  res.threads = threads;
  const auto wall0 = std::chrono::steady_clock::now();
  double acc[4] = {0, 0, 0, 0};
  int64_t acc_n = 0;
  auto observe = [&](std::size_t i, int64_t turn) {
    const double t = static_cast<double>(turn) * T0 - (beam.tau[i] - tau0[i]) / constants::c;
    const double th = std::atan2(beam.sx[i], beam.ss[i]);
    // Unwrap: the in-plane angle changes by far less than pi per turn.
    double d = th - std::remainder(angle[i], constants::two_pi);
    d = std::remainder(d, constants::two_pi);
    angle[i] += d;
    if (t >= st.fit_start) {
      angle_fit[i].add(t, angle[i]);
      sx_fit[i].add(t, beam.sx[i]);
    }
  };
  auto beam_sample = [&](int64_t turn) {
    double s[3] = {0, 0, 0};
    std::size_t alive = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (beam.lost[i]) continue;
      s[0] += beam.sx[i];
      s[1] += beam.sy[i];
      s[2] += beam.ss[i];
      ++alive;
    }
    if (alive == 0) return;
    for (int j = 0; j < 3; ++j) acc[j] += s[j] / static_cast<double>(alive);
    ++acc_n;
    if (acc_n == st.turns_per_sample || turn == st.turns) {
      const double a = static_cast<double>(acc_n);
      const double mx = acc[0] / a, my = acc[1] / a, ms = acc[2] / a;
      res.series.push_back({static_cast<double>(turn) * T0, mx, my, ms, std::sqrt(mx * mx + my * my + ms * ms)});
      acc[0] = acc[1] = acc[2] = 0;
      acc_n = 0;
    }
  };
  for (std::size_t i = 0; i < n; ++i) observe(i, 0);
  const int64_t progress_every = std::max<int64_t>(1, st.turns / 200);
#pragma omp parallel num_threads(threads)
  {
    for (int64_t turn = 0; turn < st.turns; ++turn) {
#pragma omp for schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        if (beam.lost[i]) continue;
        ParticleState p = beam.get(i);
        const int where = track_turn(ring, p, turn, opt);
        beam.set(i, p);
        if (where >= 0) {
          beam.lost[i] = 1;
          beam.lost_turn[i] = turn;
          beam.lost_element[i] = where;
          continue;
        }
        observe(i, turn + 1);
      }
#pragma omp single
      {
        beam_sample(turn + 1);
        if (st.progress && (turn + 1) % progress_every == 0)
          st.progress(static_cast<double>(turn + 1) / static_cast<double>(st.turns));
      }
    }
  }
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::vector<double> rates;
  double P[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    auto& pr = res.particles[i];
    pr.spin_rate = angle_fit[i].slope();
    pr.spin_rate_error = angle_fit[i].slope_error();
    pr.sx_rate = sx_fit[i].slope();
    pr.sx = beam.sx[i];
    pr.sy = beam.sy[i];
    pr.ss = beam.ss[i];
    if (beam.lost[i]) {
      pr.lost = true;
      pr.lost_turn = beam.lost_turn[i];
      pr.lost_element = element_name(ring.elements[static_cast<std::size_t>(beam.lost_element[i])]);
      ++res.lost;
      continue;
    }
    rates.push_back(pr.spin_rate);
    P[0] += pr.sx;
    P[1] += pr.sy;
    P[2] += pr.ss;
  }
  if (!rates.empty()) {
    double m = 0;
    for (double r : rates) m += r;
    m /= static_cast<double>(rates.size());
    double v = 0;
    for (double r : rates) v += (r - m) * (r - m);
    res.spin_rate_mean = m;
    res.spin_rate_rms = std::sqrt(v / static_cast<double>(rates.size()));
    const double a = static_cast<double>(rates.size());
    res.polarization = std::sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2]) / a;
    res.inplane_polarization = std::sqrt(P[0] * P[0] + P[2] * P[2]) / a;
  }
  res.spin_coherence_time = spin_coherence_time(rates);
  res.final_sextupole_strength = ring.has_knob("sextupole.strength") ? ring.knob("sextupole.strength") : 0.0;
  return res;
}
}  // namespace sextant
