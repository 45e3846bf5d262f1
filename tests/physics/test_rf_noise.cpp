// RF noise (physics/rf_noise.hpp, tracking/rf_noise.hpp) against its stated spectrum and
// against linear synchrotron motion driven by it:
// - the generated sequences' periodograms against noise_psd, the closed-form spectrum,
//   white and pink, with a value per turn and held over stretches;
// - the tracked growth of the synchrotron amplitude against the rates the spectrum gives
//   at the synchrotron tune (docs/theory.md, "RF noise"): phase noise (white; pink at two
//   synchrotron tunes, so the tracking samples the input spectrum at two frequencies),
//   white frequency noise, pink amplitude noise at twice the synchrotron tune;
// - bits: the noise of a turn is one function of the turn, whatever was asked before,
//   and a checkpoint round trip of the frequency noise's running sum keeps it.
//
// The ring is one drift and one thin cavity, so that a thousand realizations (seeds) of a
// few thousand turns take a second: its linear one-turn map is a thin lens (the cavity)
// and a drift, whose phase advance mu gives the lens strength g = K beta = 2 tan(mu/2)
// exactly; the predicted rates use g = 2 pi Q_s, 0.2 % off at Q_s = 1/64 (tan(x)/x - 1 =
// x^2/3). The tolerances are statistical: the squared amplitude a noise drives in one
// realization is exponentially distributed (chi-square with 2 degrees of freedom), so the
// mean over M realizations has a relative standard error of 1/sqrt(M): 3.2 % for the
// M = 1000 used here, and the tests allow 4 of those.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/physics/rf_noise.hpp"
#include "sextant/tracking/rf_noise.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
// In-place radix-2 FFT (n a power of 2).
void fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::complex<double> w = std::polar(1.0, -constants::two_pi / static_cast<double>(len));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> z = 1.0;
      for (std::size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * z;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
        z *= w;
      }
    }
  }
}

// The mean periodogram |X_k|^2 / M over consecutive segments of M turns of a process's
// per-turn sequence; the segments start at multiples of M, which every held row's length
// divides, so each segment's expected periodogram is noise_psd at its bins exactly (the
// rows are aligned: the sequence is cyclostationary with a period that divides M).
std::vector<double> periodogram(const NoiseProcess& p, int octaves, int64_t stretch, std::size_t m,
                                std::size_t segments) {
  std::vector<double> mean(m / 2 + 1, 0.0);
  std::vector<std::complex<double>> a(m);
  for (std::size_t s = 0; s < segments; ++s) {
    for (std::size_t n = 0; n < m; ++n)
      a[n] = noise_sample(p, octaves, 11, 0, static_cast<int64_t>(s * m + n) / stretch);
    fft(a);
    for (std::size_t k = 0; k <= m / 2; ++k) mean[k] += std::norm(a[k]) / static_cast<double>(m * segments);
  }
  return mean;
}

// Octave bands of bins [2^j, 2^(j+1)): the measured mean over the band against the
// spectrum's, from 16 bins up (each band then averages >= 16 bins x 1024 segments: a
// relative standard error under 0.8 %).
void expect_spectrum(const NoiseProcess& p, int octaves, int64_t stretch) {
  const std::size_t m = 1024, segments = 1024;
  const std::vector<double> got = periodogram(p, octaves, stretch, m, segments);
  for (std::size_t lo = 16; lo < m / 2; lo *= 2) {
    double g = 0, want = 0;
    for (std::size_t k = lo; k < 2 * lo && k <= m / 2; ++k) {
      g += got[k];
      want += noise_psd(p, octaves, stretch, static_cast<double>(k) / static_cast<double>(m));
    }
    EXPECT_NEAR(g / want, 1.0, 0.03) << "bins " << lo << " to " << 2 * lo << ", stretch " << stretch;
  }
}
}  // namespace

