// The built-in hinted solver on RENDERED frames: sim::Renderer draws the true sky (the shared
// catalog through a known TAN WCS, seeing, sky, noise, hot pixels), image/ finds the stars (mesh
// background + DAOFIND, as `lvmagp solve` does) and astrometry/ solves them. The truth is the
// renderer's pointing; nothing of it reaches the solver but the (offset) hint.
#include <erfa.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include <fmt/format.h>

#include "../support/test_scale.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/extract.hpp"
#include "astrometry/hinted_solver.hpp"
#include "astrometry/solver.hpp"
#include "image/select.hpp"
#include "sim/nebula.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::sim {
namespace {

using astrometry::ImageStar;
using astrometry::SolveOptions;
using core::Angle;
using core::SkyPosition;

constexpr double kDeg = std::numbers::pi / 180.0;

// Frames of the sky survey below: enough for the statistics, few enough for the test binary's
// budget (~0.1 s a frame optimised: render 20-60 ms, detection 10 ms, region index 10-50 ms).
// Unoptimised and sanitizer builds are 5-10x slower and run the fixed places only.
// LVMAGP_SURVEY_FRAMES=200 runs the full 200-frame statistic (about 4x the test's time).
#ifdef __OPTIMIZE__
constexpr int kDefaultSurveyFrames = lvmagp::testing::frames_for_build(60, 14);
#else
constexpr int kDefaultSurveyFrames = 14;
#endif
int survey_frames() {
  const char* env = std::getenv("LVMAGP_SURVEY_FRAMES");
  const int n = env ? std::atoi(env) : 0;
  return n > 0 ? n : kDefaultSurveyFrames;
}
const int kSurveyFrames = survey_frames();

SkyPosition sky(double ra_deg, double dec_deg) {
  return {Angle::from_deg(ra_deg), Angle::from_deg(dec_deg)};
}

double separation_arcsec(SkyPosition a, SkyPosition b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

double angle_diff_deg(double a, double b) {
  return std::abs(std::remainder(a - b, 360.0));
}

// A position offset_deg from p towards position angle pa_deg (spherical trigonometry).
SkyPosition offset(SkyPosition p, double offset_deg, double pa_deg) {
  const double d = p.dec.rad(), r = offset_deg * kDeg, a = pa_deg * kDeg;
  const double dec2 =
      std::asin(std::sin(d) * std::cos(r) + std::cos(d) * std::sin(r) * std::cos(a));
  const double dra = std::atan2(std::sin(a) * std::sin(r) * std::cos(d),
                                std::cos(r) - std::sin(d) * std::sin(dec2));
  return {Angle::from_rad(p.ra.rad() + dra).wrap_0_360(), Angle::from_rad(dec2)};
}

SkyPosition galactic(double l_deg, double b_deg) {
  double ra = 0.0, dec = 0.0;
  eraG2icrs(l_deg * kDeg, b_deg * kDeg, &ra, &dec);
  return {Angle::from_rad(ra), Angle::from_rad(dec)};
}

// A catalog the test places itself (stars on a line, a handful of stars).
class ListCatalog final : public astrometry::Catalog {
 public:
  explicit ListCatalog(std::vector<astrometry::CatalogStar> stars) : stars_(std::move(stars)) {}
  core::Result<std::vector<astrometry::CatalogStar>> cone(
      const astrometry::ConeQuery& q) const override {
    std::vector<astrometry::CatalogStar> out;
    for (const auto& s : stars_)
      if (separation_arcsec(sky(q.ra_deg, q.dec_deg), sky(s.ra_deg, s.dec_deg)) <=
              q.radius_deg * 3600.0 &&
          s.mag <= q.mag_limit)
        out.push_back(s);
    return out;
  }
  std::string name() const override { return "list"; }

 private:
  std::vector<astrometry::CatalogStar> stars_;
};

class SolveOnRenderedTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto c = astrometry::simulated_sky(astrometry::CatalogOptions{});
    if (c) catalog_ = new std::shared_ptr<const astrometry::Catalog>(c->catalog);
    auto r = Renderer::create(CameraModel{});
    if (r) renderer_ = new Renderer(std::move(*r));
    if (catalog_) {
      auto s = astrometry::HintedSolver::create(*catalog_);
      if (s) solver_ = new std::shared_ptr<const astrometry::HintedSolver>(std::move(*s));
    }
  }
  static void TearDownTestSuite() {
    delete solver_;
    delete renderer_;
    delete catalog_;
    solver_ = nullptr;
    renderer_ = nullptr;
    catalog_ = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(catalog_, nullptr);
    ASSERT_NE(renderer_, nullptr);
    ASSERT_NE(solver_, nullptr);
  }

