// libFuzzer harness: a beam file's bytes through the openPMD reader (HDF5 included), as
// `beam.file` and `sextant.read_beam` read it. libhdf5 runs in the reader's child process
// (interchange/openpmd.cpp), where a corrupt file may crash it or make it loop; what must
// hold here, in the parent, is that every input ends in a beam or an InputError, never a
// crash or a hang. (The child's coverage does not reach the fuzzer: it mutates the
// seeds' bytes without guidance inside libhdf5.)
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "sextant/core/error.hpp"
#include "sextant/core/reference.hpp"
#include "sextant/interchange/openpmd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  using namespace sextant;
  static const std::string path = "/tmp/sextant-fuzz-beam-" + std::to_string(::getpid()) + ".h5";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    std::vector<double> deltas;
    const Particles b = read_openpmd_beam(path, -1, Reference::magic(Species::proton()), deltas, 0, 100000);
    if (b.size() != deltas.size()) __builtin_trap();
  } catch (const InputError&) {
  }
  return 0;
}
