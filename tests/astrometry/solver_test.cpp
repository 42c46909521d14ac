// The Solver interface: backend choice, star-list checks, the injected clock, brief().
#include "astrometry/solver.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>

#include "astrometry/astrometry_net.hpp"
#include "astrometry/hinted_solver.hpp"
#include "core/clock.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;

// make_solver builds both backends without looking for astrometry.net (a missing solve-field is
// the error of a solve, tested below and in astrometry_net_test.cpp).
TEST(SolverTest, MakeSolverBuildsBothBackends) {
  auto catalog = testing::test_catalog();
  ASSERT_NE(catalog, nullptr);
  auto builtin = make_solver(SolverBackend::kBuiltin, catalog);
  ASSERT_TRUE(builtin) << builtin.error().brief();
  EXPECT_EQ((*builtin)->backend(), SolverBackend::kBuiltin);
  auto anet = make_solver(SolverBackend::kAstrometryNet, catalog);
  ASSERT_TRUE(anet) << anet.error().brief();
  EXPECT_EQ((*anet)->backend(), SolverBackend::kAstrometryNet);
  EXPECT_NE(dynamic_cast<const AstrometryNetSolver*>(anet->get()), nullptr);
  MakeSolverOptions mo;
  mo.astrometry_net_fallback = true;
  auto with_fallback = make_solver(SolverBackend::kBuiltin, catalog, mo);
  ASSERT_TRUE(with_fallback) << with_fallback.error().brief();
  const auto* hinted = dynamic_cast<const HintedSolver*>(with_fallback->get());
  ASSERT_NE(hinted, nullptr);
  ASSERT_NE(hinted->options().fallback, nullptr);
  EXPECT_EQ(hinted->options().fallback->backend(), SolverBackend::kAstrometryNet);
  EXPECT_EQ(dynamic_cast<const HintedSolver*>(builtin->get())->options().fallback, nullptr);
  EXPECT_FALSE(make_solver(SolverBackend::kBuiltin, nullptr));
  EXPECT_FALSE(make_solver(SolverBackend::kAstrometryNet, nullptr));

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

// A stand-in fallback: records that it ran and answers what the test says.
class FakeSolver final : public Solver {
 public:
  explicit FakeSolver(core::Result<SolveResult> answer) : answer_(std::move(answer)) {}
  core::Result<SolveResult> solve(std::span<const ImageStar>, const SolveOptions&,
                                  const ElapsedSeconds&) const override {
    ++calls;
    return answer_;
  }
  SolverBackend backend() const override { return SolverBackend::kAstrometryNet; }
  mutable int calls = 0;

 private:
  core::Result<SolveResult> answer_;
};

std::vector<ImageStar> random_stars(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.5, 1600.5), y(0.5, 1100.5), f(1, 1000);
  std::vector<ImageStar> stars;
  for (int i = 0; i < 40; ++i) stars.push_back({x(rng), y(rng), f(rng)});
  return stars;
}

