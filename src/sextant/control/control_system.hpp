#pragma once
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "sextant/control/actuator.hpp"
#include "sextant/control/pid.hpp"
#include "sextant/control/polarimeter.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

/// Sign of the loop (docs/theory.md, "Control"): the PID works in sextant's signs,
/// e = target - <s_x> with s_x radially outward and k_s (+k_s at QF) as in the ring.
/// With d(rate)/dk_s > 0 on this ring (examples/fixed-sextupole-scan) that is negative
/// feedback for positive K_P and K_D, so the paper's gains work as printed
/// (K_P = 300, K_D = 300 s). The zero crossing puts the paper's k_s in sextant's sign;
/// the paper's "s_x towards the centre" then needs e = <s_x>(paper) - target for its
/// loop to be stable, which is the same loop.
/// Polarimeter at s = 0 (docs/theory.md, "Control"): the beam-average spin every turn, averaged over each
/// controller period (or cumulatively since injection), plus Gaussian noise of rms
/// `noise` (rad) on each period's <s_x>, from its own seeded generator. Or (counting) a
/// polarimeter that counts scattering events (docs/theory.md, "A polarimeter that
/// counts"): each period the beam loses exp(-t0/lifetime) - exp(-t1/lifetime) of its
/// injected `intensity` onto the target, `efficiency` of those are counted in four
/// counters (draw_counts), and the window's counts give <s_x> (estimate_polarization).
/// Defaults: the scenario schema's (control.polarimeter.*, control.pid.period at the
/// paper's ring's revolution period).
struct PolarimeterSettings {
  int64_t turns_per_period = 26;  // tau = turns_per_period * T_rev
  bool cumulative = true;
  double noise = 0.0;
  // Where the noise enters: false, on each measurement (the window's mean) at every
  // update; true, on each period's <s_x> estimate before the window averages it (a
  // cumulative window then averages the noise down as 1/sqrt(periods)).
  bool noise_per_period = false;
  uint64_t seed = 1;
  bool counting = false;        // the counting model (else Gaussian noise)
  double intensity = 1e10;      // particles stored at injection (beam.intensity)
  double lifetime = 1000;       // s: the beam's decay by the extraction onto the target
  double efficiency = 0.01;     // counted events per extracted particle
  double analysing_power = 0.6; // A
  // An A(theta) table's bins over the counters' acceptance (polarimeter.hpp); empty:
  // the one analysing power above.
  std::vector<AnalyserBin> analyser;
  /// sqrt(<A^2>) over the counted events (the constant A without a table): the small-A P
  /// error of the estimate from n counts in a pair is 1/(sqrt(<A^2>) sqrt(n)).
  double figure_of_merit() const;
  /// <A> over the counted events: what the summed counts' asymmetry divided by P is.
  double mean_analysing_power() const;
  // Counting, `period` window: the loop acts only once the counts gathered since its last
  // update measure <s_x> to this error (rad) or better; until then the knobs hold
  // (0: every period).
  double update_error = 0;
};

/// One sextupole family with its own loop: the knob it drives, the PID, the actuator.
struct FamilySettings {
  std::string knob = "sextupole.strength";
  bool enabled = true;  // false: the knob stays at its initial value (open loop)
  PidSettings pid;
  ActuatorSettings actuator;
};

/// Stray vertical field redrawn uniformly in [base, base + spread] at every controller
/// period (the paper's random 0-20 pT case); spread = 0: constant.
struct StrayFieldSettings {
  double base = 0.0, spread = 0.0;  // T
};

/// Most control samples a run records (about 50 MiB with timeseries.csv; 26 s of
/// storage on the paper's ring at every period).
inline constexpr int64_t kMaxControlSamples = int64_t{1} << 18;

