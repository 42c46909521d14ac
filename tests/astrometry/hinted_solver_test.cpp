// The built-in hinted solver against star lists made through a known true WCS
// (solver_test_util.hpp): success rate, centre and PA accuracy over the sky, both parities,
// wide hints, SIP distortion, no false solutions, bad input and the time limit.
#include "astrometry/hinted_solver.hpp"

#include <gtest/gtest.h>

#include <erfa.h>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "../support/test_scale.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;
using testing::FrameSpec;
using testing::make_frame;
using testing::offset_position;
using testing::separation_arcsec;

class HintedSolverTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    catalog_ = new std::shared_ptr<const Catalog>(testing::test_catalog());
    ASSERT_NE(*catalog_, nullptr);
    auto s = HintedSolver::create(*catalog_);
    ASSERT_TRUE(s) << s.error().brief();
    solver_ = new std::shared_ptr<HintedSolver>(*s);
  }
  static void TearDownTestSuite() {
    delete solver_;
    delete catalog_;
  }
  static const Catalog& catalog() { return **catalog_; }
  static const HintedSolver& solver() { return **solver_; }
  static std::shared_ptr<const Catalog>* catalog_;
  static std::shared_ptr<HintedSolver>* solver_;
};
std::shared_ptr<const Catalog>* HintedSolverTest::catalog_ = nullptr;
std::shared_ptr<HintedSolver>* HintedSolverTest::solver_ = nullptr;

// Smallest difference of two angles in degrees.
double angle_diff_deg(double a, double b) {
  return std::abs(std::remainder(a - b, 360.0));
}

TEST(SolveOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(SolveOptions{}.validate());
  EXPECT_TRUE(HintedSolverOptions{}.validate());
  // A triangle's hypothesis needs two stars besides its own three: the guard cannot be weakened.
  HintedSolverOptions weak;
  weak.triangle_min_extra_matches = 1;
  ASSERT_FALSE(weak.validate());
  EXPECT_NE(weak.validate().error().message.find("triangle_min_extra_matches 1"),
            std::string::npos);
  EXPECT_EQ(SolveOptions{}.scale_arcsec_per_px, 1.009);
  EXPECT_EQ(SolveOptions{}.search_radius_deg, 1.0);
  EXPECT_EQ(SolveOptions{}.time_limit_s, 2.0);
}

TEST(SolveOptionsTest, BadOptionsNameTheField) {
  SolveOptions o;
  o.scale_arcsec_per_px = 0.0;
  ASSERT_FALSE(o.validate());
  EXPECT_NE(o.validate().error().message.find("scale_arcsec_per_px 0"), std::string::npos);
  o = {};
  o.hint = core::SkyPosition{Angle::from_deg(10), Angle::from_deg(91)};
  ASSERT_FALSE(o.validate());
  EXPECT_NE(o.validate().error().message.find("Dec 91"), std::string::npos);
  o = {};
  o.search_radius_deg = -1;
  EXPECT_FALSE(o.validate());
  o = {};
  o.scale_tolerance = 0.9;
  EXPECT_FALSE(o.validate());
  o = {};
  o.time_limit_s = 0;
  EXPECT_FALSE(o.validate());
}

TEST(SolverBackendTest, ParsesNames) {
  EXPECT_EQ(*parse_solver_backend("builtin"), SolverBackend::kBuiltin);
  EXPECT_EQ(*parse_solver_backend("astrometry.net"), SolverBackend::kAstrometryNet);
  EXPECT_FALSE(parse_solver_backend("blind"));
  EXPECT_EQ(to_string(SolverBackend::kAstrometryNet), "astrometry.net");
}

