// libFuzzer harness: --set arguments (one per line of the input) over the default
// scenario, then the typed settings and the resolved YAML read back. Bad input must end
// in InputError.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/core/error.hpp"
#include "sextant/io/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  using namespace sextant;
  std::vector<std::string> sets;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(in, line);) sets.push_back(line);
  try {
    const Scenario sc = load_scenario("", sets);
    const Scenario back = load_scenario_text(sc.to_yaml(true), "back.yaml", {});
    for (const auto& k : scenario_schema())
      if (k.type != KeySpec::Real && back.str(k.key) != sc.str(k.key)) __builtin_trap();  // must read back
  } catch (const InputError&) {
  }
  return 0;
}