struct ControlSample {
  double time = 0;       // end of the period, s
  double mean_sx = 0;    // <s_x> averaged over this period (sextant sign), rad
  double window_sx = 0;  // over the polarimeter's window (this period, or since injection)
  double measured = 0;   // what the polarimeter reports: window_sx + noise
  double noise = 0;      // the noise drawn for this period
  double mean_sy = 0, mean_ss = 0, polarization = 0, inplane_polarization = 0;
  double vertical_field = 0;
  // The counting polarimeter: the particles stored at the period's end, this period's
  // counts and the window's estimate (its asymmetries and <s_x>, <s_y> with errors).
  double intensity = 0;
  PolarimeterCounts counts;
  PolarizationEstimate estimate;
  bool updated = true;      // the loop acted at this period's end
  double update_periods = 1;  // the periods the measurement's counts span
  struct Family {
    double error = 0, p = 0, i = 0, d = 0, set = 0, applied = 0;
    // A response-matrix loop: the measured <s_x> of this family's signal (signal f: the
    // beam for the first family, the pilot bunch for the second); NaN otherwise.
    double signal = std::numeric_limits<double>::quiet_NaN();
  };
  std::vector<Family> family;
};

/// What a controller sees at the end of a period (the inputs of a user controller).
struct ControllerInput {
  double time = 0;       // end of the period, s
  double mean_sx = 0;    // <s_x> over this period, rad
  double window_sx = 0;  // over the polarimeter's window
  double measured = 0;   // window_sx + noise: what the polarimeter reports
  double noise = 0;
  double measured_error = 0;  // its stated error: the Gaussian noise's rms, or the counts' error
  double period = 0;                // controller period, s
  std::vector<std::string> knobs;   // the families' knobs
  std::vector<double> knob_values;  // their values now (as applied, without ripple)
  // Every signal the polarimeter reads, measured as `measured` is: the beam's <s_x>
  // (= measured) first, then each bunch of set_signals (the pilot bunch).
  std::vector<double> signals;
  // Each signal's target: its family's control.pid target (with lock_in shifted by the
  // signal's value when the loops closed).
  std::vector<double> targets;
  // control.scheme = response_matrix: the response matrix R[b][f] the run measured (or
  // was given), rad/s per knob unit; empty otherwise.
  std::vector<std::vector<double>> response;
  // Every knob of the ring (Ring::knobs, in its order) and its value now: the readbacks
  // of what a controller outside may set besides the loop's families.
  std::vector<std::pair<std::string, double>> ring_knobs;
};

/// What a controller returns: the new set value of each family's knob (one per family,
/// in order, handed to each family's actuator), and set values of other knobs of the ring
/// (RF, quadrupoles, stray fields, ... : Ring::knobs other than the families'), applied
/// directly at the end of this period, in the order given.
struct ControllerOutput {
  std::vector<double> knobs;
  std::vector<std::pair<std::string, double>> ring;
};

/// A response-matrix loop (control.scheme = response_matrix): the polarimeter reads the
/// beam and `bunches` apart, one signal per family, and family f's PID acts on the
/// decoupled error (W e)_f, W = diag(R) R^-1, R[b][f] = d(rate of signal b)/d(knob f):
/// with a diagonal R each family sees its own signal's error, and in general a change
/// of (W e)_f moves only family f (docs/theory.md, "Several families").
struct SignalSettings {
  struct Range {
    std::size_t first = 0, last = 0;  // particles [first, last) of the tracked beam
  };
  std::vector<Range> bunches;              // the signals after the beam's
  std::vector<std::vector<double>> response;  // R, (1 + bunches) x families (empty: lock_in)
  // Measuring R in the fill (control.response.measure = lock_in): for the first
  // cycles * 2^families * half_period controller periods the loops are open and family f's
  // knob is its start value + amplitude * c_f(n), c_f(n) = +1 for even n / (half_period 2^f),
  // else -1 (square waves orthogonal over a cycle); each signal's per-period rate
  // y_b(n) = (v_b(n) - v_b(n-1)) / tau (v: the period's <s_x> plus its noise draw) is fitted
  // by least squares on c_b + sum_f R_bf x_f(n), x_f(n) the knob applied over periods n-1
  // and n averaged (the mean of s_x over period n moves by tau (rate_{n-1} + rate_n) / 2),
  // over the whole stretch and over each cycle alone (their spread: response_error()).
  // Then the knobs return to their start values and the loops close on W of that R,
  // bumplessly: each signal's target is shifted by its value at the close, and a
  // cumulative window restarts there.
  struct LockIn {
    int64_t half_period = 0;  // controller periods; 0: no lock-in (R given)
    int64_t cycles = 0;
    double amplitude = 0.0;   // knob units
  } lock_in;
};
/// W = diag(R) R^-1 of a square response matrix, or InputError when R is singular to
/// working accuracy (the signals do not tell the families apart).
std::vector<std::vector<double>> decoupling_matrix(const std::vector<std::vector<double>>& response);
/// A controller in place of the built-in PIDs (ControllerOutput).
using Controller = std::function<ControllerOutput(const ControllerInput&)>;

