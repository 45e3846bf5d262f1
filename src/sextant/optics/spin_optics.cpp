#include "sextant/optics/spin_optics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <complex>
#include <cmath>
#include <cstdio>
#include <limits>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/maps/tpsa.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {

RotationAxis rotation_axis(const Matrix3& r) {
  // r - r^T = 2 sin(angle) [axis]x and r + r^T = 2 cos(angle) I + 2 (1 - cos) axis axis^T.
  const Vector3 a = {r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]};
  const double s2 = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);  // 2 sin(angle)
  const double c = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0);            // cos(angle)
  RotationAxis out;
  out.angle = std::atan2(0.5 * s2, c);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // The identity to round-off (the entries of a rotation built from tracked unit vectors
  // carry a few 1e-16): no axis. Above that the axis is as good as the rotation's round-off
  // over its angle (angle_per_turn is reported beside it).
  if (s2 < 1e-15 && c > 0.0) {
    out.axis = {nan, nan, nan};
    return out;
  }
  if (c >= 0.0) {
    for (int i = 0; i < 3; ++i) out.axis[i] = a[i] / s2;
    return out;
  }
  // Beyond a quarter turn the antisymmetric part loses precision near a half turn: the
  // axis from the symmetric part's largest diagonal column, its sign from a.
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (r[i][i] > r[k][k]) k = i;
  Vector3 n;
  for (int i = 0; i < 3; ++i) n[i] = 0.5 * (r[i][k] + r[k][i]) - (i == k ? c : 0.0);
  const double norm = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  const double sign = (n[0] * a[0] + n[1] * a[1] + n[2] * a[2]) < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 3; ++i) out.axis[i] = sign * n[i] / norm;
  return out;
}

double ClosedOrbitSpin::spin_tune() const { return n0.angle / constants::two_pi; }

namespace {
// The rotation's angle times its axis, continuous through the identity (where the axis
// is undefined but the product is not: a/2 (angle/sin angle)).
Vector3 angle_vector(const Matrix3& r, const RotationAxis& n) {
  const Vector3 a = {r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]};
  if (std::isnan(n.axis[0])) return {0.5 * a[0], 0.5 * a[1], 0.5 * a[2]};
  return {n.angle * n.axis[0], n.angle * n.axis[1], n.angle * n.axis[2]};
}

ClosedOrbitSpin finish(const Ring& ring, double delta, const Vector6& z, const Matrix3& r, double dtau) {
  ClosedOrbitSpin o;
  o.delta = delta;
  o.orbit = z;
  o.turn_time = ring.revolution_period() - dtau / constants::c;
  o.rotation = r;
  o.n0 = rotation_axis(r);
  const Vector3 v = angle_vector(r, o.n0);
  for (int i = 0; i < 3; ++i) o.rate[i] = v[i] / o.turn_time;
  return o;
}

// Three particles on orbit z with spins along x, y and s: tracked, their spins are the
// columns of the accumulated spin rotation (spin_matrix).
using SpinFrame = std::array<ParticleState, 3>;
SpinFrame unit_spins(const Vector6& z) {
  SpinFrame p;
  for (int j = 0; j < 3; ++j) {
    p[j] = to_state(z);
    p[j].sx = j == 0;
    p[j].sy = j == 1;
    p[j].ss = j == 2;
  }
  return p;
}
Matrix3 spin_matrix(const SpinFrame& p) {
  Matrix3 r;
  for (int j = 0; j < 3; ++j) {
    r[0][j] = p[j].sx;
    r[1][j] = p[j].sy;
    r[2][j] = p[j].ss;
  }
  return r;
}

// The three spins on the closed orbit z, one turn by `turn` (which tracks a ParticleState
// one turn and returns false when it is lost).
template <class Turn>
ClosedOrbitSpin spin_on(const Ring& ring, double delta, const Vector6& z, Turn&& turn) {
  SpinFrame p = unit_spins(z);
  for (ParticleState& q : p)
    if (!turn(q)) throw InputError("spin optics: the closed orbit at delta = " + std::to_string(delta) + " is lost");
  return finish(ring, delta, z, spin_matrix(p), p[2].tau - z[4]);
}
}  // namespace

ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta) {
  const Vector6 z = closed_orbit(ring, delta);
  return spin_on(ring, delta, z, [&](ParticleState& p) { return track_turn(ring, p, 0, {true, false}) < 0; });
}

SpinAlong spin_along(const Ring& ring, const ClosedOrbitSpin& co) {
  SpinAlong out;
  if (std::isnan(co.n0.axis[0])) {
    char angle[32];
    std::snprintf(angle, sizeof angle, "%.3g", co.n0.angle);
    out.why = std::string("the one-turn spin rotation on the closed orbit is the identity to round-off (angle ") +
              angle + " rad): every spin direction is closed, n0 has none";
    return out;
  }
  ParticleState p = to_state(co.orbit);
  p.sx = co.n0.axis[0];
  p.sy = co.n0.axis[1];
  p.ss = co.n0.axis[2];
  out.n0.push_back(co.n0.axis);
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    if (track_elements(ring, p, i, i + 1, 0, {true, false}) >= 0)
      throw InputError("spin optics: the closed orbit is lost at element " + element_name(ring.elements[i]));
    out.n0.push_back({p.sx, p.sy, p.ss});
  }
  return out;
}

OneTurnMaps build_one_turn_maps(const Ring& ring, int order) {
  if (order < 1 || order > tpsa::kMaxOrder)
    throw InputError("spin optics: map order " + std::to_string(order) + " outside 1.." +
                     std::to_string(tpsa::kMaxOrder));
  OneTurnMaps m;
  m.order = order;
  NumericsCounters numerics;
  for (const MapRun& r : map_runs(ring, 0, ring.elements.size()))
    if (r.map) m.segments.push_back(build_segment_map(ring, r.first, r.last, order, numerics));
  if (numerics.total() != 0)
    throw InputError("spin optics: the map build's stepper did not converge (" + std::to_string(numerics.total()) +
                     " steps): no maps");
  return m;
}

