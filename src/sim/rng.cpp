#include "sim/rng.hpp"

#include <array>
#include <cmath>

namespace lvmagp::sim {

namespace {

// ZIGNOR tables (Doornik 2005, "An Improved Ziggurat Method to Generate Normal Random Samples"):
// 128 blocks, R = 3.442619855899 the start of the tail, V = 9.91256303526217e-3 each block's area.
constexpr int kZigBlocks = 128;
constexpr double kZigR = 3.442619855899;
constexpr double kZigV = 9.91256303526217e-3;

struct ZigguratTables {
  std::array<double, kZigBlocks + 1> x{};
  std::array<double, kZigBlocks> ratio{};
};

ZigguratTables make_ziggurat_tables() {
  ZigguratTables t;
  double f = std::exp(-0.5 * kZigR * kZigR);
  t.x[0] = kZigV / f;  // the bottom block, base strip plus tail
  t.x[1] = kZigR;
  t.x[kZigBlocks] = 0.0;
  for (int i = 2; i < kZigBlocks; ++i) {
    t.x[i] = std::sqrt(-2.0 * std::log(kZigV / t.x[i - 1] + f));
    f = std::exp(-0.5 * t.x[i] * t.x[i]);
  }
  for (int i = 0; i < kZigBlocks; ++i) t.ratio[i] = t.x[i + 1] / t.x[i];
  return t;
}

const ZigguratTables& ziggurat() {
  static const ZigguratTables tables = make_ziggurat_tables();  // immutable after first use
  return tables;
}

}  // namespace

double Rng::normal() {
  const ZigguratTables& z = ziggurat();
  for (;;) {
    // One draw gives both the block (low 7 bits) and the abscissa (top 53 bits): disjoint bits of
    // xoshiro256**, which has no weak low bits, so the two are independent (Doornik's point).
    const std::uint64_t bits = next_u64();
    const int i = static_cast<int>(bits & 0x7F);
    const double u = 2.0 * (static_cast<double>(bits >> 11) * 0x1.0p-53) - 1.0;
    if (std::fabs(u) < z.ratio[i]) return u * z.x[i];  // inside the rectangle: ~99% of draws
    if (i == 0) {
      // The tail beyond R (Marsaglia 1964).
      double x = 0.0, y = 0.0;
      do {
        x = std::log(uniform_open0()) / kZigR;
        y = std::log(uniform_open0());
      } while (-2.0 * y < x * x);
      return u < 0 ? x - kZigR : kZigR - x;
    }
    // The wedge between the rectangle and the curve.
    const double x = u * z.x[i];
    const double f0 = std::exp(-0.5 * (z.x[i] * z.x[i] - x * x));
    const double f1 = std::exp(-0.5 * (z.x[i + 1] * z.x[i + 1] - x * x));
    if (f1 + uniform() * (f0 - f1) < 1.0) return x;
  }
}

std::int64_t Rng::poisson(double mean) {
  if (!(mean > 0.0)) return 0;
  if (mean < 30.0) {
    const double limit = std::exp(-mean);
    std::int64_t k = 0;
    double product = uniform_open0();
    while (product > limit) {
      ++k;
      product *= uniform_open0();
    }
    return k;
  }
  const double value = std::floor(mean + std::sqrt(mean) * normal() + 0.5);
  return value < 0.0 ? 0 : static_cast<std::int64_t>(value);
}

std::uint64_t seed_from_name(const char* text, std::uint64_t salt) {
  std::uint64_t hash = 0xCBF29CE484222325ULL;  // FNV-1a offset basis
  for (const char* p = text; *p != '\0'; ++p) {
    hash ^= static_cast<unsigned char>(*p);
    hash *= 0x100000001B3ULL;
  }
  std::uint64_t state = hash ^ salt;
  return core::splitmix64(state);
}

}  // namespace lvmagp::sim
