#pragma once
#include <algorithm>
#include <functional>

#include "sextant/tracking/observer.hpp"

namespace sextant {
/// Reports the fraction of turns done, about 200 times over a run, from the loop's thread.
class ProgressObserver : public Observer {
 public:
  ProgressObserver(std::function<void(double)> report, int64_t turns)
      : report_(std::move(report)), every_(std::max<int64_t>(1, turns / 200)) {}
  void turn(TurnContext& ctx) override {
    if (report_ && ctx.turn % every_ == 0)
      report_(static_cast<double>(ctx.turn) / static_cast<double>(ctx.total_turns));
  }

 private:
  std::function<void(double)> report_;
  int64_t every_;
};
}  // namespace sextant
