// image/simd.hpp (internal to image/): helpers for the hot loops over frame rows.
// LVMAGP_ROW_KERNEL marks such a loop for an AVX2 clone beside the baseline x86-64 (SSE2) one,
// picked once at load time (GCC ifunc), so one binary runs everywhere and uses 8-float registers
// where the CPU has them; elsewhere (other compilers, other architectures) it is empty.
// Floating-point contraction stays off (ISO C++ mode): both clones give bitwise the same results.
// FloatBlock / MaskBlock: 8 floats and their lane masks as GNU vectors (GCC and Clang), one AVX
// register or two SSE ones; load and store them with std::memcpy (unaligned, no aliasing; no
// vector-typed function arguments, whose ABI differs between the clones).
#pragma once

#include <cstdint>

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define LVMAGP_ROW_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define LVMAGP_ROW_KERNEL
#endif

namespace lvmagp::image::simd {

constexpr int kBlock = 8;
typedef float FloatBlock __attribute__((vector_size(kBlock * sizeof(float))));
typedef std::int32_t MaskBlock __attribute__((vector_size(kBlock * sizeof(std::int32_t))));
typedef std::uint8_t ByteBlock __attribute__((vector_size(kBlock)));

}  // namespace lvmagp::image::simd
