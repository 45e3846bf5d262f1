#include "sextant/tracking/rf_noise.hpp"

#include <stdexcept>
#include <string>

#include "sextant/core/serialize.hpp"

namespace sextant {

namespace {
enum : uint64_t { kPhase = 0, kAmplitude = 1, kFrequency = 2 };
}

double RfNoise::frequency(int64_t turn) const {
  return noise_sample(s_.frequency, s_.octaves, s_.seed, kFrequency, turn / s_.stretch);
}

double RfNoise::frequency_sum(int64_t turn) const {
  if (s_.frequency.rms == 0) return 0.0;
  if (turn < turn_)
    throw std::logic_error("RF noise: turn " + std::to_string(turn) + " asked after advancing to turn " +
                     std::to_string(turn_));
  double sum = sum_;
  for (int64_t n = turn_; n < turn; ++n) sum += frequency(n);
  return sum;
}

void RfNoise::advance(int64_t turn) {
  sum_ = frequency_sum(turn);
  turn_ = turn;
  now_ = compute(turn);
}

RfNoiseTurn RfNoise::at(int64_t turn) const { return turn == turn_ ? now_ : compute(turn); }

RfNoiseTurn RfNoise::compute(int64_t turn) const {
  const int64_t j = turn / s_.stretch;
  return {noise_sample(s_.phase, s_.octaves, s_.seed, kPhase, j),
          noise_sample(s_.amplitude, s_.octaves, s_.seed, kAmplitude, j), frequency_sum(turn)};
}

void RfNoise::transfer(Archive& a) {
  a.pod(turn_);
  a.pod(sum_);
  if (a.reading()) now_ = compute(turn_);
}
}  // namespace sextant