// 200 frames (40 under the sanitizers): 20 chosen places (poles, Galactic plane and poles, RA
// 0/360) and 180 uniform on the sphere; random PA, parity, seeing 1-4", centroid noise 0.05-0.2 px,
// depth 14-16.5 mag, hint up to 0.98 deg off (the default search radius is 1 deg).
TEST_F(HintedSolverTest, TwoHundredFramesOverTheSky) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<std::pair<double, double>> places = {
      {0.0, 90.0},     {123.0, 89.95}, {0.0, -90.0},  {250.0, -89.9}, {0.0, 0.0},
      {359.999, 10.0}, {0.001, -30.0}, {359.9, 60.0}, {0.05, -75.0},  {180.0, 0.0}};
  // Galactic poles and points on the plane (l = 0, 60, ..., 300 at b = 0, and b = +-2).
  for (double lb : {90.0, -90.0}) {
    double ra = 0, dec = 0;
    eraG2icrs(0.0, lb * M_PI / 180, &ra, &dec);
    places.emplace_back(ra * 180 / M_PI, dec * 180 / M_PI);
  }
  for (double l : {0.0, 60.0, 120.0, 180.0, 240.0, 300.0, 30.0, 330.0}) {
    double ra = 0, dec = 0;
    eraG2icrs(l * M_PI / 180, (l == 30.0 ? 2.0 : l == 330.0 ? -2.0 : 0.0) * M_PI / 180, &ra, &dec);
    places.emplace_back(ra * 180 / M_PI, dec * 180 / M_PI);
  }
  while (static_cast<int>(places.size()) < lvmagp::testing::frames_for_build(200, 40))
    places.emplace_back(360.0 * uni(rng), std::asin(2 * uni(rng) - 1) * 180 / M_PI);

  int solved = 0, wrong = 0;
  std::vector<double> centre_err, pa_err, rotation_err;
  for (std::size_t i = 0; i < places.size(); ++i) {
    FrameSpec spec;
    spec.ra_deg = places[i].first;
    spec.dec_deg = places[i].second;
    spec.pa_deg = 360.0 * uni(rng);
    spec.parity = uni(rng) < 0.5 ? 1 : -1;
    spec.seeing_arcsec = 1.0 + 3.0 * uni(rng);
    spec.centroid_sigma_px = 0.05 + 0.15 * uni(rng);
    spec.mag_limit = 14.0 + 2.5 * uni(rng);
    const auto frame = make_frame(catalog(), spec, 1000 + i);
    SolveOptions o;
    o.hint = offset_position(spec.ra_deg, spec.dec_deg, 0.98 * uni(rng), 360.0 * uni(rng));
    auto r = solver().solve(frame.stars, o);
    ASSERT_TRUE(r) << r.error().brief();
    if (!r->solved) {
      ADD_FAILURE() << "frame " << i << " (RA " << spec.ra_deg << " Dec " << spec.dec_deg << ", "
                    << frame.n_true << " true of " << frame.stars.size()
                    << " stars) not solved: " << r->reason;
      continue;
    }
    ++solved;
    const core::SkyPosition truth{Angle::from_deg(spec.ra_deg), Angle::from_deg(spec.dec_deg)};
    const double err = separation_arcsec(r->centre, truth);
    if (err >= 0.5) {
      ++wrong;
      ADD_FAILURE() << "frame " << i << " solved wrongly: centre off by " << err << "\"";
    }
    EXPECT_EQ(r->parity, spec.parity) << "frame " << i;
    centre_err.push_back(err);
    // PA is defined against the meridian of the centre, undefined at a pole itself: compare PA
    // away from the poles, and everywhere the rotation of the image +y axis (the truth's pixel
    // centre and a pixel 300 px up, mapped through the solved WCS).
    if (std::abs(spec.dec_deg) < 89.5) pa_err.push_back(angle_diff_deg(r->pa.deg(), spec.pa_deg));
    auto c0 = frame.truth.pixel_to_sky(800.5, 550.5);
    auto c1 = frame.truth.pixel_to_sky(800.5, 850.5);
    ASSERT_TRUE(c0 && c1);
    auto p0 = r->wcs.sky_to_pixel(*c0);
    auto p1 = r->wcs.sky_to_pixel(*c1);
    ASSERT_TRUE(p0 && p1);
    const double dx = (*p1)[0] - (*p0)[0], dy = (*p1)[1] - (*p0)[1];
    rotation_err.push_back(std::abs(std::atan2(dx, dy)) * 180 / M_PI);
    // The PA of a frame is known to about (centroid noise / lever arm) / sqrt(matches): 0.2 px
    // over ~450 px with 8 stars is 0.009 deg, so a sparse frame cannot meet 0.005 deg alone.
    const double expected_deg = spec.centroid_sigma_px / 450.0 /
                                std::sqrt(static_cast<double>(r->n_matched())) * 180 / M_PI;
    EXPECT_LT(rotation_err.back(), std::max(0.005, 5 * expected_deg))
        << "frame " << i << ": " << r->brief();
    // Pixel centre of the result: pixel_to_sky of ((W+1)/2, (H+1)/2) is the reported centre.
    auto c = r->wcs.pixel_to_sky(800.5, 550.5);
    ASSERT_TRUE(c);
    EXPECT_LT(separation_arcsec(*c, r->centre), 1e-6);
  }
  const int n = static_cast<int>(places.size());
  EXPECT_GE(solved, n - n / 200) << "success rate must be >= 99.5 %";
  EXPECT_EQ(wrong, 0);
  ASSERT_FALSE(centre_err.empty());
  std::sort(centre_err.begin(), centre_err.end());
  std::sort(pa_err.begin(), pa_err.end());
  const double median_centre = centre_err[centre_err.size() / 2];
  EXPECT_LT(median_centre, 0.05) << "median centre error, arcsec";
  // The PA goal, as a median like the centre's; each frame is held to its own noise above.
  EXPECT_LT(pa_err[pa_err.size() / 2], 0.005)
      << "median PA error, deg (largest " << pa_err.back() << ")";
  std::sort(rotation_err.begin(), rotation_err.end());
  EXPECT_LT(rotation_err[rotation_err.size() / 2], 0.005) << "median rotation of +y, deg";
  // A tail percentile needs the full count (40 frames' 95th is their second largest).
  if (!lvmagp::testing::kSanitizedBuild) {
    EXPECT_LT(rotation_err[rotation_err.size() * 95 / 100], 0.01) << "95th percentile, deg";
  }
  RecordProperty("median_centre_error_arcsec", std::to_string(median_centre));
  RecordProperty("median_pa_error_deg", std::to_string(pa_err[pa_err.size() / 2]));
  RecordProperty("max_pa_error_deg", std::to_string(pa_err.back()));
}