namespace {
// One turn of p by the segment maps, the elements between them (RF off) tracked; false
// when p is lost or leaves the numbers.
bool map_turn(const Ring& ring, const OneTurnMaps& maps, ParticleState& p) {
  const int monomials = tpsa::tables().size[maps.order];
  std::size_t at = 0;
  for (const SegmentMap& s : maps.segments) {
    if (s.first > at && track_elements(ring, p, at, s.first, 0, {true, false}) >= 0) return false;
    apply_segment_map(s.coef.data(), monomials, p, true);
    at = s.last;
  }
  if (at < ring.elements.size() && track_elements(ring, p, at, ring.elements.size(), 0, {true, false}) >= 0)
    return false;
  return std::isfinite(p.x) && std::isfinite(p.sx);
}
}  // namespace

ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta, const OneTurnMaps& maps) {
  const Vector6 z = closed_orbit(ring, delta);
  return spin_on(ring, delta, z, [&](ParticleState& p) { return map_turn(ring, maps, p); });
}

Vector3 SpinOptics::synchrotron_averaged_rate(double delta_hat) const {
  Vector3 r;
  for (int i = 0; i < 3; ++i) r[i] = tracked.rate[i] + averaged.value[i] * delta_hat * delta_hat;
  return r;
}

namespace {
// First and second derivatives at 0 from values at -2h, -h, 0, h, 2h: five-point values,
// and as their errors the differences from the three-point ones.
struct Differences {
  double d1, d1_error, d2, d2_error;
};
Differences differences(const double (&f)[5], double h) {
  const double d1_5 = (8.0 * (f[3] - f[1]) - (f[4] - f[0])) / (12.0 * h), d1_3 = (f[3] - f[1]) / (2.0 * h);
  const double d2_5 = (-f[4] + 16.0 * f[3] - 30.0 * f[2] + 16.0 * f[1] - f[0]) / (12.0 * h * h);
  const double d2_3 = (f[3] - 2.0 * f[2] + f[1]) / (h * h);
  return {d1_5, std::abs(d1_5 - d1_3), d2_5, std::abs(d2_5 - d2_3)};
}
}  // namespace

std::array<double, 2> SpinOptics::actions(double x, double px, double y, double py, double delta) const {
  const double xb = x - tracked.orbit[0] - dispersion * delta, pxb = px - tracked.orbit[1] - dispersion_prime * delta;
  const double yb = y - tracked.orbit[2], pyb = py - tracked.orbit[3];
  auto j = [](double u, double pu, double b, double a) {
    return 0.5 * ((1.0 + a * a) / b * u * u + 2.0 * a * u * pu + b * pu * pu);
  };
  return {j(xb, pxb, beta_x, alpha_x), j(yb, pyb, beta_y, alpha_y)};
}

Vector3 SpinOptics::averaged_rate(double delta_hat, double jx, double jy) const {
  Vector3 r = synchrotron_averaged_rate(delta_hat);
  for (int i = 0; i < 3; ++i) r[i] += action_x.value[i] * jx + action_y.value[i] * jy;
  return r;
}

namespace {
// The spin phase per turn (angle vector) and turn time averaged over the turns of a
// particle started on the linear ellipse of excursion `a` in plane `plane` (0: x, 1: y)
// about the closed orbit z0, RF off: its turns lie on the true invariant curve (the linear
// ellipse misses the amplitude-dependent shift of the orbit's centre, which the large
// linear dependence of the rate on x turns into a term of the same order as the rest:
// 1 to 4 % on hybrid696). Three spins give the accumulated rotation exactly (products of
// rotations, no small-angle sum); the mean of its increments per turn is the mean phase
// per turn.
// The weight of turn n of `turns` in a weighted Birkhoff average (Das, Sander, Saiki,
// Yorke, Nonlinearity 30 (2017) 2473): exp(-1/(u (1 - u))), u = (n - 1/2)/turns; it makes
// the mean of a quasi-periodic sequence converge faster than any power of the turns.
// Zero beyond the last turn (a mean over the first `turns` of a longer run).
double birkhoff_weight(int n, int turns) {
  if (n > turns) return 0.0;
  const double u = (n - 0.5) / turns;
  return std::exp(-1.0 / (u * (1.0 - u)));
}
struct EllipseMean {
  Vector3 phase{};
  double time = 0;
  Vector3 half_phase{};  // the same over the first half of the turns (its difference: the error)
  double half_time = 0;
};
// A start on the linear ellipse of excursion `a` in plane `plane` (0: x, 1: y) about the
// closed orbit z0, at phase psi.
Vector6 ellipse_start(const Vector6& z0, int plane, double a, double beta, double alpha, double psi) {
  Vector6 z = z0;
  z[2 * plane] += a * std::cos(psi);
  z[2 * plane + 1] += -a / beta * (std::sin(psi) + alpha * std::cos(psi));
  return z;
}
// The means of EllipseMean for each start, RF off: the three spins of every start are
// tracked in SIMD lanes (each lane exactly as alone, so the results are those of one
// particle at a time), the batches in parallel; `excursion[i]` names start i in the
// message when one is lost.
std::vector<EllipseMean> ellipse_means(const Ring& ring, const std::vector<Vector6>& starts,
                                       const std::vector<double>& excursion, int turns) {
  const std::size_t count = 3 * starts.size(), batches = (count + kLanes - 1) / kLanes;
  // Per particle and turn: s_x, s_y, s_s, tau.
  std::vector<double> rec(count * static_cast<std::size_t>(turns) * 4);
  std::vector<int> lost(batches, -1);
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic) if (omp_get_max_threads() > 1 && batches > 1)
#endif
  for (std::size_t b = 0; b < batches; ++b) {
    ParticleStateT<Lanes> q;
    for (int l = 0; l < kLanes; ++l) {  // spare lanes: copies of the batch's first particle
      const std::size_t use = b * kLanes + l < count ? b * kLanes + l : b * kLanes;
      set_lane(q, l, unit_spins(starts[use / 3])[use % 3]);
    }
    int32_t lost_at[kLanes];
    for (int n = 1; n <= turns && lost[b] < 0; ++n) {
      LaneMask alive(true);
      track_turn_lanes(ring, q, alive, n - 1, {true, false}, lost_at);
      for (int l = 0; l < kLanes && b * kLanes + l < count; ++l) {
        const ParticleState p = lane(q, l);
        if (!alive[l]) lost[b] = static_cast<int>((b * kLanes + l) / 3);
        double* r = &rec[((b * kLanes + l) * static_cast<std::size_t>(turns) + (n - 1)) * 4];
        r[0] = p.sx, r[1] = p.sy, r[2] = p.ss, r[3] = p.tau;
      }
    }
  }
  for (int i : lost)
    if (i >= 0)
      throw InputError("spin optics: a particle of betatron excursion " + std::to_string(excursion[i]) + " m is lost");
  const double t_design = ring.revolution_period();
  const int half = turns / 2;
  std::vector<EllipseMean> out(starts.size());
  for (std::size_t i = 0; i < starts.size(); ++i) {
    EllipseMean& o = out[i];
    Vector3 before{};
    double t_before = 0.0, wsum = 0.0, hsum = 0.0;
    for (int n = 1; n <= turns; ++n) {
      Matrix3 f;
      for (int j = 0; j < 3; ++j) {
        const double* r = &rec[((3 * i + j) * static_cast<std::size_t>(turns) + (n - 1)) * 4];
        for (int c = 0; c < 3; ++c) f[c][j] = r[c];
      }
      const Vector3 v = angle_vector(f, rotation_axis(f));
      const double tau = rec[((3 * i) * static_cast<std::size_t>(turns) + (n - 1)) * 4 + 3];
      const double t = n * t_design - (tau - starts[i][4]) / constants::c;
      const double w = birkhoff_weight(n, turns);
      for (int c = 0; c < 3; ++c) o.phase[c] += w * (v[c] - before[c]);
      o.time += w * (t - t_before);
      wsum += w;
      if (n <= half) {
        const double wh = birkhoff_weight(n, half);
        for (int c = 0; c < 3; ++c) o.half_phase[c] += wh * (v[c] - before[c]);
        o.half_time += wh * (t - t_before);
        hsum += wh;
      }
      before = v;
      t_before = t;
    }
    for (int c = 0; c < 3; ++c) {
      o.phase[c] /= wsum;
      o.half_phase[c] /= hsum;
    }
    o.time /= wsum;
    o.half_time /= hsum;
  }
  return out;
}
}  // namespace

