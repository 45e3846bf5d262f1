#include "sextant/io/scenario.hpp"

#include "sextant/io/ring_presets.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <variant>

#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/core/yaml_document.hpp"
#include "sextant/io/ring_presets.hpp"
#include "sextant/tracking/pacer.hpp"

namespace sextant {

namespace {
// A schema entry with its field in Settings (the lambda's + makes it a plain function).
// A choice-type key's allowed values are its field's type's (core/choice.hpp).
template <class F>
KeySpec at(KeySpec k, F f) {
  using T = std::decay_t<decltype(f(std::declval<Settings&>()))>;
  if constexpr (std::is_base_of_v<ChoiceBase, T>) {
    if (k.type != KeySpec::Choice || !k.choices.empty())
      throw std::logic_error("scenario schema: key '" + k.key + "': a Choice field takes its choices from its type");
    for (std::string_view n : T::kNames) k.choices.emplace_back(n);
    k.field = +[](Settings& x) -> ChoiceBase& { return F{}(x); };
  } else {
    if (k.type == KeySpec::Choice) throw std::logic_error("scenario schema: key '" + k.key + "' needs a Choice field");
    k.field = +f;
  }
  return k;
}
KeySpec checked(KeySpec k, std::string (*check)(const std::string&)) {
  k.check = check;
  return k;
}
}  // namespace

const std::vector<KeySpec>& scenario_schema() {
  using K = KeySpec;
  static const std::vector<KeySpec> s = {
      at({"species.name",
       K::Choice,
       "proton",
       "",
       "particle species"}, [](Settings& x) -> auto& { return x.species.name; }),
      at({"species.mass", K::Real, "938.27208816", "MeV", "rest energy (species.name = custom)", 0, 1e308, true}, [](Settings& x) -> auto& { return x.species.mass; }),
      at({"species.charge", K::Real, "1", "e", "charge (species.name = custom)"}, [](Settings& x) -> auto& { return x.species.charge; }),
      at({"species.anomaly", K::Real, "1.792847356", "1", "magnetic anomaly G (species.name = custom)"}, [](Settings& x) -> auto& { return x.species.anomaly; }),
      at({"species.edm_eta", K::Real, "0", "1", "EDM coefficient eta of the Thomas-BMT equation (paper eq. 1)"}, [](Settings& x) -> auto& { return x.species.edm_eta; }),
      at({"species.edm", K::Real, "0", "e cm",
       "electric dipole moment d, the same physics as species.edm_eta: eta = 4 m c d/(e hbar)"}, [](Settings& x) -> auto& { return x.species.edm; }),
      at({"reference.momentum", K::Real, "0", "MeV/c", "design momentum p0; 0 = magic momentum m c/sqrt(G)", 0, 1e308}, [](Settings& x) -> auto& { return x.reference.momentum; }),
      at({"ring.preset",
       K::Choice,
       "hybrid696",
       "",
       "hybrid696 (the paper's ring), pedm800 (the proton-EDM collaboration's 800 m symmetric-hybrid ring: docs/reference-optics.md) or file (ring.lattice_file)"}, [](Settings& x) -> auto& { return x.ring.preset; }),
      at({"ring.gas.pressure", K::Real, "0", "Pa",
       "residual gas pressure (1e-9 Pa = 1e-11 mbar); 0: no gas. Each turn: multiple Coulomb scattering, the "
       "mean energy loss, single scattering beyond ring.gas.acceptance_angle as a loss", 0, 1e5}, [](Settings& x) -> auto& { return x.ring.gas.pressure; }),
      at({"ring.gas.composition", K::String, "H2", "",
       "the gas's molecules by molecular fraction: H2, or e.g. H2:0.9,CO:0.1 (H2, He, N2, O2, CO, CO2, H2O, CH4, Ar)"}, [](Settings& x) -> auto& { return x.ring.gas.composition; }),
      at({"ring.gas.temperature", K::Real, "293", "K", "the gas's temperature", 1, 1e4}, [](Settings& x) -> auto& { return x.ring.gas.temperature; }),
      at({"ring.gas.acceptance_angle", K::Real, "0", "rad",
       "the smallest scattering angle that takes a particle out of the ring's acceptance (e.g. a / beta for an "
       "aperture a at the largest beta, with beta the mean beta): single scatterings beyond it are losses; 0: none",
       0, 1}, [](Settings& x) -> auto& { return x.ring.gas.acceptance_angle; }),
      at({"ring.lattice_file", K::String, "", "", "ring description (ring.preset = file), relative to the scenario: sextant's ring YAML or a PALS lattice (top-level key PALS)"}, [](Settings& x) -> auto& { return x.ring.lattice_file; }),
      at({"ring.layout",
       K::Choice,
       "tune_matched",
       "",
       "hybrid696 layout: tune_matched (deflector 6.85 m, straight 7.65 m) or literal (7.25/7.25 m); pedm800 has one"}, [](Settings& x) -> auto& { return x.ring.layout; }),
      at({"ring.cells", K::Integer, "48", "1", "hybrid696, pedm800: number of cells (even; a cell is a deflector and a quadrupole)", 2, 20000}, [](Settings& x) -> auto& { return x.ring.cells; }),
      at({"ring.circumference", K::Real, "696", "m", "hybrid696, pedm800: circumference (pedm800's default: 800)", 0, 1e308, true}, [](Settings& x) -> auto& { return x.ring.circumference; }),
      at({"ring.quadrupole.gradient", K::Real, "0.05", "T/m", "|k_q|: +g at QF, -g at QD (pedm800's default: 0.2048)", 0, 1e308}, [](Settings& x) -> auto& { return x.ring.quadrupole.gradient; }),
      at({"ring.quadrupole.length", K::Real, "0.4", "m", "quadrupole length", 0, 1e308, true}, [](Settings& x) -> auto& { return x.ring.quadrupole.length; }),
      at({"ring.sextupole.strength", K::Real, "0", "T/m^2", "k_s: +k_s at QF, -k_s at QD (B_y = -k_s (x^2 - y^2))"}, [](Settings& x) -> auto& { return x.ring.sextupole.strength; }),
      at({"ring.deflector.field_index", K::Real, "1", "1", "n in E_r = -E0 (R/r)^n: 1 cylindrical, 2 spherical", -10, 10}, [](Settings& x) -> auto& { return x.ring.deflector.field_index; }),
      at({"ring.deflector.edge", K::Choice, "hard", "", "deflector edge model"}, [](Settings& x) -> auto& { return x.ring.deflector.edge; }),
      at({"ring.deflector.fringe_length", K::Real, "0.05", "m", "length of each soft-edge ramp (edge = soft)", 0, 1e308,
       true}, [](Settings& x) -> auto& { return x.ring.deflector.fringe_length; }),
      at({"ring.ibs.model", K::Choice, "none", "",
       "intrabeam scattering: none, or nagaitsev (Bjorken-Mtingwa in Nagaitsev's form, no vertical dispersion): "
       "rates for the injected bunch (beam.intensity / ring.ibs.bunches particles, beam.transverse.emittance_x/_y, "
       "beam.momentum.sigma), recomputed as the bunch grows, applied as kicks and damping every turn"},
       [](Settings& x) -> auto& { return x.ring.ibs.model; }),
      at({"ring.ibs.coulomb_log", K::Real, "0", "1",
       "the Coulomb logarithm; 0: from the bunch (its Debye length and closest approach)", 0, 100},
       [](Settings& x) -> auto& { return x.ring.ibs.coulomb_log; }),
      at({"ring.ibs.bunches", K::Integer, "1", "1",
       "the bunches beam.intensity is shared among: each scatters within itself, beam.intensity / bunches particles",
       1, 1e9}, [](Settings& x) -> auto& { return x.ring.ibs.bunches; }),
      at({"ring.ibs.bunch_length", K::Real, "0", "m",
       "rms bunch length for the rates; 0: matched to beam.momentum.sigma, |eta| C sigma_delta / (2 pi Q_s)", 0, 1e6},
       [](Settings& x) -> auto& { return x.ring.ibs.bunch_length; }),
      at({"ring.rf.enabled", K::Boolean, "true", "", "RF cavity on"}, [](Settings& x) -> auto& { return x.ring.rf.enabled; }),
      at({"ring.rf.voltage", K::Real, "1890", "V", "RF peak voltage (assumption: the paper gives none)", 0, 1e308}, [](Settings& x) -> auto& { return x.ring.rf.voltage; }),
      at({"ring.rf.harmonic", K::Integer, "80", "1", "RF harmonic number h", 1, 1e9}, [](Settings& x) -> auto& { return x.ring.rf.harmonic; }),
      at({"ring.rf.frequency_offset", K::Real, "0", "1", "relative RF frequency error df/f"}, [](Settings& x) -> auto& { return x.ring.rf.frequency_offset; }),
      at({"ring.rf.noise.phase", K::Real, "0", "rad",
       "RF phase noise: the rms of its values (one per ring.rf.noise.stretch turns), added to every cavity's phase; "
       "0: none", 0, 10}, [](Settings& x) -> auto& { return x.ring.rf.noise.phase; }),
      at({"ring.rf.noise.phase_spectrum", K::Choice, "white", "",
       "the phase noise's spectrum: white (independent values) or pink (1/f over ring.rf.noise.octaves octaves)"},
       [](Settings& x) -> auto& { return x.ring.rf.noise.phase_spectrum; }),
      at({"ring.rf.noise.amplitude", K::Real, "0", "1",
       "RF amplitude noise: the rms relative voltage error, every cavity's voltage times (1 + a); 0: none", 0, 0.5},
       [](Settings& x) -> auto& { return x.ring.rf.noise.amplitude; }),
      at({"ring.rf.noise.amplitude_spectrum", K::Choice, "white", "", "the amplitude noise's spectrum: white or pink"},
       [](Settings& x) -> auto& { return x.ring.rf.noise.amplitude_spectrum; }),
      at({"ring.rf.noise.frequency", K::Real, "0", "1",
       "RF frequency noise: the rms of df/f, whose phase 2 pi h sum(df/f) over the turns adds to the RF phase; 0: none",
       0, 0.01}, [](Settings& x) -> auto& { return x.ring.rf.noise.frequency; }),
      at({"ring.rf.noise.frequency_spectrum", K::Choice, "white", "", "the frequency noise's spectrum: white or pink"},
       [](Settings& x) -> auto& { return x.ring.rf.noise.frequency_spectrum; }),
      at({"ring.rf.noise.stretch", K::Integer, "1", "turns",
       "turns each noise value holds (1: a new value every turn)", 1, 1e12},
       [](Settings& x) -> auto& { return x.ring.rf.noise.stretch; }),
      at({"ring.rf.noise.octaves", K::Integer, "20", "1",
       "pink noise's octaves: 1/f from f_rev / (stretch 2^octaves) to f_rev / (2 stretch)", 1, 40},
       [](Settings& x) -> auto& { return x.ring.rf.noise.octaves; }),
      at({"ring.imperfections.vertical_field", K::Real, "0", "T", "uniform vertical magnetic field over the ring"}, [](Settings& x) -> auto& { return x.ring.imperfections.vertical_field; }),
      at({"ring.imperfections.radial_field", K::Real, "0", "T", "uniform radial magnetic field over the ring"}, [](Settings& x) -> auto& { return x.ring.imperfections.radial_field; }),
      at({"ring.imperfections.vertical_field_spread", K::Real, "0", "T",
       "if > 0: the vertical field is redrawn uniformly in [vertical_field, vertical_field + spread] every controller "
       "period",
       0, 1e308}, [](Settings& x) -> auto& { return x.ring.imperfections.vertical_field_spread; }),
      at({"ring.errors.seed", K::Integer, "1", "1", "seed of the random misalignments (ring.errors.*_rms)", 0, 9.2e18}, [](Settings& x) -> auto& { return x.ring.errors.seed; }),
      at({"ring.errors.quadrupole.dx_rms", K::Real, "0", "m", "rms of a Gaussian horizontal offset of every quadrupole (one draw per magnet name)", 0, 0.1}, [](Settings& x) -> auto& { return x.ring.errors.quadrupole.dx_rms; }),
      at({"ring.errors.quadrupole.dy_rms", K::Real, "0", "m", "rms of a Gaussian vertical offset of every quadrupole", 0, 0.1}, [](Settings& x) -> auto& { return x.ring.errors.quadrupole.dy_rms; }),
      at({"ring.errors.quadrupole.roll_rms", K::Real, "0", "rad", "rms of a Gaussian roll of every quadrupole about s", 0, 0.1}, [](Settings& x) -> auto& { return x.ring.errors.quadrupole.roll_rms; }),
      at({"ring.errors.deflector.dx_rms", K::Real, "0", "m", "rms of a Gaussian radial offset of every deflector's electrodes", 0, 0.1}, [](Settings& x) -> auto& { return x.ring.errors.deflector.dx_rms; }),
      at({"ring.errors.deflector.tilt_rms", K::Real, "0", "rad", "rms of a Gaussian tilt (roll about s) of every deflector's electrodes: a vertical E", 0, 0.1}, [](Settings& x) -> auto& { return x.ring.errors.deflector.tilt_rms; }),
      at({"ring.errors.radial_field.amplitude", K::Real, "0", "T",
       "harmonic radial magnetic field B_x = amplitude cos(2 pi n s/C + phase), piecewise constant: its value at each "
       "element's centre over that element (elements' radial_field), beside the uniform ring.imperfections.radial_field"}, [](Settings& x) -> auto& { return x.ring.errors.radial_field.amplitude; }),
      at({"ring.errors.radial_field.harmonic", K::Integer, "1", "1", "the harmonic n of that field (0: uniform)", 0, 100000}, [](Settings& x) -> auto& { return x.ring.errors.radial_field.harmonic; }),
      at({"ring.errors.radial_field.phase", K::Real, "0", "rad", "the phase of that field at s = 0"}, [](Settings& x) -> auto& { return x.ring.errors.radial_field.phase; }),
      at({"ring.errors.radial_field.rms", K::Real, "0", "T", "rms of a Gaussian radial field B_x drawn for every element with a length (one draw per name, constant over it)", 0, 1}, [](Settings& x) -> auto& { return x.ring.errors.radial_field.rms; }),
      at({"ring.errors.drift.longitudinal_field_rms", K::Real, "0", "T", "rms of a Gaussian longitudinal field B_s drawn for every drift", 0, 1}, [](Settings& x) -> auto& { return x.ring.errors.drift.longitudinal_field_rms; }),
      at({"ring.errors.drift.potential_rms", K::Real, "0", "V", "rms of a Gaussian potential drawn for every drift (an E_s pair at its ends)", 0, 1e6}, [](Settings& x) -> auto& { return x.ring.errors.drift.potential_rms; }),
      at({"ring.errors.elements", K::String, "", "",
       "per-element errors (or any element parameter): NAME.PARAM=VALUE, comma-separated; NAME may end in * (every "
       "element whose name starts so), e.g. QF2.dy=1e-5,DEF0.tilt=1e-6,O0a.longitudinal_field=1e-9; applied after the "
       "random draws"}, [](Settings& x) -> auto& { return x.ring.errors.elements; }),
      at({"ring.knobs", K::String, "", "",
       "knob settings: KNOB=VALUE, comma-separated, any knob of the ring (a name it lacks is refused with the list), e.g. "
       "sextupole.qf=0.002,sextupole.qd=-0.001 (the two sextupole families); applied last, after ring.errors, over "
       "the keys that set the same knob"}, [](Settings& x) -> auto& { return x.ring.knobs; }),
      at({"ring.quadrupole.polarity", K::Choice, "normal", "",
       "normal or reversed: every quadrupole's gradient negated (QF <-> QD), the polarity flip of the EDM combinations"}, [](Settings& x) -> auto& { return x.ring.quadrupole.polarity; }),
      at({"ring.monitors", K::Boolean, "false", "",
       "hybrid696: a beam monitor at the end of every cell (beam means of orbit and spin per turn in run.h5)"}, [](Settings& x) -> auto& { return x.ring.monitors; }),
      at({"ring.aperture", K::Real, "0.1", "m", "a particle beyond |x| or |y| = aperture is lost", 0, 1e308, true}, [](Settings& x) -> auto& { return x.ring.aperture; }),
      at({"integrator.stages", K::Integer, "3", "1", "Gauss-Legendre stages: 1, 2, 3 = orbit and spin order 2, 4, 6", 1,
       3}, [](Settings& x) -> auto& { return x.integrator.stages; }),
      at({"integrator.deflector_steps", K::Integer, "1", "1", "steps per deflector", 1, 100000}, [](Settings& x) -> auto& { return x.integrator.deflector_steps; }),
      at({"integrator.magnet_steps", K::Integer, "1", "1", "steps per quadrupole (and per drift with stray fields)", 1,
       100000}, [](Settings& x) -> auto& { return x.integrator.magnet_steps; }),
      at({"integrator.fringe_steps", K::Integer, "16", "1", "steps per soft-edge ramp", 1, 100000}, [](Settings& x) -> auto& { return x.integrator.fringe_steps; }),
      at({"beam.particles", K::Integer, "74", "1", "number of particles", 1, 1e9}, [](Settings& x) -> auto& { return x.beam.particles; }),
      at({"beam.intensity", K::Real, "0", "1",
       "real particles the tracked ones stand for (beam.h5's BeamPhysics weight, totalCharge and chargeLive); 0 = "
       "one each", 0, 1e20}, [](Settings& x) -> auto& { return x.beam.intensity; }),
      at({"beam.momentum.sigma", K::Real, "1e-4", "1", "rms of the Gaussian delta = dp/p0", 0, 1}, [](Settings& x) -> auto& { return x.beam.momentum.sigma; }),
      at({"beam.momentum.cut", K::Real, "2", "sigma", "truncation of the Gaussian", 0, 1e3, true}, [](Settings& x) -> auto& { return x.beam.momentum.cut; }),
      at({"beam.momentum.distribution",
       K::Choice,
       "quantile",
       "",
       "quantile (deterministic quantiles of the truncated Gaussian) or random (seeded)"}, [](Settings& x) -> auto& { return x.beam.momentum.distribution; }),
      at({"beam.longitudinal.distribution", K::Choice, "delta_only", "",
       "delta_only: every particle at tau = 0 with its delta from beam.momentum.*; gaussian: (tau, delta) drawn "
       "(seeded) from a 2D Gaussian of rms beam.momentum.sigma in delta, cut at beam.momentum.cut in amplitude, and "
       "of rms length beam.longitudinal.bunch_length, or matched to the RF bucket when that is 0"},
       [](Settings& x) -> auto& { return x.beam.longitudinal.distribution; }),
      at({"beam.longitudinal.bunch_length", K::Real, "0", "m",
       "rms bunch length sigma_z of the gaussian distribution (tau = z / beta0), upright; 0: matched (the "
       "bucket's linear ellipse at s = 0)", 0, 1e6},
       [](Settings& x) -> auto& { return x.beam.longitudinal.bunch_length; }),
      at({"beam.momentum.delta", K::Real, "1e-4", "1", "delta of the single particle when beam.particles = 1", -0.1, 0.1}, [](Settings& x) -> auto& { return x.beam.momentum.delta; }),
      at({"beam.transverse.radius", K::Real, "0", "m", "uniform-disk radius of random initial (x, y); 0 = on the orbit", 0,
       1}, [](Settings& x) -> auto& { return x.beam.transverse.radius; }),
      at({"beam.transverse.emittance_x", K::Real, "0", "m rad",
       "rms geometric emittance of a Gaussian (x, px) from the Twiss functions at s = 0 (0 = none)", 0, 1}, [](Settings& x) -> auto& { return x.beam.transverse.emittance_x; }),
      at({"beam.transverse.emittance_y", K::Real, "0", "m rad", "same for (y, py)", 0, 1}, [](Settings& x) -> auto& { return x.beam.transverse.emittance_y; }),
      at({"beam.transverse.normalized_emittance_x", K::Real, "0", "m rad",
       "rms normalised emittance beta gamma eps_x, instead of beam.transverse.emittance_x (not both)", 0, 1},
       [](Settings& x) -> auto& { return x.beam.transverse.normalized_emittance_x; }),
      at({"beam.transverse.normalized_emittance_y", K::Real, "0", "m rad", "same for y", 0, 1},
       [](Settings& x) -> auto& { return x.beam.transverse.normalized_emittance_y; }),
      at({"beam.transverse.distribution", K::Choice, "gaussian", "",
       "the transverse distribution of an emittance: gaussian in each plane, or waterbag (uniform in the 4D "
       "ellipsoid of the two emittances; the same rms emittances, no tails)"},
       [](Settings& x) -> auto& { return x.beam.transverse.distribution; }),
      at({"beam.transverse.mismatch", K::Real, "1", "1",
       "the beam's Twiss beta and alpha at s = 0 are the ring's times this factor F (the same emittance): 1 = "
       "matched; F != 1 filaments to (F + 1/F)/2 times the emittance", 0, 1e6, true},
       [](Settings& x) -> auto& { return x.beam.transverse.mismatch; }),
      at({"beam.pilot.particles", K::Integer, "0", "1",
       "particles of a pilot bunch (0: none): tracked in the ring beside the beam, built as the beam is but with "
       "the factors below, and read apart by the polarimeter (its own <s_x>): the second signal of "
       "control.scheme = response_matrix; summary.json and run.h5 report it as the beam 'pilot'", 0, 1e9},
       [](Settings& x) -> auto& { return x.beam.pilot.particles; }),
      at({"beam.pilot.emittance_x_factor", K::Real, "1", "1", "the pilot bunch's emittance_x over the beam's", 0, 1e6},
       [](Settings& x) -> auto& { return x.beam.pilot.emittance_x_factor; }),
      at({"beam.pilot.emittance_y_factor", K::Real, "1", "1", "the pilot bunch's emittance_y over the beam's", 0, 1e6},
       [](Settings& x) -> auto& { return x.beam.pilot.emittance_y_factor; }),
      at({"beam.pilot.momentum_spread_factor", K::Real, "1", "1",
       "the pilot bunch's beam.momentum.sigma over the beam's", 0, 1e6},
       [](Settings& x) -> auto& { return x.beam.pilot.momentum_spread_factor; }),
      at({"beam.launch",
       K::Choice,
       "design",
       "",
       "design: start on the design orbit; closed_orbit: on each particle's own off-momentum closed orbit"}, [](Settings& x) -> auto& { return x.beam.launch; }),
      at({"beam.direction", K::Choice, "cw", "",
       "the beam(s) stored: cw (the ring's own direction), ccw (counter-clockwise: the same electric fields, the "
       "magnetic forces reversed, the sequence in reverse order) or both, tracked together; results in the lab frame, "
       "s_y up"}, [](Settings& x) -> auto& { return x.beam.direction; }),
      at({"beam.spin",
       K::Choice,
       "longitudinal",
       "",
       "initial spin direction"}, [](Settings& x) -> auto& { return x.beam.spin; }),
      at({"beam.seed", K::Integer, "1", "1", "seed of every random draw", 0, 9.2e18}, [](Settings& x) -> auto& { return x.beam.seed; }),
      at({"beam.file", K::String, "", "",
       "openPMD particle file (BeamPhysics, e.g. a run's beam.h5, Bmad's or ImpactX's) to start from, relative to "
       "the scenario: replaces the generated beam (beam.particles must equal its count)"}, [](Settings& x) -> auto& { return x.beam.file; }),
      at({"beam.file_iteration", K::Integer, "-1", "1", "the iteration of beam.file to start from; -1 = its last", -1, 9.2e18}, [](Settings& x) -> auto& { return x.beam.file_iteration; }),
      at({"tracking.duration", K::Real, "0.02", "s", "storage time to simulate", 0, 1e6, true}, [](Settings& x) -> auto& { return x.tracking.duration; }),
      at({"tracking.threads", K::Integer, "0", "1", "OpenMP threads (0 = all cores)", 0, 4096}, [](Settings& x) -> auto& { return x.tracking.threads; }),
      at({"tracking.fit_start", K::Real, "-1", "1",
       "fraction of the run before the spin-rate fit starts; -1 = auto (0, or 0.5 with the PID on)", -1, 0.99}, [](Settings& x) -> auto& { return x.tracking.fit_start; }),
      at({"tracking.rate_fit",
       K::Choice,
       "auto",
       "",
       "spin-rate fit: linear (theta = a + w t), synchrotron (theta = a + w t + c tau: removes the synchrotron "
       "oscillation), auto (synchrotron with RF on)"}, [](Settings& x) -> auto& { return x.tracking.rate_fit; }),
      at({"tracking.vertical_rate_fit",
       K::Choice,
       "slope",
       "",
       "vertical spin rate: slope (ds_y/dt, the least-squares slope of s_y against time, what a polarimeter "
       "sees), coupled (b of s_y = a + b I_s + c I_x, the vertical rate of a longitudinal spin; warned about where "
       "it cannot be told from the in-plane motion: docs/theory.md, \"The vertical spin rate\")"},
       [](Settings& x) -> auto& { return x.tracking.vertical_rate_fit; }),
      at({"tracking.mode", K::Choice, "element", "",
       "element: every element integrated every turn; map: the static stretches between the RF cavities and the "
       "observers' cuts replaced by their Taylor maps of orbit and spin (docs/theory.md, \"Map mode\")"}, [](Settings& x) -> auto& { return x.tracking.mode; }),
      checked(at({"tracking.pace", K::String, "as_fast_as_possible", "",
                  "as_fast_as_possible; real_time: each turn ends no earlier than its time on the beam's clock "
                  "after the start (T_rev per turn), each controller period on time; or a factor F > 0 (simulated "
                  "seconds per wall second). summary.json reports real_time_factor and, when paced, the lag behind "
                  "that clock"},
                 [](Settings& x) -> auto& { return x.tracking.pace; }),
              +[](const std::string& t) -> std::string {
                try {
                  pace_factor(t, "");
                } catch (const InputError&) {
                  return "as_fast_as_possible, real_time or a number > 0";
                }
                return "";
              }),
      at({"tracking.map.order", K::Integer, "3", "1",
       "truncation order of the maps (docs/performance.md: order against accuracy and cost)", 1, 5}, [](Settings& x) -> auto& { return x.tracking.map.order; }),
      at({"tracking.map.form", K::Choice, "symplectic", "",
       "each map through its Taylor series' generating function (symplectic: the betatron actions do not drift; "
       "a solve per map pass, 1.6 times the cost at order 3) or as the truncated Taylor series itself (taylor: "
       "its actions drift, 3e-6 to 3e-3 relative over 1e8 turns at 1 cm; docs/theory.md, \"Map mode\", and "
       "docs/performance.md, \"Symplectic form\")"},
       [](Settings& x) -> auto& { return x.tracking.map.form; }),
      at({"tracking.map.tolerance", K::Real, "1e-7", "rad/s",
       "the shadow check of map mode: the beam's extremes tracked 256 turns with the maps and element by element "
       "as the run starts; their in-plane and vertical spin rates may differ by at most this (and their orbits by "
       "1e-6 relative), or the check fails (docs/theory.md, \"Map mode\")",
       1e-15, 1.0}, [](Settings& x) -> auto& { return x.tracking.map.tolerance; }),
      at({"tracking.map.outside", K::Choice, "stop", "",
       "a failed shadow check, or a particle that starts a map outside the box the shadows covered: stop (exit 2, "
       "saying which) or warn (counted in summary.json map.outside_domain and warned about)"},
       [](Settings& x) -> auto& { return x.tracking.map.outside; }),
      at({"tracking.map.knob_nodes", K::Integer, "5", "1",
       "Chebyshev nodes per knob box: the maps are built at each and interpolated at the knobs' values", 1, 16}, [](Settings& x) -> auto& { return x.tracking.map.knob_nodes; }),
      at({"tracking.map.knob_width", K::Real, "0.005", "knob unit",
       "half-width of the box about its value in which a loop-driven knob (the sextupoles: T/m^2) moves the maps "
       "without a new build; leaving it rebuilds them there (counted in summary.json map.rebuilds_knob)", 0, 1e308, true}, [](Settings& x) -> auto& { return x.tracking.map.knob_width; }),
      at({"tracking.memory_limit", K::Real, "0", "GiB",
       "memory a run may use; a run estimated to need more is refused before it starts (0 = 80 % of the "
       "machine's memory)", 0, 1e6}, [](Settings& x) -> auto& { return x.tracking.memory_limit; }),
      at({"control.pid.enabled", K::Boolean, "true", "", "PID sextupole feedback (the paper's headline study)"}, [](Settings& x) -> auto& { return x.control.pid.enabled; }),
      at({"control.pid.knob", K::String, "sextupole.strength", "",
       "knob the loop drives (hybrid696: sextupole.strength, sextupole.qf, sextupole.qd)"}, [](Settings& x) -> auto& { return x.control.pid.knob; }),
      at({"control.pid.kp", K::Real, "300", "T/m^2/rad", "proportional gain K_P"}, [](Settings& x) -> auto& { return x.control.pid.kp; }),
      at({"control.pid.ki", K::Real, "0", "T/m^2/(rad s)", "integral gain K_I"}, [](Settings& x) -> auto& { return x.control.pid.ki; }),
      at({"control.pid.kd", K::Real, "300", "T/m^2 s/rad", "derivative gain K_D"}, [](Settings& x) -> auto& { return x.control.pid.kd; }),
      at({"control.pid.period", K::Real, "1e-4", "s", "controller period tau (rounded to whole turns)", 0, 1e6, true}, [](Settings& x) -> auto& { return x.control.pid.period; }),
      at({"control.pid.form",
       K::Choice,
       "positional",
       "",
       "positional (k_s = k_s0 + R), incremental (velocity form of the same law), accumulate (k_s += R each period)"}, [](Settings& x) -> auto& { return x.control.pid.form; }),
      at({"control.pid.derivative",
       K::Choice,
       "error",
       "",
       "e_diff from the error or from the measurement"}, [](Settings& x) -> auto& { return x.control.pid.derivative; }),
      at({"control.pid.derivative_form",
       K::Choice,
       "difference",
       "",
       "e_diff = e_n - e_n-1 (difference: K_D in T/m^2/rad; reproduces the paper) or (e_n - e_n-1)/tau (rate: K_D in "
       "T/m^2 s/rad)"}, [](Settings& x) -> auto& { return x.control.pid.derivative_form; }),
      at({"control.pid.output_min", K::Real, "-1e300", "T/m^2", "lower limit of the set k_s (paper sign)"}, [](Settings& x) -> auto& { return x.control.pid.output_min; }),
      at({"control.pid.output_max", K::Real, "1e300", "T/m^2", "upper limit of the set k_s (paper sign)"}, [](Settings& x) -> auto& { return x.control.pid.output_max; }),
      at({"control.pid.anti_windup", K::Boolean, "true", "", "stop integrating into an output limit"}, [](Settings& x) -> auto& { return x.control.pid.anti_windup; }),
      at({"control.pid.check_sign", K::Boolean, "true", "",
       "estimate d(rate)/dk_s at start and warn when the gains give positive feedback"}, [](Settings& x) -> auto& { return x.control.pid.check_sign; }),
      at({"control.pid2.enabled", K::Boolean, "false", "", "a second sextupole family with its own loop"}, [](Settings& x) -> auto& { return x.control.pid2.enabled; }),
      at({"control.pid2.knob", K::String, "sextupole.qd", "", "knob of the second family"}, [](Settings& x) -> auto& { return x.control.pid2.knob; }),
      at({"control.pid2.kp", K::Real, "0", "T/m^2/rad", "K_P of the second family"}, [](Settings& x) -> auto& { return x.control.pid2.kp; }),
      at({"control.pid2.ki", K::Real, "0", "T/m^2/(rad s)", "K_I of the second family"}, [](Settings& x) -> auto& { return x.control.pid2.ki; }),
      at({"control.pid2.kd", K::Real, "0", "T/m^2 s/rad", "K_D of the second family"}, [](Settings& x) -> auto& { return x.control.pid2.kd; }),
      at({"control.pid2.output_min", K::Real, "-1e300", "T/m^2",
       "lower limit of the second family's set value (control.pid.output_min is the first's)"},
       [](Settings& x) -> auto& { return x.control.pid2.output_min; }),
      at({"control.pid2.output_max", K::Real, "1e300", "T/m^2", "upper limit of the second family's set value"},
       [](Settings& x) -> auto& { return x.control.pid2.output_max; }),
      at({"control.scheme", K::Choice, "one_signal", "",
       "one_signal: every family's PID acts on the beam's <s_x> (the paper's loop, control.pid and control.pid2); "
       "response_matrix: one signal per family, the beam's <s_x> and the pilot bunch's (beam.pilot.*), decoupled "
       "by the inverse of their response to the families, so that family f's PID sees the error of signal f "
       "alone (docs/theory.md, \"Several families\")"},
       [](Settings& x) -> auto& { return x.control.scheme; }),
      at({"control.response.matrix", K::String, "", "rad/s per knob unit",
       "control.scheme = response_matrix: d(rate of signal b)/d(knob of family f), rows b (beam, pilot) "
       "separated by ';', columns f (control.pid's knob, control.pid2's); empty: measured as "
       "control.response.measure says"},
       [](Settings& x) -> auto& { return x.control.response.matrix; }),
      at({"control.response.measure", K::Choice, "test_runs", "",
       "how an empty control.response.matrix is measured: test_runs, at set-up, in runs of their own with every "
       "loop off (each family stepped by +-control.response.step, each bunch's <s_x> fitted against time); "
       "lock_in, in the fill itself: the loops open at injection while every family is dithered by "
       "+-control.response.step in a square wave of its own (family f's flips every 2^f test times, orthogonal "
       "to the others'), each signal's per-period rate fitted on the applied knobs, then the loops close from the "
       "knobs' start values (docs/theory.md, \"Several families\")"},
       [](Settings& x) -> auto& { return x.control.response.measure; }),
      at({"control.response.step", K::Real, "1e-4", "knob unit",
       "each family's step in the test runs, or the amplitude of its dither (lock_in)", 1e-12, 1e3},
       [](Settings& x) -> auto& { return x.control.response.step; }),
      at({"control.response.test_time", K::Real, "0", "s",
       "the length of each test run, or the dither's shortest half period (lock_in, rounded up to whole "
       "controller periods); 0: two synchrotron periods, or 1000 turns without RF", 0, 1e3},
       [](Settings& x) -> auto& { return x.control.response.test_time; }),
      at({"control.response.cycles", K::Integer, "2", "1",
       "lock_in: the dither's cycles before the loops close (a cycle: 2^families test times)", 1, 1000},
       [](Settings& x) -> auto& { return x.control.response.cycles; }),
      at({"control.polarimeter.noise", K::Real, "0", "rad", "rms Gaussian noise on each <s_x> measurement", 0, 1}, [](Settings& x) -> auto& { return x.control.polarimeter.noise; }),
      at({"control.polarimeter.beam", K::Choice, "auto", "",
       "the beam whose <s_x> the polarimeter (and the sextupole loop) reads: cw, ccw, mean (both beams' particles "
       "together), auto (cw if stored, else ccw)"}, [](Settings& x) -> auto& { return x.control.polarimeter.beam; }),
      at({"control.polarimeter.window",
       K::Choice,
       "cumulative",
       "",
       "<s_x> averaged cumulatively since injection (reproduces the paper) or over each period"}, [](Settings& x) -> auto& { return x.control.polarimeter.window; }),
      at({"control.polarimeter.noise_placement",
       K::Choice,
       "measurement",
       "",
       "where the noise enters: on each measurement of the window's <s_x> at every update, or on each period's "
       "<s_x> before the window averages it (the paper's section 5: it then averages down in a cumulative window)"}, [](Settings& x) -> auto& { return x.control.polarimeter.noise_placement; }),
      at({"control.polarimeter.model", K::Choice, "gaussian", "",
       "gaussian: <s_x> plus Gaussian noise (control.polarimeter.noise); counting: a polarimeter that counts "
       "scattering events off a target in four counters, the beam decaying as it is extracted onto the target"}, [](Settings& x) -> auto& { return x.control.polarimeter.model; }),
      at({"control.polarimeter.lifetime", K::Real, "1000", "s",
       "counting: the beam's lifetime by the extraction onto the target (the intensity falls as exp(-t/lifetime))", 1e-6, 1e12}, [](Settings& x) -> auto& { return x.control.polarimeter.lifetime; }),
      at({"control.polarimeter.efficiency", K::Real, "0.01", "1", "counting: counted events per extracted particle, the four counters together", 1e-12, 1}, [](Settings& x) -> auto& { return x.control.polarimeter.efficiency; }),
      at({"control.polarimeter.analysing_power", K::Real, "0.6", "1", "counting: the analysing power A of the scattering", 1e-6, 1}, [](Settings& x) -> auto& { return x.control.polarimeter.analysing_power; }),
      at({"control.polarimeter.analysing_power_table", K::String, "", "deg, 1, any",
       "counting: A(theta) instead of one analysing power, rows 'theta A dsigma/dOmega' separated by ';' (theta "
       "the lab scattering angle in degrees, rising; the cross section in any unit, only its ratios count; both "
       "linear between rows): each table interval inside control.polarimeter.acceptance is a bin of the counters, "
       "counted with its own mean A, and the bins' counts are combined with the weights that minimise the "
       "estimate's error (docs/theory.md, \"A polarimeter that counts\"); empty: control.polarimeter.analysing_power"},
       [](Settings& x) -> auto& { return x.control.polarimeter.analysing_power_table; }),
      at({"control.polarimeter.acceptance", K::String, "", "deg",
       "counting, with control.polarimeter.analysing_power_table: the counters' polar-angle range 'theta_min "
       "theta_max', inside the table; empty: the table's whole range"},
       [](Settings& x) -> auto& { return x.control.polarimeter.acceptance; }),
      at({"control.polarimeter.update_error", K::Real, "0", "rad",
       "counting, period window: the loop acts only once the counts gathered since its last update measure <s_x> "
       "to this error or better, holding the knobs until then (a period that lengthens as the beam is used up); "
       "0: every period", 0, 1}, [](Settings& x) -> auto& { return x.control.polarimeter.update_error; }),
      at({"control.actuator.hysteresis_width", K::Real, "0", "T/m^2", "half-width w of the hysteresis loop", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.hysteresis_width; }),
      at({"control.actuator.saturation", K::Real, "0", "T/m^2",
       "k_sat of the saturating curve k_sat tanh(k/k_sat) (0 = linear)", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.saturation; }),
      at({"control.actuator.ripple_amplitude", K::Real, "0", "T/m^2", "power-supply ripple amplitude on k_s", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.ripple_amplitude; }),
      at({"control.actuator.ripple_frequency", K::Real, "5000", "Hz", "ripple frequency", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.ripple_frequency; }),
      at({"control.actuator.delay", K::Real, "0", "s", "delay of the set value (rounded to whole periods)", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.delay; }),
      at({"control.ramp.file", K::String, "", "",
       "CSV time,knob,value (s, knob unit): piecewise-linear ramps of any knobs not driven by a loop, relative to "
       "the scenario"}, [](Settings& x) -> auto& { return x.control.ramp.file; }),
      at({"control.actuator.slew_rate", K::Real, "0", "T/m^2/s", "slew-rate limit of k_s (0 = none)", 0, 1e308}, [](Settings& x) -> auto& { return x.control.actuator.slew_rate; }),
      at({"output.checkpoint_interval", K::Real, "600", "s", "wall time between checkpoints", 0, 1e9, true}, [](Settings& x) -> auto& { return x.output.checkpoint_interval; }),
      at({"output.hdf5", K::Boolean, "true", "", "write run.h5 with the per-turn data"}, [](Settings& x) -> auto& { return x.output.hdf5; }),
      at({"output.figures", K::Boolean, "true", "",
       "draw the standard figures (sextant plot) when a run or scan finishes (needs python3-matplotlib)"}, [](Settings& x) -> auto& { return x.output.figures; }),
      at({"output.record_stride", K::Integer, "0", "turns",
       "per-particle spin, x and delta in run.h5 every this many turns; 0 = auto (every turn up to 20000 turns, "
       "else at most 20000 records)",
       0, 1e12}, [](Settings& x) -> auto& { return x.output.record_stride; }),
      at({"output.openpmd", K::Boolean, "false", "",
       "write beam.h5: the beam (orbit and spin) as openPMD 2.0 with the BeamPhysics extension at injection, every "
       "output.openpmd_every turns and at the end"}, [](Settings& x) -> auto& { return x.output.openpmd; }),
      at({"output.openpmd_encoding", K::Choice, "group", "",
       "group: beam.h5 holds every snapshot (openPMD groupBased); file: one file per snapshot, beam_TURN.h5 "
       "(fileBased: what openPMD-beamphysics' ParticleGroup(FILE) reads)"},
       [](Settings& x) -> auto& { return x.output.openpmd_encoding; }),
      at({"output.openpmd_every", K::Integer, "0", "turns", "beam.h5 snapshots every this many turns; 0 = injection and end only", 0, 1e12}, [](Settings& x) -> auto& { return x.output.openpmd_every; }),
  };
  return s;
}

namespace {
const KeySpec* find_spec(const std::string& key) {
  for (const auto& k : scenario_schema())
    if (k.key == key) return &k;
  return nullptr;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string expected(const KeySpec& k) {
  std::ostringstream o;
  switch (k.type) {
    case KeySpec::Real:
      o << "a finite number";
      break;
    case KeySpec::Integer:
      o << "an integer";
      break;
    case KeySpec::Boolean:
      o << "true or false";
      break;
    case KeySpec::String:
      o << "a string";
      break;
    case KeySpec::Choice: {
      o << "one of";
      for (const auto& c : k.choices) o << " '" << c << "'";
      return o.str();
    }
  }
  if (k.min > -1e307) o << (k.min_exclusive ? " > " : " >= ") << k.min;
  if (k.max < 1e307) o << " and <= " << k.max;
  if (!k.unit.empty() && k.unit != "1") o << " (" << k.unit << ")";
  return o.str();
}

// Checks text against the spec; returns the canonical text or throws.
std::string validate(const KeySpec& k, const std::string& text, const std::string& where) {
  auto fail = [&](const std::string& why) -> std::string {
    throw InputError(where + ": key '" + k.key + "' expects " + expected(k) + ", got '" + text + "'" +
                     (why.empty() ? "" : " (" + why + ")"));
  };
  switch (k.type) {
    case KeySpec::Real: {
      double v = 0;
      try {
        v = YAML::Load(text).as<double>();
      } catch (...) {
        return fail("not a number");
      }
      if (!std::isfinite(v)) return fail("not finite");
      if (v < k.min || (k.min_exclusive && v == k.min) || v > k.max) return fail("out of range");
      std::ostringstream o;
      o.precision(17);
      o << v;
      return o.str();
    }
    case KeySpec::Integer: {
      long long v = 0;
      try {
        v = YAML::Load(text).as<long long>();
      } catch (...) {
        return fail("not an integer");
      }
      if (static_cast<double>(v) < k.min || static_cast<double>(v) > k.max) return fail("out of range");
      return std::to_string(v);
    }
    case KeySpec::Boolean: {
      try {
        return YAML::Load(text).as<bool>() ? "true" : "false";
      } catch (...) {
        return fail("");
      }
    }
    case KeySpec::String:
      if (k.check)
        if (const std::string why = k.check(text); !why.empty()) return fail(why);
      return text;
    case KeySpec::Choice:
      if (std::find(k.choices.begin(), k.choices.end(), text) == k.choices.end()) return fail("");
      return text;
  }
  return text;
}

void walk(const YAML::Node& node, const std::string& prefix, const std::string& file,
          std::map<std::string, std::string>& values, std::map<std::string, std::string>& origins) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string name = it->first.as<std::string>();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const YAML::Node v = it->second;  // a copy: the iterator yields a temporary
    const std::string where = file + ":" + std::to_string(it->first.Mark().line + 1);
    if (v.IsMap()) {
      bool is_prefix = false;
      for (const auto& k : scenario_schema())
        if (k.key.rfind(key + ".", 0) == 0) is_prefix = true;
      if (!is_prefix) {
        const std::string dym = did_you_mean(key);
        throw InputError(where + ": unknown section '" + key + "'" +
                         (dym.empty() ? "" : "; did you mean '" + dym + "'?"));
      }
      walk(v, key, file, values, origins);
      continue;
    }
    const KeySpec* spec = find_spec(key);
    if (!spec) {
      const std::string dym = did_you_mean(key);
      throw InputError(where + ": unknown key '" + key + "'" + (dym.empty() ? "" : "; did you mean '" + dym + "'?"));
    }
    if (!v.IsScalar())
      throw InputError(where + ": key '" + key + "' expects " + expected(*spec) + ", got a list or null");
    values[key] = validate(*spec, v.Scalar(), where);
    origins[key] = where;
  }
}
}  // namespace

