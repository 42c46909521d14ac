// The hinted solver on frames of a sky it does not hold: the frame's stars come from a "true sky"
// (the full Tycho-2 index plus faint synthetic stars of a seed the solver never sees), and the
// solver holds only a real catalog: Tycho-2 alone (5-10 stars a frame, 90 % of the detections
// absent from it), or a stale deep catalog (another seed's faint stars: none of the faint
// detections is in it and most of its faint stars are not in the frame). Truth: the WCS the star
// list was made through (wcslib, solver_test_util.hpp). A solution more than 5" from it is false.
// The third catalog is the frame's own sky as a deep survey lists it (testing::SurveyCatalog: 1 %
// missing, 20 mas errors, another band): every frame must solve with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include <fmt/format.h>

#include "../support/test_scale.hpp"
#include "astrometry/hinted_solver.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::FrameSpec;
using testing::make_frame;
using testing::offset_position;
using testing::separation_arcsec;

int frames_to_try() {
  const char* env = std::getenv("LVMAGP_REAL_SKY_FRAMES");
  const int n = env ? std::atoi(env) : 0;
#ifdef __OPTIMIZE__
  return n > 0 ? n : lvmagp::testing::frames_for_build(100);
#else
  return n > 0 ? n : 10;
#endif
}

// A frame anywhere on the sky (uniform over the sphere), any PA and parity, at 1.0"/px.
FrameSpec random_frame(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  FrameSpec spec;
  spec.ra_deg = 360.0 * uni(rng);
  spec.dec_deg = std::asin(2.0 * uni(rng) - 1.0) * 180.0 / 3.141592653589793;
  spec.pa_deg = 360.0 * uni(rng);
  spec.parity = uni(rng) < 0.5 ? 1 : -1;
  spec.scale_arcsec_per_px = 1.0;
  return spec;
}

struct Tally {
  int frames = 0, solvable = 0, solved_of_solvable = 0, solved = 0, false_solutions = 0;
  std::vector<double> centre_error_arcsec;
  std::vector<double> time_ms;
};

