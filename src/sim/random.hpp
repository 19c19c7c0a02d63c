#pragma once
// Seeded random numbers with distributions written out here, so a seed gives the same cloud
// with any standard library (std::uniform_real_distribution and friends are
// implementation-defined).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace lidarq::sim {

/// splitmix64: mixes a seed and a stream number into an independent engine seed, so the
/// scene, the sensor and each noise model draw from unrelated sequences.
inline uint64_t mix_seed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

class Random {
 public:
  Random(uint64_t seed, uint64_t stream) : engine_(mix_seed(seed, stream)) {}

  /// Uniform in [0, 1), 53 bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n) (n > 0); the modulo bias, n / 2^64, is below 2^-38 for any
  /// n used here (at most 2^26 pixels).
  uint64_t below(uint64_t n) { return engine_() % n; }
  bool chance(double p) { return uniform() < p; }
  /// Standard normal by Box-Muller (one of the pair; simple beats fast here).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  /// Exponential with the given mean.
  double exponential(double mean) { return -mean * std::log(1.0 - uniform()); }
  /// Stochastic rounding of an expected count: floor(x) plus one with probability frac(x),
  /// so counts scale continuously with severity.
  uint64_t count(double expected) {
    if (!(expected > 0.0)) return 0;
    const double f = std::floor(expected);
    return static_cast<uint64_t>(f) + (chance(expected - f) ? 1u : 0u);
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace lidarq::sim
