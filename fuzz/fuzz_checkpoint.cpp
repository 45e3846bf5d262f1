// libFuzzer harness: the checkpoint reader (run_beam with `resume`) on a 3-particle run
// of the default scenario. Inputs of 32 bytes or more get a valid header (magic,
// fingerprint, size, checksum) and the last turn, so that the fuzzer reaches the content
// checks behind the header and the results built from what was read.
// SEXTANT_FUZZ_WRITE_SEED=FILE writes a valid checkpoint of that run (the seed corpus).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "sextant/app/runner.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/setup/build.hpp"

namespace {
using namespace sextant;
struct Setup {
  Scenario sc = load_scenario("", {"beam.particles=3", "tracking.duration=2e-5", "control.pid.period=4e-6"});
  Ring ring = build_ring(sc);
  std::vector<double> deltas;
  Particles beam = build_beam(sc, ring, deltas);
  std::unique_ptr<ControlSystem> control = build_control(sc, ring);
  RunSettings st;
  Setup() {
    st.turns = turns_for(sc, ring);
    st.fingerprint = run_fingerprint(sc, ring);
    st.threads = 1;
  }
};
Setup& setup() {
  static Setup s;
  return s;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* path = std::getenv("SEXTANT_FUZZ_WRITE_SEED")) {
    Setup& s = setup();
    std::string blob;
    RunSettings st = s.st;
    st.checkpoint_interval = 1e-12;
    st.write_checkpoint = [&blob](const std::string& b) { blob = b; };
    Ring ring = s.ring;
    Particles beam = s.beam;
    auto control = build_control(s.sc, ring);
    st.observers.push_back(control.get());
    run_beam(ring, beam, s.deltas, st);
    std::ofstream(path, std::ios::binary) << blob;
    std::exit(blob.empty() ? 1 : 0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  Setup& s = setup();
  std::string blob(reinterpret_cast<const char*>(data), size);
  if (blob.size() >= 32) {
    const uint64_t magic = 0x33304B4354584553ull, size_ = blob.size() - 32;
    const uint64_t sum = fnv1a(std::string_view(blob).substr(32));
    std::memcpy(blob.data(), &magic, 8);
    std::memcpy(blob.data() + 8, &s.st.fingerprint, 8);
    std::memcpy(blob.data() + 16, &size_, 8);
    std::memcpy(blob.data() + 24, &sum, 8);
  }
  // The turn counter (the payload's first field) at the end of the run, so that nothing
  // is tracked after the resume: the fuzzer checks the reader and what is built from the
  // state it read (results, outputs), not the tracking of arbitrary element strengths
  // (an input with 1e5 steps per element would only be slow).
  if (blob.size() >= 40) {
    const int64_t end = s.st.turns;
    std::memcpy(blob.data() + 32, &end, 8);
    const uint64_t sum = fnv1a(std::string_view(blob).substr(32));
    std::memcpy(blob.data() + 24, &sum, 8);
  }
  Ring ring = s.ring;
  Particles beam = s.beam;
  auto control = build_control(s.sc, ring);
  RunSettings st = s.st;
  st.observers.push_back(control.get());
  st.resume = &blob;
  try {
    run_beam(ring, beam, s.deltas, st);
  } catch (const InputError&) {
  }
  return 0;
}
