#pragma once
// Spin on the closed orbit (docs/theory.md, "Spin on the closed orbit"): the one-turn spin
// rotation of a particle on the closed orbit at s = 0 (the polarimeter), its axis n0,
// angle and spin tune, and the precession-rate vector in rad/s whose components are the
// tracked diagnostics' rates: the in-plane rate (about the vertical) and the rotation that
// moves s_y (the EDM signal and its false components). Two methods: element tracking of
// three spins, and the ring's segment maps (map mode's own maps) evaluated on the closed
// orbit; their difference is reported beside the result. And the dependence on the
// momentum offset: the rates on the closed orbits at delta, their first and second
// derivatives at delta = 0 with a truncation estimate, and from those the
// synchrotron-averaged rate of a particle of momentum amplitude delta_hat.
#include <array>
#include <string>
#include <vector>

#include "sextant/core/frame.hpp"
#include "sextant/core/particles.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {
using Matrix3 = std::array<std::array<double, 3>, 3>;
using Vector3 = std::array<double, 3>;  // (x, y, s): radial, vertical, longitudinal (the beam's frame)

/// A rotation's angle in [0, pi] and unit axis (right-handed: v turns towards axis x v).
/// The axis is NaN when the rotation is the identity to round-off (no axis to speak of).
struct RotationAxis {
  double angle = 0;
  Vector3 axis{};
};
RotationAxis rotation_axis(const Matrix3& r);

struct ClosedOrbitSpin {
  double delta = 0;      // the orbit's momentum offset at s = 0
  Vector6 orbit{};       // the closed orbit at s = 0 (RF off: tau is free)
  double turn_time = 0;  // s, one turn on it
  Matrix3 rotation{};    // the one-turn spin rotation; column j is the image of e_j
  RotationAxis n0;       // its angle and axis
  Vector3 rate{};        // Omega = angle * axis / turn_time (rad/s): ds/dt = Omega x s per turn
  /// nu0 = angle/(2 pi) in [0, 1/2]: the fractional spin tune about n0.
  double spin_tune() const;
  /// d atan2(s_x, s_s)/dt (rad/s): what the tracked spin_rate measures.
  double in_plane_rate() const { return rate[1]; }
  /// ds_y/dt of a longitudinal spin (rad/s, the beam's frame): -Omega_x.
  double vertical_rate() const { return 0.0 - rate[0]; }
};

/// By element tracking (RF off) of three spins on the closed orbit at delta.
ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta);

/// The closed spin solution n0 along the ring: n0 at s = 0 carried on the closed orbit
/// through each element, at s = 0 and every element's exit (the Twiss table's rows).
/// Empty with `why` set when n0 has no direction: a one-turn rotation that is the
/// identity to round-off (a frozen spin on a ring without EDM or field errors: every
/// direction is closed then).
struct SpinAlong {
  std::vector<Vector3> n0;
  std::string why;
};
SpinAlong spin_along(const Ring& ring, const ClosedOrbitSpin& co);

/// The ring's one-turn map as map mode builds it: segment maps of order `order` between
/// the RF cavities, each cavity by itself (tracked with RF off here).
struct OneTurnMaps {
  int order = 0;
  std::vector<SegmentMap> segments;  // in ring order; a gap between two is a cavity
};
OneTurnMaps build_one_turn_maps(const Ring& ring, int order);
/// The same closed orbit's spin with the spin rotated by the maps (the orbit, found by
/// element tracking, is the point the maps are evaluated at).
ClosedOrbitSpin closed_orbit_spin(const Ring& ring, double delta, const OneTurnMaps& maps);