// The search must work out to a 3 deg hint error with a 3 deg radius.
TEST_F(HintedSolverTest, SolvesWithAHintThreeDegreesOff) {
  const double places[][2] = {{40.0, -20.0}, {210.0, 55.0}, {300.0, -65.0}};
  for (int i = 0; i < 3; ++i) {
    FrameSpec spec;
    spec.ra_deg = places[i][0];
    spec.dec_deg = places[i][1];
    spec.pa_deg = 77.0 * i + 10;
    spec.parity = i == 1 ? -1 : 1;
    const auto frame = make_frame(catalog(), spec, 77 + i);
    SolveOptions o;
    o.search_radius_deg = 3.0;
    o.hint = offset_position(spec.ra_deg, spec.dec_deg, 2.9, 40.0 + 100 * i);
    auto r = solver().solve(frame.stars, o);
    ASSERT_TRUE(r) << r.error().brief();
    ASSERT_TRUE(r->solved) << r->reason;
    EXPECT_LT(
        separation_arcsec(r->centre, {Angle::from_deg(spec.ra_deg), Angle::from_deg(spec.dec_deg)}),
        0.5);
  }
}

// A true field outside the search cone must not be "found": a wrong solution is worse than none.
TEST_F(HintedSolverTest, NoSolutionWhenTheFieldIsOutsideTheSearchRadius) {
  FrameSpec spec;
  spec.ra_deg = 150.0;
  spec.dec_deg = 20.0;
  const auto frame = make_frame(catalog(), spec, 5);
  SolveOptions o;
  o.hint = offset_position(spec.ra_deg, spec.dec_deg, 2.5, 30.0);
  auto r = solver().solve(frame.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved) << r->brief();
  EXPECT_FALSE(r->reason.empty());
}

