#pragma once
// The one list of element types: add a type here and give it a push().
#include <string>
#include <variant>

#include "sextant/elements/deflector.hpp"
#include "sextant/elements/drift.hpp"
#include "sextant/elements/marker.hpp"
#include "sextant/elements/quadrupole.hpp"
#include "sextant/elements/rf_cavity.hpp"
#include "sextant/elements/sector_dipole.hpp"

namespace sextant {
using Element = std::variant<Drift, Quadrupole, Deflector, SectorDipole, RFCavity, Marker>;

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
}  // namespace sextant
