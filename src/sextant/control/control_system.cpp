#include "sextant/control/control_system.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/parallel/comm.hpp"

namespace sextant {
namespace {
// Solves A X = Y in place (A m x m, Y m x k, both row-major; X left in y) by Gauss-Jordan
// with partial pivoting: false when a pivot falls below `tiny` times A's largest entry
// (singular to working accuracy).
bool gauss_jordan(std::vector<double>& a, std::vector<double>& y, std::size_t m, std::size_t k, double tiny) {
  double scale = 0.0;
  for (double x : a) scale = std::max(scale, std::abs(x));
  for (std::size_t c = 0; c < m; ++c) {
    std::size_t p = c;
    for (std::size_t i = c + 1; i < m; ++i)
      if (std::abs(a[i * m + c]) > std::abs(a[p * m + c])) p = i;
    if (!(std::abs(a[p * m + c]) > tiny * scale)) return false;
    for (std::size_t j = 0; j < m; ++j) std::swap(a[p * m + j], a[c * m + j]);
    for (std::size_t j = 0; j < k; ++j) std::swap(y[p * k + j], y[c * k + j]);
    const double d = a[c * m + c];
    for (std::size_t j = 0; j < m; ++j) a[c * m + j] /= d;
    for (std::size_t j = 0; j < k; ++j) y[c * k + j] /= d;
    for (std::size_t i = 0; i < m; ++i)
      if (i != c) {
        const double q = a[i * m + c];
        for (std::size_t j = 0; j < m; ++j) a[i * m + j] -= q * a[c * m + j];
        for (std::size_t j = 0; j < k; ++j) y[i * k + j] -= q * y[c * k + j];
      }
  }
  return true;
}
}  // namespace

double PolarimeterSettings::figure_of_merit() const {
  if (analyser.empty()) return analysing_power;
  double a2 = 0.0;
  for (const AnalyserBin& b : analyser) a2 += b.share * b.analysing_power * b.analysing_power;
  return std::sqrt(a2);
}

double PolarimeterSettings::mean_analysing_power() const {
  if (analyser.empty()) return analysing_power;
  double a = 0.0;
  for (const AnalyserBin& b : analyser) a += b.share * b.analysing_power;
  return a;
}

ControlSystem::ControlSystem(Ring& ring, const PolarimeterSettings& pol, std::vector<FamilySettings> families,
                             const StrayFieldSettings& stray)
    : pol_(pol),
      fam_(std::move(families)),
      stray_(stray),
      noise_rng_(pol.seed ^ 0xA5A5A5A55A5A5A5Aull),
      field_rng_(pol.seed ^ 0x0123456789ABCDEFull) {
  if (pol_.turns_per_period < 1) throw InputError("controller period must be at least one turn");
  if (pol_.counting && !(pol_.intensity > 0 && pol_.lifetime > 0 && pol_.efficiency > 0 && pol_.efficiency <= 1 &&
                         pol_.analysing_power > 0 && pol_.analysing_power <= 1))
    throw InputError("counting polarimeter: intensity and lifetime must be positive, efficiency and analysing power in (0, 1]");
  if (pol_.counting && !pol_.analyser.empty() && !(pol_.figure_of_merit() > 0))
    throw InputError("counting polarimeter: the A(theta) table's analysing power is zero over the acceptance");
  cum_bins_.assign(pol_.analyser.size(), {});
  since_bins_.assign(pol_.analyser.size(), {});
  period_ = static_cast<double>(pol_.turns_per_period) * ring.revolution_period();
  for (auto& f : fam_) {
    if (!ring.has_knob(f.knob)) throw InputError("control: the ring has no knob '" + f.knob + "'");
    // The family starts from the knob's value: in the positional form that is the PID's
    // offset (its initial guess), in the incremental form its first output.
    const double k0 = ring.knob(f.knob);
    f.pid.period = period_;
    f.pid.offset = k0;
    pid_.emplace_back(f.pid);
    act_.emplace_back(f.actuator, k0);
    last_set_.push_back(k0);
    if (f.actuator.ripple_amplitude != 0.0) ripple_ = true;
    if (f.enabled || act_.back().static_value() != k0) ring.set_knob(f.knob, act_.back().applied(0.0));
  }
  if (stray_.spread > 0.0) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    ring.set_knob("imperfections.vertical_field", stray_.base + stray_.spread * u(field_rng_));
  }
}

bool ControlSystem::active() const {
  for (const auto& f : fam_)
    if (f.enabled) return true;
  return false;
}

