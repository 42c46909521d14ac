#include "core/percentile.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace lvmagp::core {
namespace {

// numpy.percentile([4, 1, 3, 2], [0, 25, 50, 95, 100]) = 1, 1.75, 2.5, 3.85, 4.
TEST(Percentile, InterpolatesLinearlyBetweenTheSortedValues) {
  const std::vector<double> v{4.0, 1.0, 3.0, 2.0};
  EXPECT_DOUBLE_EQ(percentile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(percentile(v, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(percentile(v, 0.5), 2.5);
  EXPECT_NEAR(percentile(v, 0.95), 3.85, 1e-12);
  EXPECT_DOUBLE_EQ(percentile(v, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(percentile({7.0}, 0.9), 7.0);
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
}

}  // namespace
}  // namespace lvmagp::core
