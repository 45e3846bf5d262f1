#include "sextant/maps/ring_map.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "sextant/core/error.hpp"
#include "sextant/maps/generating_function.hpp"
#include "sextant/maps/tpsa.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {
namespace {
/// Unit quaternion (q0, q1, q2, q3) of the rotation matrix R (columns: the images of
/// the frame's axes), as series: Shepperd's choice of the largest of 1 + tr R and
/// 1 + 2 R_ii - tr R at the design point keeps the square root away from zero
/// (S. W. Shepperd, J. Guidance and Control 1 (1978) 223).
void quaternion_of(const Tps (&R)[3][3], Tps (&q)[4]) {
  const Tps tr = R[0][0] + R[1][1] + R[2][2];
  const double cand[4] = {tr.constant(), R[0][0].constant(), R[1][1].constant(), R[2][2].constant()};
  const int best = static_cast<int>(std::max_element(cand, cand + 4) - cand);
  if (best == 0) {
    q[0] = 0.5 * sqrt(1.0 + tr);
    const Tps f = 0.25 / q[0];
    q[1] = (R[2][1] - R[1][2]) * f;
    q[2] = (R[0][2] - R[2][0]) * f;
    q[3] = (R[1][0] - R[0][1]) * f;
    return;
  }
  const int i = best - 1, j = (i + 1) % 3, k = (i + 2) % 3;
  Tps qi = 0.5 * sqrt(1.0 + R[i][i] - R[j][j] - R[k][k]);
  const Tps f = 0.25 / qi;
  q[0] = (R[k][j] - R[j][k]) * f;
  q[1 + j] = (R[j][i] + R[i][j]) * f;
  q[1 + k] = (R[k][i] + R[i][k]) * f;
  q[1 + i] = qi;
}

#ifdef __FMA__
SEXTANT_INLINE double vfma(double a, double b, double c) { return std::fma(a, b, c); }
SEXTANT_INLINE Lanes vfma(const Lanes& a, const Lanes& b, const Lanes& c) { return stdx::fma(a, b, c); }
#else
// Without FMA instructions (the x86-64 and x86-64-v2 levels) std::fma is glibc's software
// routine, and map mode ran 7 times slower than at x86-64-v3 (real-time factor 0.039
// against 0.29, the default study in map mode): a multiply and an add, rounded twice,
// the same in a lane as alone. The levels' map-mode results then differ by that rounding.
SEXTANT_INLINE double vfma(double a, double b, double c) { return a * b + c; }
SEXTANT_INLINE Lanes vfma(const Lanes& a, const Lanes& b, const Lanes& c) { return a * b + c; }
#endif

template <class V>
SEXTANT_INLINE void apply_impl(const double* coef, int n, ParticleStateT<V>& p, bool spin) {
  const auto& t = tpsa::tables();
  V m[tpsa::kMaxSize];
  const V z[tpsa::kVars] = {p.x, p.px, p.y, p.py, p.ptau};
  static_assert(kMapOutputs == 9);
  // Nine named accumulators (an array indexed in a loop was kept in memory: a store and
  // reload per term).
  V a0 = coef[0], a1 = coef[1], a2 = coef[2], a3 = coef[3], a4 = coef[4], a5 = coef[5], a6 = coef[6], a7 = coef[7],
    a8 = coef[8];
  m[0] = 1.0;
  for (int i = 1; i < n; ++i) {
    const V mi = m[t.parent[i]] * z[t.last_var[i]];
    m[i] = mi;
    const double* c = coef + i * kMapOutputs;
    a0 = vfma(V(c[0]), mi, a0);
    a1 = vfma(V(c[1]), mi, a1);
    a2 = vfma(V(c[2]), mi, a2);
    a3 = vfma(V(c[3]), mi, a3);
    a4 = vfma(V(c[4]), mi, a4);
    a5 = vfma(V(c[5]), mi, a5);
    a6 = vfma(V(c[6]), mi, a6);
    a7 = vfma(V(c[7]), mi, a7);
    a8 = vfma(V(c[8]), mi, a8);
  }
  const V acc[kMapOutputs] = {a0, a1, a2, a3, a4, a5, a6, a7, a8};
  p.x = acc[0];
  p.px = acc[1];
  p.y = acc[2];
  p.py = acc[3];
  p.tau += acc[4];
  if (!spin) return;
  // s' = s + 2 q0 (v x s) + 2 v x (v x s) for the unit quaternion (q0, v).
  const V inv = 1.0 / vsqrt(acc[5] * acc[5] + acc[6] * acc[6] + acc[7] * acc[7] + acc[8] * acc[8]);
  const V q0 = acc[5] * inv;
  const Vec3T<V> v{acc[6] * inv, acc[7] * inv, acc[8] * inv};
  const Vec3T<V> s{p.sx, p.sy, p.ss};
  const Vec3T<V> a = cross(v, s);
  const Vec3T<V> b = cross(v, a);
  p.sx = s[0] + 2.0 * (q0 * a[0] + b[0]);
  p.sy = s[1] + 2.0 * (q0 * a[1] + b[1]);
  p.ss = s[2] + 2.0 * (q0 * a[2] + b[2]);
}

/// The generating function's gradient rows (maps/generating_function.hpp) at
/// w = (x, Px, y, Py, ptau): the entrance momenta (rows 0 and 2) only, or all five.
template <bool MomentaOnly, class V>
SEXTANT_INLINE void mixed_rows(const double* g, int n, const V (&w)[tpsa::kVars], V (&out)[kMixedOutputs]) {
  const auto& t = tpsa::tables();
  V m[tpsa::kMaxSize];
  static_assert(kMixedOutputs == 5);
  V a0 = g[0], a1 = g[1], a2 = g[2], a3 = g[3], a4 = g[4];
  m[0] = 1.0;
  for (int i = 1; i < n; ++i) {
    const V mi = m[t.parent[i]] * w[t.last_var[i]];
    m[i] = mi;
    const double* c = g + i * kMixedOutputs;
    a0 = vfma(V(c[0]), mi, a0);
    a2 = vfma(V(c[2]), mi, a2);
    if constexpr (!MomentaOnly) {
      a1 = vfma(V(c[1]), mi, a1);
      a3 = vfma(V(c[3]), mi, a3);
      a4 = vfma(V(c[4]), mi, a4);
    }
  }
  out[0] = a0;
  out[1] = a1;
  out[2] = a2;
  out[3] = a3;
  out[4] = a4;
}

template <class V>
SEXTANT_INLINE int apply_symplectic_impl(const double* coef, const double* g, const double (&ci)[4],
                                         const SymplecticLinear& L, int n, ParticleStateT<V>& p, bool spin,
                                         mask_t<V> open) {
  const V x = p.x, px = p.px, y = p.y, py = p.py, tau = p.tau, pt = p.ptau;
  // The Taylor map: the spin, and the first guess of N's exit momenta, L^-1 of its exit
  // (right to the truncation, so that the chord passes start within the Taylor map's error).
  apply_impl(coef, n, p, spin);
  const V e4[4] = {p.x - L.d[0] * pt, p.px - L.d[1] * pt, p.y - L.d[2] * pt, p.py - L.d[3] * pt};
  V Px = L.Ainv[1][0] * e4[0] + L.Ainv[1][1] * e4[1] + L.Ainv[1][2] * e4[2] + L.Ainv[1][3] * e4[3];
  V Py = L.Ainv[3][0] * e4[0] + L.Ainv[3][1] * e4[1] + L.Ainv[3][2] * e4[2] + L.Ainv[3][3] * e4[3];
  V r[kMixedOutputs];
  // Chord passes on px = dF2/dx (x, Px, y, Py, ptau), py = dF2/dy with the fixed inverse
  // of their linear part's d(px, py)/d(Px, Py). A lane stops when its step falls below
  // kChordTolerance of the momenta, or stops shrinking below kChordRoundOff of them (the
  // residual is then the round-off of the rows' sum, whose terms may be larger than
  // the momenta). The floor, 1e-18 rad, keeps a particle at rest on the design orbit
  // from asking for steps below what the map's constant terms round to.
  const V scale = vabs(px) + vabs(py) + vabs(Px) + vabs(Py) + 1e-18;
  V last = INFINITY;
  for (int it = 0; it < kChordPasses && any(open); ++it) {
    const V w[tpsa::kVars] = {x, Px, y, Py, pt};
    mixed_rows<true>(g, n, w, r);
    const V e0 = r[0] - px, e2 = r[2] - py;
    const V d0 = ci[0] * e0 + ci[1] * e2, d1 = ci[2] * e0 + ci[3] * e2;
    const V step = vabs(d0) + vabs(d1);
    const mask_t<V> done = step <= kChordTolerance * scale || (step >= last && step <= kChordRoundOff * scale);
    open = open && !done;
    assign_where(open, Px, Px - d0);
    assign_where(open, Py, Py - d1);
    last = step;
  }
  const V w[tpsa::kVars] = {x, Px, y, Py, pt};
  mixed_rows<false>(g, n, w, r);
  // N's exit, then L.
  const V z[4] = {r[1], Px, r[3], Py};
  V o[4];
  for (int i = 0; i < 4; ++i)
    o[i] = L.A[i][0] * z[0] + L.A[i][1] * z[1] + L.A[i][2] * z[2] + L.A[i][3] * z[3] + L.d[i] * pt;
  p.x = o[0];
  p.px = o[1];
  p.y = o[2];
  p.py = o[3];
  p.tau = tau + r[4] + (L.a[0] * z[0] + L.a[1] * z[1] + L.a[2] * z[2] + L.a[3] * z[3] + L.b * pt);
  return count(open && vfinite(Px + Py));
}

/// Chebyshev nodes of the first kind on [-1, 1] and their barycentric weights
/// (Berrut & Trefethen, SIAM Review 46 (2004) 501, eq. 5.3).
double chebyshev_node(int j, int m) { return std::cos(3.14159265358979323846 * (2.0 * j + 1.0) / (2.0 * m)); }
double chebyshev_weight(int j, int m) {
  const double w = std::sin(3.14159265358979323846 * (2.0 * j + 1.0) / (2.0 * m));
  return j % 2 == 0 ? w : -w;
}
/// Lagrange basis values at x in [-1, 1] of the m Chebyshev nodes.
std::vector<double> lagrange_at(double x, int m) {
  std::vector<double> l(static_cast<std::size_t>(m), 0.0);
  if (m == 1) {
    l[0] = 1.0;
    return l;
  }
  double sum = 0.0;
  for (int j = 0; j < m; ++j) {
    const double d = x - chebyshev_node(j, m);
    if (d == 0.0) {
      std::fill(l.begin(), l.end(), 0.0);
      l[static_cast<std::size_t>(j)] = 1.0;
      return l;
    }
    l[static_cast<std::size_t>(j)] = chebyshev_weight(j, m) / d;
    sum += l[static_cast<std::size_t>(j)];
  }
  for (double& v : l) v /= sum;
  return l;
}
}  // namespace