// Random points (no sky behind them) never solve.
TEST_F(HintedSolverTest, RandomStarListsDoNotSolve) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> x(0.5, 1600.5), y(0.5, 1100.5), f(1, 1000);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<ImageStar> stars;
    for (int i = 0; i < 80; ++i) stars.push_back({x(rng), y(rng), f(rng)});
    SolveOptions o;
    o.hint =
        core::SkyPosition{Angle::from_deg(30.0 * trial + 5), Angle::from_deg(-40 + 20 * trial)};
    auto r = solver().solve(stars, o);
    ASSERT_TRUE(r) << r.error().brief();
    EXPECT_FALSE(r->solved) << "trial " << trial << ": " << r->brief();
  }
}

// A catalog of a given star list (cone(): the stars within the radius and magnitude limit).
class ListCatalog final : public Catalog {
 public:
  explicit ListCatalog(std::vector<CatalogStar> stars) : stars_(std::move(stars)) {}
  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& q) const override {
    std::vector<CatalogStar> out;
    const auto centre = core::SkyPosition{Angle::from_deg(q.ra_deg), Angle::from_deg(q.dec_deg)};
    for (const auto& s : stars_)
      if (s.mag <= q.mag_limit &&
          separation_arcsec(centre, {Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg)}) <=
              q.radius_deg * 3600.0)
        out.push_back(s);
    return out;
  }
  std::string name() const override { return "list"; }

 private:
  std::vector<CatalogStar> stars_;
};

