// libFuzzer harness: a ring file's text through the ring-file reader (element tables,
// nested repeats, knobs, prepare). Bad input must end in InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/interchange/ring_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  using namespace sextant;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    StepperSettings st;
    Ring ring = load_ring_text(text, "fuzz-ring.yaml", Reference::magic(Species::proton()), st, st);
    (void)ring.circumference();
  } catch (const InputError&) {
  }
  return 0;
}