void ControlSystem::on_turn(int64_t turns_done, double time, const double mean_s[3], Ring& ring) {
  for (int j = 0; j < 3; ++j) {
    acc_[j] += mean_s[j];
    cum_[j] += mean_s[j];
  }
  ++acc_n_;
  ++cum_n_;
  for (Signal& b : bunch_) {
    b.acc += b.now;
    b.cum += b.now;
    ++b.acc_n;
    ++b.cum_n;
  }
  const bool period_end = turns_done % pol_.turns_per_period == 0;
  if (period_end) {
    const double n = static_cast<double>(acc_n_);
    ControlSample s;
    s.time = time;
    s.mean_sx = acc_[0] / n;
    s.mean_sy = acc_[1] / n;
    s.mean_ss = acc_[2] / n;
    s.window_sx = pol_.cumulative ? cum_[0] / static_cast<double>(cum_n_) : s.mean_sx;
    s.polarization = std::sqrt(s.mean_sx * s.mean_sx + s.mean_sy * s.mean_sy + s.mean_ss * s.mean_ss);
    s.inplane_polarization = std::sqrt(s.mean_sx * s.mean_sx + s.mean_ss * s.mean_ss);
    if (pol_.noise > 0.0) {
      std::normal_distribution<double> g(0.0, pol_.noise);
      s.noise = g(noise_rng_);
    }
    if (pol_.counting) {
      // This period's events, from the injected intensity's share extracted onto the
      // target in the period, into the four counters; the window's counts estimate <s_x>.
      const double events =
          pol_.intensity * extracted_fraction(time - period_, time, pol_.lifetime) * pol_.efficiency;
      s.intensity = pol_.intensity * std::exp(-time / pol_.lifetime);
      const bool adaptive = pol_.update_error > 0.0;
      if (pol_.analyser.empty()) {
        s.counts = draw_counts(events, s.mean_sx, s.mean_sy, pol_.analysing_power, noise_rng_);
        cum_counts_ += s.counts;
        since_update_ += s.counts;
        s.estimate = estimate_polarization(pol_.cumulative ? cum_counts_ : adaptive ? since_update_ : s.counts,
                                           pol_.analysing_power);
      } else {
        // An A(theta) table: each bin counted with its own A, the bins' counts combined
        // with the weights that minimise the estimate's error.
        const std::vector<PolarimeterCounts> bins = draw_counts(events, s.mean_sx, s.mean_sy, pol_.analyser, noise_rng_);
        s.counts = total_counts(bins);
        cum_counts_ += s.counts;
        since_update_ += s.counts;
        for (std::size_t b = 0; b < bins.size(); ++b) {
          cum_bins_[b] += bins[b];
          since_bins_[b] += bins[b];
        }
        s.estimate = estimate_polarization(pol_.cumulative ? cum_bins_ : adaptive ? since_bins_ : bins, pol_.analyser);
      }
      ++periods_since_update_;
      s.update_periods = static_cast<double>(periods_since_update_);
      if (std::isfinite(s.estimate.px)) {
        if (adaptive && !(s.estimate.px_error <= pol_.update_error)) {
          s.updated = false;  // not yet measured well enough: gather the next period's counts too
        } else {
          held_ = s.estimate.px;
        }
      } else {
        ++empty_periods_;  // no counts to measure with: the last measurement holds
        s.updated = !adaptive;
      }
      if (s.updated) {
        since_update_ = {};
        since_bins_.assign(pol_.analyser.size(), {});
        periods_since_update_ = 0;
      }
      s.measured = held_;
      s.noise = s.measured - s.window_sx;
    } else if (pol_.noise_per_period && pol_.cumulative) {
      // Each period's estimate carries its own draw; the cumulative window is the mean of
      // the periods' estimates (every period has turns_per_period turns).
      noise_sum_ += s.noise;
      s.measured = s.window_sx + noise_sum_ * static_cast<double>(pol_.turns_per_period) / static_cast<double>(cum_n_);
    } else {
      s.measured = s.window_sx + s.noise;
    }
    s.family.resize(fam_.size());
    // The bunches' signals, measured as the beam's (their own noise draws after its).
    std::vector<double> signal{s.measured};
    // Each signal's own period: its mean over the period plus this period's draw (what
    // the lock-in fits).
    std::vector<double> own{s.mean_sx + s.noise};
    for (Signal& b : bunch_) {
      const double window = pol_.cumulative ? b.cum / static_cast<double>(b.cum_n) : b.acc / static_cast<double>(b.acc_n);
      double noise = 0.0;
      if (pol_.noise > 0.0) {
        std::normal_distribution<double> g(0.0, pol_.noise);
        noise = g(noise_rng_);
      }
      if (pol_.noise_per_period && pol_.cumulative) {
        b.noise_sum += noise;
        signal.push_back(window + b.noise_sum * static_cast<double>(pol_.turns_per_period) / static_cast<double>(b.cum_n));
      } else {
        signal.push_back(window + noise);
      }
      own.push_back(b.acc / static_cast<double>(b.acc_n) + noise);
      b.acc = 0.0;
      b.acc_n = 0;
    }
    if (!bunch_.empty())
      for (std::size_t f = 0; f < fam_.size(); ++f) s.family[f].signal = signal[f];
    std::vector<std::pair<std::string, double>> user_ring;  // a controller's other knobs
    if (measuring_response()) {
      lock_in_period(own, time, s, ring);
    } else {
    // The decoupled errors (W e)_f of a response-matrix loop, on each signal's target.
    std::vector<double> target;
    if (!bunch_.empty())
      for (std::size_t b = 0; b < signal.size(); ++b)
        target.push_back(fam_[b].pid.target + (held_at_close_.empty() ? 0.0 : held_at_close_[b]));
    std::vector<double> decoupled;
    if (!w_.empty())
      for (std::size_t f = 0; f < fam_.size(); ++f) {
        double e = 0.0;
        for (std::size_t b = 0; b < signal.size(); ++b) e += w_[f][b] * (target[b] - signal[b]);
        decoupled.push_back(e);
      }
    std::vector<double> user;
    // The loop's interval: the periods since its last update.
    const double interval = period_ * s.update_periods;
    if (controller_ && s.updated) {
      ControllerInput in;
      in.time = time;
      in.mean_sx = s.mean_sx;
      in.window_sx = s.window_sx;
      in.measured = s.measured;
      in.noise = s.noise;
      in.measured_error = pol_.counting ? s.estimate.px_error : pol_.noise;
      in.period = interval;
      in.signals = signal;
      in.targets = target;
      in.response = sig_.response;
      for (std::size_t f = 0; f < fam_.size(); ++f) {
        in.knobs.push_back(fam_[f].knob);
        in.knob_values.push_back(act_[f].static_value());
      }
      for (const Knob& k : ring.knobs()) in.ring_knobs.emplace_back(k.name, k.value);
      ControllerOutput answer = call_controller(in);
      user = std::move(answer.knobs);
      user_ring = std::move(answer.ring);
      if (user.size() != fam_.size())
        throw InputError("controller: returned " + std::to_string(user.size()) + " knob value(s) for " +
                         std::to_string(fam_.size()) + " famil" + (fam_.size() == 1 ? "y" : "ies"));
      for (double v : user)
        if (!std::isfinite(v)) throw InputError("controller: returned a non-finite knob value");
      // The other knobs, set as given (no actuator: a power supply's own model is the
      // controller's); a family's knob goes through its actuator, in `user`.
      for (const auto& [name, value] : user_ring) {
        for (const auto& f : fam_)
          if (f.knob == name)
            throw InputError("controller: '" + name + "' is a knob of the loop (it is set through its family)");
        try {
          (void)ring.knob_info(name);  // the ring's own refusal of an unknown knob, with its list
        } catch (const InputError& e) {
          throw InputError(std::string("controller: ") + e.what());
        }
        if (!std::isfinite(value)) throw InputError("controller: a non-finite value for knob '" + name + "'");
      }
    }
    for (std::size_t f = 0; f < fam_.size(); ++f) {
      auto& out = s.family[f];
      if (fam_[f].enabled && !s.updated) {
        // Between updates the set value holds (the actuator still follows it).
        out.set = last_set_[f];
        act_[f].set(out.set, period_);
        ring.set_knob(fam_[f].knob, act_[f].applied(time));
      } else if (fam_[f].enabled) {
        if (controller_) {
          out.error = w_.empty() ? fam_[f].pid.target - s.measured : decoupled[f];
          out.set = user[f];
        } else {
          // The PID's measurement is the one whose error is its signal's (decoupled) error.
          const PidTerms t = pid_[f].update(w_.empty() ? s.measured : fam_[f].pid.target - decoupled[f], interval);
          out.error = t.error;
          out.p = t.p;
          out.i = t.i;
          out.d = t.d;
          out.set = t.output;
        }
        last_set_[f] = out.set;
        act_[f].set(out.set, period_);
        ring.set_knob(fam_[f].knob, act_[f].applied(time));
      } else {
        out.set = ring.knob(fam_[f].knob);
      }
      out.applied = act_[f].static_value();
    }
    }
    s.vertical_field = ring.vertical_field;  // the field during this period
    // A controller's other knobs act from the next period on (after this one's record).
    for (const auto& [name, value] : user_ring) ring.set_knob(name, value);
    if (stray_.spread > 0.0) {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      ring.set_knob("imperfections.vertical_field", stray_.base + stray_.spread * u(field_rng_));
    }
    // Every period's sample up to kMaxControlSamples periods, then every sample_stride_-th
    // (the loop itself runs every period); the last period's is kept apart (finish()).
    ++periods_;
    last_ = s;
    if ((periods_ - 1) % sample_stride_ == 0) samples_.push_back(std::move(s));
    acc_[0] = acc_[1] = acc_[2] = 0.0;
    acc_n_ = 0;
  }
  if (ripple_) {
    // Ripple is applied continuously in time, resolved turn by turn: the value for the
    // next turn is taken at its start.
    for (std::size_t f = 0; f < fam_.size(); ++f)
      if (fam_[f].actuator.ripple_amplitude != 0.0) ring.set_knob(fam_[f].knob, act_[f].applied(time));
  }
}
}  // namespace sextant

