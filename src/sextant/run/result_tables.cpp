#include "sextant/run/result_tables.hpp"

#include <cmath>
#include <limits>

#include "sextant/optics/spin_optimize.hpp"
#include "sextant/run/beam_run.hpp"

namespace sextant {
namespace {
using K = ColumnKind;
}

const std::vector<Column<ParticleResult>>& particle_columns() {
  using P = ParticleResult;
  static const std::vector<Column<P>> c = {
      {"delta", "1", "momentum deviation dp/p0 of the particle's label (the beam's distribution)", K::Real,
       [](const P& p, std::size_t) { return p.delta; }},
      {"x0", "m", "injected x (radially outward)", K::Real, [](const P& p, std::size_t) { return p.x0; }},
      {"px0", "1", "injected P_x/p0", K::Real, [](const P& p, std::size_t) { return p.px0; }},
      {"y0", "m", "injected y (lab frame, up)", K::Real, [](const P& p, std::size_t) { return p.y0; }},
      {"py0", "1", "injected P_y/p0 (lab frame)", K::Real, [](const P& p, std::size_t) { return p.py0; }},
      {"spin_rate", "rad/s", "in-plane spin rate d(theta)/dt, theta = atan2(s_x, s_s), from the rate fit", K::Real,
       [](const P& p, std::size_t) { return p.spin_rate; }},
      {"spin_rate_error", "rad/s", "standard error of spin_rate, with the synchrotron-bias bound", K::Real,
       [](const P& p, std::size_t) { return p.spin_rate_error; }},
      {"sx_rate", "1/s", "d(s_x)/dt, least squares over the fit window", K::Real,
       [](const P& p, std::size_t) { return p.sx_rate; }},
      {"sx", "1", "final s_x (radially outward)", K::Real, [](const P& p, std::size_t) { return p.sx; }},
      {"sy", "1", "final s_y (lab frame, up)", K::Real, [](const P& p, std::size_t) { return p.sy; }},
      {"ss", "1", "final s_s (along the beam's motion)", K::Real, [](const P& p, std::size_t) { return p.ss; }},
      {"lost", "1", "1 if the particle was lost, else 0", K::Integer,
       [](const P& p, std::size_t) { return p.lost ? 1.0 : 0.0; }},
      {"lost_turn", "turn", "the turn it was lost on (-1: not lost)", K::Integer,
       [](const P& p, std::size_t) { return static_cast<double>(p.lost_turn); }},
      {"lost_element", "", "the element it was lost at (empty: not lost)", K::Text, nullptr,
       [](const P& p) { return p.lost_element; }},
      {"vertical_spin_rate", "rad/s",
       "vertical spin rate (lab frame, s_y up): ds_y/dt, or with tracking.vertical_rate_fit = coupled the rate of a "
       "longitudinal spin",
       K::Real, [](const P& p, std::size_t) { return p.vertical_spin_rate; }},
      {"vertical_spin_rate_error", "rad/s",
       "the slope's error: its standard error and the bound on the bias of the synchrotron oscillation over the "
       "window (NaN for the coupled fit)",
       K::Real, [](const P& p, std::size_t) { return p.vertical_spin_rate_error; }},
  };
  return c;
}

const std::vector<Column<TurnSample>>& turn_columns() {
  using T = TurnSample;
  static const std::vector<Column<T>> c = {
      {"time", "s", "turns done times the revolution period", K::Real, [](const T& t, std::size_t) { return t.time; }},
      {"mean_sx", "1", "beam mean of s_x", K::Real, [](const T& t, std::size_t) { return t.mean_sx; }},
      {"mean_sy", "1", "beam mean of s_y (lab frame, up)", K::Real, [](const T& t, std::size_t) { return t.mean_sy; }},
      {"mean_ss", "1", "beam mean of s_s", K::Real, [](const T& t, std::size_t) { return t.mean_ss; }},
  };
  return c;
}

const std::vector<Column<ControlSample>>& control_columns() {
  using S = ControlSample;
  using F = ControlSample::Family;
  // A family's value (NaN past the families the run has).
  static constexpr auto fam = [](const S& s, std::size_t f, double F::*m) {
    return f < s.family.size() ? s.family[f].*m : std::numeric_limits<double>::quiet_NaN();
  };
  static const std::vector<Column<S>> c = {
      {"time", "s", "end of the controller period", K::Real, [](const S& s, std::size_t) { return s.time; }},
      {"mean_sx", "rad", "<s_x> averaged over the period", K::Real, [](const S& s, std::size_t) { return s.mean_sx; }},
      {"window_sx", "rad", "<s_x> over the polarimeter's window", K::Real,
       [](const S& s, std::size_t) { return s.window_sx; }},
      {"measured_sx", "rad", "what the polarimeter reports: window_sx + noise", K::Real,
       [](const S& s, std::size_t) { return s.measured; }},
      {"noise", "rad", "the measurement noise drawn for the period", K::Real,
       [](const S& s, std::size_t) { return s.noise; }},
      {"error", "rad", "the loop's error signal", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::error); }, nullptr, true},
      {"p_term", "T/m^2", "the PID's proportional term", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::p); }, nullptr, true},
      {"i_term", "T/m^2", "the PID's integral term", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::i); }, nullptr, true},
      {"d_term", "T/m^2", "the PID's derivative term", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::d); }, nullptr, true},
      {"ks_set", "T/m^2", "the knob value the loop set", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::set); }, nullptr, true},
      {"ks_applied", "T/m^2", "the knob value applied (after the actuator)", K::Real,
       [](const S& s, std::size_t f) { return fam(s, f, &F::applied); }, nullptr, true},
      {"signal", "rad",
       "control.scheme = response_matrix: the measured <s_x> of the family's signal (the beam's for the first family, "
       "the pilot bunch's for the second; NaN otherwise)",
       K::Real, [](const S& s, std::size_t f) { return fam(s, f, &F::signal); }, nullptr, true},
      {"mean_sy", "1", "<s_y> over the period (lab frame, up)", K::Real,
       [](const S& s, std::size_t) { return s.mean_sy; }},
      {"mean_ss", "1", "<s_s> over the period", K::Real, [](const S& s, std::size_t) { return s.mean_ss; }},
      {"polarization", "1", "|<s>| at the end of the period", K::Real,
       [](const S& s, std::size_t) { return s.polarization; }},
      {"inplane_polarization", "1", "|(<s_x>, <s_s>)| at the end of the period", K::Real,
       [](const S& s, std::size_t) { return s.inplane_polarization; }},
      {"vertical_field", "T", "the ring's uniform vertical stray field in the period", K::Real,
       [](const S& s, std::size_t) { return s.vertical_field; }},
  };
  return c;
}

