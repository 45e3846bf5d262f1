#pragma once
// tracking.pace: the turn loop locked to the wall clock. Turn n of a run ends no earlier
// than (n - n0) T_rev / factor after turn n0, the first this process tracked (a resumed
// run re-anchors where it resumes); factor 1 is the beam's own speed. Every `every` turns
// (the controller period: what a control room sees) it records how late the loop was
// against that clock, so that a run that cannot keep up says so instead of slowing the
// ring's clock without a word.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <string>
#include <thread>

#include "sextant/core/error.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

/// tracking.pace as a factor: 0 for as_fast_as_possible, 1 for real_time, else the
/// number (> 0: simulated seconds per wall second). InputError naming `where` otherwise.
double pace_factor(const std::string& pace, const std::string& where);

class Pacer : public Observer {
 public:
  using Clock = std::chrono::steady_clock;
  /// factor > 0, or 0 for as fast as possible (then the pacer only times the loop: two
  /// clock reads a run); every >= 1 turns between publish points; the revolution period (s).
  Pacer(double factor, int64_t every, double turn_seconds)
      : factor_(factor),
        every_(std::max<int64_t>(1, every)),
        period_wall_(factor > 0 ? static_cast<double>(every_) * turn_seconds / factor : 0.0) {}

  // Anchored at the end of the first turn tracked, not at start(): the maps' build and
  // checks come between the two and are not the ring's time.
  void turn(TurnContext& c) override {
    if (!anchored_) anchor(c);
    if (factor_ == 0) return;
    const Clock::time_point target =
        t0_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((c.time - s0_) / factor_));
    const Clock::time_point now = Clock::now();
    if (c.turn % every_ == 0) {
      const double lag = std::chrono::duration<double>(now - target).count();
      ++periods_;
      if (lag > 0) {
        lag_sum_ += lag;
        lag_max_ = std::max(lag_max_, lag);
        if (lag > period_wall_) ++late_;
      }
    }
    // Sleeping only when ahead by more than kSlack keeps the system calls few (a turn
    // lasts microseconds); the target is absolute, so the overshoot of one sleep is made
    // up by the turns after it and the clock does not drift.
    if (target - now > kSlack) std::this_thread::sleep_until(target);
  }

  void finish(TurnContext& c) override {
    if (!anchored_) return;
    s1_ = c.time;
    t1_ = Clock::now();
  }

  /// Storage seconds tracked per wall second, from the end of the first turn to the end
  /// of the last (NaN with fewer than two turns timed).
  double real_time_factor() const {
    const double wall = std::chrono::duration<double>(t1_ - t0_).count();
    return s1_ > s0_ && wall > 0 ? (s1_ - s0_) / wall : std::numeric_limits<double>::quiet_NaN();
  }
  double factor() const { return factor_; }
  int64_t periods() const { return periods_; }
  /// Publish points at which the loop was more than one period behind the clock.
  int64_t late_periods() const { return late_; }
  /// The largest and the mean lag behind the clock at the publish points (s; 0 when on time).
  double lag_max() const { return lag_max_; }
  double lag_mean() const { return periods_ > 0 ? lag_sum_ / static_cast<double>(periods_) : 0.0; }

  static constexpr Clock::duration kSlack = std::chrono::microseconds(200);

 private:
  void anchor(TurnContext& c) {
    anchored_ = true;
    t0_ = Clock::now();
    s0_ = c.time;
  }
  double factor_;
  int64_t every_;
  double period_wall_;  // one publish period of wall time (s)
  bool anchored_ = false;
  Clock::time_point t0_{}, t1_{};
  double s0_ = 0, s1_ = 0;
  int64_t periods_ = 0, late_ = 0;
  double lag_sum_ = 0, lag_max_ = 0;
};

inline double pace_factor(const std::string& pace, const std::string& where) {
  if (pace == "as_fast_as_possible") return 0.0;
  if (pace == "real_time") return 1.0;
  std::size_t used = 0;
  double f = 0;
  try {
    f = std::stod(pace, &used);
  } catch (...) {
    used = 0;
  }
  if (used != pace.size() || !(f > 0) || !(f < 1e12))
    throw InputError(where + ": tracking.pace is as_fast_as_possible, real_time or a factor > 0 (simulated "
                             "seconds per wall second), got '" + pace + "'");
  return f;
}
}  // namespace sextant