/// The invariant spin field n(z) at s = 0 (the polarimeter), RF off, at fixed delta: the
/// unit field with R(z) n(z) = n(M z) for the one-turn orbit map M and spin rotation R
/// (docs/theory.md, "The invariant spin field"). Two methods:
/// - stroboscopic averaging (Heinemann and Hoffstaetter, Phys. Rev. E 54, 4240 (1996)), run
///   forward: n(z) is parallel to the mean over turns k of R(z -> z_k)^T n0, with the
///   weighted Birkhoff mean (as ellipse_means); the part of n0 across n(z_k) turns with the
///   amplitude-dependent spin tune and averages out. Its error: the change from half the
///   turns. It needs many spin turns over the run: refused (`why`) where the closed-orbit
///   spin tune gives fewer than kMinSpinTurns, as on a frozen-spin ring;
/// - the first-order solution (Chao's SLIM, Nucl. Instrum. Methods 180, 29 (1981)):
///   n(z) = n0 + X (z - z_co) with X M4 - R0 X = C, M4 the 4D one-turn orbit matrix, R0 the
///   closed-orbit spin rotation and C = d(R(z) n0)/dz, all by central differences of
///   element tracking; exact to first order in the amplitude, so the two differ by
///   O(|z - z_co|^2) where both apply. Its denominators are the distances of nu0 +- Q_x,
///   nu0 +- Q_y from an integer (`resonance_distance`).
struct InvariantSpinField {
  static constexpr double kMinSpinTurns = 8;  // spin turns the stroboscopic average needs
  ClosedOrbitSpin closed;                     // at delta: n0, nu0
  int turns = 0;                              // of the stroboscopic average
  bool maps = false;                          // tracked with the segment maps (else the elements)
  std::string why;                            // why there is no stroboscopic result ("" when there is)
  std::string undefined;                      // why there is no field at all (n0 undefined)
  std::vector<Vector3> stroboscopic;          // per point (NaN where `why` or the point was lost)
  std::vector<double> error;                  // |n_N - n_(N/2)| per point
  std::vector<char> lost;                     // the point's particles were lost (both methods NaN there)
  std::vector<Vector3> linear;                // the first-order solution per point (normalised; NaN: linear_why)
  /// Its error estimate per point: the one-turn invariance residual |R(z) n(z) - n(M z)|
  /// over 2 sin(pi d), d the smallest distance from an integer of nu0 and nu0 +- Q (the
  /// denominators of the second-order terms): large on a frozen-spin ring, where the
  /// first order holds only as far as the amplitude-dependent spin tune stays below nu0.
  std::vector<double> linear_error;
  static constexpr double kLinearLimit = 0.1;  // above it: linear NaN there, linear_why says how many
  std::string linear_why;
  std::array<std::array<double, 4>, 3> coefficients{};  // X: dn/d(x, px, y, py) at the closed orbit
  double tune_x = 0, tune_y = 0;              // fractional tunes from M4 (the sign of Q is not told)
  double resonance_distance = 0;              // min distance of nu0 +- Q_x,y from an integer
  /// max over the 3 spins of |s_maps - s_elements| after 64 turns at the point farthest
  /// from the closed orbit (NaN without maps): the maps' spin error where it is largest.
  /// Above kMapSpinTolerance (or the orbit's below), or that point lost on the elements
  /// (the maps see no aperture), the average on the maps is refused (`why`).
  double map_spin_error = 0;
  static constexpr double kMapSpinTolerance = 1e-9;
  /// The same for the orbit: max |x, y (maps) - x, y (elements)| over the point's largest
  /// excursion from the closed orbit; above kMapOrbitTolerance refused too.
  double map_orbit_error = 0;
  static constexpr double kMapOrbitTolerance = 1e-6;
};
/// At the points (x, px, y, py) at s = 0 (absolute coordinates; tau free, RF off) and the
/// momentum offset delta; `turns` of stroboscopic averaging on the maps (`maps`: with no
/// segments, element tracking).
InvariantSpinField invariant_spin_field(const Ring& ring, const OneTurnMaps& maps, double delta,
                                        const std::vector<std::array<double, 4>>& points, int turns);

/// A derivative at delta = 0 by finite differences over closed orbits at +-h, +-2h: the
/// five-point value and, as its truncation estimate, its difference from the three-point
/// value (which is the larger error of the two).
struct Derivative {
  Vector3 value{}, error{};
};

