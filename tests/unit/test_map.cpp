// Map mode: the truncated power series against analytic derivatives, and the ring's
// segment maps against element tracking of the same particles.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sextant/app/map_check.hpp"
#include "sextant/core/error.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/maps/generating_function.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/maps/tpsa.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {
namespace {

TEST(Tpsa, ProductsAndFunctionsMatchTheirTaylorSeries) {
  const tpsa::OrderScope order(5);
  const auto& t = tpsa::tables();
  ASSERT_EQ(t.size[5], 252);
  ASSERT_EQ(t.size[1], 6);
  const Tps x = Tps::variable(0), y = Tps::variable(2);
  // (1 + x)^-1 = sum (-x)^k: coefficients of x^k are (-1)^k.
  const Tps inv = 1.0 / (1.0 + x);
  for (int k = 0; k <= 5; ++k) {
    int e[tpsa::kVars] = {k, 0, 0, 0, 0};
    EXPECT_DOUBLE_EQ(inv.coefficient(t.index(e)), k % 2 ? -1.0 : 1.0) << k;
  }
  // sqrt(4 + x) = 2 + x/4 - x^2/64 + x^3/512 - 5 x^4/16384 + 7 x^5/131072.
  const Tps s = sqrt(4.0 + x);
  const double want[6] = {2.0, 0.25, -1.0 / 64, 1.0 / 512, -5.0 / 16384, 7.0 / 131072};
  for (int k = 0; k <= 5; ++k) {
    int e[tpsa::kVars] = {k, 0, 0, 0, 0};
    EXPECT_NEAR(s.coefficient(t.index(e)), want[k], 1e-16) << k;
  }
  // A product of two variables and truncation: (x + y)^3 has 3 x^2 y, and (x y)^3 (degree 6) is gone.
  const Tps c = (x + y) * (x + y) * (x + y);
  int e21[tpsa::kVars] = {2, 0, 1, 0, 0};
  EXPECT_DOUBLE_EQ(c.coefficient(t.index(e21)), 3.0);
  const Tps six = (x * y) * (x * y) * (x * y);
  for (int i = 0; i < t.size[5]; ++i) EXPECT_EQ(six.coefficient(i), 0.0);
  // Evaluation against the function: 1/(1+x) at x = 0.01 to the truncation error 0.01^6.
  const double dz[tpsa::kVars] = {0.01, 0, 0, 0, 0};
  EXPECT_NEAR(inv.evaluate(dz), 1.0 / 1.01, 2e-12);
  EXPECT_THROW((void)(1.0 / (x - x)), tpsa::SeriesError);
}

}  // namespace
}  // namespace sextant

