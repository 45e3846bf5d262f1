#pragma once
// Noise of the RF system (docs/theory.md, "RF noise"): the phase, the amplitude and the
// frequency of the voltage the cavities see, each a stationary random sequence with a
// white or a 1/f (pink) spectrum, one value per turn or per stretch of turns. One
// low-level RF system drives every cavity: all cavities see the same noise.
//
// A sequence's value for sample j (= turn / stretch) is a pure function of (seed, process,
// j) (core/counter_random.hpp): white, one normal draw per sample; pink, the Voss-McCartney
// sum of `octaves` rows, row k holding one normal draw for 2^k samples (Gardner, "White and
// brown music, fractal curves and one-over-f fluctuations", Sci. Am. 238 (1978); the rows
// of equal variance, aligned). Its spectrum is known in closed form (noise_psd), which is
// what the growth rates below and the tests use.
#include <cstdint>
#include <string>

namespace sextant {

enum class NoiseSpectrum { White, Pink };
NoiseSpectrum parse_noise_spectrum(const std::string& name);  // "white" | "pink" (InputError otherwise)

/// One noise process: the rms of its per-sample values and its spectrum.
struct NoiseProcess {
  double rms = 0;
  NoiseSpectrum spectrum = NoiseSpectrum::White;
};

struct RfNoiseSettings {
  NoiseProcess phase;      // rad, added to the RF phase
  NoiseProcess amplitude;  // relative voltage error: V (1 + a)
  NoiseProcess frequency;  // relative frequency error df/f; a cavity's phase moves by 2 pi h sum(df/f)
  int64_t stretch = 1;     // turns a sample holds
  int octaves = 20;        // the pink rows (1/f from f_sample / 2^octaves to f_sample / 2)
  uint64_t seed = 1;
  bool any() const { return phase.rms != 0 || amplitude.rms != 0 || frequency.rms != 0; }
};

/// The two-sided power spectral density per turn of a process's per-turn sequence at
/// frequency f in cycles per turn (|f| <= 1/2; integral over [-1/2, 1/2] = rms^2):
///   white: rms^2 H_L(f),   pink: (rms^2 / K) sum_{k<K} H_{L 2^k}(f),
/// with H_T(f) = sin^2(pi f T) / (T sin^2(pi f)) the spectrum of a unit-variance value
/// held T turns, L = stretch and K = octaves. The pink sequence's rows are aligned (all change at sample 0), so the
/// sequence is cyclostationary: this is its time-averaged spectrum.
double noise_psd(const NoiseProcess& p, int octaves, int64_t stretch, double f);

/// The value of a process for sample j (one per stretch), process_id distinguishing the
/// three processes' streams.
double noise_sample(const NoiseProcess& p, int octaves, uint64_t seed, uint64_t process_id, int64_t j);

/// The predicted growth of synchrotron oscillations from the noise, for small amplitudes
/// (linear synchrotron motion at tune Q_s per turn, Q_s << 1; docs/theory.md, "RF noise"):
///   phase_diffusion: d<phi^2>/dturn of a particle's synchrotron-phase amplitude (rad^2,
///     of the RF phase) from the phase noise and the frequency noise's phase,
///     (2 pi Q_s)^2 [S_phi(Q_s) + (2 pi h)^2 S_y(Q_s) / (4 sin^2(pi Q_s))];
///   amplitude_growth: d ln<J>/dturn from the amplitude noise, (2 pi Q_s)^2 S_a(2 Q_s) / 2.
struct RfNoiseGrowth {
  double phase_diffusion = 0;
  double amplitude_growth = 0;
};
RfNoiseGrowth rf_noise_growth(const RfNoiseSettings& s, double synchrotron_tune, double harmonic);
}  // namespace sextant
