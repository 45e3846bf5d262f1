#include "sextant/app/summary_table.hpp"

#include <cmath>
#include <limits>

#include "sextant/run/beam_run.hpp"

namespace sextant {

namespace {
using K = ColumnKind;
using O = RunOutcome;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Complete: tracked to the end, every beam with a particle left and no non-finite one.
bool complete(const O& o) {
  bool c = !o.result.interrupted;
  for (const BeamResult* b : o.result.beams()) c = c && b->lost < b->particles.size() && b->nonfinite == 0;
  return c;
}
// tracking.pace other than as_fast_as_possible: the pace_* rows.
bool paced(const O& o) { return o.pacer && o.pacer->factor() > 0; }
bool two_beams(const O& o) {
  const TwoBeamFigures t = two_beam_figures(o.result);
  return t.cw && t.ccw;
}
}  // namespace

const std::vector<Column<O>>& summary_columns() {
  // {name, unit, meaning, kind, value, text, per_family (unused), set (unused), present}
  static const std::vector<Column<O>> c = {
      {"spin_rate_mean", "rad/s", "mean in-plane spin rate of the first beam's particles (null: none has a rate)",
       K::Real, [](const O& o, std::size_t) { return o.result.spin_rate_mean; }},
      {"spin_rate_rms", "rad/s", "rms of the first beam's in-plane spin rates", K::Real,
       [](const O& o, std::size_t) { return o.result.spin_rate_rms; }},
      {"spin_coherence_time", "s", "1 rad over spin_rate_rms (the paper's SCT)", K::Real,
       [](const O& o, std::size_t) { return o.result.spin_coherence_time; }},
      {"final_sextupole_strength", "T/m^2", "the first family's sextupole strength at the end", K::Real,
       [](const O& o, std::size_t) { return o.result.final_sextupole_strength; }},
      {"turns", "1", "turns tracked", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.result.turns); }},
      {"complete", "", "tracked to the end, every beam with a particle left and no non-finite one", K::Boolean,
       [](const O& o, std::size_t) { return complete(o) ? 1.0 : 0.0; }},
      {"interrupted", "", "stopped by a signal or the time limit before the end", K::Boolean,
       [](const O& o, std::size_t) { return o.result.interrupted ? 1.0 : 0.0; }},
      {"nonfinite_particles", "1", "particles whose coordinates or spin became non-finite (all beams)", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.result.nonfinite); }},
      {"resumed_from_turn", "1", "the checkpoint's turn a resumed run started from (absent when not resumed)",
       K::Integer, [](const O& o, std::size_t) { return static_cast<double>(o.result.resumed_from); }, nullptr, false,
       nullptr, [](const O& o) { return o.result.resumed_from >= 0; }},
      {"duration", "s", "storage time tracked", K::Real, [](const O& o, std::size_t) { return o.result.duration; }},
      {"wall_seconds", "s", "wall-clock time of the turn loop", K::Real,
       [](const O& o, std::size_t) { return o.result.wall_seconds; }},
      {"real_time_factor", "1",
       "storage seconds tracked per wall second, from the end of the first turn to the end of the last (the maps' "
       "build and checks left out; 1: as fast as the beam)",
       K::Real, [](const O& o, std::size_t) { return o.pacer->real_time_factor(); }, nullptr, false, nullptr,
       [](const O& o) { return o.pacer != nullptr; }},
      {"pace_factor", "1", "tracking.pace as a factor (1: real_time; absent: as_fast_as_possible)", K::Real,
       [](const O& o, std::size_t) { return o.pacer->factor(); }, nullptr, false, nullptr,
       paced},
      {"pace_lag_max", "s",
       "the most the loop was behind the paced clock at a controller period's end (0: every period on time)",
       K::Real, [](const O& o, std::size_t) { return o.pacer->lag_max(); }, nullptr, false, nullptr,
       paced},
      {"pace_lag_mean", "s", "the mean lag behind the paced clock over the controller periods", K::Real,
       [](const O& o, std::size_t) { return o.pacer->lag_mean(); }, nullptr, false, nullptr,
       paced},
      {"pace_periods", "1", "controller periods the paced loop published", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.pacer->periods()); }, nullptr, false, nullptr,
       paced},
      {"pace_late_periods", "1", "controller periods published more than one period late (the loop fell behind)",
       K::Integer, [](const O& o, std::size_t) { return static_cast<double>(o.pacer->late_periods()); }, nullptr,
       false, nullptr, paced},
      {"gas_angle_per_turn", "rad", "ring.gas: the rms angle kick per plane and turn (multiple Coulomb scattering)",
       K::Real, [](const O& o, std::size_t) { return o.gas->settings().angle_rms; }, nullptr, false, nullptr,
       [](const O& o) { return o.gas != nullptr; }},
      {"gas_energy_loss_per_turn", "1", "ring.gas: the mean energy lost per turn, in p_tau (Delta E/(p0 c))",
       K::Real, [](const O& o, std::size_t) { return o.gas->settings().energy_loss; }, nullptr, false, nullptr,
       [](const O& o) { return o.gas != nullptr; }},
      {"gas_single_scattering_lifetime", "s",
       "ring.gas: the beam lifetime by single scattering beyond ring.gas.acceptance_angle (absent: no acceptance given)",
       K::Real,
       [](const O& o, std::size_t) { return o.ring.revolution_period() / o.gas->settings().loss_probability; },
       nullptr, false, nullptr, [](const O& o) { return o.gas != nullptr && o.gas->settings().loss_probability > 0; }},
      {"rf_noise_phase_diffusion", "rad^2/s",
       "ring.rf.noise: the predicted growth of a particle's squared synchrotron-phase amplitude (RF radians) from "
       "the phase and frequency noise, small amplitudes (docs/theory.md, RF noise)",
       K::Real,
       [](const O& o, std::size_t) { return o.rf_noise_growth.phase_diffusion * o.ring.revolution_frequency(); },
       nullptr, false, nullptr, [](const O& o) { return o.rf_noise != nullptr && o.rf_noise_growth.phase_diffusion > 0; }},
      {"rf_noise_amplitude_growth_rate", "1/s",
       "ring.rf.noise: the predicted rate d ln<J>/dt of the synchrotron action from the amplitude noise, small "
       "amplitudes (docs/theory.md, RF noise)",
       K::Real,
       [](const O& o, std::size_t) { return o.rf_noise_growth.amplitude_growth * o.ring.revolution_frequency(); },
       nullptr, false, nullptr, [](const O& o) { return o.rf_noise != nullptr && o.rf_noise_growth.amplitude_growth > 0; }},
      {"ibs_rate_x", "1/s", "ring.ibs: the rate (1/eps_x) d eps_x/dt of the injected bunch (negative: cooling)", K::Real,
       [](const O& o, std::size_t) { return o.ibs->initial().rates.x; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_rate_y", "1/s", "ring.ibs: the rate (1/eps_y) d eps_y/dt", K::Real,
       [](const O& o, std::size_t) { return o.ibs->initial().rates.y; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_rate_z", "1/s", "ring.ibs: the rate (1/sigma_delta^2) d sigma_delta^2/dt", K::Real,
       [](const O& o, std::size_t) { return o.ibs->initial().rates.z; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_coulomb_log", "1", "ring.ibs: the Coulomb logarithm of the injected bunch's rates", K::Real,
       [](const O& o, std::size_t) { return o.ibs->initial().coulomb_log; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_bunch_length", "m", "ring.ibs: the rms bunch length of the injected bunch's rates", K::Real,
       [](const O& o, std::size_t) { return o.ibs->initial().bunch_length; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_final_emittance_x", "m rad", "ring.ibs: the bunch model's eps_x at the end (the rates integrated)", K::Real,
       [](const O& o, std::size_t) { return o.ibs->bunch().emittance_x; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_final_emittance_y", "m rad", "ring.ibs: the bunch model's eps_y at the end", K::Real,
       [](const O& o, std::size_t) { return o.ibs->bunch().emittance_y; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_final_sigma_delta", "1", "ring.ibs: the bunch model's momentum spread at the end", K::Real,
       [](const O& o, std::size_t) { return o.ibs->bunch().sigma_delta; }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"ibs_rate_updates", "1", "ring.ibs: how often the rates were recomputed as the bunch model moved", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.ibs->recomputations()); }, nullptr, false, nullptr,
       [](const O& o) { return o.ibs != nullptr; }},
      {"threads", "1", "threads asked for (tracking.threads; 0 = adaptive)", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.result.threads); }},
      {"threads_used", "", "the threads the turn loop ran on: the count, or how the adaptive choice went", K::Text,
       nullptr, [](const O& o) { return o.result.threads_used; }},
      {"particles", "1", "particles of the first beam", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.result.particles.size()); }},
      {"lost", "1", "particles of the first beam lost (at the aperture, or to the residual gas)", K::Integer,
       [](const O& o, std::size_t) { return static_cast<double>(o.result.lost); }},
      {"polarization", "1", "|<s>| of the first beam at the end", K::Real,
       [](const O& o, std::size_t) { return o.result.polarization; }},
      {"inplane_polarization", "1", "|<(s_x, s_s)>| of the first beam at the end", K::Real,
       [](const O& o, std::size_t) { return o.result.inplane_polarization; }},
      {"revolution_frequency", "Hz", "the reference particle's revolution frequency", K::Real,
       [](const O& o, std::size_t) { return o.ring.revolution_frequency(); }},
      {"rate_fit", "", "the spin-rate fit: linear, or synchrotron (tau as a second regressor)", K::Text, nullptr,
       [](const O& o) { return o.summary.rate_fit; }},
      {"fit_start_time", "s", "start of the spin-rate fit window", K::Real,
       [](const O& o, std::size_t) { return o.summary.fit_start_time; }},
      {"fit_synchrotron_periods", "1", "the fit window in synchrotron periods (null without RF)", K::Real,
       [](const O& o, std::size_t) { return o.result.fit_synchrotron_periods; }},
      {"sx_drift", "rad/s", "d<s_x>/dt over the fit window, from the per-turn beam mean", K::Real,
       [](const O& o, std::size_t) { return o.summary.sx_drift; }},
      {"final_mean_sx", "1", "the beam's <s_x> over the last controller period", K::Real,
       [](const O& o, std::size_t) { return o.summary.final_mean_sx; }},
      {"pid_enabled", "", "a feedback loop set the sextupoles", K::Boolean,
       [](const O& o, std::size_t) { return o.control && o.control->active() ? 1.0 : 0.0; }},
      {"controller_period", "s", "the controller's update period (absent without a control system)", K::Real,
       [](const O& o, std::size_t) { return o.control ? o.control->period() : kNaN; }, nullptr, false, nullptr,
       [](const O& o) { return o.control != nullptr; }},
      {"loop_rate_slope", "rad/s per T/m^2", "d(rate)/dk_s of the loop's sign check (absent when not run)", K::Real,
       [](const O& o, std::size_t) { return o.summary.loop_rate_slope; }, nullptr, false, nullptr,
       [](const O& o) { return o.summary.loop_rate_slope != 0.0; }},
      {"response_matrix", "rad/s per knob unit",
       "control.scheme = response_matrix: the loop's response matrix, rows the signals (beam, pilot), columns the "
       "families, as control.response.matrix takes it (absent otherwise)",
       K::Text, nullptr, [](const O& o) { return o.summary.response_matrix; }, false, nullptr,
       [](const O& o) { return !o.summary.response_matrix.empty(); }},
      {"response_matrix_error", "rad/s per knob unit",
       "control.response.measure = lock_in with two cycles or more: each response's standard error, from the spread "
       "of the dither's cycles' own fits, laid out as response_matrix (absent otherwise)",
       K::Text, nullptr, [](const O& o) { return o.summary.response_matrix_error; }, false, nullptr,
       [](const O& o) { return !o.summary.response_matrix_error.empty(); }},
      {"polarimeter_figure_of_merit", "1",
       "counting model: sqrt(<A^2>) over the counted events (control.polarimeter.analysing_power without an "
       "A(theta) table): <s_x> from n counts in the down-up pair has the error 1/(sqrt(<A^2>) sqrt(n)) for small "
       "A P (absent for the gaussian model)",
       K::Real, [](const O& o, std::size_t) { return o.control->polarimeter().figure_of_merit(); }, nullptr, false,
       nullptr, [](const O& o) { return o.control && o.control->polarimeter().counting; }},
      {"polarimeter_mean_analysing_power", "1",
       "counting model: <A> over the counted events, the summed counts' asymmetry over the polarization "
       "(absent for the gaussian model)",
       K::Real, [](const O& o, std::size_t) { return o.control->polarimeter().mean_analysing_power(); }, nullptr,
       false, nullptr, [](const O& o) { return o.control && o.control->polarimeter().counting; }},
      {"polarimeter_beam", "", "the beam the polarimeter read: cw, ccw or mean", K::Text, nullptr,
       [](const O& o) { return o.polarimeter_beam; }},
      {"tracking_mode", "", "element, or map (tracking.mode)", K::Text, nullptr,
       [](const O& o) { return std::string(o.result.map ? "map" : "element"); }},
      {"edm_estimate", "rad/s", "(cw - ccw)/2 of beams.*.vertical_spin_rate_mean (absent with one beam)", K::Real,
       [](const O& o, std::size_t) { return two_beam_figures(o.result).edm_estimate; }, nullptr, false, nullptr,
       two_beams},
      {"vertical_spin_rate_sum", "rad/s", "(cw + ccw)/2 of beams.*.vertical_spin_rate_mean (absent with one beam)",
       K::Real, [](const O& o, std::size_t) { return two_beam_figures(o.result).vertical_spin_rate_sum; }, nullptr,
       false, nullptr, two_beams},
      {"vertical_orbit_separation", "m", "cw - ccw of beams.*.mean_y (absent with one beam)", K::Real,
       [](const O& o, std::size_t) { return two_beam_figures(o.result).vertical_orbit_separation; }, nullptr, false,
       nullptr, two_beams},
  };
  return c;
}
}  // namespace sextant