namespace sextant {
namespace {
/// Lanes all holding particle p.
ParticleStateT<Lanes> broadcast(const ParticleState& p) {
  ParticleStateT<Lanes> q;
  for (int l = 0; l < kLanes; ++l) set_lane(q, l, p);
  return q;
}

// The ring's maps against element tracking of the same particle for 2000 turns (RF on,
// spin on), in both forms: the error falls from order 2 to 3 and stays near the element
// tracking's round-off from there (measured, order 2/3/4, Taylor: x 7.9e-7 / 1.8e-12 /
// 2.0e-13 m, s_x 2.4e-8 / 9.7e-12 / 4.8e-12; symplectic: x 4.7e-7 / 5.1e-12 / 4.3e-14 m,
// s_x 1.3e-8 / 1.8e-11 / 4.8e-12).
TEST(RingMap, TracksLikeTheElements) {
  Ring ring = build_ring(load_scenario("", {}));
  const Kinematics k = ring.kinematics();
  ParticleState p0;
  p0.x = 1e-3;
  p0.y = 5e-4;
  p0.ptau = ptau_from_delta(k, 1e-4);
  p0.sx = 0;
  p0.ss = 1;
  const int turns = 2000;
  ParticleState e = p0;
  const TrackOptions opt{true, true};
  for (int t = 0; t < turns; ++t) ASSERT_EQ(track_turn(ring, e, t, opt), -1);
  for (bool symplectic : {false, true}) {
    double err[6] = {};
    for (int order = 2; order <= 4; ++order) {
      MapSettings ms;
      ms.order = order;
      ms.symplectic = symplectic;
      RingMap map(ms);
      map.plan(ring, {ring.elements.size()});
      EXPECT_EQ(map.stats().segments, 2);  // either side of the RF cavity
      EXPECT_EQ(map.stats().elements_tracked, 1);
      ParticleStateT<Lanes> q = broadcast(p0);
      LaneMask alive(true);
      int32_t where[kLanes];
      for (int t = 0; t < turns; ++t) map.track(ring, q, alive, 0, ring.elements.size(), t, opt, where);
      ASSERT_TRUE(all(alive));
      const ParticleState m = lane(q, 0);
      for (int l = 1; l < kLanes; ++l) EXPECT_EQ(lane(q, l).sx, m.sx);  // lanes independent
      err[order] = std::max({std::abs(m.x - e.x), std::abs(m.y - e.y), std::abs(m.sx - e.sx), std::abs(m.sy - e.sy)});
      std::printf("%s, order %d: dx %.2e m, dy %.2e m, dtau %.2e m, dsx %.2e, dsy %.2e\n",
                  symplectic ? "symplectic" : "Taylor", order, m.x - e.x, m.y - e.y, m.tau - e.tau, m.sx - e.sx,
                  m.sy - e.sy);
    }
    EXPECT_GT(err[2], 1e-7) << symplectic;   // order 2 misses the sextupole-like terms
    EXPECT_LT(err[3], 3e-11) << symplectic;  // order 3 and up: near the element tracking's round-off
    EXPECT_LT(err[4], 3e-11) << symplectic;
  }
}

// Knobs as map parameters: maps interpolated between Chebyshev nodes equal the map built
// at that value (to the interpolation error); leaving the box rebuilds, counted.
TEST(RingMap, KnobInterpolationMatchesADirectBuild) {
  Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.001"}));
  MapSettings ms;
  ms.order = 3;
  ms.knobs = {"sextupole.strength"};
  ms.knob_width = {0.002};
  RingMap map(ms);
  map.plan(ring, {ring.elements.size()});
  EXPECT_EQ(map.stats().builds, 1);
  ring.set_knob("sextupole.strength", -0.0023);  // inside [-0.003, 0.001], between nodes
  map.update(ring);
  EXPECT_EQ(map.stats().builds, 1);
  MapSettings direct = ms;
  direct.knobs.clear();
  direct.knob_width.clear();
  RingMap exact(direct);
  exact.plan(ring, {ring.elements.size()});
  const Kinematics k = ring.kinematics();
  ParticleState p0;
  p0.x = 2e-3;
  p0.ptau = ptau_from_delta(k, 2e-4);
  ParticleStateT<Lanes> a = broadcast(p0), b = a;
  LaneMask alive(true);
  int32_t where[kLanes];
  const TrackOptions opt{true, true};
  for (int t = 0; t < 100; ++t) {
    map.track(ring, a, alive, 0, ring.elements.size(), t, opt, where);
    exact.track(ring, b, alive, 0, ring.elements.size(), t, opt, where);
  }
  const ParticleState pa = lane(a, 0), pb = lane(b, 0);
  EXPECT_NEAR(pa.x, pb.x, 1e-13);
  EXPECT_NEAR(pa.sx, pb.sx, 1e-13);
  EXPECT_GT(std::abs(pb.sx - lane(broadcast(p0), 0).sx), 1e-6);  // the spin did move
  ring.set_knob("sextupole.strength", 0.0015);  // outside the box
  map.update(ring);
  EXPECT_EQ(map.stats().builds, 2);
  EXPECT_EQ(map.stats().rebuilds_knob, 1);
  EXPECT_DOUBLE_EQ(map.centres()[0], 0.0015);
  // Anything else changed (a quadrupole's roll): rebuilt, counted apart.
  std::size_t qi = 0;
  while (!std::holds_alternative<Quadrupole>(ring.elements[qi])) ++qi;
  set_param(ring.elements[qi], "roll", 1e-4);
  ring.prepare_elements({qi});
  map.update(ring);
  EXPECT_EQ(map.stats().rebuilds_ring, 1);
  EXPECT_EQ(map.stats().builds, 3);
  // A knob that is not a map parameter is such a change too; the map knob's own sets
  // inside its box are not.
  ring.set_knob("quadrupole.gradient", ring.knob("quadrupole.gradient") * 1.0001);
  map.update(ring);
  EXPECT_EQ(map.stats().rebuilds_ring, 2);
  for (double v : {0.0012, 0.0018, 0.0015}) {
    ring.set_knob("sextupole.strength", v);
    map.update(ring);
  }
  EXPECT_EQ(map.stats().builds, 4);
  EXPECT_EQ(map.stats().rebuilds_ring, 2);
}

TEST(RingMap, TwoMapKnobsOverOneParameterAreRefused) {
  Ring ring = build_ring(load_scenario("", {}));
  MapSettings ms;
  ms.knobs = {"sextupole.strength", "sextupole.qf"};  // both set the QF sextupoles
  ms.knob_width = {0.001, 0.001};
  RingMap map(ms);
  try {
    map.plan(ring, {ring.elements.size()});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("sextupole.strength and sextupole.qf both set"), std::string::npos) << what;
  }
  ms.knobs = {"sextupole.qf", "sextupole.qd"};  // two families: fine
  RingMap families(ms);
  EXPECT_NO_THROW(families.plan(ring, {ring.elements.size()}));
}

// What has no series form is an error naming the element, never a silent constant.
TEST(RingMap, ElementsWithoutASeriesFormAreErrors) {
  Ring ring = build_ring(load_scenario("", {"ring.deflector.field_index=1.2"}));
  MapSettings ms;
  RingMap map(ms);
  try {
    map.plan(ring, {ring.elements.size()});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("field index"), std::string::npos) << e.what();
  }
  ms.knobs = {"no.such.knob"};
  ms.knob_width = {1.0};
  RingMap bad(ms);
  Ring good = build_ring(load_scenario("", {}));
  EXPECT_THROW(bad.plan(good, {good.elements.size()}), InputError);
}
}  // namespace
}  // namespace sextant

