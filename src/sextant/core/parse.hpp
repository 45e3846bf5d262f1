#pragma once
#include <cmath>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <sstream>
#include <string>
#include <vector>

namespace sextant {
/// The whole of `text` as a finite number, or nothing (trailing characters, NaN, inf,
/// a value beyond the largest double, not a number at all). A value below the smallest
/// normal double (1e-320) is the subnormal (or zero) it rounds to, as in every C
/// library's strtod: a number, not an error (std::stod throws out_of_range for it).
inline std::optional<double> parse_finite(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(x)) return std::nullopt;
  return x;
}

/// A number already validated by parse_finite (scenario values after their check): the
/// same parse, and a logic error if it was not one.
inline double validated_real(const std::string& text) {
  const std::optional<double> x = parse_finite(text);
  if (!x) throw std::logic_error("not a validated number: '" + text + "'");
  return *x;
}

/// A table of numbers written in one string: rows separated by ';', the numbers of a row
/// by spaces or commas ("30.5 3.9; -368 425"). `bad` holds the first token that is not a
/// finite number ("" when there is none; the rows are then incomplete). A row without
/// numbers is an empty row.
struct NumberRows {
  std::vector<std::vector<double>> rows;
  std::string bad;
};
inline NumberRows parse_rows(const std::string& text) {
  NumberRows t;
  std::stringstream rows(text);
  for (std::string row; std::getline(rows, row, ';');) {
    for (char& c : row)
      if (c == ',') c = ' ';
    std::istringstream in(row);
    std::vector<double> v;
    for (std::string tok; in >> tok;) {
      const std::optional<double> x = parse_finite(tok);
      if (!x) {
        t.bad = tok;
        return t;
      }
      v.push_back(*x);
    }
    t.rows.push_back(std::move(v));
  }
  return t;
}
}  // namespace sextant
