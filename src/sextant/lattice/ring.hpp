#pragma once
#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sextant/core/reference.hpp"
#include "sextant/elements/element.hpp"

namespace sextant {

/// The element index of a binding to a ring-level parameter (vertical_field, radial_field).
inline constexpr std::size_t kRingParameter = std::numeric_limits<std::size_t>::max();

/// One parameter a knob writes: element (or kRingParameter), parameter name, factor.
struct KnobBinding {
  std::size_t element = kRingParameter;
  std::string param;
  double factor = 1.0;
};

/// A knob as data: a named strength a scan, ramp or controller may change between
/// turns. Setting it to v writes factor * v into each bound parameter and re-prepares
/// only the bound elements. Its value starts as what its elements hold (first binding's
/// value / factor); `consistent` is false when the bound parameters do not all equal
/// factor * value, and setting such a knob is an error (it would wipe their differences).
struct Knob {
  std::string name;
  std::string unit;
  double value = 0.0;
  std::vector<KnobBinding> bindings;
  bool consistent = true;
  std::string inconsistency;  // which parameters differ, when not consistent
  /// Element prepares made by setting this knob (all elements when it sets a ring-level
  /// field): map mode tells the knobs it interpolates from other changes of the ring.
  uint64_t prepares = 0;
};

/// Most elements a ring may have (the paper's ring has 195): a larger one is refused
/// before it is built, not allowed to exhaust the memory.
inline constexpr std::size_t kMaxRingElements = 200000;

/// A ring: reference particle, element sequence (s = 0 at the polarimeter, which is
/// where the tracker observes at the end of every turn), uniform imperfection fields
/// and knobs. The elements are plain parameters; prepare() computes what the tracker
/// needs from them (PreparedElement), and tracking a ring whose elements or fields
/// changed since then is an error (no stale constants are ever used).
class Ring {
 public:
  Reference reference;
  std::vector<Element> elements;
  double vertical_field = 0.0;  // uniform B_y over the whole ring, T
  double radial_field = 0.0;    // uniform B_x over the whole ring, T
  double aperture = 0.1;        // |x| or |y| beyond this (m) counts as lost

  /// Validates every element (InputError naming it) and computes every element's
  /// constants from the reference and fields.
  void prepare();
  /// Re-prepares the listed elements only (all of them when a length or a ring-level
  /// field changed).
  void prepare_elements(const std::vector<std::size_t>& which);
  /// Why elements [first, last) cannot be tracked as prepared ("" if they can).
  std::string stale(std::size_t first, std::size_t last) const;
  /// Every parameter of the ring as one vector: the ring-level values (vertical_field,
  /// radial_field, aperture, p0, charge, mass: kRingParameters of them), then each
  /// element's parameter table in order. What is built from the ring (a RingMap)
  /// compares it bitwise to know whether it was built from the ring as it is now.
  std::vector<double> parameters() const;
  static constexpr std::size_t kRingParameters = 6;
  /// Where parameters() holds element `element`'s parameter `name` (npos if it has none
  /// of that name), and a ring-level parameter (vertical_field, radial_field).
  std::size_t parameter_index(std::size_t element, const std::string& name) const;
  static std::size_t ring_parameter_index(const std::string& name);
  /// The prepared elements, after checking that [first, last) are current (InputError
  /// "call prepare()" otherwise).
  const std::vector<PreparedElement>& prepared(std::size_t first, std::size_t last) const;
  const std::vector<PreparedElement>& prepared() const { return prepared(0, elements.size()); }
  /// Without the check, for the turn loop's workers (the loop checks once per turn).
  const std::vector<PreparedElement>& prepared_unchecked() const { return prepared_; }
  /// How many element prepares this ring has done (tests: a knob re-prepares only what
  /// it binds).
  uint64_t element_prepares() const { return element_prepares_; }
  /// Of them, those made by set_knob(name) (Knob::prepares).
  uint64_t knob_prepares(const std::string& name) const { return knob_info(name).prepares; }

  double circumference() const;
  double revolution_period() const { return circumference() / reference.velocity(); }
  double revolution_frequency() const { return 1.0 / revolution_period(); }
  Kinematics kinematics() const { return Kinematics::from(reference); }

  /// Reads every knob's value (and consistency) again from its bound parameters, after
  /// elements were edited directly (errors, polarity).
  void reread_knobs();
  /// Adds (or replaces) a knob; its value is read from its bound parameters.
  void add_knob(const std::string& name, const std::string& unit, std::vector<KnobBinding> bindings);
  bool has_knob(const std::string& name) const;
  void set_knob(const std::string& name, double value);
  double knob(const std::string& name) const;
  const Knob& knob_info(const std::string& name) const;
  const std::vector<Knob>& knobs() const { return knobs_; }
  /// A ring-level parameter (vertical_field, radial_field) by name.
  double ring_param(const std::string& name) const;
  void set_ring_param(const std::string& name, double value);
  /// Sets the stable RF phase of every cavity whose phase is unset (NaN) from the sign
  /// of the slip factor: pi above transition, 0 below.
  void set_rf_stable_phase(double slip_factor);
  /// How far the RF bucket centre moves in tau per turn when the RF frequency is off by
  /// df/f: the phase 2 pi h (df/f) n - k tau is stationary for
  /// tau = n (df/f) C / ((1 + df/f) beta0) (first enabled cavity; 0 without RF).
  double rf_bucket_drift_per_turn() const;
  /// The first enabled cavity with a voltage (the one that bunches), or nullptr.
  const RFCavity* active_rf() const;
  /// Checkpoint state: every parameter of every element (from the parameter tables),
  /// the ring-level fields and the knob values; load_state() re-prepares.
  void save_state(class Writer& w) const;
  void load_state(class Reader& r);