namespace sextant {
namespace {
/// The orbit part of a segment map about the point z0 as series in the deviations:
/// the first-order terms are its Jacobian there (6x6 with tau: dtau_out/dtau = 1).
void jacobian(const SegmentMap& m, const double (&z0)[tpsa::kVars], double (&M)[6][6]) {
  const tpsa::OrderScope scope(1);
  const auto& t = tpsa::tables();
  std::vector<Tps> mono(static_cast<std::size_t>(m.monomials));
  Tps z[tpsa::kVars];
  for (int v = 0; v < tpsa::kVars; ++v) z[v] = Tps::variable(v, z0[v]);
  mono[0] = 1.0;
  Tps out[5];
  for (int k = 0; k < 5; ++k) out[k] = m.coef[static_cast<std::size_t>(k)];
  for (int i = 1; i < m.monomials; ++i) {
    mono[static_cast<std::size_t>(i)] = mono[static_cast<std::size_t>(t.parent[i])] * z[t.last_var[i]];
    for (int k = 0; k < 5; ++k)
      out[k] += mono[static_cast<std::size_t>(i)] * m.coef[static_cast<std::size_t>(i) * kMapOutputs + static_cast<std::size_t>(k)];
  }
  // Rows and columns in (x, px, y, py, tau, ptau); the map's variable 4 is ptau.
  const int var_of[6] = {0, 1, 2, 3, -1, 4};
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) {
      if (r == 5) {
        M[r][c] = c == 5 ? 1.0 : 0.0;  // ptau unchanged
        continue;
      }
      const int row = r < 4 ? r : 4;  // tau row: tau_in + dtau
      if (var_of[c] < 0) {
        M[r][c] = r == 4 ? 1.0 : 0.0;
        continue;
      }
      M[r][c] = out[row].coefficient(1 + var_of[c]);
    }
}

/// max |M^T J M - J| for the 6x6 M (J: the canonical pairs (x, px), (y, py), (tau, ptau)).
double symplectic_error(const double (&M)[6][6]) {
  double J[6][6] = {};
  for (int p = 0; p < 3; ++p) {
    J[2 * p][2 * p + 1] = 1.0;
    J[2 * p + 1][2 * p] = -1.0;
  }
  double worst = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) {
      double s = 0;
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) s += M[i][a] * J[i][j] * M[j][b];
      worst = std::max(worst, std::abs(s - J[a][b]));
    }
  return worst;
}