namespace sextant {
ControllerOutput ControlSystem::call_controller(const ControllerInput& in) {
  if (!comm_ || comm_->size() == 1) return controller_(in);
  // Rank 0 asks the controller; every rank gets its answer (or its error) as bytes:
  // 'V', the count of family values, the values, then each ring knob's name, a NUL and
  // its value.
  std::string msg;
  ControllerOutput out;
  auto put = [&](const void* p, std::size_t n) { msg.append(static_cast<const char*>(p), n); };
  if (comm_->root()) {
    try {
      out = controller_(in);
      msg.assign(1, 'V');
      const uint64_t n = out.knobs.size();
      put(&n, sizeof n);
      put(out.knobs.data(), out.knobs.size() * sizeof(double));
      for (const auto& [name, value] : out.ring) {
        msg += name;
        msg += '\0';
        put(&value, sizeof value);
      }
    } catch (const std::exception& e) {
      msg.assign(1, 'E');
      msg.append(e.what());
    }
  }
  comm_->broadcast(msg, 0);
  if (msg.empty() || msg[0] == 'E') throw InputError(msg.empty() ? "controller: no answer from rank 0" : msg.substr(1));
  out = {};
  uint64_t n = 0;
  std::size_t at = 1;
  std::memcpy(&n, msg.data() + at, sizeof n);
  at += sizeof n;
  out.knobs.resize(n);
  std::memcpy(out.knobs.data(), msg.data() + at, n * sizeof(double));
  at += n * sizeof(double);
  while (at < msg.size()) {
    const std::size_t end = msg.find('\0', at);
    std::pair<std::string, double> kv{msg.substr(at, end - at), 0.0};
    std::memcpy(&kv.second, msg.data() + end + 1, sizeof(double));
    out.ring.push_back(std::move(kv));
    at = end + 1 + sizeof(double);
  }
  return out;
}

void ControlSystem::turn(TurnContext& ctx) {
  if (ctx.alive() == 0) return;
  // Each bunch's <s_x> over its particles not lost, in index order (a bunch with none
  // left keeps its last value).
  const Particles& beam = ctx.beam();
  for (std::size_t k = 0; k < bunch_.size(); ++k) {
    const auto& r = sig_.bunches[k];
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = r.first; i < std::min(r.last, beam.size()); ++i)
      if (!beam.lost[i]) {
        sum += beam.sx[i];
        ++n;
      }
    if (n > 0) bunch_[k].now = sum / static_cast<double>(n);
  }
  on_turn(ctx.turn, ctx.time, ctx.mean_spin(), ctx.ring());
}