void apply_segment_map(const double* coef, int monomials, ParticleStateT<Lanes>& p, bool spin) {
  apply_impl(coef, monomials, p, spin);
}
void apply_segment_map(const double* coef, int monomials, ParticleState& p, bool spin) {
  apply_impl(coef, monomials, p, spin);
}
int apply_symplectic_map(const double* coef, const double* mixed, const double (&chord)[4], const SymplecticLinear& L,
                         int monomials, ParticleStateT<Lanes>& p, bool spin, const LaneMask& live) {
  return apply_symplectic_impl(coef, mixed, chord, L, monomials, p, spin, live);
}
int apply_symplectic_map(const double* coef, const double* mixed, const double (&chord)[4], const SymplecticLinear& L,
                         int monomials, ParticleState& p, bool spin) {
  return apply_symplectic_impl(coef, mixed, chord, L, monomials, p, spin, true);
}

namespace {
/// Runs f on a thread of its own with a large stack, and rethrows what it threw. A
/// series is 2 KiB and a stage iteration holds a few hundred of them and their
/// temporaries (more under a sanitizer, which gives each temporary its own slot): the
/// map build must not depend on the calling thread's stack (an OpenMP worker's, 8 MiB
/// or less).
template <class F>
void on_large_stack(F&& f) {
  struct Job {
    F* f;
    std::exception_ptr error;
  } job{&f, nullptr};
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, std::size_t{256} << 20);
  pthread_t thread;
  const int rc = pthread_create(
      &thread, &attr,
      [](void* p) -> void* {
        auto* j = static_cast<Job*>(p);
        try {
          (*j->f)();
        } catch (...) {
          j->error = std::current_exception();
        }
        return nullptr;
      },
      &job);
  pthread_attr_destroy(&attr);
  if (rc != 0) throw std::runtime_error("map mode: no thread for the map build (pthread_create failed)");
  pthread_join(thread, nullptr);
  if (job.error) std::rethrow_exception(job.error);
}
}  // namespace