// The maps' Jacobians are symplectic: to round-off on the design orbit (the steppers are
// symplectic, the map's linear part is exact), and at beam amplitudes to what the
// truncation leaves, which falls with the order. These numbers are docs/theory.md's
// "Map mode" bound on the action drift over a fill.
TEST(RingMap, SegmentMapsAreSymplecticToTheTruncation) {
  Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.0016"}));
  double previous = 1.0;
  for (int order = 2; order <= 4; ++order) {
    NumericsCounters nc;
    double on_axis = 0, at_beam = 0;
    // The two segments of the default ring (the RF cavity between them).
    std::size_t rf = 0;
    while (!std::holds_alternative<RFCavity>(ring.elements[rf])) ++rf;
    for (auto [a, b] : {std::pair<std::size_t, std::size_t>{0, rf}, {rf + 1, ring.elements.size()}}) {
      const SegmentMap seg = build_segment_map(ring, a, b, order, nc);
      double M[6][6];
      const double zero[tpsa::kVars] = {0, 0, 0, 0, 0};
      jacobian(seg, zero, M);
      on_axis = std::max(on_axis, symplectic_error(M));
      const double beam[tpsa::kVars] = {2e-3, 1e-4, 1e-3, 5e-5, 3e-4};  // several sigma of the default beam
      jacobian(seg, beam, M);
      at_beam = std::max(at_beam, symplectic_error(M));
    }
    std::printf("order %d: |M^T J M - J| on the design orbit %.2e, at the beam's amplitudes %.2e\n", order, on_axis,
                at_beam);
    EXPECT_LT(on_axis, 1e-12) << order;
    EXPECT_LT(at_beam, previous) << order;  // falls with the order
    previous = at_beam;
    EXPECT_EQ(nc.total(), 0u);
  }
  // Measured 8.4e-9 at order 4 (2.2e-6 at order 3, 1.7e-4 at order 2).
  EXPECT_LT(previous, 3e-8);
}

/// The symplectic form's Jacobian at z0 (x, px, y, py, ptau; rows and columns as
/// jacobian's), by central differences with one Richardson step (error O(h^4)).
void symplectic_jacobian(const SegmentMap& seg, const GeneratingFunction& g, const SymplecticLinear& L,
                         const double (&z0)[tpsa::kVars], double (&M)[6][6]) {
  double chord[4];
  chord_inverse(g.coef.data(), chord);
  auto out = [&](const double(&z)[tpsa::kVars], double(&o)[5]) {
    ParticleState p;
    p.x = z[0], p.px = z[1], p.y = z[2], p.py = z[3], p.ptau = z[4], p.tau = 0.0;
    EXPECT_EQ(apply_symplectic_map(seg.coef.data(), g.coef.data(), chord, L, seg.monomials, p, false), 0);
    o[0] = p.x, o[1] = p.px, o[2] = p.y, o[3] = p.py, o[4] = p.tau;
  };
  const double h[tpsa::kVars] = {1e-5, 1e-6, 1e-5, 1e-6, 1e-6};
  double col[5][5];  // [variable][row]
  for (int v = 0; v < tpsa::kVars; ++v) {
    double d[2][5];
    for (int k = 0; k < 2; ++k) {
      double zp[tpsa::kVars], zm[tpsa::kVars], op[5], om[5];
      std::copy(z0, z0 + tpsa::kVars, zp);
      std::copy(z0, z0 + tpsa::kVars, zm);
      const double step = h[v] / (1 << k);
      zp[v] += step;
      zm[v] -= step;
      out(zp, op);
      out(zm, om);
      for (int r = 0; r < 5; ++r) d[k][r] = (op[r] - om[r]) / (2 * step);
    }
    for (int r = 0; r < 5; ++r) col[v][r] = (4 * d[1][r] - d[0][r]) / 3;
  }
  const int var_of[6] = {0, 1, 2, 3, -1, 4};
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) {
      if (r == 5) {
        M[r][c] = c == 5 ? 1.0 : 0.0;
        continue;
      }
      const int row = r < 4 ? r : 4;
      M[r][c] = var_of[c] < 0 ? (r == 4 ? 1.0 : 0.0) : col[var_of[c]][row];
    }
}