void ControlSystem::set_signals(const SignalSettings& sg, Ring& ring) {
  check_signals(sg.bunches.size());
  sig_ = sg;
  bunch_.assign(sg.bunches.size(), Signal{});
  const std::size_t n = fam_.size();
  const auto& li = sg.lock_in;
  if (li.half_period <= 0) {
    w_ = decoupling_matrix(sg.response);
    return;
  }
  if (!(li.cycles >= 1 && li.amplitude > 0.0 && n < 20))
    throw InputError("control.response: the lock-in needs a positive amplitude, at least one cycle and fewer than 20 families");
  sig_.response.clear();
  lock_in_periods_ = li.cycles * (li.half_period << n);
  const std::size_t m = n + 1, cycles = static_cast<std::size_t>(li.cycles);
  xtx_.assign(cycles * m * m, 0.0);
  xty_.assign(cycles * m * n, 0.0);
  v_prev_.assign(n, 0.0);
  k0_ = last_set_;
  x_now_.assign(n, 0.0);
  // The first period's dither, set at injection.
  for (std::size_t f = 0; f < n; ++f) {
    last_set_[f] = k0_[f] + li.amplitude;  // c_f(0) = +1
    act_[f].set(last_set_[f], period_);
    ring.set_knob(fam_[f].knob, act_[f].applied(0.0));
    x_now_[f] = act_[f].static_value();
  }
  x_prev_ = x_now_;
}