TEST(RfNoise, SequencesHaveTheirStatedSpectrum) {
  expect_spectrum({1e-3, NoiseSpectrum::White}, 20, 1);
  expect_spectrum({1e-3, NoiseSpectrum::White}, 20, 4);
  // Pink over 8 octaves (rows held 1 to 128 samples), a value per turn and per 2 turns.
  expect_spectrum({2e-4, NoiseSpectrum::Pink}, 8, 1);
  expect_spectrum({2e-4, NoiseSpectrum::Pink}, 8, 2);
  // The spectrum integrates to the variance, and the pink one falls as 1/f between its
  // octaves' ends: S(f) f constant to 25 % from f = 2^-7 to 2^-3 (Voss-McCartney's
  // ripple; the rows are octaves apart).
  for (NoiseSpectrum sp : {NoiseSpectrum::White, NoiseSpectrum::Pink}) {
    const NoiseProcess p{0.5, sp};
    double integral = 0;
    const int n = 1 << 16;
    for (int k = 0; k < n; ++k) integral += noise_psd(p, 8, 3, -0.5 + (k + 0.5) / n) / n;
    EXPECT_NEAR(integral, 0.25, 1e-3);
  }
  const NoiseProcess pink{1.0, NoiseSpectrum::Pink};
  const double ref = noise_psd(pink, 8, 1, 1.0 / 32) / 32;
  for (double f = 1.0 / 128; f <= 1.0 / 8; f *= 1.25)
    EXPECT_NEAR(noise_psd(pink, 8, 1, f) * f / ref, 1.0, 0.25) << "f = " << f;
}

namespace {
// One drift and one thin cavity whose small-amplitude synchrotron tune is q.
struct ToyRing {
  Ring ring;
  double q = 0, beta = 0, alpha = 0, gamma = 0;  // the (tau, ptau) Twiss at s = 0
  double wave_number = 0, harmonic = 4;
  explicit ToyRing(double tune) {
    ring.reference = Reference::magic(Species::proton());
    Drift d;
    d.name = "D";
    d.length = 50.0;
    RFCavity c;
    c.name = "C";
    c.harmonic = harmonic;
    c.phase = 0.0;  // a drift alone is below transition: the rising zero crossing
    ring.elements = {d, c};
    ring.prepare();
    // The drift's d tau / d ptau, then the voltage whose lens gives cos mu = 1 - K D / 2.
    const Matrix6 m0 = one_turn_matrix(ring, Vector6{}, false);
    const double D = m0[4][5];
    wave_number = constants::two_pi * harmonic * ring.reference.beta0 / ring.circumference();
    const double K = 2.0 * (1.0 - std::cos(constants::two_pi * tune)) / std::abs(D);
    std::get<RFCavity>(ring.elements[1]).voltage = K / wave_number * ring.reference.p0_MeV * 1e6;
    ring.prepare();
    const Matrix6 m = one_turn_matrix(ring, Vector6{}, true);
    const double c2 = 0.5 * (m[4][4] + m[5][5]);
    EXPECT_LT(std::abs(c2), 1.0);
    const double s = std::copysign(std::sqrt(1.0 - c2 * c2), m[4][5]);
    q = std::acos(c2) / constants::two_pi;
    beta = m[4][5] / s;
    alpha = (m[4][4] - m[5][5]) / (2.0 * s);
    gamma = -m[5][4] / s;
  }
  // The synchrotron action of (tau, ptau), tau taken from `centre` (the bucket's).
  double action(const ParticleState& p, double centre) const {
    const double t = p.tau - centre;
    return 0.5 * (gamma * t * t + 2.0 * alpha * t * p.ptau + beta * p.ptau * p.ptau);
  }
  // The squared RF-phase amplitude of that action.
  double phase_amplitude2(double j) const { return 2.0 * beta * j * wave_number * wave_number; }
};

constexpr int kRealizations = 1000;

TrackOptions orbit_only(const RfNoise& noise) {
  TrackOptions opt;
  opt.spin = false;
  opt.rf_noise = &noise;
  return opt;
}
constexpr int64_t kTurns = 2048;  // a multiple of every pink row's length: the rates hold exactly

// The mean over realizations of one particle's squared synchrotron-phase amplitude after
// kTurns, starting on the bucket's centre, relative to the bucket's centre then, per turn;
// and the mean squared RF phase by which the frequency noise moved that centre.
struct Tracked {
  double growth = 0, moved2 = 0;
};
Tracked tracked_phase_growth(const ToyRing& t, RfNoiseSettings s) {
  double sum = 0, moved2 = 0;
  for (int r = 0; r < kRealizations; ++r) {
    s.seed = static_cast<uint64_t>(r) + 1;
    RfNoise noise(s);
    const TrackOptions opt = orbit_only(noise);
    ParticleState p;
    for (int64_t turn = 0; turn < kTurns; ++turn) {
      EXPECT_EQ(track_turn(t.ring, p, turn, opt), -1);
      noise.advance(turn + 1);
    }
    const double moved = constants::two_pi * t.harmonic * noise.at(kTurns).frequency_sum;
    moved2 += moved * moved;
    sum += t.phase_amplitude2(t.action(p, moved / t.wave_number));
  }
  return {sum / kRealizations / static_cast<double>(kTurns), moved2 / kRealizations};
}
}  // namespace