// The symplectic form (tracking.map.form = symplectic, maps/generating_function.hpp):
// its linear part keeps the map's tau row (the sign convention of the pair (tau, ptau)),
// its Jacobian is symplectic at 1 cm where the Taylor map's is not, it agrees with the
// Taylor map at the truncation order, and a lane gives the bits of the same particle alone.
TEST(RingMap, SymplecticFormIsSymplecticAtAmplitude) {
  Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.0016"}));
  std::size_t rf = 0;
  while (!std::holds_alternative<RFCavity>(ring.elements[rf])) ++rf;
  NumericsCounters nc;
  // The segment after the cavity (the one with the sextupoles: the other is linear to 1e-10 at 1 cm).
  const SegmentMap seg = build_segment_map(ring, rf + 1, ring.elements.size(), 3, nc);
  const SymplecticLinear L = symplectic_linear_part(seg);
  EXPECT_LT(L.correction, 1e-12);  // the Taylor map's linear part: symplectic to round-off
  for (int v = 0; v < 4; ++v)      // a = -A^T J d reproduces the map's own tau row
    EXPECT_NEAR(L.a[v], seg.coef[static_cast<std::size_t>(1 + v) * kMapOutputs + 4], 1e-12) << v;
  const GeneratingFunction g = generating_function(seg, L);
  // The mixed-variable rows of a map symplectic to its truncation are a gradient to that
  // order (measured 4.6e-16 at the 1 cm weighting): the partial inversion is right.
  std::printf("order 3: the mixed rows' asymmetry before they were made a gradient %.2e\n", g.asymmetry);
  EXPECT_LT(g.asymmetry, 1e-13);
  double Mt[6][6], Ms[6][6];
  const double zero[tpsa::kVars] = {0, 0, 0, 0, 0};
  symplectic_jacobian(seg, g, L, zero, Ms);
  jacobian(seg, zero, Mt);
  double linear = 0;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) linear = std::max(linear, std::abs(Ms[r][c] - Mt[r][c]));
  EXPECT_LT(linear, 1e-9);  // the same linear map
  // 1 cm in both planes and the beam edge's momentum: measured Taylor 2.0e-6, the
  // symplectic form 2.3e-11 (the differences' own error with h as above).
  const double edge[tpsa::kVars] = {1e-2, 2e-4, 1e-2, 1e-4, 3e-4};
  jacobian(seg, edge, Mt);
  symplectic_jacobian(seg, g, L, edge, Ms);
  const double et = symplectic_error(Mt), es = symplectic_error(Ms);
  std::printf("at 1 cm: |M^T J M - J| Taylor %.2e, symplectic form %.2e\n", et, es);
  EXPECT_GT(et, 5e-7);
  EXPECT_LT(es, 1e-9);
  EXPECT_LT(es, et / 1000);
  // The two forms agree to the truncation: the difference falls as the fourth power of
  // the amplitude (measured 6.3e-13 m at 2 mm, 4.0e-14 m at 1 mm: ratio 16.0 = 2^4).
  double chord[4];
  chord_inverse(g.coef.data(), chord);
  auto difference = [&](double a) {
    ParticleState t;
    t.x = a, t.px = a * 2e-2, t.y = a, t.py = a * 1e-2, t.ptau = a * 3e-2;
    ParticleState s = t;
    apply_segment_map(seg.coef.data(), seg.monomials, t, true);
    EXPECT_EQ(apply_symplectic_map(seg.coef.data(), g.coef.data(), chord, L, seg.monomials, s, true), 0);
    EXPECT_EQ(s.sx, t.sx);  // the spin: the Taylor map's
    return std::max(std::abs(s.x - t.x), std::abs(s.y - t.y));
  };
  const double d2 = difference(2e-3), d1 = difference(1e-3);
  std::printf("symplectic - Taylor at 2 mm %.2e m, at 1 mm %.2e m (ratio %.1f)\n", d2, d1, d2 / d1);
  EXPECT_GT(d2 / d1, 12.0);
  EXPECT_LT(d2 / d1, 20.0);
  EXPECT_LT(d2, 1e-10);
  // Lanes: each lane a different particle, each equal to the particle alone, bit for bit.
  ParticleStateT<Lanes> q;
  std::vector<ParticleState> alone;
  for (int l = 0; l < kLanes; ++l) {
    ParticleState p;
    p.x = 1e-3 * (l + 1), p.px = -2e-5 * l, p.y = 5e-4 * (kLanes - l), p.ptau = 1e-4 * (l - 3);
    p.ss = 1.0;
    set_lane(q, l, p);
    EXPECT_EQ(apply_symplectic_map(seg.coef.data(), g.coef.data(), chord, L, seg.monomials, p, true), 0);
    alone.push_back(p);
  }
  EXPECT_EQ(apply_symplectic_map(seg.coef.data(), g.coef.data(), chord, L, seg.monomials, q, true, LaneMask(true)), 0);
  for (int l = 0; l < kLanes; ++l) {
    const ParticleState p = lane(q, l);
    EXPECT_EQ(p.x, alone[static_cast<std::size_t>(l)].x) << l;
    EXPECT_EQ(p.px, alone[static_cast<std::size_t>(l)].px) << l;
    EXPECT_EQ(p.tau, alone[static_cast<std::size_t>(l)].tau) << l;
    EXPECT_EQ(p.sx, alone[static_cast<std::size_t>(l)].sx) << l;
  }
}
}  // namespace
}  // namespace sextant