void ControlSystem::lock_in_period(const std::vector<double>& v, double time, ControlSample& s, Ring& ring) {
  const std::size_t n = fam_.size(), m = n + 1;
  const int64_t k = periods_;  // this period, from 0
  const auto& li = sig_.lock_in;
  if (k > 0) {
    // This period's rate per signal, on the knobs of this period and the last (about
    // their start values) and a constant, into its cycle's sums.
    const std::size_t cycle = static_cast<std::size_t>(k / (li.half_period << n));
    double* a = xtx_.data() + cycle * m * m;
    double* y = xty_.data() + cycle * m * n;
    std::vector<double> row(m, 1.0);
    for (std::size_t f = 0; f < n; ++f) row[1 + f] = 0.5 * (x_now_[f] + x_prev_[f]) - k0_[f];
    for (std::size_t i = 0; i < m; ++i) {
      for (std::size_t j = 0; j < m; ++j) a[i * m + j] += row[i] * row[j];
      for (std::size_t b = 0; b < n; ++b) y[i * n + b] += row[i] * (v[b] - v_prev_[b]) / period_;
    }
  }
  v_prev_ = v;
  x_prev_ = x_now_;
  const bool last = k + 1 == lock_in_periods_;
  for (std::size_t f = 0; f < n; ++f) {
    const bool up = ((k + 1) / (li.half_period << f)) % 2 == 0;
    auto& out = s.family[f];
    out.set = last ? k0_[f] : k0_[f] + (up ? li.amplitude : -li.amplitude);
    last_set_[f] = out.set;
    act_[f].set(out.set, period_);
    ring.set_knob(fam_[f].knob, act_[f].applied(time));
    x_now_[f] = out.applied = act_[f].static_value();
  }
  if (!last) return;
  // The loops close without a bump: each signal's target moves by where the open stretch
  // left it (its last period's value), and a cumulative window starts again from the next
  // period. (Closing on the targets themselves, the stretch's drift of <s_x>, 5e-4 rad in
  // examples/two-families, is an error the loops ring on for the rest of a 0.3 s run.)
  held_at_close_ = v;
  cum_[0] = cum_[1] = cum_[2] = 0.0;
  cum_n_ = 0;
  noise_sum_ = 0.0;
  for (Signal& b : bunch_) {
    b.cum = b.noise_sum = 0.0;
    b.cum_n = 0;
  }
  // The whole stretch's fit, and each cycle's alone: their spread estimates the matrix's
  // error (the residuals are not white: the bunch-mean rate's synchrotron oscillation
  // leaks into the fit, so the fit's own standard errors would understate it).
  const std::size_t cycles = static_cast<std::size_t>(li.cycles);
  std::vector<double> a(m * m, 0.0), y(m * n, 0.0);
  for (std::size_t c = 0; c < cycles; ++c) {
    for (std::size_t i = 0; i < m * m; ++i) a[i] += xtx_[c * m * m + i];
    for (std::size_t i = 0; i < m * n; ++i) y[i] += xty_[c * m * n + i];
  }
  std::vector<std::vector<double>> r = lock_in_fit(a, y, n);
  error_.clear();
  if (cycles >= 2) {
    error_.assign(n, std::vector<double>(n, 0.0));
    for (std::size_t c = 0; c < cycles; ++c) {
      const auto rc = lock_in_fit(std::vector<double>(xtx_.begin() + c * m * m, xtx_.begin() + (c + 1) * m * m),
                                  std::vector<double>(xty_.begin() + c * m * n, xty_.begin() + (c + 1) * m * n), n);
      for (std::size_t b = 0; b < n; ++b)
        for (std::size_t f = 0; f < n; ++f) error_[b][f] += (rc[b][f] - r[b][f]) * (rc[b][f] - r[b][f]);
    }
    // The standard error of the mean of the cycles' estimates.
    const double kc = static_cast<double>(cycles);
    for (auto& row : error_)
      for (double& e : row) e = std::sqrt(e / (kc - 1.0) / kc);
  }
  measured_response(std::move(r));
}

