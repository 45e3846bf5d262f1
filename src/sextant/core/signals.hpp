#pragma once
// The signal that asked this process to stop (SIGINT, SIGTERM; 0: none), set by the
// command line's handlers and by Python's Ctrl-C guard. Work that blocks outside the
// tracker (a beam file read in a child process) polls it so that a signal ends it within
// a second.
#include <atomic>

namespace sextant {
inline std::atomic<int>& pending_signal() {
  static std::atomic<int> s{0};
  return s;
}
}  // namespace sextant
