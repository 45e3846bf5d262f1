#pragma once
// Map mode (docs/theory.md, "Map mode"): the static stretches of a ring, between the RF
// cavities and the points where observers look at the beam, replaced by their Taylor
// maps in (x, px, y, py, ptau) about the design orbit, built by pushing truncated power
// series (maps/tpsa.hpp) through the same element pushes that track. Each map gives
// x, px, y, py, tau - tau_in and the spin rotation as a unit quaternion (normalised at
// every use); ptau is unchanged through static fields (conserved exactly). The RF
// cavities are tracked element by element every turn, so the RF phase, its frequency
// offset and the bucket drift are exactly those of element mode.
//
// Knobs as map parameters: the maps are built at the Chebyshev nodes of a box around
// each knob's value and their coefficients interpolated (barycentric Lagrange) at the
// knobs' values of each turn, so a controller, a ramp, ripple or a redrawn stray field
// moves the map without a new build. A knob leaving its box, or any other change of the
// ring, makes a new build (counted in MapStats, reported in summary.json).
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/integrators/numerics.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/tracking/pusher.hpp"

namespace sextant {

/// The linear optics at the entrance of every element and at the ring's end (n + 1
/// points) that the aperture guard (RingMap::track) bounds a particle's excursion
/// with. optics/ is a floor below maps/: the caller passes them in (run_beam: from
/// compute_optics). The source throws InputError for a ring without linear optics.
struct LinearOpticsPoint {
  double beta_x, alpha_x, beta_y, alpha_y, dx, dpx;  // Twiss, dispersion (m, 1)
  double x_co, px_co, y_co, py_co;                   // the closed orbit at delta = 0
};
using LinearOpticsSource = std::function<std::vector<LinearOpticsPoint>(const Ring&)>;

struct MapSettings {
  int order = 3;       // truncation order (1..tpsa::kMaxOrder)
  // Each map through the generating function of its Taylor series (true: exactly
  // symplectic, maps/generating_function.hpp; tracking.map.form's default) or as the
  // Taylor series (false).
  bool symplectic = true;
  int knob_nodes = 5;  // Chebyshev nodes per knob
  // The map parameters: knob names, the half-width of each one's box (its unit), and
  // optionally its centre (NaN: the knob's value when the map is built).
  std::vector<std::string> knobs;
  std::vector<double> knob_width;
  std::vector<double> knob_centre;
  // The shadow check (RingMap::start, docs/theory.md "Map mode"): the largest spin-rate
  // error (rad/s) the maps may show on the beam's extremes; and whether a failed check or
  // a particle outside the box the shadows covered stops the run (true) or is counted
  // and warned about.
  double tolerance = 1e-7;
  bool stop_outside = true;
  // The linear optics for the aperture guard (none: the guard's entrance rule).
  LinearOpticsSource linear_optics;
  // More shadows, at s = 0, besides the beam's extremes: particles where a beam that
  // grows during the run (residual gas, intrabeam scattering) is expected to reach, so
  // that the check and the box cover what the beam will be, not only what it was.
  std::vector<ParticleState> extra_shadows;
};

/// The maps checked against element tracking on the beam itself (RingMap::start): the
/// shadows are the beam's extremes (the particles of largest and smallest x, px, y, py,
/// ptau) and MapSettings::extra_shadows, tracked kShadowTurns turns both ways from the
/// beam as the run starts; their
/// largest differences of the in-plane spin angle and of s_y over those turns, as rates,
/// and of the orbit, relative to the shadow's amplitude. The box they covered (|x|, |y|,
/// |ptau| at the maps' entrances, with a tenth to spare) is the domain the run then
/// checks every particle against.
struct MapDomain {
  std::size_t shadows = 0;
  int64_t turns = 0;
  double spin_rate_error = 0.0, vertical_rate_error = 0.0;  // rad/s
  double orbit_error = 0.0;                                 // relative
  bool passed = true;
  double amplitude_x = INFINITY, amplitude_y = INFINITY, ptau = INFINITY;  // the box
  static constexpr double kOrbitTolerance = 1e-6;
};

/// Number of outputs of a segment map: x, px, y, py, tau - tau_in, q0, q1, q2, q3.
inline constexpr int kMapOutputs = 9;

/// The Taylor map of ring elements [first, last) (no RF cavity among them), order
/// `order`: kMapOutputs rows of `monomials` coefficients (maps/tpsa.hpp's graded order).
struct SegmentMap {
  std::size_t first = 0, last = 0;
  int order = 0, monomials = 0;
  std::vector<double> coef;
  // With MapSettings::symplectic: the rows of its generating function
  // (GeneratingFunction::coef, kMixedOutputs per monomial); else empty.
  std::vector<double> mixed;
};

/// Builds the map of elements [first, last) of the prepared ring. The steppers' counters
/// of the build go to `numerics`. InputError if the design orbit is lost on the way or
/// an element has no series form (a cavity, a deflector with n other than 1 or 2).
SegmentMap build_segment_map(const Ring& ring, std::size_t first, std::size_t last, int order,
                             NumericsCounters& numerics);
/// The same on the calling thread (build_segment_map runs it on a thread with a 256 MiB
/// stack).
SegmentMap build_segment_map_here(const Ring& ring, std::size_t first, std::size_t last, int order,
                                  NumericsCounters& numerics);

/// How elements [first, last) fall into maps: the runs of elements between RF cavities
/// (map = true, a segment map each) and each cavity by itself (map = false, tracked
/// element by element: its field changes in time). Runs are in ring order; empty runs are
/// left out.
struct MapRun {
  std::size_t first = 0, last = 0;
  bool map = true;
};
std::vector<MapRun> map_runs(const Ring& ring, std::size_t first, std::size_t last);

/// Applies a map (coefficients `coef`, `monomials` per output) to particles in lanes:
/// orbit, tau, and with `spin` the spin rotated by the normalised quaternion.
void apply_segment_map(const double* coef, int monomials, ParticleStateT<Lanes>& p, bool spin);
void apply_segment_map(const double* coef, int monomials, ParticleState& p, bool spin);
/// The symplectic linear part L of a segment map (maps/generating_function.hpp): (x, px, y, py) -> A (x, px, y, py) +
/// d ptau, tau -> tau + a . (x, px, y, py) + b ptau; A symplectic to round-off (the
/// Taylor map's linear part, corrected by A <- A (1 + J (A^T J A - J) / 2)), a from A and
/// d by the symplectic condition (a = -A^T J d), b the map's.
struct SymplecticLinear {
  double A[4][4] = {}, d[4] = {}, a[4] = {}, b = 0.0;
  double Ainv[4][4] = {};   // -J A^T J
  double correction = 0.0;  // max |A^T J A - J| of the Taylor map's linear part before
};
/// The same map in its symplectic form M = L o N (maps/generating_function.hpp: N's
/// generating-function rows `mixed` with their chord inverse `chord`, then the linear
/// part L): the spin as the Taylor map turns it, the orbit from N's exit momenta solved
/// for at this pass. Returns the lanes of `live` whose solve did not converge in
/// kChordPasses passes (they keep the last pass's orbit).
int apply_symplectic_map(const double* coef, const double* mixed, const double (&chord)[4], const SymplecticLinear& L,
                         int monomials, ParticleStateT<Lanes>& p, bool spin, const LaneMask& live);
int apply_symplectic_map(const double* coef, const double* mixed, const double (&chord)[4], const SymplecticLinear& L,
                         int monomials, ParticleState& p, bool spin);
/// The solve for the exit momenta: at most this many chord passes, ending when a pass
/// would move them by less than kChordTolerance relative, or by no less than the pass
/// before while below kChordRoundOff (a lane by itself: the bits of a particle do not
/// depend on its neighbours).
inline constexpr int kChordPasses = 12;
inline constexpr double kChordTolerance = 1e-15, kChordRoundOff = 1e-12;

/// The counts of a run's maps that add up: over beams, and over a resume (the checkpoint
/// writes them as they lie here: eight-byte fields, no padding).
struct MapCounts {
  int64_t builds = 0;          // segment-map sets built (each: every node of the knob box)
  int64_t rebuilds_knob = 0;   // of them: a knob left its box
  int64_t rebuilds_ring = 0;   // of them: something else in the ring changed
  double build_seconds = 0.0;  // wall time of the builds
  NumericsCounters numerics;   // the steppers' counters during the builds
  // Particle passes through a map from outside the box (+1 for a failed check), and
  // through a generating function whose solve did not converge (tracking.map.form =
  // symplectic): both where the maps are not what was checked.
  int64_t outside_domain = 0;
  // Particle passes through a map segment tracked element by element instead: its linear
  // envelope inside the segment came near the aperture (RingMap::track).
  int64_t near_aperture = 0;
  MapCounts& operator+=(const MapCounts& o) {
    builds += o.builds;
    rebuilds_knob += o.rebuilds_knob;
    rebuilds_ring += o.rebuilds_ring;
    build_seconds += o.build_seconds;
    numerics += o.numerics;
    outside_domain += o.outside_domain;
    near_aperture += o.near_aperture;
    return *this;
  }
};
static_assert(sizeof(MapCounts) == 9 * 8, "MapCounts goes into checkpoints byte for byte");

struct MapStats : MapCounts {
  int segments = 0;          // maps per turn
  int elements_tracked = 0;  // elements tracked element by element per turn (cavities)
  MapDomain domain;          // of the last build
  MapCounts& counts() { return *this; }
  const MapCounts& counts() const { return *this; }
};

/// One ring in map mode: the turn loop's pusher (tracking/pusher.hpp) for a beam whose
/// static stretches go by their maps.
class RingMap final : public Pusher {
 public:
  explicit RingMap(const MapSettings& settings) : st_(settings) {}
  /// Cuts the turn into pieces at `cuts` (element indices where the turn loop stops the
  /// beam for observers, ascending, ending at the ring's size) and at every RF cavity,
  /// and builds the maps. Checks the settings' knobs exist.
  void plan(const Ring& ring, const std::vector<std::size_t>& cuts) override;
  /// Between turns: interpolates the coefficients at the ring's knob values now, and
  /// rebuilds when a knob left its box or anything else in the ring changed.
  void update(const Ring& ring) override;
  /// Tracks lanes through elements [first, last) (piece boundaries), like track_lanes:
  /// a lane whose orbit leaves the aperture or is not finite at the end of a piece is
  /// lost there (lost_element = the piece's last element). A map sees only its ends, so
  /// a lane whose linear envelope inside a segment (ApertureGuard) reaches kGuard of the
  /// aperture is tracked through that segment element by element instead, and lost
  /// where element mode loses it (counted: near_aperture).
  void track(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
             int64_t turn, const TrackOptions& opt, int32_t* lost_element) const override;
  MapStats stats() const {
    MapStats s = stats_;
    s.outside_domain = outside_.load(std::memory_order_relaxed);
    s.near_aperture = near_aperture_.load(std::memory_order_relaxed);
    return s;
  }
  /// The fraction of the aperture a lane's envelope inside a segment may reach before
  /// the segment is tracked element by element for it.
  static constexpr double kGuard = 0.7;
  /// Per map segment, the linear optics that bound a particle's excursion inside it:
  /// at the entrance (Twiss, dispersion, closed orbit) and the largest beta, |D| and
  /// closed-orbit excursion at the element ends inside it, from the settings'
  /// linear_optics at each build. The excursion of a particle of actions J_x, J_y and momentum deviation delta
  /// at the entrance is at most sqrt(2 J beta_max) + |D|_max |delta| + |co|_max.
  struct ApertureGuard {
    double beta_x = 1, alpha_x = 0, beta_y = 1, alpha_y = 0, d = 0, dp = 0;
    double x_co = 0, px_co = 0, y_co = 0, py_co = 0;
    double beta_x_max = 0, beta_y_max = 0, d_max = 0, x_co_max = 0, y_co_max = 0;
  };
  /// The shadow check (MapDomain), before the first turn of the run: InputError when it
  /// fails and stop_outside, else counted.
  static constexpr int64_t kShadowTurns = 256;
  void start(const Ring& ring, const Particles& beam, std::size_t first, std::size_t last,
             const TrackOptions& opt) override;
  /// With stop_outside: why the run cannot go on ("" while every particle stayed in the
  /// box the shadows covered).
  std::string refuse() const override;
  /// Ring::stale over the elements tracked element by element (the cavities).
  std::string stale_tracked(const Ring& ring) const;
  /// The maps follow every prepare (update), the cavities' constants are tracked: those
  /// are checked every turn, the whole ring every kStaleStride turns and at the last, so
  /// an edit without prepare() still ends the run, a few turns later, at a fraction of
  /// the cost per turn.
  static constexpr int64_t kStaleStride = 256;
  std::string stale(const Ring& ring, int64_t turns_done, bool last) const override {
    return turns_done % kStaleStride == 0 || last ? ring.stale(0, ring.elements.size()) : stale_tracked(ring);
  }
  const MapSettings& settings() const { return st_; }
  /// The knob box (centre) now: part of the state a resume needs for the same bits.
  const std::vector<double>& centres() const { return centre_; }
  void set_centres(const std::vector<double>& c);