/// The measurement-and-control loop, an observer of the turn loop (called after every
/// turn). Without any enabled family it is a pure polarimeter (records <s_x> per period,
/// changes nothing).
class ControlSystem : public Observer {
 public:
  ControlSystem(Ring& ring, const PolarimeterSettings& pol, std::vector<FamilySettings> families,
                const StrayFieldSettings& stray);

  /// Called after every turn with the beam means of the spin at the polarimeter.
  /// `time` = turns_done * T_rev.
  void on_turn(int64_t turns_done, double time, const double mean_s[3], Ring& ring);
  /// Observer: on_turn with the turn's beam means (while any particle is left).
  void turn(TurnContext& ctx) override;
  /// Replaces the PIDs of the enabled families by `c`, called once per period. With MPI
  /// ranks (`comm`) it is called on rank 0 only and its output broadcast, so every rank
  /// applies the same values (and an exception on rank 0 ends every rank's run).
  /// The response-matrix loop's signals (checked against the families; see SignalSettings).
  /// With lock_in, `ring`'s knobs start the dither.
  void set_signals(const SignalSettings& s, Ring& ring);
  /// Whether this loop can read `bunches` signals beside the beam's (InputError if not).
  void check_signals(std::size_t bunches) const;
  const SignalSettings& signals() const { return sig_; }
  const std::vector<std::vector<double>>& decoupling() const { return w_; }
  /// lock_in: the controller periods the dither lasts, and whether it still runs.
  int64_t lock_in_periods() const { return lock_in_periods_; }
  bool measuring_response() const { return periods_ < lock_in_periods_; }
  /// The warnings of response_warnings() on the matrix the lock-in measured (when it ended).
  const std::vector<std::string>& response_notes() const { return notes_; }
  /// lock_in with two cycles or more: each response's standard error from the spread of
  /// the cycles' own fits (empty otherwise).
  const std::vector<std::vector<double>>& response_error() const { return error_; }
  void set_controller(Controller c, const class Comm* comm = nullptr) {
    controller_ = std::move(c);
    comm_ = comm;
  }

  /// The recorded samples: every period's, or in a run of more than kMaxControlSamples
  /// periods every sample_stride()-th and the last (memory independent of storage time).
  const std::vector<ControlSample>& samples() const { return samples_; }
  /// Record at most about `most` samples over a run of `periods` periods.
  void limit_samples(int64_t periods, int64_t most = kMaxControlSamples);
  int64_t sample_stride() const { return sample_stride_; }
  /// Counting polarimeter: the periods whose window had no up or down counts (the loop
  /// then held the last measurement).
  int64_t empty_periods() const { return empty_periods_; }
  /// Periods done, and the last one's sample (whether recorded or not).
  int64_t periods() const { return periods_; }
  const ControlSample& last_sample() const { return last_; }
  void finish(TurnContext&) override;
  const std::vector<FamilySettings>& families() const { return fam_; }
  double period() const { return period_; }
  const PolarimeterSettings& polarimeter() const { return pol_; }
  /// The k_s the family's magnet has now (without ripple).
  double applied(std::size_t family) const { return act_[family].static_value(); }
  bool active() const;
  /// Checkpoint state: loops, actuators, polarimeter sums, generators, recorded samples.
  void transfer(Archive& a) override;