const std::vector<Column<ControlSample>>& counting_columns() {
  using S = ControlSample;
  static const std::vector<Column<S>> c = {
      {"intensity", "1", "particles stored at the end of the period (the injected intensity decayed by extraction)",
       K::Real, [](const S& s, std::size_t) { return s.intensity; }},
      {"counts_left", "1", "events counted towards +x in the period", K::Real,
       [](const S& s, std::size_t) { return s.counts.left; }},
      {"counts_right", "1", "events counted towards -x in the period", K::Real,
       [](const S& s, std::size_t) { return s.counts.right; }},
      {"counts_up", "1", "events counted towards +y in the period", K::Real,
       [](const S& s, std::size_t) { return s.counts.up; }},
      {"counts_down", "1", "events counted towards -y in the period", K::Real,
       [](const S& s, std::size_t) { return s.counts.down; }},
      {"asymmetry_x", "1", "the window's (down - up)/(down + up): A <s_x>", K::Real,
       [](const S& s, std::size_t) { return s.estimate.asym_x; }},
      {"asymmetry_x_error", "1", "its binomial error sqrt((1 - asymmetry_x^2)/(down + up))", K::Real,
       [](const S& s, std::size_t) { return s.estimate.asym_x_error; }},
      {"asymmetry_y", "1", "the window's (left - right)/(left + right): A <s_y>", K::Real,
       [](const S& s, std::size_t) { return s.estimate.asym_y; }},
      {"asymmetry_y_error", "1", "its binomial error", K::Real,
       [](const S& s, std::size_t) { return s.estimate.asym_y_error; }},
      {"measured_sx_error", "rad", "the error of the window's <s_x> estimate, asymmetry_x_error / A", K::Real,
       [](const S& s, std::size_t) { return s.estimate.px_error; }},
      {"measured_sy", "1", "the window's <s_y> estimate, asymmetry_y / A", K::Real,
       [](const S& s, std::size_t) { return s.estimate.py; }},
      {"measured_sy_error", "1", "its error, asymmetry_y_error / A", K::Real,
       [](const S& s, std::size_t) { return s.estimate.py_error; }},
      {"updated", "", "whether the loop acted at the period's end (control.polarimeter.update_error: only once "
       "the counts since its last update measure <s_x> well enough)", K::Boolean,
       [](const S& s, std::size_t) { return s.updated ? 1.0 : 0.0; }},
      {"update_periods", "1", "the periods whose counts the window's estimate sums", K::Integer,
       [](const S& s, std::size_t) { return s.update_periods; }},
  };
  return c;
}

