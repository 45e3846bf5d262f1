#include "sextant/optics/spin_optics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/maps/tpsa.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {

RotationAxis rotation_axis(const Matrix3& r) {
  // r - r^T = 2 sin(angle) [axis]x and r + r^T = 2 cos(angle) I + 2 (1 - cos) axis axis^T.
  const Vector3 a = {r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]};
  const double s2 = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);  // 2 sin(angle)
  const double c = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0);           // cos(angle)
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
  o.turn_time = ring.circumference() / ring.reference.velocity() - dtau / constants::c;
  o.rotation = r;
  o.n0 = rotation_axis(r);
  const Vector3 v = angle_vector(r, o.n0);
  for (int i = 0; i < 3; ++i) o.rate[i] = v[i] / o.turn_time;
  return o;
}

// Three spins along x, y, s on the closed orbit z, one turn by `turn` (which tracks a
// ParticleState one turn and returns false when it is lost).
template <class Turn>
ClosedOrbitSpin spin_on(const Ring& ring, double delta, const Vector6& z, Turn&& turn) {
  Matrix3 r{};
  double dtau = 0.0;
  for (int j = 0; j < 3; ++j) {
    ParticleState p = to_state(z);
    p.sx = j == 0;
    p.sy = j == 1;
    p.ss = j == 2;
    if (!turn(p)) throw InputError("spin optics: the closed orbit at delta = " + std::to_string(delta) + " is lost");
    r[0][j] = p.sx;
    r[1][j] = p.sy;
    r[2][j] = p.ss;
    dtau = p.tau - z[4];
  }
  return finish(ring, delta, z, r, dtau);
}
}  // namespace

ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta) {
  const Vector6 z = closed_orbit(ring, delta);
  return spin_on(ring, delta, z, [&](ParticleState& p) { return track_turn(ring, p, 0, {true, false}) < 0; });
}

OneTurnMaps build_one_turn_maps(const Ring& ring, int order) {
  if (order < 1 || order > tpsa::kMaxOrder)
    throw InputError("spin optics: map order " + std::to_string(order) + " outside 1.." +
                     std::to_string(tpsa::kMaxOrder));
  OneTurnMaps m;
  m.order = order;
  NumericsCounters numerics;
  const std::size_t n = ring.elements.size();
  std::size_t run = 0;
  for (std::size_t i = 0; i <= n; ++i) {
    if (i < n && !std::holds_alternative<RFCavity>(ring.elements[i])) continue;
    if (i > run) m.segments.push_back(build_segment_map(ring, run, i, order, numerics));
    run = i + 1;
  }
  if (numerics.total() != 0)
    throw InputError("spin optics: the map build's stepper did not converge (" +
                     std::to_string(numerics.total()) + " steps): no maps");
  return m;
}

ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta, const OneTurnMaps& maps) {
  const Vector6 z = closed_orbit(ring, delta);
  const int monomials = tpsa::tables().size[maps.order];
  return spin_on(ring, delta, z, [&](ParticleState& p) {
    std::size_t at = 0;
    for (const SegmentMap& s : maps.segments) {
      if (s.first > at && track_elements(ring, p, at, s.first, 0, {true, false}) >= 0) return false;
      apply_segment_map(s.coef.data(), monomials, p, true);
      at = s.last;
    }
    if (at < ring.elements.size() && track_elements(ring, p, at, ring.elements.size(), 0, {true, false}) >= 0)
      return false;
    return std::isfinite(p.x) && std::isfinite(p.sx);
  });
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

SpinOptics spin_optics(const Ring& ring, int order, double h) {
  if (!(h > 0.0) || !(h < 0.01)) throw InputError("spin optics: the momentum step must be in (0, 0.01)");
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
    const double ratio = out.slip2 / out.slip;
    out.averaged.value[i] = (0.5 * p.d2 - p.d1 * ratio) / (2.0 * t0);
    // The truncation of the phase derivatives and of the slip terms, added.
    const double ratio_error = (0.5 * dt.d2_error + std::abs(ratio) * dt.d1_error) / std::abs(out.slip);
    out.averaged.error[i] =
        (0.5 * p.d2_error + p.d1_error * std::abs(ratio) + std::abs(p.d1) * ratio_error) / (2.0 * t0);
  }
  return out;
}
}  // namespace sextant