SegmentMap build_segment_map(const Ring& ring, std::size_t first, std::size_t last, int order,
                             NumericsCounters& numerics) {
  SegmentMap m;
  on_large_stack([&] { m = build_segment_map_here(ring, first, last, order, numerics); });
  return m;
}

SegmentMap build_segment_map_here(const Ring& ring, std::size_t first, std::size_t last, int order,
                                  NumericsCounters& numerics) {
  const tpsa::OrderScope scope(order);
  const auto& els = ring.prepared(first, last);
  const NumericsCounters before = numerics_counters;
  const TrackContext ctx{ring.kinematics(), true, 0};
  Tps R[3][3];
  ParticleStateT<Tps> orbit;
  for (int b = 0; b < 3; ++b) {
    ParticleStateT<Tps> p;
    p.x = Tps::variable(0);
    p.px = Tps::variable(1);
    p.y = Tps::variable(2);
    p.py = Tps::variable(3);
    p.ptau = Tps::variable(4);
    p.tau = 0.0;
    p.sx = b == 0 ? 1.0 : 0.0;
    p.sy = b == 1 ? 1.0 : 0.0;
    p.ss = b == 2 ? 1.0 : 0.0;
    for (std::size_t i = first; i < last; ++i) {
      const std::string& name = element_name(ring.elements[i]);
      if (std::holds_alternative<Prepared<RFCavity>>(els[i]))
        throw InputError("map mode: element " + name + " (an RF cavity) inside a static map segment");
      bool ok = false;
      try {
        ok = std::visit([&](const auto& e) { return push(e, ctx, p, true); }, els[i]);
      } catch (const std::exception& ex) {
        throw InputError("map mode: element " + name + ": " + ex.what());
      }
      if (!ok || !vfinite(p.x) || !vfinite(p.px) || !vfinite(p.y) || !vfinite(p.py) || !vfinite(p.tau))
        throw InputError("map mode: the design orbit is lost in element " + name +
                         " (no forward momentum or a non-finite map): no map about it");
    }
    R[0][b] = p.sx;
    R[1][b] = p.sy;
    R[2][b] = p.ss;
    if (b == 0) orbit = p;
  }
  Tps q[4];
  quaternion_of(R, q);
  SegmentMap m;
  m.first = first;
  m.last = last;
  m.order = order;
  m.monomials = tpsa::tables().size[order];
  m.coef.assign(static_cast<std::size_t>(m.monomials) * kMapOutputs, 0.0);
  const Tps* out[kMapOutputs] = {&orbit.x, &orbit.px, &orbit.y, &orbit.py, &orbit.tau, &q[0], &q[1], &q[2], &q[3]};
  for (int i = 0; i < m.monomials; ++i)
    for (int k = 0; k < kMapOutputs; ++k)
      m.coef[static_cast<std::size_t>(i) * kMapOutputs + static_cast<std::size_t>(k)] = out[k]->coefficient(i);
  numerics += numerics_counters - before;
  return m;
}

