// core/rng.hpp: the seeded random-number engine every layer shares.
//
// Rng is xoshiro256** (Blackman & Vigna 2018) seeded through SplitMix64, as its authors
// recommend, with uniform draws of 53-bit resolution: the same seed gives the same numbers on
// every compiler and standard library (std::*_distribution are implementation-defined), which
// seeded catalogs and simulations rely on. Distributions built on it stay with their users, whose
// streams must not change (sim::Rng's ziggurat normal and Poisson; the synthetic catalog's
// Box-Muller and PTRS Poisson). Header-only so that the draws inline into hot loops. Not
// thread-safe: one Rng per thread or per simulated device. Never fails.
#pragma once

#include <array>
#include <cstdint>

namespace lvmagp::core {

// SplitMix64 (Steele, Lea & Flood 2014): advances `state` and returns a well-mixed 64-bit word.
// Also a seed hash: mixing keys into a state gives well-spread seeds for Rng.
constexpr std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class Rng {
 public:
  // The four state words are the next four splitmix64 outputs from `seed`.
  explicit Rng(std::uint64_t seed) {
    std::uint64_t state = seed;
    for (auto& word : s_) word = splitmix64(state);
  }

  // 64 uniformly distributed bits.
  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1), 53-bit resolution.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in (0, 1], for logarithms.
  double uniform_open0() { return 1.0 - uniform(); }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
};

}  // namespace lvmagp::core
