// Portable, seeded random numbers (identical streams on every platform and compiler).
//
// The standard library's distributions are implementation-defined, so channels and scenarios
// would differ between toolchains. hetuav uses xoshiro256** seeded through SplitMix64, with its
// own uniform, normal (Box-Muller) and integer draws.
#pragma once

#include <cstdint>
#include <initializer_list>

namespace hetuav {

/// SplitMix64 step: a good 64-bit mixer, used to seed and to derive keyed streams.
std::uint64_t splitmix64(std::uint64_t& state);

/// Hashes a list of integers into one 64-bit key (order matters).
std::uint64_t hash_key(std::initializer_list<std::uint64_t> parts);

/// xoshiro256** generator with portable distributions.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  /// A stream keyed by several integers, e.g. (seed, slot, uav, node kind, node index).
  static Rng keyed(std::initializer_list<std::uint64_t> parts) { return Rng(hash_key(parts)); }

  std::uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi] (inclusive), unbiased.
  std::int64_t uniform_int(std::int64_t lo, std::int64_t hi);
  /// Standard normal N(0, 1) (Box-Muller; caches the second draw).
  double normal();
  /// Student-t with `dof` degrees of freedom (dof a positive integer), unit scale.
  double student_t(int dof);

 private:
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace hetuav
