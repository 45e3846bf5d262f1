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

/// One handler per element type, for std::visit over an Element: the interchange writers
/// map each type this way, with no catch-all, so a type added to the variant without a
/// mapping does not compile (ElementVisitor{[](const Drift&) {...}, ...}).
template <class... F>
struct ElementVisitor : F... {
  using F::operator()...;
};
template <class... F>
ElementVisitor(F...) -> ElementVisitor<F...>;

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
/// The element's MAD-X keyword (DRIFT, QUADRUPOLE, SBEND, ...; DEFLECTOR, which MAD-X lacks).
inline const char* element_madx_keyword(const Element& e) {
  return std::visit([](const auto& x) -> const char* { return std::decay_t<decltype(x)>::madx_keyword; }, e);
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
/// The sign a parameter takes for a beam going round the ring the other way (-1 for the
/// magnetic strengths, the vertical offsets and the rolls: counter_rotating_element).
double reversal_sign(const Element& e, const std::string& param);
/// The element as the counter-rotating beam sees it, in that beam's own frame (x
/// radially outward, y down, s along its motion: the proper rotation by pi about the
/// radial axis): every parameter whose reversal_sign is -1 negated, after the element's
/// automatic defaults that depend on the reference are made explicit (a dipole's "the
/// field that bends the reference" becomes a number before it changes sign).
Element counter_rotating_element(const Element& e, const Reference& ref);
/// Why the element cannot be tracked as it is ("" if it can): parameters out of range
/// (set directly, not through set_param) or cross-parameter conditions.
std::string element_problem(const Element& e);
}  // namespace sextant
