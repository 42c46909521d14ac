// The Solver interface: backend choice, star-list checks, the injected clock, brief().
#include "astrometry/solver.hpp"

#include <gtest/gtest.h>

#include <chrono>

#include "core/clock.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;

TEST(SolverTest, MakeSolverBuiltinSolvesAndAstrometryNetIsUnavailable) {
  auto catalog = testing::test_catalog();
  ASSERT_NE(catalog, nullptr);
  auto builtin = make_solver(SolverBackend::kBuiltin, catalog);
  ASSERT_TRUE(builtin) << builtin.error().brief();
  EXPECT_EQ((*builtin)->backend(), SolverBackend::kBuiltin);
  auto anet = make_solver(SolverBackend::kAstrometryNet, catalog);
  ASSERT_FALSE(anet);
  EXPECT_EQ(anet.error().code, core::ErrorCode::kUnavailable);
  EXPECT_FALSE(make_solver(SolverBackend::kBuiltin, nullptr));

  testing::FrameSpec spec;
  spec.ra_deg = 95.0;
  spec.dec_deg = -52.0;
  spec.pa_deg = 12.0;
  const auto frame = testing::make_frame(*catalog, spec, 31);
  SolveOptions o;
  o.hint = testing::offset_position(95.0, -52.0, 0.5, 100.0);
  // The elapsed time is read from a VirtualClock advanced by the test: 0 s elapsed.
  core::VirtualClock clock(core::TimePoint{} + std::chrono::hours(500000));
  auto r = (*builtin)->solve(frame.stars, o, elapsed_seconds(clock));
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_EQ(r->time_s, 0.0);
  EXPECT_EQ(r->brief().rfind("solved: RA 9", 0), 0u) << r->brief();
  EXPECT_NE(r->brief().find("parity +1"), std::string::npos) << r->brief();
}

TEST(SolverTest, ElapsedSecondsFollowsTheClock) {
  core::VirtualClock clock(core::TimePoint{} + std::chrono::hours(500000));
  const ElapsedSeconds e = elapsed_seconds(clock);
  EXPECT_EQ(e(), 0.0);
  clock.advance_by(std::chrono::milliseconds(1500));
  EXPECT_DOUBLE_EQ(e(), 1.5);
}

TEST(SolverTest, ValidateStars) {
  SolveOptions o;
  std::vector<ImageStar> s{{1, 1, 1}, {100, 1, 1}, {1, 100, 1}};
  EXPECT_FALSE(validate_stars(s, o));
  s.push_back({100, 100, 1});
  EXPECT_TRUE(validate_stars(s, o));
  // On a line to within 0.1 px: refused.
  std::vector<ImageStar> line;
  for (int i = 0; i < 10; ++i) line.push_back({100.0 * i, 3.0 + 0.1 * (i % 2), 1.0});
  auto v = validate_stars(line, o);
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("line"), std::string::npos);
  SolveResult none;
  none.reason = "no stars";
  EXPECT_EQ(none.brief(), "not solved: no stars");
}

}  // namespace
}  // namespace lvmagp::astrometry
