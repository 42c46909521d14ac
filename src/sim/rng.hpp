// sim/rng.hpp: the simulator's seeded random-number generator, an explicit object.
//
// Rng is the shared engine (core::Rng: xoshiro256** seeded through SplitMix64, uniform draws) with
// the simulator's own normal (Marsaglia-Tsang ziggurat, Doornik's 2005 ZIGNOR variant) and
// Poisson draws, so the same seed gives the same numbers on every compiler and standard library
// (std::*_distribution are implementation-defined). Not thread-safe: one Rng per thread or per
// simulated device. Never fails. Nothing global: the ziggurat tables are immutable constants.
#pragma once

#include <cstdint>

#include "core/rng.hpp"

namespace lvmagp::sim {

class Rng : public core::Rng {
 public:
  // Seeded as core::Rng, whose next_u64, uniform and uniform_open0 it draws on.
  explicit Rng(std::uint64_t seed) : core::Rng(seed) {}

  // Standard normal N(0, 1).
  double normal();
  // Poisson with the given mean (>= 0). Exact (Knuth's product of uniforms) for mean < 30; above,
  // the rounded Gaussian N(mean, mean), whose mean and variance are those of the Poisson law
  // (skewness 1/sqrt(mean) < 0.18 is what is lost).
  std::int64_t poisson(double mean);
};

// A well-mixed 64-bit seed from a text (FNV-1a then SplitMix64): stable across platforms, unlike
// std::hash. Used to seed per-camera fixed patterns from the camera name.
std::uint64_t seed_from_name(const char* text, std::uint64_t salt = 0);

}  // namespace lvmagp::sim