std::vector<MapRun> map_runs(const Ring& ring, std::size_t first, std::size_t last) {
  std::vector<MapRun> runs;
  std::size_t run = first;
  for (std::size_t i = first; i < last; ++i) {
    if (!std::holds_alternative<RFCavity>(ring.elements[i])) continue;
    if (i > run) runs.push_back({run, i, true});
    runs.push_back({i, i + 1, false});
    run = i + 1;
  }
  if (last > run) runs.push_back({run, last, true});
  return runs;
}

void RingMap::plan(const Ring& ring, const std::vector<std::size_t>& cuts) {
  if (st_.order < 1 || st_.order > tpsa::kMaxOrder)
    throw InputError("tracking.map.order " + std::to_string(st_.order) + " outside 1.." +
                     std::to_string(tpsa::kMaxOrder));
  if (st_.knob_nodes < 1 || st_.knob_nodes > 16) throw InputError("tracking.map.knob_nodes must be in 1..16");
  if (st_.knob_width.size() != st_.knobs.size()) st_.knob_width.resize(st_.knobs.size(), 0.0);
  if (st_.knob_centre.size() != st_.knobs.size()) st_.knob_centre.resize(st_.knobs.size(), std::nan(""));
  for (std::size_t k = 0; k < st_.knobs.size(); ++k) {
    if (!ring.has_knob(st_.knobs[k])) throw InputError("map mode: no knob " + st_.knobs[k] + " on this ring");
    if (!(st_.knob_width[k] > 0.0) || !std::isfinite(st_.knob_width[k]))
      throw InputError("map mode: knob " + st_.knobs[k] + " needs a positive box half-width");
  }
  pieces_.clear();
  std::size_t a = 0;
  int segments = 0;
  stats_.elements_tracked = 0;
  for (std::size_t b : cuts) {
    for (const MapRun& r : map_runs(ring, a, b)) {
      pieces_.push_back({r.first, r.last, r.map ? segments++ : -1});
      if (!r.map) ++stats_.elements_tracked;  // one cavity
    }
    a = b;
  }
  stats_.segments = segments;
  // Which entries of Ring::parameters() the map knobs write (they may change between builds).
  masked_.clear();
  // Two map knobs over one parameter: the ring then holds whichever was set last, which
  // no interpolation over both can know. Refused, naming them.
  std::vector<std::size_t> owner;  // masked_[i] is written by knob owner[i]
  auto mask = [&](std::size_t entry, std::size_t knob, const std::string& what) {
    for (std::size_t i = 0; i < masked_.size(); ++i)
      if (masked_[i] == entry && owner[i] != knob)
        throw InputError("map mode: knobs " + st_.knobs[owner[i]] + " and " + st_.knobs[knob] + " both set " + what +
                         ": the maps cannot take both as parameters (move one of them, or use tracking.mode: element)");
    masked_.push_back(entry);
    owner.push_back(knob);
  };
  for (std::size_t k = 0; k < st_.knobs.size(); ++k)
    for (const KnobBinding& bnd : ring.knob_info(st_.knobs[k]).bindings) {
      if (bnd.element == kRingParameter) {
        mask(Ring::ring_parameter_index(bnd.param), k, "the ring's " + bnd.param);
        continue;
      }
      if (const std::size_t at = ring.parameter_index(bnd.element, bnd.param); at != std::string::npos)
        mask(at, k, bnd.param + " of element " + element_name(ring.elements[bnd.element]));
    }
  centre_.assign(st_.knobs.size(), std::nan(""));
  for (std::size_t k = 0; k < st_.knobs.size(); ++k)
    centre_[k] = std::isnan(st_.knob_centre[k]) ? ring.knob(st_.knobs[k]) : st_.knob_centre[k];
  build(ring);
}