SpinOptics spin_optics(const Ring& ring, int order, double h, double amplitude) {
  if (!(h > 0.0) || !(h < 0.01)) throw InputError("spin optics: the momentum step must be in (0, 0.01)");
  if (!(amplitude > 0.0) || !(amplitude < 0.05))
    throw InputError("spin optics: the betatron amplitude must be in (0, 0.05) m");
  SpinOptics out;
  out.order = order;
  out.step = h;
  OneTurnMaps maps;
  try {
    maps = build_one_turn_maps(ring, order);
  } catch (const InputError& e) {
    out.no_maps = e.what();
    out.map_rate_error = std::numeric_limits<double>::quiet_NaN();
  }
  ClosedOrbitSpin at[5];  // delta = -2h, -h, 0, h, 2h
  for (int k = 0; k < 5; ++k) {
    const double d = (k - 2) * h;
    at[k] = closed_orbit_spin(ring, d);
    if (!out.no_maps.empty()) continue;
    const ClosedOrbitSpin m = closed_orbit_spin(ring, d, maps);
    for (int i = 0; i < 3; ++i) out.map_rate_error = std::max(out.map_rate_error, std::abs(m.rate[i] - at[k].rate[i]));
    if (k == 2) out.mapped = m;
  }
  out.tracked = at[2];
  const double t0 = at[2].turn_time;
  double t[5];
  for (int k = 0; k < 5; ++k) t[k] = at[k].turn_time / t0 - 1.0;
  const Differences dt = differences(t, h);
  out.slip = dt.d1;
  out.slip2 = 0.5 * dt.d2;
  Vector3 dphi_ddelta;  // d(phase per turn)/d(delta) on the closed orbit
  for (int i = 0; i < 3; ++i) {
    double rate[5], phase[5];
    for (int k = 0; k < 5; ++k) {
      rate[k] = at[k].rate[i];
      phase[k] = at[k].rate[i] * at[k].turn_time;
    }
    const Differences r = differences(rate, h), p = differences(phase, h);
    out.d_rate.value[i] = r.d1;
    out.d_rate.error[i] = r.d1_error;
    out.d2_rate.value[i] = r.d2;
    out.d2_rate.error[i] = r.d2_error;
    dphi_ddelta[i] = p.d1;
    const double ratio = out.slip2 / out.slip;
    out.averaged.value[i] = (0.5 * p.d2 - p.d1 * ratio) / (2.0 * t0);
    // The truncation of the phase derivatives and of the slip terms, added.
    const double ratio_error = (0.5 * dt.d2_error + std::abs(ratio) * dt.d1_error) / std::abs(out.slip);
    out.averaged.error[i] =
        (0.5 * p.d2_error + p.d1_error * std::abs(ratio) + std::abs(p.d1) * ratio_error) / (2.0 * t0);
  }
  // The betatron amplitudes (a ring without linear optics, e.g. no vertical focusing, has
  // none: NaN, and why).
  OpticsResult o;
  try {
    o = compute_optics(ring, true);
  } catch (const InputError& e) {
    out.no_betatron = e.what();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (Derivative* d : {&out.action_x, &out.action_y}) d->value = d->error = {nan, nan, nan};
    out.beta_x = out.alpha_x = out.beta_y = out.alpha_y = out.dispersion = out.dispersion_prime = nan;
    return out;
  }
  const TwissPoint& tw = o.twiss.front();
  out.beta_x = tw.beta_x;
  out.alpha_x = tw.alpha_x;
  out.beta_y = tw.beta_y;
  out.alpha_y = tw.alpha_y;
  out.dispersion = tw.dx;
  out.dispersion_prime = tw.dpx;
  out.amplitude = amplitude;
  // Per plane, two actions (J, J/2) and four start phases (0, pi/2, pi, 3 pi/2): the
  // log of an accumulated rotation depends a little on where on the curve it starts (a
  // fixed offset rotation does not add to a rate, but its angle vector does not add
  // either); starts pi apart are mirror images in y, so in a ring with midplane symmetry
  // the vertical-rate parts of the y plane cancel. Their spread goes into the error.
  constexpr int kTurns = 1024, kStarts = 4;
  EllipseMean runs[2][2][kStarts];
  std::vector<Vector6> starts;
  std::vector<double> excursion;
  for (int task = 0; task < 2 * 2 * kStarts; ++task) {
    const int plane = task / (2 * kStarts), size = (task / kStarts) % 2, start = task % kStarts;
    const double beta = plane == 0 ? tw.beta_x : tw.beta_y, alpha = plane == 0 ? tw.alpha_x : tw.alpha_y;
    const double a = size == 0 ? amplitude : amplitude / std::sqrt(2.0);
    starts.push_back(ellipse_start(out.tracked.orbit, plane, a, beta, alpha, constants::two_pi * start / kStarts));
    excursion.push_back(a);
  }
  const std::vector<EllipseMean> means = ellipse_means(ring, starts, excursion, kTurns);
  for (int task = 0; task < 2 * 2 * kStarts; ++task)
    runs[task / (2 * kStarts)][(task / kStarts) % 2][task % kStarts] = means[task];
  for (int plane = 0; plane < 2; ++plane) {
    const double beta = plane == 0 ? tw.beta_x : tw.beta_y;
    const double j1 = amplitude * amplitude / (2.0 * beta);
    Derivative& d = plane == 0 ? out.action_x : out.action_y;
    for (int i = 0; i < 3; ++i) {
      const double p0 = at[2].rate[i] * t0;
      // The coefficient from the means of starts [first, last): extrapolated, at J/2, and
      // from half the turns.
      auto coefficient = [&](int first, int last) {
        double p1 = 0, t1 = 0, p2 = 0, t2 = 0, hp1 = 0, ht1 = 0, hp2 = 0, ht2 = 0;
        const double n = last - first;
        for (int st = first; st < last; ++st) {
          const EllipseMean &a = runs[plane][0][st], &b = runs[plane][1][st];
          p1 += a.phase[i] / n, t1 += a.time / n, p2 += b.phase[i] / n, t2 += b.time / n;
          hp1 += a.half_phase[i] / n, ht1 += a.half_time / n, hp2 += b.half_phase[i] / n, ht2 += b.half_time / n;
        }
        auto c = [&](double ph, double t, double j) {
          return ((ph - p0) / j - dphi_ddelta[i] * (t / t0 - 1.0) / j / out.slip) / t0;
        };
        return std::array<double, 3>{2.0 * c(p2, t2, 0.5 * j1) - c(p1, t1, j1), c(p2, t2, 0.5 * j1),
                                     2.0 * c(hp2, ht2, 0.5 * j1) - c(hp1, ht1, j1)};
      };
      const auto all = coefficient(0, kStarts);
      d.value[i] = all[0];
      // The extrapolation in J, the average's convergence in the turns, the start phases
      // (each mirror pair of starts against the whole).
      double spread = 0.0;
      for (int pair = 0; pair < kStarts / 2; ++pair) {
        const auto one = coefficient(pair, pair + 1), mirror = coefficient(pair + kStarts / 2, pair + kStarts / 2 + 1);
        spread = std::max(spread, std::abs(0.5 * (one[0] + mirror[0]) - all[0]));
      }
      d.error[i] = std::abs(all[0] - all[1]) + std::abs(all[0] - all[2]) + spread;
    }
  }
  return out;
}

