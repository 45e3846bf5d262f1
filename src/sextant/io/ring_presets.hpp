#pragma once
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sextant {

/// A ring preset built by the 696 m ring's generator with numbers of its own: the
/// deflectors' length it fixes, and its defaults of scenario keys (entered at load, so
/// that the resolved scenario a run writes rebuilds the same ring). pedm800, the
/// proton-EDM collaboration's 800 m ring: 12.5 m deflectors (600 m, R = 95.49 m),
/// C = 800 m and |k_q| = 0.2048 T/m (which gives the published tunes); sources and
/// choices in docs/reference-optics.md, "The 800 m ring".
struct RingPreset {
  std::string_view name;
  double deflector_length = 0;  // m
  std::vector<std::pair<std::string, std::string>> key_defaults;
};

/// The preset of that name, or nullptr (hybrid696 and file take the schema's defaults).
inline const RingPreset* find_ring_preset(std::string_view name) {
  static const std::vector<RingPreset> presets = {
      {"pedm800", 12.5, {{"ring.circumference", "800"}, {"ring.quadrupole.gradient", "0.2048"}}}};
  for (const auto& p : presets)
    if (p.name == name) return &p;
  return nullptr;
}

}  // namespace sextant