void RingMap::set_centres(const std::vector<double>& c) {
  if (c.size() != centre_.size()) throw InputError("map mode: a checkpoint's knob boxes do not match the run's");
  centre_ = c;
}

std::vector<double> RingMap::fingerprint(const Ring& ring) const {
  std::vector<double> f = ring.parameters();
  for (std::size_t i : masked_) f[i] = 0.0;
  return f;
}

void RingMap::build(const Ring& ring) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t K = st_.knobs.size();
  const int m = st_.knob_nodes;
  std::size_t nodes = 1;
  for (std::size_t k = 0; k < K; ++k) nodes *= static_cast<std::size_t>(m);
  node_maps_.assign(nodes, {});
  linear_.clear();
  for (std::size_t node = 0; node < nodes; ++node) {
    Ring r = ring;
    std::size_t rest = node;
    for (std::size_t k = 0; k < K; ++k) {
      const int j = static_cast<int>(rest % static_cast<std::size_t>(m));
      rest /= static_cast<std::size_t>(m);
      const double v = centre_[k] + st_.knob_width[k] * (m == 1 ? 0.0 : chebyshev_node(j, m));
      r.set_knob(st_.knobs[k], v);
    }
    for (const Piece& p : pieces_)
      if (p.segment >= 0) {
        SegmentMap seg = build_segment_map(r, p.first, p.last, st_.order, stats_.numerics);
        if (st_.symplectic) {
          if (node == 0) linear_.push_back(symplectic_linear_part(seg));
          seg.mixed = generating_function(seg, linear_[node_maps_[node].size()]).coef;
        }
        node_maps_[node].push_back(std::move(seg));
      }
  }
  fingerprint_ = fingerprint(ring);
  other_prepares_seen_ = other_prepares(ring);
  blended_at_.assign(K, std::nan(""));
  blended_.assign(static_cast<std::size_t>(stats_.segments), {});
  blended_mixed_.assign(static_cast<std::size_t>(stats_.segments), {});
  chord_.assign(static_cast<std::size_t>(stats_.segments), {});
  blend_valid_ = false;
  build_guards(ring);
  ++stats_.builds;
  stats_.build_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  update(ring);
}

void RingMap::build_guards(const Ring& ring) {
  guards_.clear();
  if (!st_.linear_optics) return;  // the entrance rule (near_aperture)
  std::vector<LinearOpticsPoint> o;
  try {
    o = st_.linear_optics(ring);
  } catch (const InputError&) {
    return;  // no linear optics: the entrance rule
  }
  if (o.size() != ring.elements.size() + 1) throw std::logic_error("map mode: linear optics of another ring");
  guards_.assign(static_cast<std::size_t>(stats_.segments), {});
  for (const Piece& pc : pieces_) {
    if (pc.segment < 0) continue;
    ApertureGuard& g = guards_[static_cast<std::size_t>(pc.segment)];
    // o[i] is at the entrance of element i (the exit of element i - 1).
    const LinearOpticsPoint& a = o[pc.first];
    g = {a.beta_x, a.alpha_x, a.beta_y, a.alpha_y, a.dx, a.dpx, a.x_co, a.px_co, a.y_co, a.py_co};
    for (std::size_t i = pc.first; i <= pc.last; ++i) {
      const LinearOpticsPoint& t = o[i];
      g.beta_x_max = std::max(g.beta_x_max, t.beta_x);
      g.beta_y_max = std::max(g.beta_y_max, t.beta_y);
      g.d_max = std::max(g.d_max, std::abs(t.dx));
      g.x_co_max = std::max(g.x_co_max, std::abs(t.x_co));
      g.y_co_max = std::max(g.y_co_max, std::abs(t.y_co));
    }
  }
}