namespace sextant {
namespace {
// A whole run with the PID, both ways (the short version of the bench's 1 s proof,
// which ctest runs as map_accuracy_1s): measured over 2 ms, order 3, per-particle rates
// 3e-9 rad/s apart, final k_s 1e-8 relative, <s_x> 1e-12 rad.
TEST(RingMap, ARunWithThePidMatchesElementTracking) {
  const Scenario sc = load_scenario("", {"beam.particles=16", "tracking.map.order=3"});
  const MapAccuracy a = compare_map_to_elements(sc, 0.002, 2);
  EXPECT_EQ(a.particles, 16u);
  EXPECT_EQ(a.lost_element, 0u);
  EXPECT_EQ(a.lost_map, 0u);
  EXPECT_GT(a.mean_sx_max, 1e-6);  // the loop had something to act on
  EXPECT_LT(a.spin_rate_max_error, 1e-7);
  EXPECT_LT(a.final_ks_relative_error, 1e-6);
  EXPECT_LT(a.mean_sx_max_error, 1e-10);
  EXPECT_LT(a.action_x_max_relative_error, 1e-6);
  EXPECT_GT(a.map_build_seconds, 0.0);
  std::printf("rates %.2e rad/s, k_s %.2e, <s_x> %.2e, J_x %.2e\n", a.spin_rate_max_error, a.final_ks_relative_error,
              a.mean_sx_max_error, a.action_x_max_relative_error);
}
}  // namespace
}  // namespace sextant