 private:
  struct Piece {
    std::size_t first = 0, last = 0;
    int segment = -1;  // -1: tracked element by element
  };
  void build(const Ring& ring);
  std::string refusal() const;
  bool checked_ = false;  // start() ran: the box is the shadows'
  mutable std::atomic<int64_t> outside_{0};
  mutable std::atomic<int64_t> near_aperture_{0};
  // [segment]; empty without linear optics (none given, or the ring has none): every
  // lane beyond kGuard of the aperture at a segment's entrance then goes element by
  // element.
  std::vector<ApertureGuard> guards_;
  void build_guards(const Ring& ring);
  LaneMask near_aperture(const ParticleStateT<Lanes>& p, int segment, double aperture, double inv_beta0) const;
  // Ring::parameters() with the map knobs' entries zeroed: the ring the maps were built from.
  std::vector<double> fingerprint(const Ring& ring) const;
  MapSettings st_;
  std::vector<Piece> pieces_;
  std::vector<std::vector<SegmentMap>> node_maps_;  // [node][segment]
  std::vector<std::vector<double>> blended_;        // [segment]: coefficients at blended_at_
  std::vector<std::vector<double>> blended_mixed_;  // [segment]: generating-function rows there (symplectic)
  struct Chord {
    double inv[4] = {};
  };
  std::vector<Chord> chord_;  // [segment]: their chord inverse
  // [segment]: the symplectic linear part L of M = L o N, from the first node's map
  // (one L for the whole knob box, so that the blended N is again one map's).
  std::vector<SymplecticLinear> linear_;
  std::vector<double> centre_, blended_at_, knobs_now_;
  bool blend_valid_ = false;         // blended_ holds the coefficients at blended_at_
  std::vector<std::size_t> masked_;  // entries of Ring::parameters() the map knobs write
  std::vector<double> fingerprint_;
  // Element prepares not made by the map knobs (Ring::knob_prepares) when the
  // fingerprint was last compared: only a change of it can change the fingerprint.
  uint64_t other_prepares_seen_ = 0;
  uint64_t other_prepares(const Ring& ring) const;
  MapStats stats_;
};
}  // namespace sextant