LaneMask RingMap::near_aperture(const ParticleStateT<Lanes>& p, int segment, double aperture, double inv_beta0) const {
  const double limit = kGuard * aperture;
  if (guards_.empty()) return vabs(p.x) > limit || vabs(p.y) > limit;
  const ApertureGuard& g = guards_[static_cast<std::size_t>(segment)];
  // delta from ptau: (1 + delta)^2 = 1 + 2 ptau / beta0 + ptau^2.
  const Lanes delta = vsqrt(1.0 + 2.0 * inv_beta0 * p.ptau + p.ptau * p.ptau) - 1.0;
  const Lanes xb = p.x - g.x_co - g.d * delta, pxb = p.px - g.px_co - g.dp * delta;
  const Lanes yb = p.y - g.y_co, pyb = p.py - g.py_co;
  // 2 J = gamma u^2 + 2 alpha u pu + beta pu^2.
  const Lanes jx2 =
      ((1.0 + g.alpha_x * g.alpha_x) / g.beta_x) * xb * xb + (2.0 * g.alpha_x) * xb * pxb + g.beta_x * pxb * pxb;
  const Lanes jy2 =
      ((1.0 + g.alpha_y * g.alpha_y) / g.beta_y) * yb * yb + (2.0 * g.alpha_y) * yb * pyb + g.beta_y * pyb * pyb;
  // sqrt(2 J beta_max) + rest <= limit, squared (no square roots): room = limit - rest.
  const Lanes room_x = (limit - g.x_co_max) - g.d_max * vabs(delta);
  const double room_y = limit - g.y_co_max;
  // Not finite (a lane the map would lose anyway) counts as near: element tracking says where.
  if (!(room_y >= 0.0)) return LaneMask(true);
  return !(room_x >= 0.0 && jx2 * g.beta_x_max <= room_x * room_x && jy2 * g.beta_y_max <= room_y * room_y);
}

uint64_t RingMap::other_prepares(const Ring& ring) const {
  uint64_t n = ring.element_prepares();
  for (const std::string& k : st_.knobs) n -= ring.knob_prepares(k);
  return n;
}

void RingMap::update(const Ring& ring) {
  const std::size_t K = st_.knobs.size();
  // The map knobs' own prepares (a loop's update, ripple every turn) cannot change the
  // fingerprint (it masks what they write): compare it only after other prepares.
  if (const uint64_t other = other_prepares(ring); other != other_prepares_seen_) {
    other_prepares_seen_ = other;
    const std::vector<double> now = fingerprint(ring);
    // Bitwise: an unset parameter is NaN (an RF phase from the slip factor), equal to itself here.
    if (now.size() != fingerprint_.size() ||
        std::memcmp(now.data(), fingerprint_.data(), now.size() * sizeof(double)) != 0) {
      ++stats_.rebuilds_ring;
      for (std::size_t k = 0; k < K; ++k) centre_[k] = ring.knob(st_.knobs[k]);
      return build(ring);
    }
  }
  std::vector<double>& v = knobs_now_;
  v.resize(K);
  bool outside = false;
  for (std::size_t k = 0; k < K; ++k) {
    v[k] = ring.knob(st_.knobs[k]);
    if (std::abs(v[k] - centre_[k]) > st_.knob_width[k] * (1.0 + 1e-12)) outside = true;
  }
  if (outside) {
    ++stats_.rebuilds_knob;
    centre_ = v;
    return build(ring);
  }
  if (blend_valid_ && v == blended_at_) return;
  blended_at_ = v;
  blend_valid_ = true;
  // Tensor-product Lagrange weights of the nodes at v.
  const int m = st_.knob_nodes;
  std::vector<std::vector<double>> l(K);
  for (std::size_t k = 0; k < K; ++k) l[k] = lagrange_at((v[k] - centre_[k]) / st_.knob_width[k], m);
  // The same weights for the generating functions' rows: a combination of gradients is
  // the gradient of the combination, so the blended map is again exactly symplectic.
  for (int s = 0; s < stats_.segments; ++s) {
    const auto seg = static_cast<std::size_t>(s);
    std::vector<double>& out = blended_[seg];
    std::vector<double>& mixed = blended_mixed_[seg];
    out.assign(node_maps_[0][seg].coef.size(), 0.0);
    mixed.assign(node_maps_[0][seg].mixed.size(), 0.0);
    for (std::size_t node = 0; node < node_maps_.size(); ++node) {
      double w = 1.0;
      std::size_t rest = node;
      for (std::size_t k = 0; k < K; ++k) {
        w *= l[k][rest % static_cast<std::size_t>(m)];
        rest /= static_cast<std::size_t>(m);
      }
      if (w == 0.0) continue;
      const std::vector<double>& c = node_maps_[node][seg].coef;
      for (std::size_t i = 0; i < c.size(); ++i) out[i] += w * c[i];
      const std::vector<double>& g = node_maps_[node][seg].mixed;
      for (std::size_t i = 0; i < g.size(); ++i) mixed[i] += w * g[i];
    }
    if (!mixed.empty()) {
      chord_inverse(mixed.data(), chord_[seg].inv);
    }
  }
}

