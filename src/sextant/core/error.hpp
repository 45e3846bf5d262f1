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
}  // namespace sextant