std::string did_you_mean(const std::string& key) {
  std::string best;
  std::size_t bestd = 1000;
  for (const auto& k : scenario_schema()) {
    std::size_t d = edit_distance(key, k.key);
    // Also compare the last component alone (a key put in the wrong section).
    const auto dot = key.rfind('.');
    const auto kdot = k.key.rfind('.');
    if (dot != std::string::npos && kdot != std::string::npos && key.substr(dot) == k.key.substr(kdot))
      d = std::min<std::size_t>(d, 2);
    if (d < bestd) {
      bestd = d;
      best = k.key;
    }
  }
  return bestd <= std::max<std::size_t>(3, key.size() / 4) ? best : "";
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets, const std::string& sets_origin) {
  return path.empty() ? load_scenario_text(std::nullopt, "", sets, sets_origin)
                      : load_scenario_text(read_text_file(path, "scenario file"), path, sets, sets_origin);
}

Scenario load_scenario_text(const std::optional<std::string>& text, const std::string& path,
                            const std::vector<std::string>& sets, const std::string& sets_origin) {
  Scenario sc;
  for (const auto& k : scenario_schema()) {
    sc.values_[k.key] = k.default_value;
    sc.origins_[k.key] = "default";
  }
  if (text) {
    const YAML::Node root = parse_yaml_document(*text, path);
    if (root.IsNull()) {
      // An empty file is the default scenario.
    } else if (!root.IsMap()) {
      throw InputError(path + ":1: a scenario must be a mapping of sections (ring:, beam:, ...)");
    } else {
      try {
        walk(root, "", path, sc.values_, sc.origins_);
      } catch (const YAML::Exception& e) {  // a node of a shape no rule names: still bad input
        throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
      }
    }
    sc.source_file = path;
    const auto slash = path.rfind('/');
    sc.source_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  }
  for (const auto& k : scenario_schema()) sc.store(k);
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError(sets_origin + " " + s + ": expected KEY=VALUE (for example ring.sextupole.strength=-0.0013)");
    sc.set(s.substr(0, eq), s.substr(eq + 1), sets_origin);
  }
  // A preset's own defaults for the keys the scenario leaves out (so that the resolved
  // scenario a run writes holds them).
  if (const RingPreset* p = find_ring_preset(sc.settings().ring.preset.str()))
    for (const auto& [key, value] : p->key_defaults)
      if (sc.origin(key) == "default") sc.set(key, value, "ring.preset " + std::string(p->name));
  return sc;
}