 private:
  PolarimeterSettings pol_;
  std::vector<FamilySettings> fam_;
  std::vector<Pid> pid_;
  std::vector<Actuator> act_;
  StrayFieldSettings stray_;
  double period_ = 0.0;
  double acc_[3] = {0, 0, 0}, cum_[3] = {0, 0, 0};
  int64_t acc_n_ = 0, cum_n_ = 0;
  double noise_sum_ = 0.0;  // sum of the per-period draws (noise_per_period; rebuilt from samples_ on resume)
  PolarimeterCounts cum_counts_;  // counting: since injection
  double held_ = 0.0;             // counting: the last measurement (held through an empty window)
  int64_t empty_periods_ = 0;
  PolarimeterCounts since_update_;  // update_error: the counts since the last update
  // With an A(theta) table, the same two per bin (their sums are the two above).
  std::vector<PolarimeterCounts> cum_bins_, since_bins_;
  int64_t periods_since_update_ = 0;
  std::vector<double> last_set_;    // each family's last set value (held between updates)
  std::mt19937_64 noise_rng_, field_rng_;
  std::vector<ControlSample> samples_;
  int64_t periods_ = 0, sample_stride_ = 1;
  ControlSample last_;
  bool last_appended_ = false;  // finish() added last_ to samples_
  bool ripple_ = false;
  Controller controller_;
  const class Comm* comm_ = nullptr;
  // Response-matrix signals after the beam's: per bunch its <s_x> this turn and sums.
  struct Signal {
    double now = 0, acc = 0, cum = 0, noise_sum = 0;
    int64_t acc_n = 0, cum_n = 0;
  };
  SignalSettings sig_;
  std::vector<std::vector<double>> w_;
  std::vector<Signal> bunch_;
  // lock_in: the stretch's length, the knobs' start values, the knobs applied this period
  // and the last, the signals' last period values, and the normal equations' sums
  // (row-major (1 + F)^2, and (1 + F) x signals) of the fit about the start values.
  int64_t lock_in_periods_ = 0;
  std::vector<double> k0_, x_now_, x_prev_, v_prev_, xtx_, xty_;
  std::vector<double> held_at_close_;  // each signal's value when the loops closed (their targets' shift)
  std::vector<std::string> notes_;
  std::vector<std::vector<double>> error_;
  static std::vector<std::vector<double>> lock_in_fit(std::vector<double> a, std::vector<double> y, std::size_t n);
  ControllerOutput call_controller(const ControllerInput& in);
  void lock_in_period(const std::vector<double>& v, double time, ControlSample& s, Ring& ring);
  void measured_response(std::vector<std::vector<double>> r);
};
/// What a response matrix says of the loop that decouples with it, as warnings (none:
/// empty): its condition number above 100 (max-row-sum norms: the decoupling amplifies the
/// signals' noise and the matrix's own error that much), a family whose K_P or K_D has the
/// sign of positive feedback on its signal, and with a period window a loop factor
/// |R_ff| tau (K_P + 2 K_D) of 2 or more (docs/theory.md, "Several families").
std::vector<std::string> response_warnings(const ControlSystem& control);
/// control.polarimeter.update_error: the warning (empty if none) when, by the run's end
/// (`duration`), the loop would wait so long for its counts that the P term's loop factor
/// interval * |slope| * K_P (slope = d(rate)/dk_s) reaches 2, beyond which a P loop on
/// this integrating plant oscillates with growing amplitude.
std::string adaptive_loop_warning(const PolarimeterSettings& p, double period, double kp, double slope,
                                  double duration);
}  // namespace sextant
