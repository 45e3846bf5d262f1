#pragma once
// Parameter tables: each element type lists its parameters once (name, unit, default,
// allowed range, meaning) with how to read and write them. The ring-file reader, the
// Python classes, knobs, checkpoints and staleness checks all go through the table.
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "sextant/core/reference.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {

struct ParamSpec {
  enum Kind { Real, Integer, Boolean, Choice };
  ParamSpec(std::string name_, std::string unit_, std::string doc_, Kind kind_ = Real, double def_ = 0.0,
            double min_ = -std::numeric_limits<double>::infinity(),
            double max_ = std::numeric_limits<double>::infinity(), bool min_exclusive_ = false,
            bool required_ = false, std::vector<std::string> choices_ = {})
      : name(std::move(name_)),
        unit(std::move(unit_)),
        doc(std::move(doc_)),
        kind(kind_),
        def(def_),
        min(min_),
        max(max_),
        min_exclusive(min_exclusive_),
        required(required_),
        choices(std::move(choices_)) {}
  std::string name;
  std::string unit;
  std::string doc;
  Kind kind;
  double def;  // NaN: "automatic" (the doc says what that means)
  double min, max;
  bool min_exclusive;
  bool required;                     // a ring file must give it
  std::vector<std::string> choices;  // Choice: the value is the index
  // What the parameter is beyond its value (the element's passport): part of the
  // element's body, an alignment (an offset, roll or tilt of the element as placed) or a
  // field error. The interchange writers write the body; an alignment or field error
  // away from its default is refused by name (require_exportable), never dropped.
  enum Role { Body, Alignment, FieldError };
  Role role = Body;
  // The sign the parameter takes for the counter-rotating beam (counter_rotating_element:
  // -1 for the magnetic strengths, the vertical offsets, rolls and tilts).
  double reversal = 1.0;
  bool nan_allowed() const { return std::isnan(def); }
};

/// The table-row markers of a parameter's passport: {alignment({"dx", ...}), get, set}.
inline ParamSpec alignment(ParamSpec p) {
  p.role = ParamSpec::Alignment;
  return p;
}
inline ParamSpec field_error(ParamSpec p) {
  p.role = ParamSpec::FieldError;
  return p;
}
inline ParamSpec reverses(ParamSpec p) {
  p.reversal = -1.0;
  return p;
}

/// Why `v` is not a valid value of `p` ("" if it is).
inline std::string param_problem(const ParamSpec& p, double v) {
  auto num = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.12g", x);
    return std::string(b);
  };
  if (std::isnan(v)) return p.nan_allowed() ? "" : "expects a number, got NaN";
  if (!std::isfinite(v)) return "expects a finite number";
  switch (p.kind) {
    case ParamSpec::Boolean:
      if (v != 0.0 && v != 1.0) return "expects true or false";
      return "";
    case ParamSpec::Choice:
      if (v != std::floor(v) || v < 0 || v >= static_cast<double>(p.choices.size())) return "expects one of its choices";
      return "";
    case ParamSpec::Integer:
      if (v != std::floor(v)) return "expects an integer, got " + num(v);
      break;
    case ParamSpec::Real:
      break;
  }
  if (p.min_exclusive ? !(v > p.min) : !(v >= p.min)) {
    if (p.min == 0.0) return std::string(p.min_exclusive ? "expects a positive number" : "expects a number >= 0") +
                             ", got " + num(v);
    return std::string("expects a value ") + (p.min_exclusive ? "> " : ">= ") + num(p.min) + ", got " + num(v);
  }
  if (!(v <= p.max)) return "expects a value <= " + num(p.max) + ", got " + num(v);
  return "";
}

/// One parameter of element type T: its spec and plain accessors (function pointers, so
/// that a staleness check over a whole ring costs a few ns per parameter).
template <class T>
struct Param {
  ParamSpec spec;
  double (*get)(const T&);
  void (*set)(T&, double);
};

/// What an element's prepare() needs from the ring: the reference, the steppers'
/// constants, the uniform imperfection field (normalised q B/p0, 1/m) and the
/// circumference.
struct PrepareContext {
  const Reference& reference;
  Kinematics kin;
  double bx = 0.0, by = 0.0;  // uniform field, 1/m
  double circumference = 0.0;
  double to_norm = 0.0;  // q c/(p0 c): T -> 1/m
};

/// An element as the tracker sees it: a copy of its parameters at prepare() and the
/// constants and solver caches computed from them (T::Cache). The plain element holds
/// no cache.
template <class T>
struct Prepared {
  T e;
  typename T::Cache c;
};
}  // namespace sextant
