#pragma once
// The one list of element types. A type is one header: its parameters and their table
// (params()), its kind name, its Cache and prepare(), and its push() (docs/developing.md).
// Everything else (ring files, Python, knobs, checkpoints, the tracker) goes through
// the functions below, so adding a type here is the only other step.
#include <cstring>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "sextant/core/error.hpp"
#include "sextant/elements/deflector.hpp"
#include "sextant/elements/drift.hpp"
#include "sextant/elements/marker.hpp"
#include "sextant/elements/quadrupole.hpp"
#include "sextant/elements/rf_cavity.hpp"
#include "sextant/elements/sector_dipole.hpp"

namespace sextant {
using Element = std::variant<Drift, Quadrupole, Deflector, SectorDipole, RFCavity, Marker, Monitor>;

namespace detail {
template <class V>
struct PreparedVariant;
template <class... T>
struct PreparedVariant<std::variant<T...>> {
  using type = std::variant<Prepared<T>...>;
};
template <class V>
struct KindList;
template <class... T>
struct KindList<std::variant<T...>> {
  static std::vector<std::string> names() { return {T::kind...}; }
};
}  // namespace detail

/// Calls fn(T{}) for every element type T, in the variant's order.
template <class Fn>
void for_each_element_type(Fn&& fn) {
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (fn(std::variant_alternative_t<I, Element>{}), ...);
  }(std::make_index_sequence<std::variant_size_v<Element>>{});
}

/// An element with its prepared constants, as the tracker holds it.
using PreparedElement = detail::PreparedVariant<Element>::type;

inline double element_length(const Element& e) {
  return std::visit(
      [](const auto& x) -> double {
        if constexpr (requires { x.total_length(); }) return x.total_length();
        if constexpr (requires { x.length; }) return x.length;
        return 0.0;
      },
      e);
}
inline const std::string& element_name(const Element& e) {
  return std::visit([](const auto& x) -> const std::string& { return x.name; }, e);
}
inline std::string element_kind(const Element& e) {
  return std::visit([](const auto& x) -> std::string { return std::decay_t<decltype(x)>::kind; }, e);
}
/// Every kind name, in the variant's order ("drift", "quadrupole", ...).
inline std::vector<std::string> element_kinds() { return detail::KindList<Element>::names(); }

/// The parameter specs of an element's type.
inline std::vector<ParamSpec> element_params(const Element& e) {
  return std::visit(
      [](const auto& x) {
        std::vector<ParamSpec> out;
        for (const auto& p : std::decay_t<decltype(x)>::params()) out.push_back(p.spec);
        return out;
      },
      e);
}

/// A default element of kind `kind` named `name` (InputError listing the kinds if unknown).
Element make_element(const std::string& kind, const std::string& name);

/// The value of parameter `param` (InputError naming the element's parameters if unknown).
double get_param(const Element& e, const std::string& param);
/// Sets a parameter, validated against its table entry (range, integer, choice) and the
/// element's cross-parameter conditions; InputError naming element, parameter and rule.
void set_param(Element& e, const std::string& param, double value);
/// Every parameter value in table order (checkpoints, staleness checks).
void param_values(const Element& e, std::vector<double>& out);
/// Why the element cannot be tracked as it is ("" if it can): parameters out of range
/// (set directly, not through set_param) or cross-parameter conditions.
std::string element_problem(const Element& e);
}  // namespace sextant