  /// The ring as a beam going round it the other way sees it (the counter-clockwise beam
  /// of a clockwise ring), in that beam's own frame: x radially outward, y down, s along
  /// its motion (the proper rotation by pi about the radial axis, docs/theory.md "Two
  /// beams"). The elements in reverse order (element i is element N-1-i here), each
  /// through counter_rotating_element (magnetic strengths, vertical offsets, rolls and
  /// tilts negated; electric fields as they are); the uniform vertical field negated,
  /// the radial one kept; the same knobs, bound to the mirrored elements with each
  /// factor times its parameter's reversal sign, so one knob value means one magnet
  /// setting for both beams. Prepared.
  Ring counter_rotating() const;
  /// Puts `other` in this ring's knob set: the rings of one run share their knob values
  /// (the way xtrack's Environment shares its variables across lines), so a set_knob on
  /// any ring of the set sets that knob on every ring of the set that has it, each
  /// through its own bindings (a counter-rotating ring's mirror those of the ring it was
  /// made from: one value, one magnet setting for every beam). A copy of a ring is not
  /// in the set (it is another magnet); a ring leaves its set when it is destroyed or
  /// assigned to.
  void share_knobs(Ring& other);
  /// How many rings this ring's knob set holds (1: alone).
  std::size_t knob_set_size() const { return knob_set_.set ? knob_set_.set->size() : 1; }

 private:
  void prepare_one(std::size_t i, const PrepareContext& c);
  PrepareContext prepare_context() const;
  // Sets a knob through this ring's bindings only.
  void apply_knob(const std::string& name, double value);
  // This ring's place in its knob set: the set's rings (this one among them); not
  // carried by a copy or a move (the new ring is another magnet), left on destruction.
  struct KnobSetLink {
    std::shared_ptr<std::vector<Ring*>> set;
    Ring* owner = nullptr;
    KnobSetLink() = default;
    KnobSetLink(const KnobSetLink&) {}
    KnobSetLink& operator=(const KnobSetLink&) {
      leave();
      return *this;
    }
    ~KnobSetLink() { leave(); }
    void leave() {
      if (set) set->erase(std::remove(set->begin(), set->end(), owner), set->end());
      set.reset();
      owner = nullptr;
    }
  } knob_set_;
  bool reversed_ = false;  // a counter_rotating() image (its circumference summed in the original's order)
  std::vector<Knob> knobs_;
  std::vector<PreparedElement> prepared_;
  std::vector<std::vector<double>> fingerprint_;  // each element's parameters at prepare
  double prepared_fields_[5] = {};                // B_x, B_y, p0, charge, mass at prepare
  double prepared_circumference_ = 0.0;
  bool is_prepared_ = false;
  uint64_t element_prepares_ = 0;
};

/// Options of the paper's ring (docs/theory.md, "Orbit"). All lengths in m. Defaults: the scenario
/// schema's ring.* keys (Scenario.SettingsStructDefaultsAreTheSchemas).
struct Hybrid696Options {
  bool literal_layout = false;  // false: deflector 6.85 m / straight 7.65 m (tune-matched)
  double gradient = 0.05;       // |k_q|, T/m; +g at QF, -g at QD
  double sextupole = 0.0;       // k_s, T/m^2; +k_s at QF, -k_s at QD
  double quad_length = 0.4;
  double deflector_length = 0.0;  // > 0: this length (the layout then only places the quads); 0: from the layout
  int cells = 48;
  double circumference = 696.0;
  double field_index = 1.0;
  EdgeModel edge = EdgeModel::Hard;
  double fringe_length = 0.05;
  bool rf_enabled = true;
  double rf_voltage = 1890.0;
  double rf_harmonic = 80.0;
  double rf_frequency_offset = 0.0;
  StepperSettings deflector_stepper{3, 1};
  StepperSettings magnet_stepper{3, 1};
  bool monitors = false;  // a beam monitor at the end of every cell
};

/// 48 cells [deflector | drift | quad+sextupole | drift], F and D alternating (family
/// F, D); one thin RF cavity at the centre of the first straight (splitting that QF in
/// two halves); the standard knobs (add_standard_knobs).
Ring make_hybrid696(const Reference& ref, const Hybrid696Options& opt);
/// The deflectors' length the generator uses: deflector_length if set, else the layout's
/// (literal: half a cell; tune-matched: half a cell less the quadrupole).
double deflector_length(const Hybrid696Options& opt);


/// The knobs every ring gets, by one rule for presets and ring files:
///   imperfections.vertical_field, imperfections.radial_field (T): the ring's uniform fields;
///   rf.voltage (V), rf.frequency_offset (1): every RF cavity (if there is one);
///   quadrupole.gradient (T/m), sextupole.strength (T/m^2): every quadrupole with a
///     family, factor +1 at F and -1 at D;
///   sextupole.qf, sextupole.qd (T/m^2): the F family at +1, the D family at -1 (so
///     sextupole.qf = sextupole.qd = k_s is sextupole.strength = k_s).
/// A knob with nothing to bind is not created.
void add_standard_knobs(Ring& ring);
}  // namespace sextant