namespace {
// The mean in-plane and vertical rates (rad/s, beam's frame) of longitudinal spins on
// the closed orbits at the momentum offsets `deltas`, tau = 0, tracked with RF in SIMD
// lanes (each exactly as alone): the weighted Birkhoff means (as ellipse_means) of the
// increments of atan2(s_x, s_s) and s_y over the time's, over `turns` and over the first
// half of them; and how often each momentum offset changed sign (twice a period inside
// the RF bucket, never outside it). `lost`: a particle was lost (the rest is then empty).
struct SynchrotronMean {
  double in_plane = 0, vertical = 0, half_in_plane = 0, half_vertical = 0;
  int sign_changes = 0;
  bool lost = false;
};
// Why the synchrotron oscillation cannot be tracked to its average ("" when it can): no
// RF, or a period over 20000 turns.
std::string synchrotron_refusal(double synchrotron_tune) {
  if (!(synchrotron_tune > 0.0)) return "no RF: no synchrotron oscillation to average over";
  if (1.0 / synchrotron_tune > 20000.0) return "the synchrotron period is longer than 20000 turns";
  return "";
}
// A start at z with tau = 0 (on a closed orbit: the turning point of its synchrotron
// oscillation), spin longitudinal.
ParticleState synchrotron_start(const Vector6& z) {
  ParticleState p = to_state(z);
  p.tau = 0.0;
  p.sx = 0.0;
  p.sy = 0.0;
  p.ss = 1.0;
  return p;
}
std::vector<SynchrotronMean> synchrotron_means(const Ring& ring, const std::vector<ParticleState>& starts,
                                               int turns) {
  const std::size_t N = starts.size(), batches = (N + kLanes - 1) / kLanes;
  struct Sums {
    double angle = 0, sy = 0, t = 0, a = 0, v = 0, w = 0, ha = 0, hv = 0, hw = 0;
    bool above = false;
    int changes = 0;
  };
  std::vector<Sums> acc(N);
  for (std::size_t k = 0; k < N; ++k) acc[k].above = starts[k].ptau > 0.0;
  const double t_design = ring.revolution_period();
  const int half = turns / 2;
  std::vector<char> lost(batches, 0);
  // Each batch on its own (its lanes' sums are its own): batches in parallel.
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic) if (omp_get_max_threads() > 1 && batches > 1)
#endif
  for (std::size_t bi = 0; bi < batches; ++bi) {
    ParticleStateT<Lanes> q;
    for (int l = 0; l < kLanes; ++l) {  // spare lanes: copies of the first particle
      const std::size_t k = bi * kLanes + static_cast<std::size_t>(l);
      set_lane(q, l, starts[k < N ? k : 0]);
    }
    int32_t lost_at[kLanes];
    for (int n = 1; n <= turns; ++n) {
      const double w = birkhoff_weight(n, turns), wh = birkhoff_weight(n, half);
      LaneMask alive(true);
      track_turn_lanes(ring, q, alive, n - 1, {true, true}, lost_at);
      if (!all(alive)) {
        lost[bi] = 1;
        break;
      }
      for (std::size_t k = bi * kLanes; k < N && k < (bi + 1) * kLanes; ++k) {
        const ParticleState p = lane(q, static_cast<int>(k % kLanes));
        Sums& s = acc[k];
        const double an = std::atan2(p.sx, p.ss), tn = n * t_design - p.tau / constants::c;
        const double da = std::remainder(an - s.angle, constants::two_pi), dv = p.sy - s.sy, dt = tn - s.t;
        s.a += w * da, s.v += w * dv, s.w += w * dt;
        s.ha += wh * da, s.hv += wh * dv, s.hw += wh * dt;
        s.angle = an, s.sy = p.sy, s.t = tn;
        if ((p.ptau > 0.0) != s.above) s.above = !s.above, ++s.changes;
      }
    }
  }
  std::vector<SynchrotronMean> out(N);
  for (char l : lost)
    if (l) {
      for (auto& one : out) one.lost = true;
      return out;
    }
  for (std::size_t k = 0; k < N; ++k)
    out[k] = {acc[k].a / acc[k].w, acc[k].v / acc[k].w, acc[k].ha / acc[k].hw, acc[k].hv / acc[k].hw, acc[k].changes};
  return out;
}
}  // namespace

