#pragma once
#include <functional>
#include <string>
#include <vector>

#include "sextant/core/reference.hpp"
#include "sextant/elements/element.hpp"

namespace sextant {

/// A knob: a named strength that a scan or controller may change between turns.
/// Setting it writes multiplier * value into each bound element parameter and
/// refreshes the cached constants.
struct Knob {
  std::string name;
  std::string unit;
  double value = 0.0;
  std::function<void(class Ring&, double)> apply;
};

/// A ring: reference particle, element sequence (s = 0 at the polarimeter, which is
/// where the tracker observes at the end of every turn), uniform imperfection fields
/// and knobs.
class Ring {
 public:
  Reference reference;
  std::vector<Element> elements;
  double vertical_field = 0.0;  // uniform B_y over the whole ring, T
  double radial_field = 0.0;    // uniform B_x over the whole ring, T
  double aperture = 0.1;        // |x| or |y| beyond this (m) counts as lost

  /// Recomputes every element's cached constants from the reference and fields.
  /// Call after changing any element parameter directly (knobs do it themselves).
  void prepare();

  double circumference() const;
  double revolution_period() const { return circumference() / reference.velocity(); }
  double revolution_frequency() const { return 1.0 / revolution_period(); }
  Kinematics kinematics() const { return Kinematics::from(reference); }

  void add_knob(Knob k);
  bool has_knob(const std::string& name) const;
  void set_knob(const std::string& name, double value);
  double knob(const std::string& name) const;
  const std::vector<Knob>& knobs() const { return knobs_; }
  /// Sets the stable RF phase of every cavity whose phase is unset (NaN) from the sign
  /// of the slip factor: pi above transition, 0 below.
  void set_rf_stable_phase(double slip_factor);
  /// How far the RF bucket centre moves in tau per turn when the RF frequency is off by
  /// df/f: the phase 2 pi h (df/f) n - k tau is stationary for
  /// tau = n (df/f) C / ((1 + df/f) beta0) (first enabled cavity; 0 without RF).
  double rf_bucket_drift_per_turn() const;
  /// The first enabled cavity with a voltage (the one that bunches), or nullptr.
  const RFCavity* active_rf() const;
  /// Checkpoint state: every strength a knob or controller may change (quadrupole and
  /// sextupole strengths, RF settings, stray fields, knob values); load() re-prepares.
  void save_state(class Writer& w) const;
  void load_state(class Reader& r);

 private:
  std::vector<Knob> knobs_;
};

/// Options of the paper's ring (SPEC 1.5). All lengths in m.
struct Hybrid696Options {
  bool literal_layout = false;  // false: deflector 6.85 m / straight 7.65 m (tune-matched)
  double gradient = 0.05;       // |k_q|, T/m; +g at QF, -g at QD
  double sextupole = 0.0;       // k_s, T/m^2; +k_s at QF, -k_s at QD
  double quad_length = 0.4;
  int cells = 48;
  double circumference = 696.0;
  double field_index = 1.0;
  EdgeModel edge = EdgeModel::Hard;
  double fringe_length = 0.0;
  bool rf_enabled = true;
  double rf_voltage = 1890.0;
  double rf_harmonic = 80.0;
  double rf_frequency_offset = 0.0;
  StepperSettings deflector_stepper{3, 1};
  StepperSettings magnet_stepper{3, 1};
};

/// 48 cells [deflector | drift | quad+sextupole | drift], F and D alternating; one thin
/// RF cavity at the centre of the first straight (splitting that QF in two halves);
/// knobs quadrupole.gradient, sextupole.strength, rf.voltage, rf.frequency_offset,
/// imperfections.vertical_field, imperfections.radial_field.
Ring make_hybrid696(const Reference& ref, const Hybrid696Options& opt);

/// Adds the knobs every ring has (imperfection fields, RF) to a ring.
void add_common_knobs(Ring& ring);
}  // namespace sextant
