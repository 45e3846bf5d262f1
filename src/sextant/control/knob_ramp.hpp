#pragma once
// Knob ramps: any knob follows a piecewise-linear function of time read from a CSV file
// (control.ramp.file), e.g. a quadrupole-strength ramp while the PID holds the spin.
#include <map>
#include <string>
#include <vector>

#include "sextant/tracking/observer.hpp"

namespace sextant {

/// A piecewise-linear function of time: linear between the points, constant before the
/// first and after the last (the knob holds its end values).
struct RampFunction {
  std::vector<double> t, v;
  double at(double time) const;
};

/// Reads "time,knob,value" rows (a header line first; times in s, values in the knob's
/// unit, increasing times per knob). InputError naming file and line for anything else.
std::map<std::string, RampFunction> read_ramp_file(const std::string& path);

/// Sets every ramped knob to its value at the start of each turn (after the turn before
/// it, at time turn * T_rev), and at injection. Stateless: the knob values themselves
/// are in the ring's checkpoint state.
class KnobRamp : public Observer {
 public:
  /// Checks that the ring has each knob (InputError naming the file otherwise).
  KnobRamp(std::map<std::string, RampFunction> ramps, const Ring& ring, const std::string& source);
  void start(TurnContext& ctx) override { apply(ctx); }
  void turn(TurnContext& ctx) override { apply(ctx); }
  const std::map<std::string, RampFunction>& ramps() const { return ramps_; }

 private:
  void apply(TurnContext& ctx);
  std::map<std::string, RampFunction> ramps_;
};
}  // namespace sextant
