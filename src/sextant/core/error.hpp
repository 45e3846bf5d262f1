#pragma once
#include <stdexcept>
#include <string>

namespace sextant {
/// Bad user input: the CLI maps it to exit code 2. The message names the file, line
/// and key where they are known, and what was expected.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An output that could not be written (disk full, no permission, not a regular file):
/// also exit code 2, with the path and the system's reason; what was written before
/// stays, and a run is never reported complete without all its files.
class OutputError : public InputError {
 public:
  using InputError::InputError;
};

/// Work stopped because a signal asked the process to stop (core/signals.hpp): the CLI
/// exits 128 + signal, Python hands the signal to its own handler. The runner's
/// Interrupted is one; a beam-file read a signal ended is another.
class SignalStop : public std::runtime_error {
 public:
  SignalStop(int sig, const std::string& what) : std::runtime_error(what), signal(sig) {}
  int signal;
};
}  // namespace sextant