void track_synchrotron_average(const Ring& ring, SpinOptics& so, double synchrotron_tune, int periods) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  so.averaged_tracked.value = so.averaged_tracked.error = {nan, nan, nan};
  so.averaged_turns = 0;
  if (const std::string why = synchrotron_refusal(synchrotron_tune); !why.empty()) {
    so.averaged_not_tracked = why;
    return;
  }
  so.averaged_turns = static_cast<int>(std::lround(periods / synchrotron_tune));
  // Pairs +-delta_hat: their mean cancels the rates' first-order oscillation (the
  // in-plane one is 2500 times the averaged part at 1e-4 on the paper's ring), which
  // the Birkhoff mean would otherwise need many more periods to suppress.
  const double h = so.step;
  std::vector<ParticleState> starts;
  for (double d : {h, -h, 0.5 * h, -0.5 * h}) starts.push_back(synchrotron_start(closed_orbit(ring, d)));
  const auto m = synchrotron_means(ring, starts, so.averaged_turns);
  for (const SynchrotronMean& one : m)
    if (one.lost) {
      so.averaged_not_tracked = "a particle at delta_hat = " + std::to_string(h) + " or half that is lost with RF";
      return;
    } else if (one.sign_changes < periods) {  // 2 periods expected; fewer: not a closed oscillation
      so.averaged_not_tracked = "a particle at delta_hat = " + std::to_string(h) +
                                " is outside the RF bucket (its momentum offset changed sign " +
                                std::to_string(one.sign_changes) + " times in " + std::to_string(periods) +
                                " synchrotron periods)";
      return;
    }
  // K at delta_hat = h (pair 0) and h/2 (pair 1), over all the turns or the first half;
  // component 0 is Omega_x = -(ds_y/dt of a longitudinal spin), 1 the in-plane rate.
  auto k_of = [&](int pair, bool half_turns, int i) {
    const SynchrotronMean &a = m[2 * pair], &c = m[2 * pair + 1];
    const double dh = pair == 0 ? h : 0.5 * h;
    const double rate = i == 1 ? 0.5 * (half_turns ? a.half_in_plane + c.half_in_plane : a.in_plane + c.in_plane)
                               : -0.5 * (half_turns ? a.half_vertical + c.half_vertical : a.vertical + c.vertical);
    return (rate - so.tracked.rate[i]) / (dh * dh);
  };
  for (int i = 0; i < 2; ++i) {
    const double full = k_of(0, false, i), half = k_of(1, false, i);
    const double extrapolated = 2.0 * half - full, from_half_turns = 2.0 * k_of(1, true, i) - k_of(0, true, i);
    so.averaged_tracked.value[i] = extrapolated;
    so.averaged_tracked.error[i] = std::abs(half - full) + std::abs(extrapolated - from_half_turns);
  }
  so.averaged_not_tracked.clear();
}

std::string SpinOptics::averaged_disagreement(const Frame& frame) const {
  if (!averaged_not_tracked.empty()) return "";
  std::string out;
  const char* names[2] = {"vertical", "in-plane"};
  for (int i = 0; i < 2; ++i) {
    const double f = averaged.value[i], t = averaged_tracked.value[i];
    if (std::abs(f - t) <= 2.0 * (averaged.error[i] + averaged_tracked.error[i]) + 0.02 * std::abs(t)) continue;
    // The vertical one as the columns give it (ds_y/dt = -Omega_x, lab frame).
    const double sign = i == 0 ? frame.vertical(-1.0) : 1.0;
    // How much that is at delta_hat = step, beside the closed-orbit rate.
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "%s%s: the formula's K = %.4g rad/s is %.1f %% off the tracked K = %.4g +- %.2g rad/s (at delta_hat = "
                  "%g: %.2g rad/s, beside the closed-orbit rate %.4g rad/s)",
                  out.empty() ? "" : "; ", names[i], sign * f, 100.0 * (f / t - 1.0), sign * t,
                  averaged_tracked.error[i], step, sign * (t - f) * step * step, sign * tracked.rate[i]);
    out += buf;
  }
  return out;
}

PredictedRates predict_in_plane_rates(const SpinOptics& so, const Particles& beam, std::size_t first, std::size_t last,
                                      const Kinematics& kin, double synchrotron_omega) {
  PredictedRates out;
  if (!so.no_betatron.empty()) {
    out.not_predicted = "no betatron terms: " + so.no_betatron;
    return out;
  }
  if (!(synchrotron_omega > 0.0)) {
    out.not_predicted = "no RF: the averaged rates need the synchrotron oscillation";
    return out;
  }
  const double tau_scale = synchrotron_omega / (so.slip * constants::c);
  for (std::size_t i = first; i < last; ++i) {
    const ParticleState p = beam.get(i);
    const double delta = delta_from_ptau(kin, p.ptau);
    const double z = tau_scale * p.tau;
    const auto j = so.actions(p.x, p.px, p.y, p.py, delta);
    const double dhat2 = delta * delta + z * z;
    out.rate.push_back(so.averaged_rate(std::sqrt(dhat2), j[0], j[1])[1]);
    out.error.push_back(so.averaged.error[1] * dhat2 + so.action_x.error[1] * j[0] + so.action_y.error[1] * j[1]);
    out.amplitude.push_back({dhat2, j[0], j[1]});
  }
  return out;
}