  struct Shot {
    Pointing truth;
    RenderedFrame frame;
    std::vector<ImageStar> stars;
  };

  // Renders the pointing of `catalog` (the shared one by default) and detects its stars.
  static Shot shoot(const Pointing& p, double seeing_arcsec, std::uint64_t seed,
                    const astrometry::Catalog* catalog = nullptr, bool hot_pixels = true) {
    Shot s;
    s.truth = p;
    RenderOptions ro;
    ro.seeing_fwhm_arcsec = seeing_arcsec;
    ro.hot_pixels = hot_pixels;
    Rng rng(seed);
    auto f = renderer_->render(catalog ? *catalog : **catalog_, p, ro, std::nullopt, rng);
    EXPECT_TRUE(f) << f.error().brief();
    if (!f) return s;
    s.frame = std::move(*f);
    s.stars = detect(s.frame.image);
    return s;
  }

  // What `lvmagp solve` does to a frame: astrometry::extract_stars (mesh background, DAOFIND
  // without photutils' sharpness ceiling), FITS pixels.
  static std::vector<ImageStar> detect(const image::ImageU16& raw) {
    auto stars = astrometry::extract_stars(image::to_float(raw));
    EXPECT_TRUE(stars) << stars.error().brief();
    return stars ? std::move(*stars) : std::vector<ImageStar>{};
  }

  static const astrometry::HintedSolver& solver() { return **solver_; }
  static std::shared_ptr<const astrometry::Catalog>* catalog_;
  static Renderer* renderer_;
  static std::shared_ptr<const astrometry::HintedSolver>* solver_;
};
std::shared_ptr<const astrometry::Catalog>* SolveOnRenderedTest::catalog_ = nullptr;
Renderer* SolveOnRenderedTest::renderer_ = nullptr;
std::shared_ptr<const astrometry::HintedSolver>* SolveOnRenderedTest::solver_ = nullptr;