std::vector<std::vector<double>> ControlSystem::lock_in_fit(std::vector<double> a, std::vector<double> y,
                                                            std::size_t n) {
  // The normal equations' solution: R[b][f] = theta_b[1 + f].
  if (!gauss_jordan(a, y, n + 1, n, 1e-12))
    throw InputError("control.response (lock_in): the dither did not move the knobs apart (an actuator's "
                     "hysteresis wider than control.response.step, a slew limit or a delay longer than the "
                     "dither's half period?): no response matrix to decouple with");
  std::vector<std::vector<double>> r(n, std::vector<double>(n));
  for (std::size_t b = 0; b < n; ++b)
    for (std::size_t f = 0; f < n; ++f) r[b][f] = y[(1 + f) * n + b];
  return r;
}

void ControlSystem::measured_response(std::vector<std::vector<double>> r) {
  w_ = decoupling_matrix(r);
  sig_.response = std::move(r);
  notes_ = response_warnings(*this);
}

std::vector<std::string> response_warnings(const ControlSystem& control) {
  std::vector<std::string> out;
  const auto& r = control.signals().response;
  const auto& w = control.decoupling();
  const std::string who = "control.scheme = response_matrix: ";
  // The condition number (max-row-sum norms) of R: R^-1 = diag(R)^-1 W.
  double norm = 0.0, inv = 0.0;
  for (std::size_t b = 0; b < w.size(); ++b) {
    double x = 0.0, q = 0.0;
    for (std::size_t f = 0; f < w.size(); ++f) {
      x += std::abs(r[b][f]);
      q += std::abs(w[b][f] / r[b][b]);
    }
    norm = std::max(norm, x);
    inv = std::max(inv, q);
  }
  char m[600];
  if (norm * inv > 100.0) {
    std::snprintf(m, sizeof m,
                  "%sthe response matrix's condition number is %.3g: the signals barely tell the families apart, and "
                  "the decoupled errors amplify the signals' noise and the matrix's error up to that much (give the "
                  "pilot bunch a stronger difference from the beam, in another plane)",
                  who.c_str(), norm * inv);
    out.push_back(m);
  }
  // The lock-in's matrix against its cycles' spread.
  const auto& err = control.response_error();
  for (std::size_t b = 0; b < err.size(); ++b) {
    double largest = 0.0, worst = 0.0;
    for (std::size_t f = 0; f < err[b].size(); ++f) {
      largest = std::max(largest, std::abs(r[b][f]));
      worst = std::max(worst, err[b][f]);
    }
    if (worst > 0.1 * largest) {
      std::snprintf(m, sizeof m,
                    "%sthe lock-in's responses of signal %zu are uncertain: the dither's cycles give them to +-%.3g "
                    "(standard error) against its largest response %.3g; the decoupling is that far off (raise "
                    "control.response.step or .cycles: the bunch-mean rate's synchrotron oscillation is in the fit)",
                    who.c_str(), b + 1, worst, largest);
      out.push_back(m);
    }
  }
  for (std::size_t f = 0; f < r.size(); ++f) {
    const auto& fam = control.families()[f];
    const auto& p = fam.pid;
    const double rf = r[f][f];
    if (rf * p.kp < 0 || rf * p.kd < 0) {
      std::snprintf(m, sizeof m,
                    "%sfamily %zu (%s) has d(rate)/dk = %g rad/s per knob unit on its signal, so its K_P and K_D "
                    "need the sign of %s1 for negative feedback (K_P = %g, K_D = %g)",
                    who.c_str(), f + 1, fam.knob.c_str(), rf, rf > 0 ? "+" : "-", p.kp, p.kd);
      out.push_back(m);
    }
    // A period window: e_{n+1} = e_n - a k_n with a = |R_ff| tau is unstable for
    // a (K_P + 2 K_D) >= 2 (K_D per period; necessary, not sufficient).
    const double tau = control.period();
    const double kd = p.derivative_per_period ? std::abs(p.kd) : std::abs(p.kd) / tau;
    const double factor = std::abs(rf) * tau * (std::abs(p.kp) + 2.0 * kd);
    if (!control.polarimeter().cumulative && factor >= 2.0) {
      std::snprintf(m, sizeof m,
                    "%sfamily %zu (%s)'s loop factor |R_ff| tau (K_P + 2 K_D) = %.3g is 2 or more: with a period "
                    "window the loop oscillates with growing amplitude; lower its gains below %.3g for K_P + 2 K_D",
                    who.c_str(), f + 1, fam.knob.c_str(), factor, 2.0 / (std::abs(rf) * tau));
      out.push_back(m);
    }
  }
  return out;
}