void check_omitted_orders(const Ring& ring, const SpinOptics& so, const Kinematics& kin, double synchrotron_tune,
                          PredictedRates& p, int periods) {
  p.omitted.clear();
  p.residual = p.residual_half = {};
  if (p.rate.empty()) {
    p.not_checked = "no prediction to check";
    return;
  }
  if (const std::string why = synchrotron_refusal(synchrotron_tune); !why.empty()) {
    p.not_checked = why;
    return;
  }
  // The check point: the beam's largest delta_hat^2, J_x, J_y.
  std::array<double, 3> box{};
  for (const auto& a : p.amplitude)
    for (int k = 0; k < 3; ++k) box[k] = std::max(box[k], a[k]);
  // Directions 0, 1, 2: delta_hat^2, J_x, J_y alone; 3: all three. Scales 1 and 1/2 in q;
  // each a pair (+delta_hat, betatron phase 0) and (-delta_hat, phase pi).
  std::vector<ParticleState> starts;
  for (int d = 0; d < 4; ++d)
    for (int scale = 0; scale < 2; ++scale)
      for (int side = 0; side < 2; ++side) {
        const double f = scale == 0 ? 1.0 : 0.5, sign = side == 0 ? 1.0 : -1.0, psi = side == 0 ? 0.0 : constants::pi;
        const double dhat2 = d == 0 || d == 3 ? f * box[0] : 0.0, jx = d == 1 || d == 3 ? f * box[1] : 0.0,
                     jy = d == 2 || d == 3 ? f * box[2] : 0.0;
        Vector6 z = closed_orbit(ring, sign * std::sqrt(dhat2));
        z = ellipse_start(z, 0, std::sqrt(2.0 * jx * so.beta_x), so.beta_x, so.alpha_x, psi);
        z = ellipse_start(z, 1, std::sqrt(2.0 * jy * so.beta_y), so.beta_y, so.alpha_y, psi);
        starts.push_back(synchrotron_start(z));
      }
  const int turns = static_cast<int>(std::lround(periods / synchrotron_tune));
  const std::vector<SynchrotronMean> m = synchrotron_means(ring, starts, turns);
  for (std::size_t k = 0; k < m.size(); ++k) {
    if (m[k].lost) {
      p.not_checked = "a check particle at the beam's largest amplitudes is lost with RF";
      return;
    }
    const std::size_t d = k / 4;  // directions 0 and 3 have a momentum oscillation
    if ((d == 0 || d == 3) && box[0] > 0.0 && m[k].sign_changes < periods) {
      p.not_checked = "a check particle at the beam's largest delta_hat is outside the RF bucket";
      return;
    }
  }
  // The prediction for the same starts, by the same function as the beam's.
  Particles checks;
  checks.resize(starts.size());
  for (std::size_t k = 0; k < starts.size(); ++k) checks.set(k, starts[k]);
  const PredictedRates at =
      predict_in_plane_rates(so, checks, 0, starts.size(), kin, constants::two_pi * synchrotron_tune / ring.revolution_period());
  if (at.rate.size() != starts.size()) {
    p.not_checked = "the check particles' rates are not predicted: " + at.not_predicted;
    return;
  }
  // Residual and the tracked mean's own error, per direction and scale (pair means).
  double r[4][2], e[4][2];
  for (int d = 0; d < 4; ++d)
    for (int scale = 0; scale < 2; ++scale) {
      const std::size_t k = 4 * d + 2 * scale;
      const double tracked = 0.5 * (m[k].in_plane + m[k + 1].in_plane);
      const double half_turns = 0.5 * (m[k].half_in_plane + m[k + 1].half_in_plane);
      r[d][scale] = tracked - 0.5 * (at.rate[k] + at.rate[k + 1]);
      e[d][scale] = std::abs(tracked - half_turns);
    }
  // A q + B q^2 through R(1) and R(1/2): A = 4 R(1/2) - R(1), B = 2 R(1) - 4 R(1/2); the
  // tracked error carried the same way.
  struct Fit {
    double a, b;
  };
  auto fit = [](double r1, double rh, double e1, double eh) {
    return Fit{std::abs(4.0 * rh - r1) + 4.0 * eh + e1, std::abs(2.0 * r1 - 4.0 * rh) + 2.0 * e1 + 4.0 * eh};
  };
  Fit axis[3], cross;
  double cr[2] = {r[3][0], r[3][1]}, ce[2] = {e[3][0], e[3][1]};
  for (int a = 0; a < 3; ++a) {
    axis[a] = fit(r[a][0], r[a][1], e[a][0], e[a][1]);
    for (int scale = 0; scale < 2; ++scale) cr[scale] -= r[a][scale], ce[scale] += e[a][scale];
  }
  cross = fit(cr[0], cr[1], ce[0], ce[1]);
  for (int d = 0; d < 4; ++d) p.residual[d] = r[d][0], p.residual_half[d] = r[d][1];
  for (const auto& amp : p.amplitude) {
    double q[3], sum = 0.0, qmax = 0.0, pair = 0.0;
    for (int a = 0; a < 3; ++a) {
      q[a] = box[a] > 0.0 ? amp[a] / box[a] : 0.0;
      sum += axis[a].a * q[a] + axis[a].b * q[a] * q[a];
      qmax = std::max(qmax, q[a]);
      for (int b = 0; b < a; ++b) pair = std::max(pair, q[a] * q[b]);
    }
    p.omitted.push_back(sum + cross.a * qmax + cross.b * pair);
  }
  p.not_checked.clear();
}
namespace {
// The distance of a tune from the nearest integer.
double integer_distance(double nu) { return std::abs(nu - std::round(nu)); }

// The first-order invariant spin field about the closed orbit (X M4 - R0 X = C, see the
// header), its tunes and resonance distance, into `out`; element tracking throughout.
void linear_spin_field(const Ring& ring, InvariantSpinField& out) {
  const Vector6& co = out.closed.orbit;
  const Vector3& n0 = out.closed.n0.axis;
  constexpr double h = 1e-6;  // as the optics' central differences (optics.cpp fd_step)
  Eigen::Matrix4d m4;
  Eigen::Matrix<double, 3, 4> c;
  for (int j = 0; j < 4; ++j) {
    ParticleState p[2];
    for (int side = 0; side < 2; ++side) {
      Vector6 z = co;
      z[j] += side == 0 ? h : -h;
      p[side] = to_state(z);
      p[side].sx = n0[0], p[side].sy = n0[1], p[side].ss = n0[2];
      if (track_turn(ring, p[side], 0, {true, false}) >= 0)
        throw InputError("invariant spin field: a particle 1e-6 off the closed orbit is lost");
    }
    const double zp[4] = {p[0].x, p[0].px, p[0].y, p[0].py}, zm[4] = {p[1].x, p[1].px, p[1].y, p[1].py};
    for (int i = 0; i < 4; ++i) m4(i, j) = (zp[i] - zm[i]) / (2.0 * h);
    c(0, j) = (p[0].sx - p[1].sx) / (2.0 * h);
    c(1, j) = (p[0].sy - p[1].sy) / (2.0 * h);
    c(2, j) = (p[0].ss - p[1].ss) / (2.0 * h);
  }
  // vec(X) row by row: equation (i, j) is sum_k X_ik M4_kj - sum_l R0_il X_lj = C_ij.
  Eigen::Matrix<double, 12, 12> a = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 1> b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      b(4 * i + j) = c(i, j);
      for (int k = 0; k < 4; ++k) a(4 * i + j, 4 * i + k) += m4(k, j);
      for (int l = 0; l < 3; ++l) a(4 * i + j, 4 * l + j) -= out.closed.rotation[i][l];
    }
  const Eigen::Matrix<double, 12, 1> x = a.fullPivLu().solve(b);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 4; ++k) out.coefficients[i][k] = x(4 * i + k);
  // The tunes: M4's eigenvalues exp(+-2 pi i Q); the mode with the larger horizontal
  // eigenvector part is Q_x.
  Eigen::EigenSolver<Eigen::Matrix4d> es(m4);
  const Eigen::Matrix4cd vectors = es.eigenvectors();  // by value: col() of the temporary would dangle
  double qs[2] = {0, 0}, wx[2] = {-1, -1};
  int found = 0;
  for (int e = 0; e < 4 && found < 2; ++e) {
    const std::complex<double> l = es.eigenvalues()(e);
    if (l.imag() <= 0.0) continue;
    qs[found] = std::arg(l) / constants::two_pi;
    wx[found] = std::norm(vectors(0, e)) + std::norm(vectors(1, e));
    ++found;
  }
  if (found < 2) throw InputError("invariant spin field: the one-turn orbit matrix at this delta is not stable");
  const bool first_is_x = wx[0] >= wx[1];
  // The sign of sin(mu) from the plane's m12, as the optics' tunes (plane_twiss).
  out.tune_x = m4(0, 1) >= 0.0 ? qs[first_is_x ? 0 : 1] : 1.0 - qs[first_is_x ? 0 : 1];
  out.tune_y = m4(2, 3) >= 0.0 ? qs[first_is_x ? 1 : 0] : 1.0 - qs[first_is_x ? 1 : 0];
  const double nu = out.closed.spin_tune();
  out.resonance_distance = 0.5;
  for (double q : {out.tune_x, out.tune_y})
    for (double v : {nu + q, nu - q}) out.resonance_distance = std::min(out.resonance_distance, integer_distance(v));
}