void Scenario::store(const KeySpec& k) {
  const std::string& v = values_.at(k.key);
  std::visit(
      [&](auto f) {
        using F = decltype(f);
        if constexpr (std::is_same_v<F, std::monostate>) {
          throw std::logic_error("scenario schema: key '" + k.key + "' has no field in Settings");
        } else {
          auto& x = f(settings_);
          using T = std::decay_t<decltype(x)>;
          if constexpr (std::is_same_v<T, double>)
            x = validated_real(v);
          else if constexpr (std::is_same_v<T, int64_t>)
            x = std::stoll(v);
          else if constexpr (std::is_same_v<T, bool>)
            x = v == "true";
          else if constexpr (std::is_same_v<T, ChoiceBase>)
            x.set(v);
          else
            x = v;
        }
      },
      k.field);
}

Scenario Scenario::from_settings(const Settings& st) {
  Scenario sc = load_scenario("", {});
  Settings copy = st;  // the accessors take a mutable Settings
  for (const auto& k : scenario_schema()) {
    std::string text;
    std::visit(
        [&](auto f) {
          if constexpr (!std::is_same_v<decltype(f), std::monostate>) {
            const auto& x = f(copy);
            using T = std::decay_t<decltype(x)>;
            std::ostringstream o;
            if constexpr (std::is_same_v<T, double>) {
              o.precision(17);
              o << x;
            } else if constexpr (std::is_same_v<T, bool>) {
              o << (x ? "true" : "false");
            } else if constexpr (std::is_same_v<T, ChoiceBase>) {
              o << x.str();
            } else {
              o << x;
            }
            text = o.str();
          }
        },
        k.field);
    if (k.type == KeySpec::Real && validated_real(text) == validated_real(sc.values_.at(k.key))) continue;
    if (text != sc.values_.at(k.key)) sc.set(k.key, text, "settings");
  }
  return sc;
}