TEST(RealSkySolveTest, SparseAndStaleCatalogsSolveWithoutFalseSolutions) {
  const testing::RealSky sky = testing::real_sky();
  if (!sky.truth) GTEST_SKIP() << "no Tycho-2 index at " << CatalogOptions{}.tycho2_path;
  auto tycho_solver = HintedSolver::create(sky.tycho2);
  auto stale_solver = HintedSolver::create(sky.stale);
  auto survey_solver = HintedSolver::create(sky.survey);
  ASSERT_TRUE(tycho_solver && stale_solver && survey_solver);
  std::mt19937_64 rng(20261223);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Tally tycho, stale, survey;
  const int n = frames_to_try();
  for (int i = 0; i < n; ++i) {
    FrameSpec spec = random_frame(rng);
    spec.mag_limit = 15.5 + uni(rng);
    auto frame = make_frame(*sky.truth, spec, 1000 + i);
    // Tycho-2 stars detected on the chip: the solvable frames for the Tycho-only solver.
    FrameSpec all_tycho = spec;
    all_tycho.missing_fraction = 0.0;
    all_tycho.spurious = all_tycho.hot_pixels = 0;
    const auto on_chip = make_frame(*sky.tycho2, all_tycho, 1000 + i);
    int detected = 0;
    for (const auto& t : on_chip.stars)
      detected += std::any_of(frame.stars.begin(), frame.stars.end(), [&](const ImageStar& s) {
        return std::hypot(s.x_px - t.x_px, s.y_px - t.y_px) < 1.0;
      });
    SolveOptions o;
    o.scale_arcsec_per_px = 1.009;
    o.hint = offset_position(spec.ra_deg, spec.dec_deg, 0.5 * uni(rng), 360.0 * uni(rng));
    o.search_radius_deg = 1.0;
    const auto centre = frame.truth.pixel_to_sky((o.width_px + 1) / 2.0, (o.height_px + 1) / 2.0);
    for (auto [solver, tally, solvable] :
         {std::tuple{*tycho_solver, &tycho, detected >= 5}, std::tuple{*stale_solver, &stale, true},
          std::tuple{*survey_solver, &survey, true}}) {
      auto r = solver->solve(frame.stars, o);
      ASSERT_TRUE(r) << r.error().brief();
      ++tally->frames;
      tally->solvable += solvable;
      if (!r->solved) {
        if (solvable && tally != &stale)  // the stale catalog's misses are expected
          fmt::print("frame {} ({:.2f}, {:+.2f}) unsolved, {} tycho on chip: {}\n", i, spec.ra_deg,
                     spec.dec_deg, detected, r->reason);
        continue;
      }
      ++tally->solved;
      const double err = separation_arcsec(r->centre, *centre);
      if (err > 5.0) {
        ++tally->false_solutions;
        fmt::print("frame {} FALSE: {} (err {:.1f}\")\n", i, r->brief(), err);
        continue;
      }
      tally->solved_of_solvable += solvable;
      tally->centre_error_arcsec.push_back(err);
    }
  }
  for (auto [name, t] :
       {std::pair{"tycho2", &tycho}, std::pair{"stale", &stale}, std::pair{"survey", &survey}}) {
    auto& e = t->centre_error_arcsec;
    std::sort(e.begin(), e.end());
    fmt::print(
        "{}: {} frames, {} solvable, {} of them solved, {} solved, {} false, centre error "
        "median {:.3f}\"\n",
        name, t->frames, t->solvable, t->solved_of_solvable, t->solved, t->false_solutions,
        e.empty() ? 0.0 : e[e.size() / 2]);
  }
  EXPECT_EQ(tycho.false_solutions, 0);
  EXPECT_EQ(stale.false_solutions, 0);
  EXPECT_EQ(survey.false_solutions, 0);
  // A deep survey of the frame's own sky solves every frame.
  EXPECT_EQ(survey.solved_of_solvable, survey.frames);
  // Every frame with five catalog stars detected on the chip: where no four of them form a quad
  // the index holds, three form a triangle and the other two verify it.
  EXPECT_EQ(tycho.solved_of_solvable, tycho.solvable);
  for (const Tally* t : {&tycho, &stale, &survey}) {
    if (!t->centre_error_arcsec.empty()) {
      EXPECT_LT(t->centre_error_arcsec[t->centre_error_arcsec.size() / 2], 0.3);
    }
  }
}

// The null case: the hint is 3-6 deg from the frame, beyond the 1 deg searched, so any solution is
// false. Tycho-2 alone, a stale deep catalog and the true sky itself.
TEST(RealSkySolveTest, NoFalseSolutionWhenTheFrameIsNotWhereTheHintSays) {
  const testing::RealSky sky = testing::real_sky();
  if (!sky.truth) GTEST_SKIP() << "no Tycho-2 index at " << CatalogOptions{}.tycho2_path;
  std::vector<std::shared_ptr<HintedSolver>> solvers;
  for (const auto& c : {sky.tycho2, sky.stale, sky.truth})
    solvers.push_back(*HintedSolver::create(c));
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const int n = (frames_to_try() + 1) / 2;
  int solved = 0, hypotheses = 0;
  for (int i = 0; i < n; ++i) {
    FrameSpec spec = random_frame(rng);
    auto frame = make_frame(*sky.truth, spec, 5000 + i);
    SolveOptions o;
    o.hint = offset_position(spec.ra_deg, spec.dec_deg, 3.0 + 3.0 * uni(rng), 360.0 * uni(rng));
    for (const auto& solver : solvers) {
      auto r = solver->solve(frame.stars, o);
      ASSERT_TRUE(r) << r.error().brief();
      hypotheses += r->hypotheses_tested;
      if (r->solved) {
        ++solved;
        fmt::print("frame {} FALSE with {}: {}\n", i, solver->catalog().name(), r->brief());
      }
    }
  }
  fmt::print("{} frames x 3 catalogs: {} hypotheses, {} false solutions\n", n, hypotheses, solved);
  EXPECT_EQ(solved, 0);
}

}  // namespace
}  // namespace lvmagp::astrometry