// The fallback runs only when the built-in solver does not solve; its answer, its "not solved"
// and its errors (kUnavailable for a missing solve-field) come back with both reasons.
TEST(SolverTest, FallbackRunsOnlyWhenTheBuiltinSolverFails) {
  auto catalog = testing::test_catalog();
  ASSERT_NE(catalog, nullptr);
  SolveResult fallback_answer;
  fallback_answer.solved = true;
  fallback_answer.parity = -1;
  auto solving = std::make_shared<FakeSolver>(fallback_answer);
  HintedSolverOptions ho;
  ho.fallback = solving;
  auto solver = HintedSolver::create(catalog, ho);
  ASSERT_TRUE(solver) << solver.error().brief();
  SolveOptions o;
  o.hint = core::SkyPosition{Angle::from_deg(100), Angle::from_deg(-5)};

  // A real field: solved by the built-in solver, the fallback never asked.
  testing::FrameSpec spec;
  spec.ra_deg = 100.2;
  spec.dec_deg = -5.1;
  const auto frame = testing::make_frame(*catalog, spec, 8);
  auto r = (*solver)->solve(frame.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_FALSE(r->used_fallback);
  EXPECT_EQ(solving->calls, 0);

  // Random stars: the fallback's answer, marked, timed on the caller's clock.
  double now = 0.0;
  r = (*solver)->solve(random_stars(1), o, [&] { return now += 0.001; });
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_EQ(solving->calls, 1);
  EXPECT_TRUE(r->solved);
  EXPECT_TRUE(r->used_fallback);
  EXPECT_EQ(r->parity, -1);
  EXPECT_DOUBLE_EQ(r->time_s, now);

  // A fallback that does not solve: both reasons.
  SolveResult no;
  no.reason = "did not solve";
  ho.fallback = std::make_shared<FakeSolver>(no);
  solver = HintedSolver::create(catalog, ho);
  r = (*solver)->solve(random_stars(2), o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved);
  EXPECT_TRUE(r->used_fallback);
  EXPECT_NE(r->reason.find("built-in solver: no verified match"), std::string::npos) << r->reason;
  EXPECT_NE(r->reason.find("fallback astrometry.net: did not solve"), std::string::npos)
      << r->reason;

  // A fallback that is unavailable: its error code, both messages.
  ho.fallback = std::make_shared<FakeSolver>(
      core::fail(core::ErrorCode::kUnavailable, "solve-field not found"));
  solver = HintedSolver::create(catalog, ho);
  r = (*solver)->solve(random_stars(3), o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find("built-in solver: no verified match"), std::string::npos);
  EXPECT_NE(r.error().message.find("solve-field not found"), std::string::npos);

  // Bad input is the built-in solver's error; the fallback is not asked.
  auto three = random_stars(4);
  three.resize(3);
  r = (*solver)->solve(three, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
}

// The real fallback: Debian's astrometry.net missing (empty search path) is kUnavailable naming
// solve-field; present, it solves a frame the built-in solver is configured not to (a code
// tolerance of 1e-9, far below the ~0.002 that 0.1 px of centroid noise moves a code).
TEST(SolverTest, AstrometryNetFallback) {
  auto catalog = testing::test_catalog();
  ASSERT_NE(catalog, nullptr);
  namespace fs = std::filesystem;
  std::string cache = (fs::temp_directory_path() / "lvmagp-fallback-test-XXXXXX").string();
  ASSERT_NE(::mkdtemp(cache.data()), nullptr);
  AstrometryNetOptions ao;
  ao.index.cache_dir = cache;
  ao.index.patch_radius_deg = 1.0;
  ao.search_path = "";
  HintedSolverOptions crippled;
  crippled.code_tolerance = 1e-9;
  crippled.fallback = *AstrometryNetSolver::create(catalog, ao);
  auto solver = HintedSolver::create(catalog, crippled);
  ASSERT_TRUE(solver) << solver.error().brief();
  testing::FrameSpec spec;
  spec.ra_deg = 201.0;
  spec.dec_deg = -43.0;
  spec.pa_deg = 140.0;
  spec.parity = -1;
  const auto frame = testing::make_frame(*catalog, spec, 21);
  SolveOptions o;
  o.hint = testing::offset_position(spec.ra_deg, spec.dec_deg, 0.2, 30.0);
  o.search_radius_deg = 0.5;
  auto r = (*solver)->solve(frame.stars, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find("solve-field"), std::string::npos) << r.error().message;

  if (find_program("solve-field", std::nullopt, "astrometry.net") &&
      find_program("build-astrometry-index", std::nullopt, "astrometry.net")) {
    ao.search_path.reset();
    crippled.fallback = *AstrometryNetSolver::create(catalog, ao);
    solver = HintedSolver::create(catalog, crippled);
    r = (*solver)->solve(frame.stars, o);
    ASSERT_TRUE(r) << r.error().brief();
    ASSERT_TRUE(r->solved) << r->reason;
    EXPECT_TRUE(r->used_fallback);
    EXPECT_EQ(r->parity, -1);
    // astrometry_net_test.cpp holds solve-field's centre to 0.03" on such lists; 0.5" is the
    // issue's bound for any "solved".
    EXPECT_LT(testing::separation_arcsec(
                  r->centre, {Angle::from_deg(spec.ra_deg), Angle::from_deg(spec.dec_deg)}),
              0.5);
  }
  std::error_code ec;
  fs::remove_all(cache, ec);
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