void ControlSystem::check_signals(std::size_t bunches) const {
  if (pol_.counting)
    throw InputError("control.scheme = response_matrix reads each bunch's <s_x> with the Gaussian polarimeter "
                     "(control.polarimeter.model = gaussian): the counting model counts one beam");
  const std::size_t n = 1 + bunches;
  if (fam_.size() != n)
    throw InputError("control.scheme = response_matrix: " + std::to_string(n) + " signals (the beam and " +
                     std::to_string(bunches) + " pilot bunch(es)) for " + std::to_string(fam_.size()) + " famil" +
                     (fam_.size() == 1 ? "y" : "ies") + ": one signal per family");
  for (const auto& f : fam_)
    if (!f.enabled) throw InputError("control.scheme = response_matrix: every family's loop must be enabled");
}

std::vector<std::vector<double>> decoupling_matrix(const std::vector<std::vector<double>>& r) {
  const std::size_t n = r.size();
  for (const auto& row : r)
    if (row.size() != n) throw InputError("control.response.matrix: the response matrix must be square (signals x families)");
  for (const auto& row : r)
    for (double v : row)
      if (!std::isfinite(v)) throw InputError("control.response.matrix: a response is not finite");
  // [R | I] by Gauss-Jordan; singular to working accuracy when a pivot falls below 1e-9
  // of the largest response.
  std::vector<double> a, inv(n * n, 0.0);
  for (const auto& row : r) a.insert(a.end(), row.begin(), row.end());
  for (std::size_t i = 0; i < n; ++i) inv[i * n + i] = 1.0;
  if (!gauss_jordan(a, inv, n, n, 1e-9))
    throw InputError("control.response.matrix is singular: the signals do not tell the families apart (give the "
                     "pilot bunch a different emittance or momentum spread from the beam's)");
  std::vector<std::vector<double>> w(n, std::vector<double>(n));
  for (std::size_t f = 0; f < n; ++f)
    for (std::size_t b = 0; b < n; ++b) w[f][b] = inv[f * n + b] * r[f][f];
  return w;
}