std::vector<ControlCell> control_cells(std::size_t families, bool counting) {
  std::vector<ControlCell> cells;
  for (const auto& c : control_columns()) cells.push_back({&c, 0, c.name});
  for (std::size_t f = 1; f < families; ++f)
    for (const auto& c : control_columns())
      if (c.per_family) cells.push_back({&c, f, column_name(c, f)});
  if (counting)
    for (const auto& c : counting_columns()) cells.push_back({&c, 0, c.name});
  return cells;
}

std::vector<ControlCell> control_cells(const ControlSystem* control) {
  return control ? control_cells(control->families().size(), control->polarimeter().counting) : control_cells(std::size_t{0});
}

namespace {
double mean_of(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double m = 0;
  for (double x : v) m += x;
  return m / static_cast<double>(v.size());
}
double rms_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.empty() ? m : std::sqrt(s / static_cast<double>(v.size()));
}
double rms_about_zero(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}
// The omitted orders' check residual of direction d (NaN where not checked).
double check_residual(const BeamSpinOptics& r, int d) {
  return r.predicted.omitted.empty() ? std::numeric_limits<double>::quiet_NaN() : r.predicted.residual[d];
}
// Component 1 of a rate's derivative (Omega_y: the in-plane rate) as it is, component 0 as
// the vertical rate -Omega_x in the lab frame (rates about x turn s_s into -s_y), and their
// truncation errors.
template <Derivative SpinOptics::*D, int I>
double rate_part(const BeamSpinOptics& r, std::size_t) {
  const double v = (r.so.*D).value[I];
  return I == 1 ? v : r.frame.vertical(0.0 - v);
}
template <Derivative SpinOptics::*D, int I>
double rate_part_error(const BeamSpinOptics& r, std::size_t) {
  return (r.so.*D).error[I];
}
}  // namespace

