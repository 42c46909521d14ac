// IFU registration against the fibres' own light, in a world whose cameras and IFU are not where
// the guider believes (sim/world.hpp): the truth is where the star really lands on the fibre.
#include "agp/ifu_calibration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "optics/ifu.hpp"
#include "sim/truth.hpp"
#include "sim_unit_fixture.hpp"

namespace lvmagp::agp {
namespace {

using sim::simtest::icrs_at;
using sim::simtest::secs;
using sim_devices::testutil::run;

// Hand-made raster: counts from the Gaussian-disc model at a known centre, with noise, through
// passing cloud (each exposure's transparency 0.3-1).
TEST(IfuFit, RecoversAKnownCentreFromNoisyCountsThroughCloud) {
  const optics::IfuLayout layout = optics::lvm_ifu_layout(2);
  const std::array<double, 2> truth{2503.4, 998.1};
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> cloud(0.3, 1.0);
  std::vector<IfuSample> samples;
  for (double r : {0.0, 9.0, 14.0, 18.0, 22.0})
    for (int k = 0; k < (r == 0.0 ? 1 : 8); ++k) {
      IfuSample s;
      const double transparency = cloud(rng);
      s.star_px = {2501.0 + r * std::cos(k * M_PI / 4), 1001.0 + r * std::sin(k * M_PI / 4)};
      for (const auto& f : layout.fibres) {
        const double rho =
            std::hypot(s.star_px[0] - truth[0] - f.dx_px, s.star_px[1] - truth[1] - f.dz_px);
        const double c =
            transparency * 1e6 * optics::gaussian_disc_fraction(rho, layout.core_radius_px, 1.2);
        const double sigma = std::sqrt(c + 400.0);
        s.fibres.push_back({f.name, c + sigma * noise(rng), sigma});
      }
      samples.push_back(s);
    }
  auto fit = fit_ifu_centre(samples, layout, {2501.0, 1001.0});
  ASSERT_TRUE(fit) << fit.error().brief();
  EXPECT_NEAR(fit->pixel[0], truth[0], 0.05);
  EXPECT_NEAR(fit->pixel[1], truth[1], 0.05);
  EXPECT_NEAR(fit->sigma_px, 1.2, 0.05);
  EXPECT_LT(fit->reduced_chi2, 1.5);
}

// The star as a seeing-limited image is not the fit's Gaussian: a Moffat-like core with wings
// (two Gaussians, a fifth of the light 3x wider). A raster centred on the true centre averages
// the mismatch out; one centred 16 px away (the believed pixel of a unit whose IFU is 16" off)
// samples one side of the fibres and pulls the fit.
std::vector<IfuSample> winged_raster(std::array<double, 2> centre, std::array<double, 2> truth,
                                     std::uint64_t seed) {
  const optics::IfuLayout layout = optics::lvm_ifu_layout(2);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<IfuSample> samples;
  for (double r : {0.0, 9.0, 14.0, 18.0, 22.0})
    for (int k = 0; k < (r == 0.0 ? 1 : 8); ++k) {
      IfuSample s;
      s.star_px = {centre[0] + r * std::cos(k * M_PI / 4), centre[1] + r * std::sin(k * M_PI / 4)};
      for (const auto& f : layout.fibres) {
        const double rho =
            std::hypot(s.star_px[0] - truth[0] - f.dx_px, s.star_px[1] - truth[1] - f.dz_px);
        const double c =
            1e6 * (0.8 * optics::gaussian_disc_fraction(rho, layout.core_radius_px, 1.0) +
                   0.2 * optics::gaussian_disc_fraction(rho, layout.core_radius_px, 3.0));
        const double sigma = std::sqrt(c + 400.0);
        s.fibres.push_back({f.name, c + sigma * noise(rng), sigma});
      }
      samples.push_back(s);
    }
  return samples;
}

TEST(IfuFit, AWingedStarRasteredOffCentreStillGivesTheCentre) {
  const optics::IfuLayout layout = optics::lvm_ifu_layout(2);
  const std::array<double, 2> truth{2486.0, 1006.0};
  // Off by 15.8 px: the fit's Gaussian misreads the wings on the side the raster covers.
  auto off = fit_ifu_centre(winged_raster({2501.0, 1001.0}, truth, 3), layout, {2501.0, 1001.0});
  ASSERT_TRUE(off) << off.error().brief();
  EXPECT_LT(std::hypot(off->pixel[0] - truth[0], off->pixel[1] - truth[1]), 0.4);
  EXPECT_GT(off->reduced_chi2, 10.0);  // the model does not describe the star, and says so
  auto centred = fit_ifu_centre(winged_raster(truth, truth, 3), layout, truth);
  ASSERT_TRUE(centred) << centred.error().brief();
  EXPECT_LT(std::hypot(centred->pixel[0] - truth[0], centred->pixel[1] - truth[1]), 0.05);
}

TEST(IfuFit, TooFewSamplesIsAClearError) {
  std::vector<IfuSample> samples(3);
  auto fit = fit_ifu_centre(samples, optics::lvm_ifu_layout(2), {2501.0, 1001.0});
  ASSERT_FALSE(fit);
  EXPECT_NE(fit.error().message.find("at least 8"), std::string::npos);
}

// The Gaussian-disc fraction against its limits: all of a star well inside, none well outside,
// half on the edge of a large core (a straight edge for a small star), Gaussian's own encircled
// energy 1 - exp(-r^2 / 2 s^2) when centred.
TEST(IfuFit, DiscFractionMatchesHandDerivedLimits) {
  EXPECT_NEAR(optics::gaussian_disc_fraction(0.0, 17.5, 1.0), 1.0, 1e-9);
  EXPECT_NEAR(optics::gaussian_disc_fraction(40.0, 17.5, 1.0), 0.0, 1e-12);
  EXPECT_NEAR(optics::gaussian_disc_fraction(17.5, 17.5, 0.5), 0.5, 0.01);
  EXPECT_NEAR(optics::gaussian_disc_fraction(0.0, 2.0, 1.5), 1.0 - std::exp(-4.0 / 4.5), 1e-6);
}

sim::SimulatedObservatoryOptions hidden_focal_plane() {
  auto o = sim::world_preset("lco");
  EXPECT_TRUE(o);
  // Only the IFU, scale and distortion hide anything here: the mechanism under test is the
  // registration. (The cameras' own placement errors need the guider to learn their relative
  // placements first: a single camera's solution extrapolates its error 1700-3500 px to the IFU.)
  sim::SimulatedObservatoryOptions w;
  w.focal_plane = o->focal_plane;
  w.focal_plane.ifu_offset_max_arcsec = 8.0;
  w.focal_plane.distortion_corner_px = 0.0;
  w.focal_plane.plate_scale_error_max = 0.0;
  w.focal_plane.flexure_arcsec_per_sin_alt = 0.0;
  w.focal_plane.flexure_arcsec_per_degc = 0.0;
  w.seed = 3;
  return w;
}

TEST(IfuCalibration, AfterTheFibreScanSolvedPointingsAreTrueOnTheIfu) {
  testutil::SimUnit f(hidden_focal_plane());
  const sim::BuiltFocalPlane& built = f.sim->built;
  ASSERT_GT(
      std::hypot(built.ifu_x_px, built.ifu_z_px) +
          std::hypot(built.cameras.at("east").shift_x_px, built.cameras.at("east").shift_z_px),
      0.5);
  // The brightest star near a field at 65 deg altitude.
  const core::SkyPosition field = icrs_at(200, 60, f.clock.now() + secs(30));
  auto stars = f.catalog->cone({field.ra.deg(), field.dec.deg(), 0.5, 12.5});
  ASSERT_TRUE(stars) << stars.error().brief();
  ASSERT_FALSE(stars->empty());
  const auto best = *std::min_element(stars->begin(), stars->end(),
                                      [](const auto& a, const auto& b) { return a.mag < b.mag; });
  // Where the star is tonight: the fibres see it there, whatever the catalog's epoch.
  const core::SkyPosition star = astrometry::apply_proper_motion(
      best, core::julian_epoch(f.clock.now()) - astrometry::kCatalogEpochYr);

  IfuCalibrationRequest r;
  r.star = star;
  auto cal = run(f.ex, f.clock, calibrate_ifu(*f.unit, r), 3600.0);
  ASSERT_TRUE(cal.value && *cal.value) << (cal.value ? cal.value->error().brief() : "");
  const IfuCalibration& c = **cal.value;
  EXPECT_GE(c.samples.size(), 30u);
  EXPECT_LT(c.fit.pixel_sigma[0], 0.2);
  EXPECT_GT(c.fit.pixel_sigma[0], 0.0);  // computed (NaN would fail both)
  EXPECT_GT(c.fit.pixel_sigma[1], 0.0);
  EXPECT_LT(c.fit.pixel_sigma[1], 0.2);
  // Then a field is acquired on the measured pixel. The truth: where the sky each frame solved
  // for on that pixel really fell, against the IFU's true centre, over the frame's exposure
  // (0.34" median here; ~20" on the believed pixel).
  const core::SkyPosition target = icrs_at(205, 62, f.clock.now() + secs(30));
  sim::TruthRecorder truth(f.clock, *f.obs, f.name);
  truth.set_target(target);
  AcquireRequest a;
  a.target = target;
  a.reference_pixel = c.fit.pixel;
  a.max_iterations = 8;
  a.tolerance_arcsec = 0.05;  // below the noise: every correction gives a sample of the bias
  auto acq = run(f.ex, f.clock, f.unit->acquire(a), 900.0);
  ASSERT_TRUE(acq.value && *acq.value) << (acq.value ? acq.value->error().brief() : "");
  std::vector<double> bias;
  for (const auto& st : (*acq.value)->steps) {
    if (st.iteration < 1 || !st.field.solved) continue;
    const auto e = truth.mean_error(st.time, a.exptime_s);  // true - target
    bias.push_back(std::hypot(e[0] + st.error_ra_arcsec, e[1] + st.error_dec_arcsec));
  }
  ASSERT_GE(bias.size(), 2u);
  std::sort(bias.begin(), bias.end());
  const double median = bias[bias.size() / 2];
  RecordProperty("median_true_minus_measured_arcsec", std::to_string(median));
  EXPECT_LT(median, 0.5) << "hidden IFU offset (" << built.ifu_x_px << ", " << built.ifu_z_px
                         << ") px, registration shift (" << c.shift_px[0] << ", " << c.shift_px[1]
                         << ") px; largest " << bias.back() << "\"";
}

}  // namespace
}  // namespace lvmagp::agp