TEST(RfNoise, TrackedPhaseNoiseGrowsTheSynchrotronAmplitudeAsItsSpectrumSays) {
  const ToyRing slow(0.0137);
  ASSERT_NEAR(slow.q, 0.0137, 1e-9);
  RfNoiseSettings s;
  s.phase = {1e-4, NoiseSpectrum::White};
  const double white = tracked_phase_growth(slow, s).growth / rf_noise_growth(s, slow.q, slow.harmonic).phase_diffusion;
  EXPECT_NEAR(white, 1.0, 0.13);
  // Pink, 8 octaves: the spectrum at Q_s = 0.0137 and at 0.0581 (between them it falls
  // by a factor 3.4), tracked. (Neither is a multiple of 1/T for a row's length T, where
  // that row's spectrum has a zero.)
  s.phase = {1e-4, NoiseSpectrum::Pink};
  s.octaves = 8;
  const ToyRing fast(0.0581);
  const double a = tracked_phase_growth(slow, s).growth / rf_noise_growth(s, slow.q, slow.harmonic).phase_diffusion;
  const double b = tracked_phase_growth(fast, s).growth / rf_noise_growth(s, fast.q, fast.harmonic).phase_diffusion;
  EXPECT_NEAR(a, 1.0, 0.13);
  EXPECT_NEAR(b, 1.0, 0.13);
  std::printf("tracked / predicted phase diffusion: white %.4f, pink at Q_s %.4f: %.4f, at %.4f: %.4f\n", white,
              slow.q, a, fast.q, b);
  EXPECT_GT(noise_psd(s.phase, 8, 1, slow.q) / noise_psd(s.phase, 8, 1, fast.q), 3.0);
}

TEST(RfNoise, TrackedFrequencyNoiseMovesTheBucketAndGrowsTheAmplitudeAsPredicted) {
  const ToyRing t(0.0137);
  RfNoiseSettings s;
  s.frequency = {1e-7, NoiseSpectrum::White};
  const Tracked got = tracked_phase_growth(t, s);
  const double ratio = got.growth / rf_noise_growth(s, t.q, t.harmonic).phase_diffusion;
  EXPECT_NEAR(ratio, 1.0, 0.13);
  // The bucket's centre went a random walk of (2 pi h sigma)^2 per turn in RF phase: a
  // chi-square of one degree of freedom per realization (relative standard error
  // sqrt(2/M) = 4.5 %; 4 of those allowed).
  const double walk = got.moved2 / (std::pow(constants::two_pi * t.harmonic * 1e-7, 2) * kTurns);
  EXPECT_NEAR(walk, 1.0, 0.18);
  std::printf("frequency noise: tracked / predicted phase diffusion %.4f, bucket walk %.4f\n", ratio, walk);
}

