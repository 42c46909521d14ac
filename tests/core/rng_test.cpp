#include "core/rng.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace lvmagp::core {
namespace {

// SplitMix64 seeded with 1234567: the reference outputs of Vigna's splitmix64.c, also given by a
// Python transcription of it.
TEST(Rng, SplitMix64MatchesTheReferenceOutputs) {
  std::uint64_t state = 1234567;
  const std::uint64_t expected[] = {6457827717110365317ULL, 3203168211198807973ULL,
                                    9817491932198370423ULL, 4593380528125082431ULL,
                                    16408922859458223821ULL};
  for (std::uint64_t e : expected) EXPECT_EQ(splitmix64(state), e);
}

// xoshiro256** with its state from those splitmix64 words: values from a Python transcription of
// Blackman & Vigna's xoshiro256starstar.c (arbitrary-precision integers masked to 64 bits).
TEST(Rng, Xoshiro256StarStarMatchesAnIndependentTranscription) {
  Rng rng(1234567);
  EXPECT_EQ(rng.next_u64(), 3504822795582309479ULL);
  EXPECT_EQ(rng.next_u64(), 1819558768956484042ULL);
  Rng again(1234567);
  EXPECT_EQ(again.uniform(), 0x1.851d0e1b1b000p-3);  // the top 53 bits of 3504822795582309479
  EXPECT_EQ(again.uniform_open0(), 1.0 - 0x1.9405f0f579928p-4);
}

}  // namespace
}  // namespace lvmagp::core
