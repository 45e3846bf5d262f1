#include "sextant/control/control_system.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/parallel/comm.hpp"

namespace sextant {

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
      s.counts = draw_counts(events, s.mean_sx, s.mean_sy, pol_.analysing_power, noise_rng_);
      cum_counts_ += s.counts;
      since_update_ += s.counts;
      ++periods_since_update_;
      const bool adaptive = pol_.update_error > 0.0;
      s.estimate = estimate_polarization(pol_.cumulative ? cum_counts_ : adaptive ? since_update_ : s.counts,
                                         pol_.analysing_power);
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
      b.acc = 0.0;
      b.acc_n = 0;
    }
    // The decoupled errors (W e)_f of a response-matrix loop.
    std::vector<double> decoupled;
    if (!w_.empty())
      for (std::size_t f = 0; f < fam_.size(); ++f) {
        double e = 0.0;
        for (std::size_t b = 0; b < signal.size(); ++b) e += w_[f][b] * (fam_[b].pid.target - signal[b]);
        decoupled.push_back(e);
        s.family[f].signal = signal[f];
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
      in.response = sig_.response;
      for (std::size_t f = 0; f < fam_.size(); ++f) {
        in.knobs.push_back(fam_[f].knob);
        in.knob_values.push_back(act_[f].static_value());
      }
      user = call_controller(in);
      if (user.size() != fam_.size())
        throw InputError("controller: returned " + std::to_string(user.size()) + " knob value(s) for " +
                         std::to_string(fam_.size()) + " famil" + (fam_.size() == 1 ? "y" : "ies"));
      for (double v : user)
        if (!std::isfinite(v)) throw InputError("controller: returned a non-finite knob value");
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
    s.vertical_field = ring.vertical_field;  // the field during this period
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
std::vector<double> ControlSystem::call_controller(const ControllerInput& in) {
  if (!comm_ || comm_->size() == 1) return controller_(in);
  // Rank 0 asks the controller; every rank gets its answer (or its error) as bytes.
  std::string msg;
  std::vector<double> v;
  if (comm_->root()) {
    try {
      v = controller_(in);
      msg.assign(1, 'V');
      msg.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
    } catch (const std::exception& e) {
      msg.assign(1, 'E');
      msg.append(e.what());
    }
  }
  comm_->broadcast(msg, 0);
  if (msg.empty() || msg[0] == 'E') throw InputError(msg.empty() ? "controller: no answer from rank 0" : msg.substr(1));
  v.resize((msg.size() - 1) / sizeof(double));
  std::memcpy(v.data(), msg.data() + 1, v.size() * sizeof(double));
  return v;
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

void ControlSystem::set_signals(const SignalSettings& sg) {
  check_signals(sg.bunches.size());
  w_ = decoupling_matrix(sg.response);
  sig_ = sg;
  bunch_.assign(sg.bunches.size(), Signal{});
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
  // Gauss-Jordan with partial pivoting on [R | I]; singular to working accuracy when a
  // pivot falls below 1e-9 of the largest response.
  double scale = 0.0;
  for (const auto& row : r)
    for (double v : row) scale = std::max(scale, std::abs(v));
  std::vector<std::vector<double>> a = r, inv(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i) inv[i][i] = 1.0;
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t p = c;
    for (std::size_t i = c + 1; i < n; ++i)
      if (std::abs(a[i][c]) > std::abs(a[p][c])) p = i;
    if (!(std::abs(a[p][c]) > 1e-9 * scale))
      throw InputError("control.response.matrix is singular: the signals do not tell the families apart (give the "
                       "pilot bunch a different emittance or momentum spread from the beam's)");
    std::swap(a[p], a[c]);
    std::swap(inv[p], inv[c]);
    const double d = a[c][c];
    for (std::size_t j = 0; j < n; ++j) {
      a[c][j] /= d;
      inv[c][j] /= d;
    }
    for (std::size_t i = 0; i < n; ++i)
      if (i != c) {
        const double m = a[i][c];
        for (std::size_t j = 0; j < n; ++j) {
          a[i][j] -= m * a[c][j];
          inv[i][j] -= m * inv[c][j];
        }
      }
  }
  for (std::size_t f = 0; f < n; ++f)
    for (std::size_t b = 0; b < n; ++b) inv[f][b] *= r[f][f];
  return inv;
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
  const double needed = 1.0 / (p.analysing_power * p.update_error * p.analysing_power * p.update_error);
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