TEST(RfNoise, TrackedAmplitudeNoiseGrowsTheActionAtTwiceTheSynchrotronTune) {
  // At Q_s = 0.0137: 2 Q_s is no multiple of 1/T for a pink row's length T either (at
  // such a zero the growth would hang on how far the noise's own slow part moves the
  // tune off it: 1/64 gave 1.07 and 1.15 times the prediction at e^0.1 and e^0.3).
  const ToyRing t(0.0137);
  RfNoiseSettings s;
  s.octaves = 8;
  s.amplitude = {1.0, NoiseSpectrum::Pink};
  // An rms that grows <J> by e^0.2 over the turns (small against 1: first order).
  const double unit = rf_noise_growth(s, t.q, t.harmonic).amplitude_growth;
  s.amplitude.rms = std::sqrt(0.2 / (unit * static_cast<double>(kTurns)));
  const double rate = rf_noise_growth(s, t.q, t.harmonic).amplitude_growth;
  // kLanes particles on one ellipse, equally spaced in phase (their first-order changes
  // cancel), of RF-phase amplitude 1e-3 rad (linear motion).
  const double j0 = 1e-6 / (2.0 * t.beta * t.wave_number * t.wave_number);
  // The kLanes particles' mean action is J0 (sigma_1^2 + sigma_2^2) / 2 for the
  // singular values of the realization's one-fill map: its relative spread is sqrt(2)
  // times the growth, so twice the realizations for the same standard error.
  const int realizations = 2 * kRealizations;
  double sum = 0;
  for (int r = 0; r < realizations; ++r) {
    s.seed = static_cast<uint64_t>(r) + 1;
    RfNoise noise(s);
    const TrackOptions opt = orbit_only(noise);
    ParticleStateT<Lanes> p;
    for (int l = 0; l < kLanes; ++l) {
      const double psi = constants::two_pi * l / kLanes, xh = std::sqrt(2 * j0) * std::cos(psi),
                   ph = -std::sqrt(2 * j0) * std::sin(psi);
      ParticleState q;
      q.tau = std::sqrt(t.beta) * xh;
      q.ptau = (ph - t.alpha * xh) / std::sqrt(t.beta);
      set_lane(p, l, q);
    }
    LaneMask alive(true);
    int32_t where[kLanes];
    for (int64_t turn = 0; turn < kTurns; ++turn) {
      track_lanes(t.ring, p, alive, 0, t.ring.elements.size(), turn, opt, where);
      noise.advance(turn + 1);
    }
    for (int l = 0; l < kLanes; ++l) sum += t.action(lane(p, l), 0.0) / j0;
  }
  const double growth = std::log(sum / (realizations * kLanes)) / static_cast<double>(kTurns);
  EXPECT_NEAR(growth / rate, 1.0, 0.13);
  std::printf("amplitude noise: tracked / predicted d ln<J>/dturn %.4f\n", growth / rate);
}

TEST(RfNoise, ATurnsNoiseIsOneFunctionOfTheTurnAndSurvivesACheckpoint) {
  RfNoiseSettings s;
  s.phase = {1e-3, NoiseSpectrum::Pink};
  s.amplitude = {1e-3, NoiseSpectrum::White};
  s.frequency = {1e-8, NoiseSpectrum::Pink};
  s.stretch = 3;
  s.seed = 7;
  RfNoise a(s), b(s);
  for (int64_t n = 1; n <= 1000; ++n) a.advance(n);
  b.advance(1000);  // in one step
  const RfNoiseTurn x = a.at(1000), y = b.at(1000);
  EXPECT_EQ(x.phase, y.phase);
  EXPECT_EQ(x.amplitude, y.amplitude);
  EXPECT_EQ(x.frequency_sum, y.frequency_sum);
  // The sum is the samples', a value per stretch of 3 turns.
  double sum = 0;
  for (int64_t n = 0; n < 1000; ++n) sum += noise_sample(s.frequency, s.octaves, s.seed, 2, n / 3);
  EXPECT_EQ(x.frequency_sum, sum);
  EXPECT_EQ(x.phase, noise_sample(s.phase, s.octaves, s.seed, 0, 1000 / 3));
  // A turn already passed cannot be asked for once the sum has moved on.
  EXPECT_THROW(a.at(999), std::logic_error);
  // Checkpoint: write a's state, read it into a fresh one.
  Writer w;
  Archive out(w);
  a.transfer(out);
  RfNoise c(s);
  Reader r(w.data());
  Archive in(r);
  c.transfer(in);
  for (int64_t n = 1001; n <= 1500; ++n) {
    a.advance(n);
    c.advance(n);
  }
  EXPECT_EQ(a.at(1500).frequency_sum, c.at(1500).frequency_sum);
  EXPECT_EQ(a.at(1500).phase, c.at(1500).phase);
  // Different seeds, different noise.
  s.seed = 8;
  EXPECT_NE(RfNoise(s).at(1000).phase, b.at(1000).phase);
}
