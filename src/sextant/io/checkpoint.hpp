#pragma once
// Checkpoints as an observer: every `interval` s of wall time, and when *stop becomes
// non-zero (SIGINT/SIGTERM), the full state after a turn (TurnContext::snapshot) is
// handed to `write`; with *stop set the run then ends after that turn.
#include <atomic>
#include <chrono>
#include <functional>
#include <string>

#include "sextant/tracking/observer.hpp"

namespace sextant {
class CheckpointObserver : public Observer {
 public:
  CheckpointObserver(double interval, std::function<void(const std::string&)> write, const std::atomic<int>* stop)
      : interval_(interval), write_(std::move(write)), stop_(stop), last_(std::chrono::steady_clock::now()) {}
  void turn(TurnContext& ctx) override {
    const bool signalled = stop_ && stop_->load() != 0;
    const bool more = ctx.turn < ctx.total_turns;
    if (write_ && more) {
      const auto now = std::chrono::steady_clock::now();
      if (signalled || (interval_ > 0 && std::chrono::duration<double>(now - last_).count() >= interval_)) {
        write_(ctx.snapshot());
        // The interval counts tracking time: from the end of this write, so that a
        // write slower than the interval cannot starve the tracking.
        last_ = std::chrono::steady_clock::now();
      }
    }
    if (signalled && more) {
      interrupted = true;
      ctx.request_stop();
    }
  }
  bool interrupted = false;  // stopped by a signal before the last turn

 private:
  double interval_;
  std::function<void(const std::string&)> write_;
  const std::atomic<int>* stop_;
  std::chrono::steady_clock::time_point last_;
};
}  // namespace sextant