struct SpinOptics {
  ClosedOrbitSpin tracked;     // delta = 0, element tracking
  ClosedOrbitSpin mapped;      // delta = 0, the maps
  int order = 0;               // of the maps
  double step = 0;             // h of the differences
  double map_rate_error = 0;   // max |Omega_maps - Omega_tracked| over delta = 0, +-h, +-2h (rad/s)
  std::string no_maps;         // why the maps could not be built ("" when they were; then NaN above)
  Derivative d_rate, d2_rate;  // dOmega/ddelta, d2Omega/ddelta2 at delta = 0 (rad/s): closed orbits, RF off
  /// The turn time on the closed orbits, T(delta)/T(0) - 1 = slip delta + slip2 delta^2
  /// (slip is the slip factor eta; slip2 the second-order one).
  double slip = 0, slip2 = 0;
  /// The coefficient K of the synchrotron-averaged rate Omega(0) + K delta_hat^2 of a
  /// particle whose momentum oscillates with amplitude delta_hat (rad/s): to second order
  /// in delta_hat and adiabatic (Q_s << 1), from the spin phase per turn phi(delta) =
  /// Omega(delta) T(delta) and the condition that the oscillation is closed, <T(delta)> =
  /// T(0) over the turns, i.e. <delta> = -(slip2/slip) <delta^2>, <delta^2> = delta_hat^2/2:
  ///   K = (phi''/2 - phi' slip2/slip) / (2 T(0)).
  /// The shift of <delta> is what the sextupoles tune (they change slip2): it is the larger
  /// term on the paper's ring (docs/theory.md, "Spin on the closed orbit").
  Derivative averaged;
  Vector3 synchrotron_averaged_rate(double delta_hat) const;
  /// The same K measured (track_synchrotron_average): components 0 (Omega_x, the
  /// vertical rate's) and 1 (the in-plane rate's); NaN with `averaged_not_tracked` saying
  /// why when not measured. The formula averages the closed orbits' rates over the
  /// momentum oscillation with the spin kept longitudinal; the tracked spin swings in
  /// the plane with the momentum, which changes the vertical K at second order (the
  /// EDM's rate turns the longitudinal part only: <cos theta>); with a radial field the
  /// tracked K is a fifth to a quarter larger, by a term not identified (docs/theory.md,
  /// "Spin on the closed orbit"). The formula has no place for either.
  Derivative averaged_tracked;
  std::string averaged_not_tracked = "not requested";
  int averaged_turns = 0;  // turns each tracked particle ran
  /// Where the formula's K and the measured one differ by more than twice their errors
  /// and 2 % of the measured value: which component, both values (the vertical one in
  /// the lab frame of `frame`'s beam; "" when they agree or there is no measurement).
  std::string averaged_disagreement(const Frame& frame) const;
  /// The betatron amplitudes' part, with RF: the coefficients K_x, K_y (rad/s per m of
  /// action) of Omega(0) + K_x J_x + K_y J_y. A particle started on the linear ellipse of
  /// action J (Twiss at s = 0, about the closed orbit at delta = 0) is tracked 1024 turns
  /// with RF off and three spins: the mean spin phase per turn (the accumulated rotation's
  /// angle vector, exact products of rotations) and the mean turn time are the weighted
  /// Birkhoff averages of their increments (its turns lie on the true invariant curve;
  /// the linear ellipse's phases alone miss the amplitude-dependent shift of the orbit's
  /// centre, 1 to 4 % here). The mean turn time is again the synchronous one, so the path
  /// lengthening dT/dJ shifts <delta> by -(dT/dJ)/(T eta) J:
  ///   K_J = (d phi_bar/dJ - phi' (dT_bar/dJ)/(T(0) eta)) / T(0),
  /// extrapolated from J and J/2 (`amplitude`: the larger ellipse's excursion, m); the
  /// error adds the extrapolation's step and the change from half the turns.
  Derivative action_x, action_y;
  std::string no_betatron;         // why the betatron terms are not computed (no linear optics: NaN then)
  double amplitude = 0;            // m: the excursion sqrt(2 J beta) of the larger ellipse
  double beta_x = 0, alpha_x = 0;  // Twiss at s = 0 the actions are taken with
  double beta_y = 0, alpha_y = 0;
  double dispersion = 0, dispersion_prime = 0;  // D, D' at s = 0 (m, 1)
  /// The linear actions (m) of a particle at (x, px, y, py, delta) at s = 0: its
  /// betatron part about the closed orbit at delta (D delta to first order).
  std::array<double, 2> actions(double x, double px, double y, double py, double delta) const;
  /// The predicted synchrotron- and betatron-averaged rate of a particle of momentum
  /// amplitude delta_hat and actions J_x, J_y (the three terms added; their cross terms
  /// are of higher order).
  Vector3 averaged_rate(double delta_hat, double jx, double jy) const;
};

/// A beam's averaged in-plane rates predicted from the spin optics, without tracking:
/// for each particle Omega_y(0) + K delta_hat^2 + K_x J_x + K_y J_y, with its actions
/// about the closed orbit at its delta (SpinOptics::actions) and its synchrotron
/// amplitude delta_hat^2 = delta^2 + (omega_s tau / (eta c))^2 (the linear synchrotron
/// ellipse: tau' = -eta c delta, delta'' = -omega_s^2 delta); their spread sets the spin
/// coherence time, 1 rad over their rms (docs/theory.md, "Spin on the closed orbit").
struct PredictedRates {
  std::vector<double> rate;   // rad/s, per particle
  /// Each rate's error from the coefficients' error estimates (their differences' and
  /// extrapolations' truncation): |dK| delta_hat^2 + |dK_x| J_x + |dK_y| J_y (rad/s).
  std::vector<double> error;
  /// Each particle's delta_hat^2, J_x, J_y (1, m, m): where it sits in the expansion.
  std::vector<std::array<double, 3>> amplitude;
  std::string not_predicted;  // why there is no prediction ("" when there is)
  /// The orders the expansion leaves out (cross terms J delta_hat^2, J_x J_y, the next
  /// orders in delta_hat and J, the formula's own error), measured by check_omitted_orders:
  /// per particle an estimate of |tracked - predicted| (rad/s); empty when not checked.
  std::vector<double> omitted;
  /// Tracked - predicted at the check points (the beam's largest delta_hat^2, J_x, J_y,
  /// each alone and all three together), at full and at half scale (rad/s).
  std::array<double, 4> residual{}, residual_half{};
  std::string not_checked = "not requested";  // why `omitted` is empty ("" when it is not)
};
/// For particles [first, last) of `beam` at s = 0; omega_s the synchrotron angular
/// frequency (rad/s): without RF (omega_s = 0) no prediction (the averages need the
/// synchrotron oscillation), and none without the betatron terms.
PredictedRates predict_in_plane_rates(const SpinOptics& so, const Particles& beam, std::size_t first, std::size_t last,
                                      const Kinematics& kin, double synchrotron_omega);