// A sparse catalog's frame: five catalog stars on the chip, near the corners of a pentagon (no
// four of them form a quad: of any four, only one lies inside the circle on the widest pair),
// among 40 detections the catalog lacks, and a catalog of 60 stars per square degree around it.
// The quads find nothing; the triangles solve it at the true WCS (wcslib's, the frame was made
// through it). The guards: four catalog stars on the chip (a triangle and one more star) do not
// solve, nor does the frame with a hint beyond the search radius, nor do random lists.
TEST(HintedSolverTriangleTest, FiveCatalogStarsWithNoQuadSolveByTheirTriangles) {
  const core::SkyPosition centre{Angle::from_deg(150.0), Angle::from_deg(20.0)};
  const auto truth = *Wcs::from_pointing(centre, 800.5, 550.5, 1.0, Angle::from_deg(33.0), -1);
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<CatalogStar> cat;
  std::vector<ImageStar> five;
  for (int k = 0; k < 5; ++k) {
    const double a = (90.0 + 72.0 * k + 6.0 * (uni(rng) - 0.5)) * M_PI / 180.0;
    const double r = 480.0 + 40.0 * uni(rng);
    const double x = 800.5 + r * std::cos(a), y = 550.5 + r * std::sin(a);
    const auto sky = *truth.pixel_to_sky(x, y);
    cat.push_back(
        {static_cast<std::uint64_t>(k + 1), sky.ra.deg(), sky.dec.deg(), 0, 0, 9.0 + k * 0.5});
    five.push_back({x + noise(rng), y + noise(rng), 1e5 * std::pow(10.0, -0.2 * k)});
  }
  // Off the chip: 60 stars per square degree over a cone of 2 deg.
  while (cat.size() < 5 + 750) {
    const auto sky = offset_position(150.0, 20.0, 2.0 * std::sqrt(uni(rng)), 360.0 * uni(rng));
    const auto px = *truth.sky_to_pixel(sky);
    if (px[0] > -10 && px[0] < 1611 && px[1] > -10 && px[1] < 1111) continue;
    cat.push_back({cat.size() + 1, sky.ra.deg(), sky.dec.deg(), 0, 0, 8.0 + 4.5 * uni(rng)});
  }
  std::vector<ImageStar> stars = five;
  for (int i = 0; i < 40; ++i)
    stars.push_back(
        {0.5 + 1600 * uni(rng), 0.5 + 1100 * uni(rng), 2e5 * std::pow(10.0, -2 * uni(rng))});
  auto catalog = std::make_shared<ListCatalog>(cat);
  SolveOptions o;
  o.hint = offset_position(150.0, 20.0, 0.4, 250.0);

  HintedSolverOptions quads_only;
  quads_only.triangle_fraction = 0.1;
  auto r = (*HintedSolver::create(catalog, quads_only))->solve(stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_FALSE(r->solved) << "the five form a quad: " << r->brief();
  EXPECT_NE(r->reason.find(" 0 triangles"), std::string::npos) << r->reason;

  auto solver = *HintedSolver::create(catalog);
  r = solver->solve(stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_LT(separation_arcsec(r->centre, centre), 0.3) << r->brief();
  EXPECT_LT(angle_diff_deg(r->pa.deg(), 33.0), 0.01) << r->brief();
  EXPECT_EQ(r->parity, -1);
  EXPECT_NEAR(r->scale_arcsec_per_px, 1.0, 1e-3);
  ASSERT_EQ(r->n_matched(), 5) << r->brief();
  for (const auto& m : r->matches) {
    EXPECT_EQ(m.catalog_id, static_cast<std::uint64_t>(m.image_index + 1)) << r->brief();
  }

  // Each of the five left out in turn: four catalog stars are a triangle and one more star, too
  // little evidence.
  for (int k = 0; k < 5; ++k) {
    std::vector<ImageStar> four(stars.begin(), stars.end());
    four.erase(four.begin() + k);
    r = solver->solve(four, o);
    ASSERT_TRUE(r) << r.error().brief();
    EXPECT_FALSE(r->solved) << "without star " << k << ": " << r->brief();
  }
  SolveOptions far = o;
  far.hint = offset_position(150.0, 20.0, 1.5, 70.0);
  r = solver->solve(stars, far);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved) << r->brief();
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<ImageStar> random;
    for (int i = 0; i < 45; ++i)
      random.push_back({0.5 + 1600 * uni(rng), 0.5 + 1100 * uni(rng), 1e5 * uni(rng)});
    r = solver->solve(random, o);
    ASSERT_TRUE(r) << r.error().brief();
    EXPECT_FALSE(r->solved) << "random list " << trial << ": " << r->brief();
  }
}

