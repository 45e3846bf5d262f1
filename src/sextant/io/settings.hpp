#pragma once
// A scenario as typed settings: one field per scenario key, the nesting of the struct
// that of the dotted key (ring.quadrupole.gradient is settings.ring.quadrupole.gradient).
// The key names, types, units, ranges and defaults live once, in the schema
// (io/scenario.cpp), whose every entry points at its field here; a Settings has no
// defaults of its own: Scenario::settings() of the built-in default scenario is the
// default. Build one in C++ from load_scenario("", {}).settings(), change fields, and
// Scenario::from_settings() validates it into the scenario the CLI would have read.
// Units: those of the schema (sextant config prints them). A choice-type key is a
// Choice<names...> (core/choice.hpp): the schema takes its allowed values from the type,
// and a comparison with a literal that is not one of them does not compile.
#include <cstdint>
#include <string>
#include <variant>

#include "sextant/core/choice.hpp"

namespace sextant {

struct Settings {
  struct Species {
    Choice<"proton", "deuteron", "electron", "positron", "custom"> name{};  // core/species.hpp: find_species
    double mass{};
    double charge{};
    double anomaly{};
    double edm_eta{};
    double edm{};
  } species;
  struct Reference {
    double momentum{};
  } reference;
  struct Ring {
    Choice<"hybrid696", "pedm800", "file"> preset{};
    std::string lattice_file{};
    Choice<"tune_matched", "literal"> layout{};
    struct Gas {
      double pressure{};
      std::string composition{};
      double temperature{};
      double acceptance_angle{};
    } gas;
    struct Ibs {
      Choice<"none", "nagaitsev"> model{};
      double coulomb_log{};
      double bunch_length{};
      int64_t bunches{};
    } ibs;
    int64_t cells{};
    double circumference{};
    struct Quadrupole {
      double gradient{};
      double length{};
      Choice<"normal", "reversed"> polarity{};
    } quadrupole;
    struct Sextupole {
      double strength{};
    } sextupole;
    struct Deflector {
      double field_index{};
      Choice<"hard", "soft"> edge{};
      double fringe_length{};
    } deflector;
    struct Rf {
      bool enabled{};
      double voltage{};
      int64_t harmonic{};
      double frequency_offset{};
      struct Noise {
        double phase{};
        Choice<"white", "pink"> phase_spectrum{};
        double amplitude{};
        Choice<"white", "pink"> amplitude_spectrum{};
        double frequency{};
        Choice<"white", "pink"> frequency_spectrum{};
        int64_t stretch{};
        int64_t octaves{};
      } noise;
    } rf;
    struct Imperfections {
      double vertical_field{};
      double radial_field{};
      double vertical_field_spread{};
    } imperfections;
    struct Errors {
      int64_t seed{};
      struct Quadrupole {
        double dx_rms{};
        double dy_rms{};
        double roll_rms{};
      } quadrupole;
      struct Deflector {
        double dx_rms{};
        double tilt_rms{};
      } deflector;
      struct RadialField {
        double amplitude{};
        int64_t harmonic{};
        double phase{};
        double rms{};
      } radial_field;
      struct Drift {
        double longitudinal_field_rms{};
        double potential_rms{};
      } drift;
      std::string elements{};
    } errors;
    std::string knobs{};
    bool monitors{};
    double aperture{};
  } ring;
  struct Integrator {
    int64_t stages{};
    int64_t deflector_steps{};
    int64_t magnet_steps{};
    int64_t fringe_steps{};
  } integrator;
  struct Beam {
    int64_t particles{};
    double intensity{};
    struct Momentum {
      double sigma{};
      double cut{};
      Choice<"quantile", "random"> distribution{};
      double delta{};
    } momentum;
    struct Longitudinal {
      Choice<"delta_only", "gaussian"> distribution{};
      double bunch_length{};
    } longitudinal;
    struct Transverse {
      double radius{};
      double emittance_x{};
      double emittance_y{};
      double normalized_emittance_x{};
      double normalized_emittance_y{};
      Choice<"gaussian", "waterbag"> distribution{};
      double mismatch{};
    } transverse;
    struct Pilot {
      int64_t particles{};
      double emittance_x_factor{};
      double emittance_y_factor{};
      double momentum_spread_factor{};
    } pilot;
    Choice<"design", "closed_orbit"> launch{};
    Choice<"cw", "ccw", "both"> direction{};
    Choice<"longitudinal", "radial", "vertical"> spin{};
    int64_t seed{};
    std::string file{};
    int64_t file_iteration{};
  } beam;
  struct Tracking {
    double duration{};
    int64_t threads{};
    double fit_start{};
    Choice<"auto", "linear", "synchrotron"> rate_fit{};
    Choice<"slope", "coupled"> vertical_rate_fit{};
    double memory_limit{};
    Choice<"element", "map"> mode{};
    std::string pace{};
    struct Map {
      int64_t order{};
      Choice<"taylor", "symplectic"> form{};
      int64_t knob_nodes{};
      double knob_width{};
      double tolerance{};
      Choice<"stop", "warn"> outside{};
    } map;
  } tracking;
  struct Control {
    struct Pid {
      bool enabled{};
      std::string knob{};
      double kp{};
      double ki{};
      double kd{};
      double period{};
      Choice<"positional", "incremental", "accumulate"> form{};
      Choice<"error", "measurement"> derivative{};
      Choice<"rate", "difference"> derivative_form{};
      double output_min{};
      double output_max{};
      bool anti_windup{};
      bool check_sign{};
    } pid;
    struct Pid2 {
      bool enabled{};
      std::string knob{};
      double kp{};
      double ki{};
      double kd{};
      double output_min{};
      double output_max{};
    } pid2;
    Choice<"one_signal", "response_matrix"> scheme{};
    struct Response {
      std::string matrix{};
      Choice<"test_runs", "lock_in"> measure{};
      double step{};
      double test_time{};
      int64_t cycles{};
    } response;
    struct Polarimeter {
      double noise{};
      Choice<"auto", "cw", "ccw", "mean"> beam{};
      Choice<"period", "cumulative"> window{};
      Choice<"measurement", "period"> noise_placement{};
      Choice<"gaussian", "counting"> model{};
      double lifetime{};
      double efficiency{};
      double analysing_power{};
      std::string analysing_power_table{};
      std::string acceptance{};
      double update_error{};
    } polarimeter;
    struct Actuator {
      double hysteresis_width{};
      double saturation{};
      double ripple_amplitude{};
      double ripple_frequency{};
      double delay{};
      double slew_rate{};
    } actuator;
    struct Ramp {
      std::string file{};
    } ramp;
  } control;
  struct Output {
    double checkpoint_interval{};
    bool hdf5{};
    bool figures{};
    int64_t record_stride{};
    bool openpmd{};
    int64_t openpmd_every{};
    Choice<"group", "file"> openpmd_encoding{};
  } output;
};

/// Where one key's value lives in a Settings (the schema's link to its field).
using SettingsField = std::variant<std::monostate, double& (*)(Settings&), int64_t& (*)(Settings&),
                                   bool& (*)(Settings&), std::string& (*)(Settings&),
                                   ChoiceBase& (*)(Settings&)>;
}  // namespace sextant