const std::string& Scenario::key_of(const void* field) const {
  Settings& s = const_cast<Settings&>(settings_);  // the accessors only take addresses here
  for (const auto& k : scenario_schema()) {
    const void* a = std::visit(
        [&](auto f) -> const void* {
          if constexpr (std::is_same_v<decltype(f), std::monostate>)
            return nullptr;
          else
            return static_cast<const void*>(&f(s));
        },
        k.field);
    if (a == field) return k.key;
  }
  throw std::logic_error("Scenario::key_of: not a field of this scenario's settings()");
}

std::string Scenario::where(const void* field) const {
  const std::string& k = key_of(field);
  return origin(k) + ": key '" + k + "'";
}

void Scenario::set(const std::string& key, const std::string& text, const std::string& origin) {
  const KeySpec* spec = find_spec(key);
  if (!spec) {
    const std::string dym = did_you_mean(key);
    throw InputError(origin + " " + key + ": unknown key '" + key + "'" +
                     (dym.empty() ? "" : "; did you mean '" + dym + "'?"));
  }
  values_[key] = validate(*spec, text, origin + " " + key);
  origins_[key] = origin;
  store(*spec);
}

double Scenario::real(const std::string& key) const { return validated_real(values_.at(key)); }
int64_t Scenario::integer(const std::string& key) const { return std::stoll(values_.at(key)); }
bool Scenario::boolean(const std::string& key) const { return values_.at(key) == "true"; }
const std::string& Scenario::str(const std::string& key) const { return values_.at(key); }
const std::string& Scenario::origin(const std::string& key) const { return origins_.at(key); }

