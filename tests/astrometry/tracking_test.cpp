// Tracking mode against star lists made through a known true WCS (solver_test_util.hpp).
#include "astrometry/tracking.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "astrometry/hinted_solver.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;

// The truth moved by (dx_px, dy_px) on the chip and rotated by rot_deg about the chip centre:
// the WCS of a previous frame (well defined at the pole too).
Wcs perturbed(const Wcs& truth, double dx_px, double dy_px, double rot_deg) {
  auto t = truth.tan_parameters();
  t.crpix_x += dx_px;
  t.crpix_y += dy_px;
  const double c = std::cos(rot_deg * M_PI / 180), s = std::sin(rot_deg * M_PI / 180);
  t.cd = {c * t.cd[0] - s * t.cd[2], c * t.cd[1] - s * t.cd[3], s * t.cd[0] + c * t.cd[2],
          s * t.cd[1] + c * t.cd[3]};
  return *Wcs::tan(t);
}

class TrackingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { catalog_ = new auto(testing::test_catalog()); }
  static void TearDownTestSuite() { delete catalog_; }
  static const Catalog& catalog() { return **catalog_; }
  static std::shared_ptr<const Catalog>* catalog_;
};
std::shared_ptr<const Catalog>* TrackingTest::catalog_ = nullptr;

// A guide-frame step: 4 px and 0.03 deg from the previous WCS; the refit finds the true centre.
TEST_F(TrackingTest, RefitsAfterASmallMove) {
  for (auto [ra, dec, parity] : {std::tuple{10.0, -40.0, 1}, {200.0, 89.99, -1}, {300.0, 5.0, 1}}) {
    testing::FrameSpec spec;
    spec.ra_deg = ra;
    spec.dec_deg = dec;
    spec.pa_deg = 140;
    spec.parity = parity;
    const auto frame = testing::make_frame(catalog(), spec, 21);
    const Wcs previous = perturbed(frame.truth, 3.0, -2.5, 0.03);
    SolveOptions o;
    auto ref = make_tracking_reference(catalog(), previous, o);
    ASSERT_TRUE(ref) << ref.error().brief();
    auto r = track(*ref, previous, frame.stars, o);
    ASSERT_TRUE(r) << r.error().brief();
    ASSERT_TRUE(r->solved) << r->reason;
    EXPECT_GE(r->n_matched(), 5);
    // 0.1 px centroid noise over tens of stars: the centre to < 0.1" (0.5" is a false solution).
    EXPECT_LT(testing::separation_arcsec(r->centre, {Angle::from_deg(ra), Angle::from_deg(dec)}),
              0.1)
        << r->brief();
    EXPECT_EQ(r->parity, parity);
  }
}

// The previous WCS is 120 px (2') off (far beyond the match radius): tracking is lost and
// track_or_solve falls back to the full solve, which finds the field.
TEST_F(TrackingTest, FallsBackToTheFullSolveWhenLost) {
  testing::FrameSpec spec;
  spec.ra_deg = 75.0;
  spec.dec_deg = 25.0;
  spec.pa_deg = 300;
  const auto frame = testing::make_frame(catalog(), spec, 22);
  const Wcs previous = perturbed(frame.truth, 120.0, 0.0, 0.0);
  SolveOptions o;
  auto ref = make_tracking_reference(catalog(), previous, o);
  ASSERT_TRUE(ref);
  auto lost = track(*ref, previous, frame.stars, o);
  ASSERT_TRUE(lost);
  EXPECT_FALSE(lost->solved);
  EXPECT_NE(lost->reason.find("tracking lost"), std::string::npos) << lost->reason;

  auto solver = HintedSolver::create(testing::test_catalog());
  ASSERT_TRUE(solver);
  bool fell_back = false;
  auto r = track_or_solve(**solver, *ref, previous, frame.stars, o, {}, {}, &fell_back);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_TRUE(fell_back);
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_LT(testing::separation_arcsec(r->centre, {Angle::from_deg(75.0), Angle::from_deg(25.0)}),
            0.5);
}

TEST_F(TrackingTest, BadInput) {
  testing::FrameSpec spec;
  const auto frame = testing::make_frame(catalog(), spec, 23);
  SolveOptions o;
  auto ref = make_tracking_reference(catalog(), frame.truth, o);
  ASSERT_TRUE(ref);
  std::vector<ImageStar> three(frame.stars.begin(), frame.stars.begin() + 3);
  EXPECT_FALSE(track(*ref, frame.truth, three, o));
  TrackingOptions t;
  t.min_matched = 2;
  EXPECT_FALSE(track(*ref, frame.truth, frame.stars, o, t));
  EXPECT_TRUE(TrackingOptions{}.validate());
}

}  // namespace
}  // namespace lvmagp::astrometry