// A TAN-SIP truth with ~3 px of quadratic+cubic distortion at the corners: the solver chooses a
// SIP order and its residual stays at the centroid noise.
TEST_F(HintedSolverTest, FitsSipDistortion) {
  FrameSpec spec;
  spec.ra_deg = 280.0;  // near the Galactic plane: many stars
  spec.dec_deg = -10.0;
  spec.pa_deg = 33.0;
  spec.mag_limit = 16.0;
  spec.centroid_sigma_px = 0.05;
  Sip sip;
  sip.order = 3;
  sip.a.assign(4, std::vector<double>(4, 0.0));
  sip.b = sip.a;
  sip.a[2][0] = 2e-6;   // 1.3 px at u = 800
  sip.b[0][2] = -3e-6;  // 0.9 px at v = 550
  sip.a[1][2] = 4e-9;   // 1 px at the corners
  sip.b[3][0] = 3e-9;   // 1.5 px at u = 800
  spec.sip = sip;
  const auto frame = make_frame(catalog(), spec, 11);
  SolveOptions o;
  o.hint = core::SkyPosition{Angle::from_deg(280.2), Angle::from_deg(-10.3)};
  auto r = solver().solve(frame.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_GE(r->sip_order, 2);
  // 0.05 px centroid noise is 0.05"; 0.1" allows for the SIP model's own approximation.
  EXPECT_LT(r->rms_arcsec, 0.1) << r->brief();
  // Compare the fitted and true WCS at the corners.
  for (auto [x, y] : {std::pair{1.0, 1.0}, {1600.0, 1.0}, {1.0, 1100.0}, {1600.0, 1100.0}}) {
    auto a = r->wcs.pixel_to_sky(x, y);
    auto b = frame.truth.pixel_to_sky(x, y);
    ASSERT_TRUE(a && b);
    EXPECT_LT(separation_arcsec(*a, *b), 0.3) << "corner " << x << "," << y;
  }
}

TEST_F(HintedSolverTest, BadInputIsAClearError) {
  SolveOptions o;
  o.hint = core::SkyPosition{Angle::from_deg(10), Angle::from_deg(20)};
  std::vector<ImageStar> three{{10, 10, 1}, {100, 500, 2}, {900, 30, 3}};
  auto r = solver().solve(three, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("at least 4"), std::string::npos) << r.error().message;

  std::vector<ImageStar> line;
  for (int i = 0; i < 30; ++i) line.push_back({10.0 + 50 * i, 20.0 + 30 * i, 1.0 * i});
  r = solver().solve(line, o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("line"), std::string::npos) << r.error().message;

  std::vector<ImageStar> ok{{10, 10, 1}, {100, 500, 2}, {900, 30, 3}, {1200, 900, 4}};
  SolveOptions bad = o;
  bad.hint = core::SkyPosition{Angle::from_deg(10), Angle::from_deg(-91)};
  r = solver().solve(ok, bad);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("Dec -91"), std::string::npos) << r.error().message;

  bad = o;
  bad.scale_arcsec_per_px = 0.0;
  r = solver().solve(ok, bad);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("scale_arcsec_per_px"), std::string::npos);

  bad = o;
  bad.hint.reset();
  r = solver().solve(ok, bad);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("hint"), std::string::npos);

  std::vector<ImageStar> nan_star = ok;
  nan_star[2].x_px = std::nan("");
  r = solver().solve(nan_star, o);
  ASSERT_FALSE(r);

  // Four stars with no sky behind them: a clean "not solved", not an error.
  r = solver().solve(ok, o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved);
}

// A clock that says the limit has passed stops the search with that reason.
TEST_F(HintedSolverTest, TimeLimitThroughTheInjectedClock) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> x(0.5, 1600.5), y(0.5, 1100.5), f(1, 1000);
  std::vector<ImageStar> stars;
  for (int i = 0; i < 60; ++i) stars.push_back({x(rng), y(rng), f(rng)});
  SolveOptions o;
  o.hint = core::SkyPosition{Angle::from_deg(100), Angle::from_deg(-5)};
  int calls = 0;
  auto r = solver().solve(stars, o, [&] { return ++calls > 3 ? 5.0 : 0.0; });
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved);
  EXPECT_NE(r->reason.find("time limit"), std::string::npos) << r->reason;
  EXPECT_DOUBLE_EQ(r->time_s, 5.0);
}

// A region is built once and reused by solves whose cone it contains.
TEST_F(HintedSolverTest, RegionIndexIsCached) {
  SolveOptions o;
  o.hint = core::SkyPosition{Angle::from_deg(60), Angle::from_deg(-45)};
  auto a = solver().index_for(o);
  ASSERT_TRUE(a);
  o.hint = core::SkyPosition{Angle::from_deg(60.1), Angle::from_deg(-45.1)};
  auto b = solver().index_for(o);
  ASSERT_TRUE(b);
  EXPECT_EQ(a->get(), b->get());
  o.hint = core::SkyPosition{Angle::from_deg(70), Angle::from_deg(-45)};
  auto c = solver().index_for(o);
  ASSERT_TRUE(c);
  EXPECT_NE(a->get(), c->get());
  EXPECT_GT((*a)->quads().size(), 100u);
}

}  // namespace
}  // namespace lvmagp::astrometry