namespace {
// A YAML double-quoted scalar that reads back as `v` (quotes, backslashes and control
// characters escaped).
std::string yaml_quoted(const std::string& v) {
  std::string o = "\"";
  for (const unsigned char c : v) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c == '\n') {
      o += "\\n";
    } else if (c == '\t') {
      o += "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      o += b;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}
}  // namespace

std::string Scenario::to_yaml(bool with_comments) const {
  // Keys grouped by section, sections in the order the schema first names them: a
  // section written twice would read back with its second half dropped.
  std::vector<const KeySpec*> order;
  for (const auto& k : scenario_schema()) order.push_back(&k);
  std::map<std::string, std::size_t> first;  // each section prefix's first position
  for (std::size_t i = 0; i < order.size(); ++i) {
    const std::string& key = order[i]->key;
    for (std::size_t d = key.find('.'); d != std::string::npos; d = key.find('.', d + 1))
      first.emplace(key.substr(0, d), i);
  }
  // A key's place: the first positions of its sections, outermost first, then its own
  // (a section sits where its first key is, a key directly in a section where it is
  // itself). Compared lexicographically: a strict weak order (the comparison that let a
  // key directly in a section tie with every subsection's keys was not one, and put a
  // subsection in two places once a new subsection came first).
  std::map<const KeySpec*, std::vector<std::size_t>> place;
  for (std::size_t i = 0; i < order.size(); ++i) {
    std::vector<std::size_t> r;
    const std::string& key = order[i]->key;
    for (std::size_t d = key.find('.'); d != std::string::npos; d = key.find('.', d + 1))
      r.push_back(first.at(key.substr(0, d)));
    r.push_back(i);
    place[order[i]] = r;
  }
  std::sort(order.begin(), order.end(),
            [&](const KeySpec* a, const KeySpec* b) { return place.at(a) < place.at(b); });
  std::ostringstream o;
  std::vector<std::string> open;  // current section path
  for (const KeySpec* kp : order) {
    const KeySpec& k = *kp;
    std::vector<std::string> parts;
    std::stringstream ss(k.key);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    std::size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    open.resize(common);
    for (std::size_t i = common; i + 1 < parts.size(); ++i) {
      o << std::string(2 * i, ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    const std::string& v = values_.at(k.key);
    std::string shown = v;
    if (k.type == KeySpec::String) shown = yaml_quoted(v);
    o << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << shown;
    if (with_comments) {
      o << "  # ";
      if (!k.unit.empty() && k.unit != "1") o << "[" << k.unit << "] ";
      o << k.doc;
    }
    o << "\n";
  }
  return o.str();
}
}  // namespace sextant