// Rendered frames at random sky positions and the hard places (both celestial poles, the
// Galactic plane and poles, RA 0/360), random PA and parity, seeing 1-4", the hint up to 1 deg
// off (default search radius 1 deg). Every frame must solve (the 99.5 % on 200 frames
// allows one miss; tests/astrometry/hinted_solver_test.cpp runs 200 synthetic lists, and
// bench/astrometry_bench.cpp BM_SolveRendered 200 rendered frames), every solution within 0.5"
// of the truth, median centre error < 0.05", median PA error < 0.005 deg.
TEST_F(SolveOnRenderedTest, SurveyOfRenderedFrames) {
  std::vector<SkyPosition> places = {sky(0.0, 90.0),      sky(211.0, -90.0),   sky(0.0, 0.0),
                                     sky(359.9995, 12.0), sky(0.0004, -41.0),  galactic(0, 90),
                                     galactic(0, -90),    galactic(30.0, 0.0), galactic(300.0, 1.0),
                                     sky(123.0, 89.97),   sky(250.0, -89.93),  galactic(180, 0),
                                     sky(359.98, -70.0),  galactic(90, -2)};
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  while (static_cast<int>(places.size()) < kSurveyFrames)
    places.push_back(sky(360.0 * uni(rng), std::asin(2.0 * uni(rng) - 1.0) / kDeg));
  places.resize(static_cast<std::size_t>(kSurveyFrames));

  int solved = 0;
  std::vector<double> centre_err, pa_err;
  for (std::size_t i = 0; i < places.size(); ++i) {
    const Pointing p{places[i], Angle::from_deg(360.0 * uni(rng)), uni(rng) < 0.5 ? 1 : -1};
    const double seeing = 1.0 + 3.0 * uni(rng);
    const Shot shot = shoot(p, seeing, 500 + i);
    SolveOptions o;
    o.hint = offset(p.centre, 0.98 * uni(rng), 360.0 * uni(rng));
    const std::string what = fmt::format(
        "frame {} (RA {:.4f} Dec {:+.4f} PA {:.2f} parity {:+d}, "
        "seeing {:.2f}\", {} stars detected, {} on chip)",
        i, p.centre.ra.deg(), p.centre.dec.deg(), p.pa.deg(), p.parity, seeing, shot.stars.size(),
        shot.frame.truth.size());
    auto r = solver().solve(shot.stars, o);
    ASSERT_TRUE(r) << what << ": " << r.error().brief();
    if (!r->solved) {
      ADD_FAILURE() << what << " not solved: " << r->reason;
      continue;
    }
    ++solved;
    const double err = separation_arcsec(r->centre, p.centre);
    EXPECT_LT(err, 0.5) << what << " solved wrongly: " << r->brief();
    EXPECT_EQ(r->parity, p.parity) << what;
    centre_err.push_back(err);
    // PA is measured against the meridian through the centre, which turns fast near a pole (the
    // truth's own meridian differs from the solution's by dRA * sin(Dec)): compared where
    // |Dec| < 89.5 deg; at the poles the centre and parity checks above still apply.
    if (std::abs(p.centre.dec.deg()) < 89.5) {
      pa_err.push_back(angle_diff_deg(r->pa.deg(), p.pa.deg()));
      // A frame's PA is known to about (centroid noise / lever arm) / sqrt(matches): DAOFIND's
      // 0.1-0.3 px over ~450 px with 10 stars is 0.004-0.012 deg (a sparse Galactic-pole frame
      // cannot meet 0.005 deg alone), so each frame is held to 5x that, the median to 0.005.
      const double expected_deg =
          0.3 / 450.0 / std::sqrt(static_cast<double>(r->n_matched())) / kDeg;
      EXPECT_LT(pa_err.back(), std::max(0.005, 5.0 * expected_deg)) << what << ": " << r->brief();
    }
    // The reported centre is the solved WCS at FITS pixel ((W + 1) / 2, (H + 1) / 2).
    auto c = r->wcs.pixel_to_sky(800.5, 550.5);
    ASSERT_TRUE(c);
    EXPECT_LT(separation_arcsec(*c, r->centre), 1e-6) << what;
  }
  EXPECT_EQ(solved, kSurveyFrames);
  ASSERT_FALSE(centre_err.empty());
  ASSERT_FALSE(pa_err.empty());
  std::sort(centre_err.begin(), centre_err.end());
  std::sort(pa_err.begin(), pa_err.end());
  EXPECT_LT(centre_err.back(), 0.5) << "largest centre error, arcsec";
  EXPECT_LT(centre_err[centre_err.size() / 2], 0.05) << "median centre error, arcsec";
  EXPECT_LT(pa_err[pa_err.size() / 2], 0.005) << "median PA error, deg";
  RecordProperty("frames", kSurveyFrames);
  RecordProperty("median_centre_error_arcsec", std::to_string(centre_err[centre_err.size() / 2]));
  RecordProperty("max_centre_error_arcsec", std::to_string(centre_err.back()));
  RecordProperty("median_pa_error_deg", std::to_string(pa_err[pa_err.size() / 2]));
}