const std::vector<Column<BeamSpinOptics>>& spin_optics_columns() {
  using S = BeamSpinOptics;
  // The lab frame's vertical: rates about x turn s_s into -s_y (ds_y/dt = -Omega_x for s = s_hat).
  static const std::vector<Column<S>> c = {
      {"spin_tune", "1", "nu0: the one-turn spin rotation's angle over 2 pi (0..1/2), closed orbit, delta = 0, RF off",
       K::Real, [](const S& r, std::size_t) { return r.so.tracked.spin_tune(); }},
      {"angle_per_turn", "rad", "2 pi nu0", K::Real, [](const S& r, std::size_t) { return r.so.tracked.n0.angle; }},
      {"n0_x", "1", "the rotation's axis n0, radial (beam's frame; NaN: the identity to round-off)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.n0.axis[0]; }},
      {"n0_y", "1", "n0, vertical (beam's frame)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.n0.axis[1]; }},
      {"n0_s", "1", "n0, longitudinal (beam's frame)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.n0.axis[2]; }},
      {"rate_x", "rad/s", "precession rate vector Omega = 2 pi nu0 n0 / T, radial (beam's frame)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.rate[0]; }},
      {"rate_y", "rad/s", "Omega, vertical (beam's frame)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.rate[1]; }},
      {"rate_s", "rad/s", "Omega, longitudinal (beam's frame)", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.rate[2]; }},
      {"in_plane_rate", "rad/s",
       "d atan2(s_x, s_s)/dt = Omega_y: the tracked spin_rate of a particle on the closed orbit", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.in_plane_rate(); }},
      {"vertical_rate", "rad/s",
       "ds_y/dt of a longitudinal spin = -Omega_x (lab frame, s_y up): the EDM signal and its "
       "false parts",
       K::Real, [](const S& r, std::size_t) { return r.frame.vertical(r.so.tracked.vertical_rate()); }},
      {"d_in_plane_rate_ddelta", "rad/s", "d Omega_y/d delta on the closed orbits (five-point difference)", K::Real,
       &rate_part<&SpinOptics::d_rate, 1>},
      {"d_in_plane_rate_ddelta_error", "rad/s", "its truncation estimate (five- minus three-point)", K::Real,
       &rate_part_error<&SpinOptics::d_rate, 1>},
      {"d2_in_plane_rate_ddelta2", "rad/s", "d2 Omega_y/d delta2 on the closed orbits", K::Real,
       &rate_part<&SpinOptics::d2_rate, 1>},
      {"d2_in_plane_rate_ddelta2_error", "rad/s", "its truncation estimate", K::Real,
       &rate_part_error<&SpinOptics::d2_rate, 1>},
      {"d_vertical_rate_ddelta", "rad/s", "d(vertical_rate)/d delta (lab frame)", K::Real,
       &rate_part<&SpinOptics::d_rate, 0>},
      {"d_vertical_rate_ddelta_error", "rad/s", "its truncation estimate", K::Real,
       &rate_part_error<&SpinOptics::d_rate, 0>},
      {"d2_vertical_rate_ddelta2", "rad/s", "d2(vertical_rate)/d delta2 (lab frame)", K::Real,
       &rate_part<&SpinOptics::d2_rate, 0>},
      {"d2_vertical_rate_ddelta2_error", "rad/s", "its truncation estimate", K::Real,
       &rate_part_error<&SpinOptics::d2_rate, 0>},
      {"slip_factor", "1", "eta in T(delta)/T(0) - 1 = eta delta + eta_2 delta^2 (closed orbits, RF off)", K::Real,
       [](const S& r, std::size_t) { return r.so.slip; }},
      {"slip_factor_2", "1", "eta_2, the second-order slip factor", K::Real,
       [](const S& r, std::size_t) { return r.so.slip2; }},
      {"averaged_in_plane_rate_per_delta_hat2", "rad/s",
       "K: with RF the synchrotron-averaged in-plane rate of a particle of momentum amplitude delta_hat is "
       "in_plane_rate + K delta_hat^2 (second order, adiabatic)",
       K::Real, &rate_part<&SpinOptics::averaged, 1>},
      {"averaged_in_plane_rate_per_delta_hat2_error", "rad/s", "its truncation estimate", K::Real,
       &rate_part_error<&SpinOptics::averaged, 1>},
      {"averaged_vertical_rate_per_delta_hat2", "rad/s", "the same for vertical_rate (lab frame)", K::Real,
       &rate_part<&SpinOptics::averaged, 0>},
      {"averaged_vertical_rate_per_delta_hat2_error", "rad/s", "its truncation estimate", K::Real,
       &rate_part_error<&SpinOptics::averaged, 0>},
      {"tracked_averaged_in_plane_rate_per_delta_hat2", "rad/s",
       "K measured: particles on the closed orbits at +-delta_hat, delta_hat = delta_step and delta_step/2 (tau = 0), "
       "spins longitudinal, tracked with RF over 12 synchrotron periods; each pair's mean rate less in_plane_rate over "
       "delta_hat^2, extrapolated in delta_hat (NaN: averaged_not_tracked says why)",
       K::Real, &rate_part<&SpinOptics::averaged_tracked, 1>},
      {"tracked_averaged_in_plane_rate_per_delta_hat2_error", "rad/s",
       "its error estimate (the extrapolation's step, the change from half the turns)", K::Real,
       &rate_part_error<&SpinOptics::averaged_tracked, 1>},
      {"tracked_averaged_vertical_rate_per_delta_hat2", "rad/s",
       "the same for vertical_rate (lab frame): it holds what the formula leaves out (docs/theory.md, \"Spin on the "
       "closed orbit\")",
       K::Real, &rate_part<&SpinOptics::averaged_tracked, 0>},
      {"tracked_averaged_vertical_rate_per_delta_hat2_error", "rad/s", "its error estimate", K::Real,
       &rate_part_error<&SpinOptics::averaged_tracked, 0>},
      {"tracked_averaged_turns", "1", "turns each of those particles was tracked (0: not measured)", K::Integer,
       [](const S& r, std::size_t) { return static_cast<double>(r.so.averaged_turns); }},
      {"averaged_in_plane_rate_per_jx", "rad/s/m",
       "K_x: with RF the betatron-averaged in-plane rate of a particle of linear action J_x adds K_x J_x (first order "
       "in J, the path lengthening's shift of <delta> included)",
       K::Real, &rate_part<&SpinOptics::action_x, 1>},
      {"averaged_in_plane_rate_per_jx_error", "rad/s/m", "its error estimate (extrapolation in J, the turns' average)",
       K::Real, &rate_part_error<&SpinOptics::action_x, 1>},
      {"averaged_in_plane_rate_per_jy", "rad/s/m", "K_y: the same for J_y", K::Real,
       &rate_part<&SpinOptics::action_y, 1>},
      {"averaged_in_plane_rate_per_jy_error", "rad/s/m", "its error estimate", K::Real,
       &rate_part_error<&SpinOptics::action_y, 1>},
      {"averaged_vertical_rate_per_jx", "rad/s/m", "the same for vertical_rate and J_x (lab frame)", K::Real,
       &rate_part<&SpinOptics::action_x, 0>},
      {"averaged_vertical_rate_per_jx_error", "rad/s/m", "its error estimate", K::Real,
       &rate_part_error<&SpinOptics::action_x, 0>},
      {"averaged_vertical_rate_per_jy", "rad/s/m", "the same for vertical_rate and J_y (lab frame)", K::Real,
       &rate_part<&SpinOptics::action_y, 0>},
      {"averaged_vertical_rate_per_jy_error", "rad/s/m", "its error estimate", K::Real,
       &rate_part_error<&SpinOptics::action_y, 0>},
      {"averaged_in_plane_rate_per_jz", "rad/s/m",
       "K_z = 2 K / (beta_z beta0^2): the synchrotron-averaged term per synchrotron action, K delta_hat^2 = K_z J_z "
       "(NaN without RF)",
       K::Real, [](const S& r, std::size_t) { return r.per_jz(rate_part<&SpinOptics::averaged, 1>(r, 0)); }},
      {"averaged_in_plane_rate_per_jz_error", "rad/s/m", "its truncation estimate", K::Real,
       [](const S& r, std::size_t) { return r.per_jz(rate_part_error<&SpinOptics::averaged, 1>(r, 0)); }},
      {"averaged_vertical_rate_per_jz", "rad/s/m", "the same for vertical_rate (lab frame)", K::Real,
       [](const S& r, std::size_t) { return r.per_jz(rate_part<&SpinOptics::averaged, 0>(r, 0)); }},
      {"averaged_vertical_rate_per_jz_error", "rad/s/m", "its truncation estimate", K::Real,
       [](const S& r, std::size_t) { return r.per_jz(rate_part_error<&SpinOptics::averaged, 0>(r, 0)); }},
      {"beta_z", "m",
       "|eta| c / (beta0 omega_s): the linear synchrotron ellipse at s = 0, J_z = (ptau^2 beta_z + tau^2 / beta_z) / 2 "
       "(tau in m, ptau = (E - E0)/(p0 c); NaN without RF)",
       K::Real, [](const S& r, std::size_t) { return r.beta_z; }},
      {"beta_x", "m", "beta_x at s = 0: J_x = (gamma x^2 + 2 alpha x px + beta px^2)/2 about the closed orbit at delta",
       K::Real, [](const S& r, std::size_t) { return r.so.beta_x; }},
      {"alpha_x", "1", "alpha_x at s = 0", K::Real, [](const S& r, std::size_t) { return r.so.alpha_x; }},
      {"beta_y", "m", "beta_y at s = 0", K::Real, [](const S& r, std::size_t) { return r.so.beta_y; }},
      {"alpha_y", "1", "alpha_y at s = 0", K::Real, [](const S& r, std::size_t) { return r.so.alpha_y; }},
      {"dispersion_x", "m", "D at s = 0 (the closed orbit at delta: D delta to first order)", K::Real,
       [](const S& r, std::size_t) { return r.so.dispersion; }},
      {"dispersion_px", "1", "D' at s = 0", K::Real, [](const S& r, std::size_t) { return r.so.dispersion_prime; }},
      {"turn_time", "s", "one turn on the closed orbit at delta = 0", K::Real,
       [](const S& r, std::size_t) { return r.so.tracked.turn_time; }},
      {"delta_step", "1", "h: the closed orbits at delta = 0, +-h, +-2h", K::Real,
       [](const S& r, std::size_t) { return r.so.step; }},
      {"map_order", "1", "order of the maps evaluated beside element tracking (tracking.map.order)", K::Integer,
       [](const S& r, std::size_t) { return static_cast<double>(r.so.order); }},
      {"map_rate_error", "rad/s", "largest |Omega(maps) - Omega(element tracking)| over the five closed orbits",
       K::Real, [](const S& r, std::size_t) { return r.so.map_rate_error; }},
      {"predicted_particles", "1", "particles of the scenario's beam the rates below are predicted for (0: none given)",
       K::Integer, [](const S& r, std::size_t) { return static_cast<double>(r.predicted_particles); }},
      {"predicted_spin_rate_mean", "rad/s",
       "mean over the beam of each particle's predicted averaged in-plane rate in_plane_rate + K delta_hat^2 + K_x J_x "
       "+ K_y J_y (its actions and synchrotron amplitude from its coordinates at s = 0); NaN: not predicted",
       K::Real, [](const S& r, std::size_t) { return mean_of(r.predicted.rate); }},
      {"predicted_spin_rate_rms", "rad/s", "their rms spread about that mean", K::Real,
       [](const S& r, std::size_t) { return rms_of(r.predicted.rate); }},
      {"predicted_spin_coherence_time", "s", "1 rad over predicted_spin_rate_rms (summary.json's definition)", K::Real,
       [](const S& r, std::size_t) {
         return r.predicted.rate.empty() ? std::numeric_limits<double>::quiet_NaN()
                                         : spin_coherence_time(r.predicted.rate);
       }},
      {"predicted_spin_coherence_time_error", "s",
       "its error: the rms of the particles' rate errors (the coefficients' estimates |dK| delta_hat^2 + |dK_x| J_x "
       "+ |dK_y| J_y, plus the omitted orders' where they were checked; their rms bounds the change of the rms "
       "spread) over the spread, times the SCT",
       K::Real,
       [](const S& r, std::size_t) { return predicted_figures(r.predicted).sct_error; }},
      {"predicted_omitted_rate_rms", "rad/s",
       "the rms over the beam of the orders the expansion omits (cross terms, next orders, the formula's error), "
       "estimated per particle from tracked check particles at the beam's largest amplitudes; NaN: not checked",
       K::Real,
       [](const S& r, std::size_t) {
         return r.predicted.omitted.empty() ? std::numeric_limits<double>::quiet_NaN() : rms_about_zero(r.predicted.omitted);
       }},
      {"predicted_check_residual_delta", "rad/s",
       "tracked - predicted averaged in-plane rate of check particles at the beam's largest delta_hat (pair +-delta_hat, "
       "24 synchrotron periods, element mode); NaN: not checked",
       K::Real, [](const S& r, std::size_t) { return check_residual(r, 0); }},
      {"predicted_check_residual_jx", "rad/s", "the same at the beam's largest J_x", K::Real,
       [](const S& r, std::size_t) { return check_residual(r, 1); }},
      {"predicted_check_residual_jy", "rad/s", "the same at the beam's largest J_y", K::Real,
       [](const S& r, std::size_t) { return check_residual(r, 2); }},
      {"predicted_check_residual_all", "rad/s", "the same at all three together", K::Real,
       [](const S& r, std::size_t) { return check_residual(r, 3); }},
      {"predicted_omitted_not_checked", "", "why predicted_omitted_rate_rms is not measured (empty when it is)", K::Text,
       nullptr,
       [](const S& r) { return r.predicted_particles == 0 ? std::string("no beam given") : r.predicted.not_checked; }},
      {"spin_rates_not_predicted", "", "why the beam's rates are not predicted (empty when they are)", K::Text, nullptr,
       [](const S& r) {
         return r.predicted_particles == 0 ? std::string("no beam given") : r.predicted.not_predicted;
       }},
      {"maps_not_built", "", "why the maps could not be built (empty when they were)", K::Text, nullptr,
       [](const S& r) { return r.so.no_maps; }},
      {"betatron_not_computed", "", "why the betatron terms are not computed (empty when they are)", K::Text, nullptr,
       [](const S& r) { return r.so.no_betatron; }},
      {"averaged_not_tracked", "", "why the tracked_averaged_* coefficients are not measured (empty when they are)",
       K::Text, nullptr, [](const S& r) { return r.so.averaged_not_tracked; }},
      {"averaged_formula_off", "",
       "where the formula's averaged_*_per_delta_hat2 differs from the tracked one by more than twice their errors and "
       "2 % (empty when they agree): use the tracked one there",
       K::Text, nullptr, [](const S& r) { return r.so.averaged_disagreement(r.frame); }},
  };
  return c;
}

const std::vector<Column<BeamResult>>& beam_columns() {
  using B = BeamResult;
  static const std::vector<Column<B>> c = {
      {"vertical_spin_rate_mean", "rad/s", "mean vertical spin rate (lab frame, s_y up)", K::Real,
       [](const B& b, std::size_t) { return b.vertical_spin_rate_mean; }},
      {"vertical_spin_rate_rms", "rad/s", "rms of the vertical spin rates", K::Real,
       [](const B& b, std::size_t) { return b.vertical_spin_rate_rms; }},
      {"spin_rate_mean", "rad/s", "mean in-plane spin rate", K::Real,
       [](const B& b, std::size_t) { return b.spin_rate_mean; }},
      {"spin_rate_rms", "rad/s", "rms of the in-plane spin rates", K::Real,
       [](const B& b, std::size_t) { return b.spin_rate_rms; }},
      {"spin_coherence_time", "s", "1 rad over spin_rate_rms", K::Real,
       [](const B& b, std::size_t) { return b.spin_coherence_time; }},
      {"polarization", "1", "|<s>| of the surviving particles at the end", K::Real,
       [](const B& b, std::size_t) { return b.polarization; }},
      {"inplane_polarization", "1", "|(<s_x>, <s_s>)| at the end", K::Real,
       [](const B& b, std::size_t) { return b.inplane_polarization; }},
      {"mean_y", "m", "beam-mean y at the polarimeter averaged over every turn (lab frame)", K::Real,
       [](const B& b, std::size_t) { return b.mean_y; }},
      {"particles", "1", "particles in the beam", K::Integer,
       [](const B& b, std::size_t) { return static_cast<double>(b.particles.size()); }},
      {"lost", "1", "particles lost", K::Integer, [](const B& b, std::size_t) { return static_cast<double>(b.lost); }},
      {"nonfinite_particles", "1", "surviving particles whose coordinates or spin are not finite", K::Integer,
       [](const B& b, std::size_t) { return static_cast<double>(b.nonfinite); }},
  };
  return c;
}

const std::vector<SeriesColumn>& monitor_columns() {
  using M = MonitorSeries;
  static const std::vector<SeriesColumn> c = {
      {"turn", "turn", "the turn being tracked (0-based)",
       [](const M& m) -> const std::vector<double>& { return m.turn; }},
      {"x", "m", "beam-mean x", [](const M& m) -> const std::vector<double>& { return m.x; }},
      {"px", "1", "beam-mean P_x/p0", [](const M& m) -> const std::vector<double>& { return m.px; }},
      {"y", "m", "beam-mean y (lab frame)", [](const M& m) -> const std::vector<double>& { return m.y; }},
      {"py", "1", "beam-mean P_y/p0 (lab frame)", [](const M& m) -> const std::vector<double>& { return m.py; }},
      {"delta", "1", "beam-mean dp/p0", [](const M& m) -> const std::vector<double>& { return m.delta; }},
      {"sx", "1", "beam-mean s_x", [](const M& m) -> const std::vector<double>& { return m.sx; }},
      {"sy", "1", "beam-mean s_y (lab frame)", [](const M& m) -> const std::vector<double>& { return m.sy; }},
      {"ss", "1", "beam-mean s_s", [](const M& m) -> const std::vector<double>& { return m.ss; }},
      {"alive", "1", "particles counted", [](const M& m) -> const std::vector<double>& { return m.alive; }},
  };
  return c;
}
}  // namespace sextant
