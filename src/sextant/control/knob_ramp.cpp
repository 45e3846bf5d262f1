#include "sextant/control/knob_ramp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"

namespace sextant {

double RampFunction::at(double time) const {
  if (time <= t.front()) return v.front();
  if (time >= t.back()) return v.back();
  const std::size_t j = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), time) - t.begin());
  const double a = (time - t[j - 1]) / (t[j] - t[j - 1]);
  return v[j - 1] + a * (v[j] - v[j - 1]);
}

std::map<std::string, RampFunction> read_ramp_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open ramp file");
  std::map<std::string, RampFunction> out;
  std::string line;
  int n = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(n) + ": ";
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) {
      c.erase(0, c.find_first_not_of(" \t"));
      c.erase(c.find_last_not_of(" \t") + 1);
      f.push_back(c);
    }
    if (!header) {
      if (f != std::vector<std::string>{"time", "knob", "value"})
        throw InputError(where + "a ramp file starts with the header 'time,knob,value'");
      header = true;
      continue;
    }
    if (f.size() != 3) throw InputError(where + "expected 3 columns (time,knob,value), got " + std::to_string(f.size()));
    auto number = [&](const std::string& s, const char* what) {
      const auto x = parse_finite(s);
      if (!x) throw InputError(where + what + " expects a finite number, got '" + s + "'");
      return *x;
    };
    const double t = number(f[0], "time"), v = number(f[2], "value");
    if (f[1].empty()) throw InputError(where + "empty knob name");
    RampFunction& r = out[f[1]];
    if (!r.t.empty() && !(t > r.t.back()))
      throw InputError(where + "times of knob '" + f[1] + "' must increase (" + f[0] + " after " +
                       std::to_string(r.t.back()) + ")");
    if (t < 0) throw InputError(where + "time must be >= 0");
    r.t.push_back(t);
    r.v.push_back(v);
  }
  if (!header) throw InputError(path + ": empty ramp file (expected the header 'time,knob,value' and rows)");
  if (out.empty()) throw InputError(path + ": the ramp file has no rows");
  return out;
}

KnobRamp::KnobRamp(std::map<std::string, RampFunction> ramps, const Ring& ring, const std::string& source)
    : ramps_(std::move(ramps)) {
  for (const auto& [k, r] : ramps_)
    if (!ring.has_knob(k)) {
      std::string list;
      for (const auto& kn : ring.knobs()) list += (list.empty() ? "" : ", ") + kn.name;
      throw InputError(source + ": the ring has no knob '" + k + "' (knobs: " + list + ")");
    }
}

void KnobRamp::apply(TurnContext& ctx) {
  Ring& ring = ctx.ring();
  for (const auto& [k, r] : ramps_) {
    const double v = r.at(ctx.time), now = ring.knob(k);
    if (std::memcmp(&v, &now, sizeof v) != 0) ring.set_knob(k, v);  // unchanged: no re-prepare
  }
}
}  // namespace sextant
