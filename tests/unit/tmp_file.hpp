#pragma once
// A file with the given text in the test's temporary folder (gtest's TempDir), for the
// scenario, ring-file and ramp tests.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace sextant::test_helpers {
inline std::string write_tmp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace sextant::test_helpers