void RingMap::start(const Ring& ring, const Particles& beam, std::size_t first, std::size_t last,
                    const TrackOptions& run_opt) {
  // The shadows compare the maps with the elements over the same turns: without the RF
  // noise (the same in both, and a resumed run's noise is past those turns).
  TrackOptions opt = run_opt;
  opt.rf_noise = nullptr;
  // The shadows: for each of x, px, y, py, ptau the particles of largest and smallest
  // value (the beam's extremes, at most 10 distinct), not lost.
  std::vector<std::size_t> pick;
  double ParticleState::*coord[] = {&ParticleState::x, &ParticleState::px, &ParticleState::y, &ParticleState::py,
                                     &ParticleState::ptau};
  for (auto c : coord) {
    std::size_t lo = last, hi = last;
    for (std::size_t i = first; i < last; ++i) {
      if (beam.lost[i]) continue;
      const double v = beam.get(i).*c;
      if (lo == last || v < beam.get(lo).*c) lo = i;
      if (hi == last || v > beam.get(hi).*c) hi = i;
    }
    for (std::size_t i : {lo, hi})
      if (i != last && std::find(pick.begin(), pick.end(), i) == pick.end()) pick.push_back(i);
  }
  std::vector<ParticleState> shadows;
  for (std::size_t i : pick) shadows.push_back(beam.get(i));
  shadows.insert(shadows.end(), st_.extra_shadows.begin(), st_.extra_shadows.end());
  MapDomain& d = stats_.domain;
  d = MapDomain{};
  d.shadows = shadows.size();
  d.turns = kShadowTurns;
  double box[3] = {0.0, 0.0, 0.0};  // the largest |x|, |y|, |ptau| the shadows reach at a map's entrance
  const double T = static_cast<double>(kShadowTurns) * ring.revolution_period();
  for (std::size_t g = 0; g < shadows.size(); g += kLanes) {
    ParticleStateT<Lanes> pe, pm;
    LaneMask alive_e(false), alive_m(false);
    int32_t where[kLanes];
    std::size_t n = std::min<std::size_t>(kLanes, shadows.size() - g);
    for (std::size_t l = 0; l < n; ++l) {
      set_lane(pe, static_cast<int>(l), shadows[g + l]);
      alive_e[static_cast<int>(l)] = true;
    }
    pm = pe;
    alive_m = alive_e;
    const ParticleStateT<Lanes> p0 = pe;
    for (int64_t turn = 0; turn < kShadowTurns; ++turn) {
      for (const Piece& pc : pieces_) {
        if (pc.segment >= 0)
          for (std::size_t l = 0; l < n; ++l) {
            const int k = static_cast<int>(l);
            box[0] = std::max(box[0], std::abs(pm.x[k]));
            box[1] = std::max(box[1], std::abs(pm.y[k]));
            box[2] = std::max(box[2], std::abs(pm.ptau[k]));
          }
        track_lanes(ring, pe, alive_e, pc.first, pc.last, turn, opt, where);
        track(ring, pm, alive_m, pc.first, pc.last, turn, opt, where);
      }
    }
    for (std::size_t l = 0; l < n; ++l) {
      const int k = static_cast<int>(l);
      if (!alive_e[k] || !alive_m[k]) {
        // Lost in one mode and not the other within the shadow turns: no agreement.
        if (alive_e[k] != alive_m[k]) d.spin_rate_error = d.orbit_error = INFINITY;
        continue;
      }
      const ParticleState e = lane(pe, k), m = lane(pm, k), s = lane(p0, k);
      // In-plane angle and s_y: their differences over the shadow turns, as rates.
      const double de = std::atan2(e.sx, e.ss) - std::atan2(m.sx, m.ss);
      d.spin_rate_error = std::max(d.spin_rate_error, std::abs(std::remainder(de, 2 * M_PI)) / T);
      d.vertical_rate_error = std::max(d.vertical_rate_error, std::abs(e.sy - m.sy) / T);
      const double scale = std::max({std::abs(s.x), std::abs(s.y), std::abs(e.x), std::abs(e.y), 1e-6});
      d.orbit_error = std::max(d.orbit_error, std::max(std::abs(e.x - m.x), std::abs(e.y - m.y)) / scale);
    }
  }
  if (!std::isfinite(d.spin_rate_error + d.vertical_rate_error + d.orbit_error) || std::isnan(d.orbit_error))
    d.spin_rate_error = d.orbit_error = INFINITY;
  d.passed = d.spin_rate_error <= st_.tolerance && d.vertical_rate_error <= st_.tolerance &&
             d.orbit_error <= MapDomain::kOrbitTolerance;
  // The box the shadows covered, with a tenth to spare: a particle that starts a map
  // outside it is outside what was checked.
  constexpr double kBoxFloor = 1e-4, kBoxFloorPtau = 1e-5;
  // (At least 0.1 mm and 1e-5: a beam that starts flat, y = 0, may move off the plane
  // by far less than that without leaving what a map of any order here reproduces.)
  d.amplitude_x = std::max(1.1 * box[0], kBoxFloor);
  d.amplitude_y = std::max(1.1 * box[1], kBoxFloor);
  d.ptau = std::max(1.1 * box[2], kBoxFloorPtau);
  if (!d.passed && st_.stop_outside) throw InputError(refusal());
  if (!d.passed) outside_.fetch_add(1, std::memory_order_relaxed);
  checked_ = true;
}

