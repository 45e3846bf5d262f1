#include "sextant/physics/rf_noise.hpp"

#include <cmath>

#include "sextant/core/constants.hpp"
#include "sextant/core/counter_random.hpp"
#include "sextant/core/error.hpp"

namespace sextant {

NoiseSpectrum parse_noise_spectrum(const std::string& name) {
  if (name == "white") return NoiseSpectrum::White;
  if (name == "pink") return NoiseSpectrum::Pink;
  throw InputError("noise spectrum '" + name + "': white or pink");
}

namespace {
// H_T(f) = sin^2(pi f T) / (T sin^2(pi f)): the spectrum of a unit-variance value held
// T samples (the Fejer kernel; H_T(0) = T, its integral over a period 1).
double held(double T, double f) {
  const double s = std::sin(constants::pi * f);
  if (std::abs(s) < 1e-300) return T;
  const double n = std::sin(constants::pi * f * T);
  return n * n / (T * s * s);
}
}  // namespace

double noise_psd(const NoiseProcess& p, int octaves, int64_t stretch, double f) {
  const double L = static_cast<double>(stretch), v = p.rms * p.rms;
  if (p.spectrum == NoiseSpectrum::White) return v * held(L, f);
  // Row k holds its value 2^k samples = L 2^k turns: H_{2^k}(L f) H_L(f) = H_{L 2^k}(f).
  double sum = 0;
  for (int k = 0; k < octaves; ++k) sum += held(L * std::ldexp(1.0, k), f);
  return v / octaves * sum;
}

double noise_sample(const NoiseProcess& p, int octaves, uint64_t seed, uint64_t process_id, int64_t j) {
  if (p.rms == 0) return 0;
  const uint64_t key = seed ^ (0xC2B2AE3D27D4EB4Full * (process_id + 1));
  const uint64_t u = static_cast<uint64_t>(j);
  if (p.spectrum == NoiseSpectrum::White) return p.rms * counter_draws(key, 0, u).normal[0];
  double sum = 0;
  for (int k = 0; k < octaves; ++k) sum += counter_draws(key, static_cast<uint64_t>(k) + 1, u >> k).normal[0];
  return p.rms / std::sqrt(static_cast<double>(octaves)) * sum;
}

RfNoiseGrowth rf_noise_growth(const RfNoiseSettings& s, double q, double harmonic) {
  const double w = constants::two_pi * q, sq = std::sin(constants::pi * q);
  const double h = constants::two_pi * harmonic;
  RfNoiseGrowth g;
  g.phase_diffusion = w * w * noise_psd(s.phase, s.octaves, s.stretch, q);
  if (s.frequency.rms != 0 && sq != 0)
    g.phase_diffusion += w * w * h * h * noise_psd(s.frequency, s.octaves, s.stretch, q) / (4 * sq * sq);
  g.amplitude_growth = 0.5 * w * w * noise_psd(s.amplitude, s.octaves, s.stretch, 2 * q);
  return g;
}
}  // namespace sextant
