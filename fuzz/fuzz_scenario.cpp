// libFuzzer harness: a scenario file's text through the loader and the ring and control
// builders. Bad input must end in InputError; anything else (a crash, a sanitizer report,
// another exception) is a defect.
#include <cstddef>
#include <cstdint>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/io/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  using namespace sextant;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Scenario sc = load_scenario_text(text, "fuzz.yaml", {});
    (void)sc.to_yaml(true);
    const Settings& s = sc.settings();
    // Building a ring of thousands of cells is slow, not wrong: keep iterations fast.
    if (s.ring.cells > 200 || s.ring.preset == "file") return 0;
    const auto& ig = s.integrator;
    if (ig.deflector_steps > 16 || ig.magnet_steps > 16 || ig.fringe_steps > 16) return 0;
    Ring ring = build_ring(sc);
    build_control(sc, ring);
  } catch (const InputError&) {
  }
  return 0;
}