void ControlSystem::transfer(Archive& a) {
  a.expect(pid_.size(), "the number of sextupole loops");
  for (auto& p : pid_) p.transfer(a);
  for (auto& x : act_) x.transfer(a);
  for (double& v : acc_) a.pod(v);
  for (double& v : cum_) a.pod(v);
  a.pod(acc_n_);
  a.pod(cum_n_);
  a.text(noise_rng_);
  a.text(field_rng_);
  uint64_t n = samples_.size();
  a.pod(n);
  a.check_count(n, 11 * sizeof(double), "control samples");
  if (a.reading()) samples_.resize(n);
  for (auto& s : samples_) {
    for (double* v : {&s.time, &s.mean_sx, &s.window_sx, &s.measured, &s.noise, &s.mean_sy, &s.mean_ss, &s.polarization,
                      &s.inplane_polarization, &s.vertical_field})
      a.pod(*v);
    a.vec(s.family);
    if (a.reading() && s.family.size() != pid_.size())
      throw InputError("checkpoint: a control sample's families differ from the scenario's sextupole loops");
  }
  if (pol_.counting) {
    auto counted = [&a](ControlSample& x) {
      a.pod(x.intensity);
      a.pod(x.counts);
      a.pod(x.estimate);
      a.pod(x.updated);
      a.pod(x.update_periods);
    };
    for (auto& x : samples_) counted(x);
    counted(last_);
    a.pod(cum_counts_);
    a.pod(held_);
    a.pod(empty_periods_);
    a.pod(since_update_);
    a.pod(periods_since_update_);
    a.vec(last_set_);
    if (!pol_.analyser.empty()) {
      // The A(theta) table's per-bin window counts, flattened (left, right, up, down).
      for (std::vector<PolarimeterCounts>* bins : {&cum_bins_, &since_bins_}) {
        std::vector<double> flat;
        for (const PolarimeterCounts& c : *bins) flat.insert(flat.end(), {c.left, c.right, c.up, c.down});
        a.vec(flat);
        if (a.reading()) {
          if (flat.size() != 4 * pol_.analyser.size())
            throw InputError("checkpoint: its polarimeter's A(theta) bins differ from the scenario's");
          for (std::size_t b = 0; b < bins->size(); ++b)
            (*bins)[b] = {flat[4 * b], flat[4 * b + 1], flat[4 * b + 2], flat[4 * b + 3]};
        }
      }
    }
  }
  a.pod(periods_);
  a.pod(noise_sum_);
  a.expect(bunch_.size(), "the pilot bunches the polarimeter reads");
  for (Signal& b : bunch_)
    for (double* v : {&b.now, &b.acc, &b.cum, &b.noise_sum}) a.pod(*v);
  for (Signal& b : bunch_) {
    a.pod(b.acc_n);
    a.pod(b.cum_n);
  }
  for (double* v : {&last_.time, &last_.mean_sx, &last_.window_sx, &last_.measured, &last_.noise, &last_.mean_sy,
                    &last_.mean_ss, &last_.polarization, &last_.inplane_polarization, &last_.vertical_field})
    a.pod(*v);
  a.vec(last_.family);
  if (lock_in_periods_ > 0) {
    // The lock-in's sums and knobs, and the matrix once measured (its W and warnings
    // follow from it).
    for (std::vector<double>* v : {&k0_, &x_now_, &x_prev_, &v_prev_, &xtx_, &xty_, &last_set_, &held_at_close_})
      a.vec(*v);
    const std::size_t n = fam_.size();
    std::vector<double> flat, flat_error;
    for (const auto& row : sig_.response) flat.insert(flat.end(), row.begin(), row.end());
    for (const auto& row : error_) flat_error.insert(flat_error.end(), row.begin(), row.end());
    a.vec(flat);
    a.vec(flat_error);
    if (a.reading()) {
      const std::size_t m = n + 1, cycles = static_cast<std::size_t>(sig_.lock_in.cycles);
      if (k0_.size() != n || x_now_.size() != n || x_prev_.size() != n || v_prev_.size() != n ||
          xtx_.size() != cycles * m * m || xty_.size() != cycles * m * n || last_set_.size() != n ||
          held_at_close_.size() != (measuring_response() ? 0 : n) ||
          !(flat.empty() || flat.size() == n * n) || flat.empty() != measuring_response())
        throw InputError("checkpoint: the lock-in's state does not fit the scenario's families");
      if (!(flat_error.empty() || flat_error.size() == n * n))
        throw InputError("checkpoint: the lock-in's state does not fit the scenario's families");
      error_.clear();
      for (std::size_t b = 0; b < flat_error.size() / std::max<std::size_t>(1, n); ++b)
        error_.emplace_back(flat_error.begin() + b * n, flat_error.begin() + (b + 1) * n);
      if (!flat.empty()) {
        std::vector<std::vector<double>> r(n);
        for (std::size_t b = 0; b < n; ++b) r[b].assign(flat.begin() + b * n, flat.begin() + (b + 1) * n);
        measured_response(std::move(r));
      }
    }
  }
}

void ControlSystem::limit_samples(int64_t periods, int64_t most) {
  sample_stride_ = periods <= most ? 1 : periods / most + 1;
}

void ControlSystem::finish(TurnContext&) {
  // The last period's sample ends the series, kept or not by the stride.
  if (!last_appended_ && periods_ > 0 && (periods_ - 1) % sample_stride_ != 0) {
    samples_.push_back(last_);
    last_appended_ = true;
  }
}
std::string adaptive_loop_warning(const PolarimeterSettings& p, double period, double kp, double slope,
                                  double duration) {
  if (!p.counting || !(p.update_error > 0.0)) return {};
  // The counts in the down-up pair that give the error (small A P), at the pair's rate at
  // the run's end: the longest interval, in whole periods.
  const double fom = p.figure_of_merit();
  const double needed = 1.0 / (fom * p.update_error * fom * p.update_error);
  const double rate = 0.5 * p.efficiency * p.intensity * std::exp(-duration / p.lifetime) / p.lifetime;
  const double interval = std::max(1.0, std::ceil(needed / rate / period)) * period;
  const double factor = interval * std::abs(slope) * std::abs(kp);
  if (factor < 2.0) return {};
  char b[400];
  std::snprintf(b, sizeof b,
                "control.polarimeter.update_error: by the run's end the loop waits about %.3g s for its counts, and "
                "its P term's loop factor interval * |d(rate)/dk_s| * K_P = %.3g * %.3g * %.3g = %.2g exceeds 2: the "
                "loop oscillates with growing amplitude there; lower control.pid.kp below %.3g or the error's demand",
                interval, interval, std::abs(slope), std::abs(kp), factor, 2.0 / (interval * std::abs(slope)));
  return b;
}

}  // namespace sextant