std::string RingMap::refusal() const {
  const MapDomain& d = stats_.domain;
  std::ostringstream w;
  w.precision(3);
  w << "map mode: the maps against element tracking on " << d.shadows
    << " shadow particle(s) (the beam's extremes) over " << d.turns << " turns: in-plane spin rate "
    << d.spin_rate_error << " rad/s, vertical " << d.vertical_rate_error
    << " rad/s (tracking.map.tolerance = " << st_.tolerance << "), orbit " << d.orbit_error << " relative (limit "
    << MapDomain::kOrbitTolerance
    << "): the beam is outside what the maps reproduce. Use tracking.mode = element, "
       "a higher tracking.map.order, a smaller beam, or tracking.map.outside = warn to run on with a count";
  return w.str();
}

std::string RingMap::refuse() const {
  const int64_t n = outside_.load(std::memory_order_relaxed);
  if (!st_.stop_outside || n == 0) return "";
  const MapDomain& d = stats_.domain;
  std::ostringstream w;
  w.precision(3);
  w << "map mode: " << n << " particle pass(es) through a map started outside the box the shadow check covered "
    << "(|x| <= " << d.amplitude_x << " m, |y| <= " << d.amplitude_y << " m, |ptau| <= " << d.ptau
    << ")" << (st_.symplectic ? " or found no solution of the map's generating function" : "")
    << ": results there would be extrapolated. Use tracking.mode = element, or tracking.map.outside = warn to count "
       "such passes instead";
  return w.str();
}

std::string RingMap::stale_tracked(const Ring& ring) const {
  for (const Piece& pc : pieces_)
    if (pc.segment < 0)
      if (std::string why = ring.stale(pc.first, pc.last); !why.empty()) return why;
  return "";
}

void RingMap::track(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
                    int64_t turn, const TrackOptions& opt, int32_t* lost_element) const {
  const double ap = ring.aperture;
  const int n = tpsa::tables().size[st_.order];
  for (const Piece& pc : pieces_) {
    if (pc.last <= first) continue;
    if (pc.first >= last) break;
    if (pc.first < first || pc.last > last) throw InputError("map mode: a tracking range that splits a map segment");
    if (pc.segment < 0) {
      track_lanes(ring, p, alive, pc.first, pc.last, turn, opt, lost_element);
    } else {
      // The box the shadow check covered (RingMap::start): a map started outside it is counted.
      if (checked_) {
        const MapDomain& d = stats_.domain;
        const LaneMask out =
            alive && !(vabs(p.x) <= d.amplitude_x && vabs(p.y) <= d.amplitude_y && vabs(p.ptau) <= d.ptau);
        if (any(out)) outside_.fetch_add(count(out), std::memory_order_relaxed);
      }
      // Lanes whose envelope inside the segment nears the aperture: element by element
      // (lost where element mode loses them); the rest through the map.
      const LaneMask near = alive && near_aperture(p, pc.segment, ap, ring.kinematics().inv_beta0);
      LaneMask mapped = alive && !near;
      if (any(near)) {
        near_aperture_.fetch_add(count(near), std::memory_order_relaxed);
        LaneMask kept = near;
        track_lanes(ring, p, kept, pc.first, pc.last, turn, opt, lost_element);
        alive = mapped || kept;
      }
      ParticleStateT<Lanes> q = p;
      const auto seg = static_cast<std::size_t>(pc.segment);
      if (st_.symplectic) {
        if (const int n_open = apply_symplectic_impl(blended_[seg].data(), blended_mixed_[seg].data(), chord_[seg].inv,
                                                     linear_[seg], n, q, opt.spin, mapped))
          outside_.fetch_add(n_open, std::memory_order_relaxed);
      } else {
        apply_impl(blended_[seg].data(), n, q, opt.spin);
      }
      assign_where(mapped, p, q);
      const LaneMask lost = mapped && !(orbit_kept(q, ap) && vfinite(q.sx));
      if (any(lost)) mark_lost(lost, static_cast<int32_t>(pc.last - 1), alive, lost_element);
    }
    if (!any(alive)) return;
  }
}
}  // namespace sextant
