// Explicit random generators.
//
// There is no global or time-seeded randomness in forestpilot: every random draw comes from an
// Rng built from the run's seed and a purpose ("world/tile", "imu-noise", rollout index, ...), so
// that the same seed gives the same run whatever the number of threads. The generator is
// xoshiro256** seeded through splitmix64; the distributions are our own (not <random>'s, whose
// algorithms differ between standard libraries), so draws are identical on every platform.
#pragma once

#include <cstdint>
#include <string_view>

namespace forestpilot {

// Derives a 64-bit seed from a parent seed, a purpose string and up to two indices. Different
// purposes give statistically independent streams.
std::uint64_t derive_seed(std::uint64_t seed, std::string_view purpose, std::uint64_t index_a = 0,
                          std::uint64_t index_b = 0);

class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  Rng(std::uint64_t seed, std::string_view purpose, std::uint64_t index_a = 0,
      std::uint64_t index_b = 0)
      : Rng(derive_seed(seed, purpose, index_a, index_b)) {}

  // Next raw 64 bits.
  std::uint64_t next();
  // Uniform in [0, 1).
  double uniform();
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), n > 0.
  std::uint64_t below(std::uint64_t n);
  // Standard normal (Box-Muller, both values used).
  double normal();
  double normal(double mean, double stddev) { return mean + stddev * normal(); }
  // Poisson with the given mean >= 0 (inversion for small means, normal approximation above 500).
  int poisson(double mean);
  // True with probability p.
  bool bernoulli(double p) { return uniform() < p; }

 private:
  std::uint64_t s_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace forestpilot