// The three spins of the frame started at z, `turns` turns by `turn`: false when lost.
template <class Turn>
bool frame_turns(SpinFrame& p, int turns, Turn&& turn) {
  for (int k = 0; k < turns; ++k)
    for (ParticleState& q : p)
      if (!turn(q, k)) return false;
  return true;
}
}  // namespace

InvariantSpinField invariant_spin_field(const Ring& ring, const OneTurnMaps& maps, double delta,
                                        const std::vector<std::array<double, 4>>& points, int turns) {
  if (turns < 64 || turns > (1 << 24))
    throw InputError("invariant spin field: turns must be in 64..16777216 (got " + std::to_string(turns) + ")");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  InvariantSpinField out;
  out.turns = turns;
  out.maps = !maps.segments.empty();
  out.closed = closed_orbit_spin(ring, delta);
  const std::size_t n = points.size();
  out.stroboscopic.assign(n, {nan, nan, nan});
  out.error.assign(n, nan);
  out.linear.assign(n, {nan, nan, nan});
  out.lost.assign(n, false);
  out.map_spin_error = out.map_orbit_error = nan;
  if (std::isnan(out.closed.n0.axis[0])) {
    out.undefined = spin_along(ring, out.closed).why;
    out.why = out.undefined;
    for (auto& row : out.coefficients) row.fill(nan);
    out.tune_x = out.tune_y = out.resonance_distance = nan;
    return out;
  }
  linear_spin_field(ring, out);
  const Vector3 n0 = out.closed.n0.axis;
  const Vector6 co = out.closed.orbit;
  auto start = [&](std::size_t i) {
    Vector6 z = co;
    for (int k = 0; k < 4; ++k) z[k] = points[i][k];
    return z;
  };
  // The first-order field n0 + X dz, normalised, at dz = (x, px, y, py) - closed orbit.
  auto linear_at = [&](const double (&dz)[4]) {
    Vector3 v = n0;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k) v[r] += out.coefficients[r][k] * dz[k];
    const double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int r = 0; r < 3; ++r) v[r] /= norm;
    return v;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double dz[4] = {points[i][0] - co[0], points[i][1] - co[1], points[i][2] - co[2], points[i][3] - co[3]};
    out.linear[i] = linear_at(dz);
  }
  auto turn = [&](ParticleState& q, int k) {
    return out.maps ? map_turn(ring, maps, q) : track_turn(ring, q, k, {true, false}) < 0;
  };
  // The first-order field's error: its invariance residual over one turn (element
  // tracking: a point lost there is lost, for both methods), r = |R(z) n(z) - n(M z)|
  // (second order in the amplitude), over the smallest denominator it can meet,
  // 2 sin(pi d): d the distance from an integer of nu0 (the amplitude-independent part of
  // the second-order terms) or of nu0 +- Q.
  const double d_min = std::min(out.resonance_distance, std::min(integer_distance(out.closed.spin_tune()), 0.5));
  out.linear_error.assign(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    ParticleState q = to_state(start(i));
    q.sx = out.linear[i][0], q.sy = out.linear[i][1], q.ss = out.linear[i][2];
    if (track_turn(ring, q, 0, {true, false}) >= 0) {  // the elements, which know the aperture
      out.lost[i] = true;
      continue;
    }
    const double dz[4] = {q.x - co[0], q.px - co[1], q.y - co[2], q.py - co[3]};
    const Vector3 v = linear_at(dz);
    const double r2 = (q.sx - v[0]) * (q.sx - v[0]) + (q.sy - v[1]) * (q.sy - v[1]) + (q.ss - v[2]) * (q.ss - v[2]);
    out.linear_error[i] = std::sqrt(r2) / (2.0 * std::sin(constants::pi * d_min));
  }
  // Past a tenth (no digit left) the first order is outside its domain: NaN, and why.
  int beyond = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (out.lost[i])
      out.linear[i] = {nan, nan, nan};
    else if (!(out.linear_error[i] <= InvariantSpinField::kLinearLimit))
      out.linear[i] = {nan, nan, nan}, ++beyond;
  if (beyond > 0) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "%d of %zu points are beyond the first order's domain (its error estimate above %g; the smallest "
                  "denominator 2 sin(pi d) has d = %.3g)",
                  beyond, n, InvariantSpinField::kLinearLimit, d_min);
    out.linear_why = buf;
  }
  // The maps against the elements where their error is largest: the farthest point kept.
  // The maps know no aperture: a far point lost on the elements within 64 turns, or a
  // spin error above kMapSpinTolerance there, refuses the average on the maps.
  std::size_t far = n;
  if (out.maps) {
    double d_far = -1.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (out.lost[i]) continue;
      double d = 0.0;
      for (int k = 0; k < 4; ++k) d += (points[i][k] - co[k]) * (points[i][k] - co[k]);
      if (d > d_far) d_far = d, far = i;
    }
  }
  if (far < n) {
    SpinFrame a = unit_spins(start(far)), e = a;
    const bool kept = frame_turns(a, 64, turn);
    double size = 0.0;  // the point's largest excursion from the closed orbit over those turns
    if (!frame_turns(e, 64, [&](ParticleState& q, int k) {
          const bool in = track_turn(ring, q, k, {true, false}) < 0;
          size = std::max({size, std::abs(q.x - co[0]), std::abs(q.y - co[2])});
          return in;
        })) {
      out.why = "the point farthest from the closed orbit is lost within 64 turns on the elements, which the maps "
                "cannot see: order 0 (the elements) gives the average";
      return out;
    }
    out.map_spin_error = out.map_orbit_error = kept ? 0.0 : std::numeric_limits<double>::infinity();
    for (int j = 0; j < 3 && kept; ++j) {
      out.map_spin_error = std::max({out.map_spin_error, std::abs(a[j].sx - e[j].sx), std::abs(a[j].sy - e[j].sy),
                                     std::abs(a[j].ss - e[j].ss)});
      out.map_orbit_error = std::max({out.map_orbit_error, std::abs(a[j].x - e[j].x), std::abs(a[j].y - e[j].y)});
    }
    out.map_orbit_error /= size > 0.0 ? size : 1.0;
    if (!(out.map_spin_error <= InvariantSpinField::kMapSpinTolerance) ||
        !(out.map_orbit_error <= InvariantSpinField::kMapOrbitTolerance)) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "the maps differ from the elements after 64 turns at the farthest point by %.3g in the spin (limit "
                    "%g) and %.3g of its excursion in the orbit (limit %g): outside their domain, order 0 (the "
                    "elements) gives the average",
                    out.map_spin_error, InvariantSpinField::kMapSpinTolerance, out.map_orbit_error,
                    InvariantSpinField::kMapOrbitTolerance);
      out.why = buf;
      return out;
    }
  }
  const double nu = out.closed.spin_tune();
  if (turns * nu < InvariantSpinField::kMinSpinTurns) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "the closed-orbit spin tune %.3g gives %.3g spin turns over %d turns, fewer than the %g the "
                  "stroboscopic average needs (a frozen spin): only the first-order solution, within its error estimate",
                  nu, turns * nu, turns, InvariantSpinField::kMinSpinTurns);
    out.why = buf;
    return out;
  }
  const int half = turns / 2;
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic) if (omp_get_max_threads() > 1 && n > 1)
#endif
  for (std::size_t i = 0; i < n; ++i) {
    if (out.lost[i]) continue;
    SpinFrame p = unit_spins(start(i));
    Vector3 sum{}, half_sum{};
    bool lost = false;
    for (int k = 1; k <= turns && !lost; ++k) {
      for (ParticleState& q : p)
        if (!turn(q, k - 1)) lost = true;
      if (lost) break;
      // R(z -> z_k)^T n0: component j is the tracked spin j (the image of e_j) along n0.
      const double w = birkhoff_weight(k, turns), wh = birkhoff_weight(k, half);
      for (int j = 0; j < 3; ++j) {
        const double v = p[j].sx * n0[0] + p[j].sy * n0[1] + p[j].ss * n0[2];
        sum[j] += w * v;
        half_sum[j] += wh * v;
      }
    }
    if (lost) {
      out.lost[i] = true;  // each point its own slot: no race
      continue;
    }
    const double a = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
    const double b = std::sqrt(half_sum[0] * half_sum[0] + half_sum[1] * half_sum[1] + half_sum[2] * half_sum[2]);
    double e2 = 0.0;
    for (int j = 0; j < 3; ++j) {
      out.stroboscopic[i][j] = sum[j] / a;
      e2 += (sum[j] / a - half_sum[j] / b) * (sum[j] / a - half_sum[j] / b);
    }
    out.error[i] = std::sqrt(e2);
  }
  return out;
}

}  // namespace sextant