// Stars narrower than DAOFIND's 3 px kernel (1" seeing is ~1 px FWHM here) are kept and hot
// pixels still dropped. Found here: photutils' sharp_hi 1.0 removed 160 of the 214 stars of the
// survey's 1.06" frame (they sit at sharpness 0.8-1.2, hot pixels at 2.0-2.1 = 1/K(0,0)), so the
// solver saw only 86, mostly faint, and missed the field. Truth: the renderer's star list.
TEST_F(SolveOnRenderedTest, OneArcsecSeeingKeepsStarsDropsHotPixels) {
  const Pointing p{sky(161.368, -10.541), Angle::from_deg(278.22), -1};
  const Shot shot = shoot(p, 1.0, 559);
  int bright = 0, bright_found = 0, far = 0;
  for (const auto& t : shot.frame.truth) {
    // Well above the 5-sigma threshold (~2000 e- is SNR ~15 in a 1" PSF) and off the kernel's
    // border band, so each must be found (1 px: DAOFIND's centroid is within ~0.3 px).
    if (t.flux_e < 2000.0 || t.x_px < 6 || t.x_px > 1595 || t.y_px < 6 || t.y_px > 1095) continue;
    ++bright;
    for (const auto& s : shot.stars)
      if (std::hypot(s.x_px - t.x_px, s.y_px - t.y_px) < 1.0) {
        ++bright_found;
        break;
      }
  }
  for (const auto& s : shot.stars) {
    bool near = false;
    for (const auto& t : shot.frame.truth)
      near |= std::hypot(s.x_px - t.x_px, s.y_px - t.y_px) < 2.0;
    far += near ? 0 : 1;
  }
  ASSERT_GT(bright, 40) << shot.frame.brief();
  // All but blends (two stars within the 3 px kernel give one peak): 97 %.
  EXPECT_GE(bright_found, 0.97 * bright) << bright_found << " of " << bright;
  // Detections at no catalog star: the ~40 hot pixels the camera draws must not pass (a faint
  // star's noise peak or a blend's second peak may: at most 5 % of the list).
  EXPECT_LE(far, 0.05 * static_cast<double>(shot.stars.size()))
      << far << " of " << shot.stars.size() << " detections are at no star";
  SolveOptions o;
  o.hint = offset(p.centre, 0.87, 40.0);
  auto r = solver().solve(shot.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_LT(separation_arcsec(r->centre, p.centre), 0.5) << r->brief();
}

// The wider case: the hint 2.9 deg off, searched with a 3 deg radius.
TEST_F(SolveOnRenderedTest, HintThreeDegreesOff) {
  const Pointing p{sky(62.0, -37.0), Angle::from_deg(251.0), -1};
  const Shot shot = shoot(p, 2.5, 77);
  SolveOptions o;
  o.search_radius_deg = 3.0;
  o.hint = offset(p.centre, 2.9, 130.0);
  ASSERT_GT(separation_arcsec(*o.hint, p.centre), 2.89 * 3600.0);
  auto r = solver().solve(shot.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_TRUE(r->solved) << r->reason;
  EXPECT_LT(separation_arcsec(r->centre, p.centre), 0.5) << r->brief();
  EXPECT_EQ(r->parity, -1);
  EXPECT_LT(angle_diff_deg(r->pa.deg(), 251.0), 0.01) << r->brief();
  // With the default 1 deg radius the same frame is not found (and not "found" elsewhere).
  o.search_radius_deg = 1.0;
  r = solver().solve(shot.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved) << r->brief();
  EXPECT_FALSE(r->reason.empty());
}

// Sources within 1 px of a rendered star, and sources at no star (2.5 px) on a trail or a warm
// column.
struct Census {
  int at_star = 0, on_artefact = 0;
};
Census census(const RenderedFrame& f, const Renderer& renderer,
              const std::vector<image::Detection>& sources) {
  Census c;
  for (const image::Detection& d : sources) {
    double nearest = 1e9;
    for (const TruthStar& t : f.truth)
      nearest = std::min(nearest, std::hypot(t.x_px - d.x_px, t.y_px - d.y_px));
    c.at_star += nearest < 1.0;
    if (nearest < 2.5) continue;
    bool artefact = false;
    for (const SatelliteTrail& t : f.satellite_trails)
      artefact |= t.distance_px(d.x_px, d.y_px) < 4.0;
    for (const WarmColumn& w : renderer.warm_columns())
      artefact |= std::fabs(d.x_px - w.x_px) < 2.0;
    c.on_artefact += artefact;
  }
  return c;
}

// The guider's solve (image::find_sources, then the solver) on frames of the camera as built in
// the lco world, with more events than lco draws: 1.5 satellite trails per frame on average,
// cosmic rays at 25x the rate, four warm columns, the flat field and vignetting, and nebulosity
// on the Galactic-plane fields. Every frame solves, within 0.5" of the truth; of the tens of
// sources on trails and columns (image/linear_features.hpp) at most 3 per frame reach the solver,
// and the rule costs at most 1 % of the sources at stars.
TEST_F(SolveOnRenderedTest, TrailsCosmicRaysWarmColumnsAndNebulosityDoNotStopTheGuidersSolve) {
  CameraModel cam;
  cam.name = "lvm.sci.agcam.east";
  cam.warm_column_count = 4;
  cam.prnu_rms = 0.01;
  cam.vignetting_at_far_corner = 0.1;
  cam.optical_axis_px = std::array<double, 2>{-800.0, 550.0};
  auto made = Renderer::create(cam);
  ASSERT_TRUE(made) << made.error().brief();
  const Renderer renderer = std::move(*made);
  NebulaOptions nebula;
  nebula.clouds_per_deg2 = 60.0;
  const std::vector<SkyPosition> places = {galactic(300.0, 0.5), galactic(20.0, -1.0),
                                           galactic(250.0, 2.0), sky(80.0, -30.0),
                                           sky(150.0, -60.0),    galactic(330.0, 0.0)};
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (std::size_t i = 0; i < places.size(); ++i) {
    const Pointing p{places[i], Angle::from_deg(360.0 * uni(rng)), 1};
    RenderOptions ro;
    ro.seeing_fwhm_arcsec = 2.0;
    ro.cosmic_ray_rate_per_cm2_s = 1.0;
    ro.satellite_trails_per_hour = 3600.0 / ro.exposure_s * 1.5;
    ro.nebula = nebula_near(p.centre, 0.3, nebula, 3);
    Rng noise(700 + i);
    auto f = renderer.render(**catalog_, p, ro, std::nullopt, noise);
    ASSERT_TRUE(f) << f.error().brief();
    const image::ImageF frame = image::to_float(f->image);
    auto sources = image::find_sources(frame, image::FindStarsOptions{});
    ASSERT_TRUE(sources) << sources.error().brief();
    image::FindStarsOptions no_lines;
    no_lines.lines.min_members = 0;
    auto unfiltered = image::find_sources(frame, no_lines);
    ASSERT_TRUE(unfiltered) << unfiltered.error().brief();
    const Census kept = census(*f, renderer, sources->sources);
    const Census all = census(*f, renderer, unfiltered->sources);
    const std::string what = fmt::format(
        "frame {} ({} trails, {} cosmic rays, {} nebula clouds, {} stars): {} sources ({} on "
        "artefacts) of {} ({} on artefacts)",
        i, f->satellite_trails.size(), f->cosmic_ray_events, ro.nebula.size(), f->truth.size(),
        sources->sources.size(), kept.on_artefact, unfiltered->sources.size(), all.on_artefact);
    // Four warm columns put tens of sources on them; the rule leaves a few at most, and takes
    // few stars (those on a column's or trail's path).
    EXPECT_GE(all.on_artefact, 20) << what;
    EXPECT_LE(kept.on_artefact, 3) << what;
    EXPECT_GE(kept.at_star, all.at_star - std::max(3, all.at_star / 100)) << what;
    std::vector<ImageStar> stars;
    for (const image::Detection& d : sources->sources)
      stars.push_back({d.x_px, d.y_px, d.flux_adu});
    SolveOptions o;
    o.hint = offset(p.centre, 0.5 * uni(rng), 360.0 * uni(rng));
    auto r = solver().solve(stars, o);
    ASSERT_TRUE(r) << what << ": " << r.error().brief();
    ASSERT_TRUE(r->solved) << what << ": " << r->reason;
    EXPECT_LT(separation_arcsec(r->centre, p.centre), 0.5) << what << ": " << r->brief();
  }
}

// Bad input from real frames: clear kInvalidArgument errors naming the problem, returned at once.
TEST_F(SolveOnRenderedTest, BadInputIsAClearError) {
  const Pointing centre{sky(150.0, -30.0), Angle::from_deg(20.0), 1};
  // The pixel positions of a test catalog's stars come from the frame's own true WCS.
  auto wcs = astrometry::Wcs::from_pointing(centre.centre, 800.5, 550.5,
                                            renderer_->camera().plate_scale_arcsec_per_px(),
                                            centre.pa, centre.parity);
  ASSERT_TRUE(wcs);
  auto star_at = [&](std::uint64_t id, double x, double y, double mag) {
    auto s = wcs->pixel_to_sky(x, y);
    EXPECT_TRUE(s);
    return astrometry::CatalogStar{id, s->ra.wrap_0_360().deg(), s->dec.deg(), 0, 0, mag};
  };
  // Three bright stars (no hot pixels drawn): three detections, fewer than a solve needs.
  const ListCatalog three({star_at(1, 300.3, 200.7, 10.0), star_at(2, 1200.2, 400.4, 10.5),
                           star_at(3, 700.6, 900.1, 11.0)});
  const Shot few = shoot(centre, 2.0, 1, &three, false);
  ASSERT_EQ(few.stars.size(), 3u);
  SolveOptions o;
  o.hint = centre.centre;
  auto r = solver().solve(few.stars, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("at least 4"), std::string::npos) << r.error().message;

  // Twelve stars along one line across the chip: collinear detections.
  std::vector<astrometry::CatalogStar> on_line;
  for (int k = 0; k < 12; ++k)
    on_line.push_back(star_at(10 + k, 100.3 + 120.0 * k, 150.2 + 65.0 * k, 10.0 + 0.2 * k));
  const ListCatalog line(on_line);
  const Shot collinear = shoot(centre, 2.0, 2, &line, false);
  ASSERT_GE(collinear.stars.size(), 10u);
  r = solver().solve(collinear.stars, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("on a line"), std::string::npos) << r.error().message;

  // A real frame with a bad hint or scale.
  const Shot real = shoot(centre, 2.0, 3);
  ASSERT_GT(real.stars.size(), 20u);
  SolveOptions bad = o;
  bad.hint = SkyPosition{Angle::from_deg(150.0), Angle::from_deg(91.0)};
  r = solver().solve(real.stars, bad);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("Dec 91 deg is outside [-90, 90]"), std::string::npos)
      << r.error().message;
  bad.hint = SkyPosition{Angle::from_deg(150.0), Angle::from_deg(-90.5)};
  r = solver().solve(real.stars, bad);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("Dec -90.5"), std::string::npos) << r.error().message;
  bad = o;
  bad.scale_arcsec_per_px = 0.0;
  r = solver().solve(real.stars, bad);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("scale_arcsec_per_px 0 must be > 0"), std::string::npos)
      << r.error().message;
  // The same frame with good options solves (the errors above are the options', not the frame's).
  r = solver().solve(real.stars, o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_TRUE(r->solved) << r->reason;
}