/// Measures the orders the expansion omits, for a beam already predicted (p): particles at
/// the beam's largest delta_hat^2, J_x and J_y (over its particles), each alone and all
/// three together, at that scale and at half of it, are tracked with RF (element mode,
/// `periods` synchrotron periods; pairs at +-delta_hat and betatron phases 0 and pi, whose
/// mean cancels the first-order oscillations) and their weighted Birkhoff-mean in-plane
/// rates compared with the prediction. In the scaled amplitudes q (each particle's
/// delta_hat^2, J_x, J_y over the check point's) the residual of each direction is fitted
/// as A q + B q^2 from the two scales (A: e.g. the formula's error in K; B: the quartic
/// terms), and what the three directions alone do not explain of the combined point as
/// the cross terms. Per particle: sum over the directions of |A| q + |B| q^2, plus the
/// cross part's |A| max q + |B| max(q_a q_b), each with the tracked means' own error
/// (their change from half the turns) carried the same way. Not checked (not_checked says
/// why) without RF, with a synchrotron period over 20000 turns, when a check particle is
/// lost or leaves the RF bucket.
void check_omitted_orders(const Ring& ring, const SpinOptics& so, const Kinematics& kin, double synchrotron_tune,
                          PredictedRates& p, int periods = 24);

/// One beam's spin optics and its frame: what optics --spin and Ring.spin_optics report
/// (run/result_tables.hpp spin_optics_columns: vertical quantities in the lab frame, y up,
/// as summary.json has them; vectors in the beam's own frame), and the rates predicted for
/// the scenario's beam (optics --spin; empty where no beam was given).
struct BeamSpinOptics {
  Frame frame;
  SpinOptics so;
  PredictedRates predicted;
  std::size_t predicted_particles = 0;  // the beam's size (0: no beam given)
  /// The linear synchrotron ellipse at s = 0 in (tau, ptau): beta_z = |eta| c / (beta0
  /// omega_s) (m), so the synchrotron action J_z = (ptau^2 beta_z + tau^2 / beta_z) / 2
  /// and delta_hat^2 = 2 J_z / (beta_z beta0^2) (ptau = beta0 delta to first order): the
  /// averaged rate's K delta_hat^2 is K_z J_z with K_z = 2 K / (beta_z beta0^2). NaN
  /// without RF.
  double beta_z = 0, beta0 = 0;
  double per_jz(double k) const { return 2.0 * k / (beta_z * beta0 * beta0); }
};

/// Spin on the closed orbit at delta = 0 and its momentum dependence (steps h), from
/// element tracking, with the maps of order `order` beside it (a ring with an element
/// that has no series form gets no maps: `no_maps` says why, the rest stands).
SpinOptics spin_optics(const Ring& ring, int order, double h = 1e-4, double amplitude = 1e-3);

/// Measures the synchrotron-averaged coefficient K into so.averaged_tracked: particles
/// on the closed orbits at +-delta_hat (tau = 0: the turning point of their synchrotron
/// oscillation), spins longitudinal, tracked with RF for `periods` synchrotron periods
/// (synchrotron_tune from the optics); the weighted Birkhoff means of their in-plane
/// angles' and s_y's increments over their time increments, averaged over the pair (which
/// cancels the first-order oscillation), less the closed-orbit rates at delta = 0, over
/// delta_hat^2. From delta_hat = h and h/2 (so.step), extrapolated linearly in delta_hat
/// (the next terms are third order); the error adds the extrapolation's step and the
/// change from half the turns. No RF, a synchrotron period longer than 20000 turns, or a
/// particle outside the RF bucket (its momentum offset changing sign fewer than `periods`
/// times): not measured (averaged_not_tracked says why).
void track_synchrotron_average(const Ring& ring, SpinOptics& so, double synchrotron_tune, int periods = 12);
}  // namespace sextant
