#pragma once
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

namespace sextant {
/// The whole of `text` as a finite number, or nothing (trailing characters, NaN, inf,
/// not a number at all).
inline std::optional<double> parse_finite(const std::string& text) {
  try {
    std::size_t pos = 0;
    const double x = std::stod(text, &pos);
    if (pos != text.size() || !std::isfinite(x)) return std::nullopt;
    return x;
  } catch (const std::logic_error&) {  // invalid_argument, out_of_range
    return std::nullopt;
  }
}
}  // namespace sextant