// The time limit is honoured through the injected clock: a frame of stars that are not in the
// catalog (so every quad is tried) stops at the first reading past the limit. The fake clock
// advances 1 ms per reading; the solver reads it every 64 quads and once more for time_s.
TEST_F(SolveOnRenderedTest, TimeLimitThroughTheInjectedClock) {
  const Pointing p{sky(80.0, 10.0), Angle::from_deg(0.0), 1};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> x(30.0, 1570.0), y(30.0, 1070.0), mag(9.0, 13.0);
  auto wcs = astrometry::Wcs::from_pointing(
      p.centre, 800.5, 550.5, renderer_->camera().plate_scale_arcsec_per_px(), p.pa, p.parity);
  ASSERT_TRUE(wcs);
  std::vector<astrometry::CatalogStar> fake;
  for (std::uint64_t k = 0; k < 60; ++k) {
    auto s = wcs->pixel_to_sky(x(rng), y(rng));
    ASSERT_TRUE(s);
    fake.push_back({k + 1, s->ra.wrap_0_360().deg(), s->dec.deg(), 0, 0, mag(rng)});
  }
  const ListCatalog scrambled(fake);
  const Shot shot = shoot(p, 2.0, 4, &scrambled);
  ASSERT_GE(shot.stars.size(), 40u);
  SolveOptions o;
  o.hint = p.centre;
  o.time_limit_s = 0.0505;
  int readings = 0;
  auto r = solver().solve(shot.stars, o, [&] { return 0.001 * ++readings; });
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->solved) << r->brief();
  EXPECT_NE(r->reason.find("time limit 0.0505 s reached"), std::string::npos) << r->reason;
  // Stopped at the first reading past 0.0505 s (the 51st), then one reading for time_s.
  EXPECT_EQ(readings, 52);
  EXPECT_NEAR(r->time_s, 0.052, 1e-12);
}

}  // namespace
}  // namespace lvmagp::sim
