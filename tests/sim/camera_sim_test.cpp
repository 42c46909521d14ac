#include "sim/camera_sim.hpp"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "astrometry/wcs.hpp"
#include "sim/truth.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using core::Angle;
using simtest::night_start;
using simtest::secs;

// A few bright stars around (150, -30) deg: the truth the frames are checked against.
class GridCatalog final : public astrometry::Catalog {
 public:
  core::Result<std::vector<astrometry::CatalogStar>> cone(
      const astrometry::ConeQuery&) const override {
    std::vector<astrometry::CatalogStar> stars;
    std::uint64_t id = 1;
    for (int i = -3; i <= 3; ++i)
      for (int j = -2; j <= 2; ++j)
        stars.push_back({id++, 150.0 + 0.06 * i / std::cos(30.0 * std::numbers::pi / 180),
                         -30.0 + 0.05 * j, 0, 0, 10.0});
    return stars;
  }
  std::string name() const override { return "grid"; }
};

Pointing at(double ra, double dec, double pa) {
  return {{Angle::from_deg(ra), Angle::from_deg(dec)}, Angle::from_deg(pa), 1};
}

struct Fixture {
  core::VirtualClock clock{night_start()};
  int scene_calls = 0;
  Pointing truth = at(150.0, -30.0, 20.0);
  Pointing reported = at(150.0, -30.0, 20.0);
  std::unique_ptr<CameraSim> camera;
  explicit Fixture(bool noiseless = true) {
    CameraSimOptions o;
    o.noiseless = noiseless;
    auto cam = CameraSim::create(
        o, clock, std::make_shared<GridCatalog>(),
        [this](core::TimePoint) -> core::Result<CameraScene> {
          ++scene_calls;
          CameraScene s;
          s.true_pointing = truth;
          s.reported_pointing = reported;
          s.telescope_cards.set("RA", reported.centre.ra.deg());
          s.telescope_cards.set("FOCUSDT", 40.0);
          return s;
        },
        1);
    EXPECT_TRUE(cam);
    camera = std::move(*cam);
  }
};

TEST(CameraSim, ExposureTimePassesOnTheClock) {
  Fixture f;
  int done = 0;
  ASSERT_TRUE(f.camera->expose(5.0, ImageType::kObject, [&] { ++done; }));
  EXPECT_EQ(f.camera->status().state, CameraState::kIntegrating);
  f.clock.advance_by(secs(2.0));
  EXPECT_NEAR(f.camera->status().remaining_time_s, 3.0, 1e-9);
  auto early = f.camera->read_frame();
  ASSERT_FALSE(early);
  EXPECT_EQ(early.error().code, core::ErrorCode::kBusy);
  f.clock.advance_by(secs(3.0));
  EXPECT_EQ(f.camera->status().state, CameraState::kReading);
  EXPECT_EQ(done, 0);
  f.clock.advance_by(secs(0.5));  // read-out
  EXPECT_EQ(done, 1);
  EXPECT_EQ(f.camera->status().state, CameraState::kDone);
  auto frame = f.camera->read_frame();
  ASSERT_TRUE(frame) << frame.error().brief();
  EXPECT_EQ(frame->frame_number, 1u);
  EXPECT_DOUBLE_EQ(frame->exposure_s, 5.0);
  EXPECT_EQ(f.camera->status().state, CameraState::kIdle);
  EXPECT_EQ(f.scene_calls, 11);  // start, every 0.5 s, end
  EXPECT_DOUBLE_EQ(*frame->header.get_double("FOCUSDT"), 40.0);
  auto again = f.camera->read_frame();
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, core::ErrorCode::kNotFound);
}

// The frame shows the pointing integrated over the exposure: after a 2" step north 1 s into a 5 s
// exposure, 9 of the 11 samples (every 0.5 s from 1.0 s, and the end) see the new pointing, so the
// rendered field moves by 2" x 9/11 = 1.636" (the two samples of start and end said 1").
TEST(CameraSim, FrameIntegratesThePointingOverTheExposure) {
  Fixture f;
  ASSERT_TRUE(f.camera->expose(5.0));
  f.clock.advance_by(secs(0.999));
  f.truth = at(150.0, -30.0 + 2.0 / 3600.0, 20.0);
  f.clock.advance_by(secs(5.0));
  auto frame = f.camera->read_frame();
  ASSERT_TRUE(frame) << frame.error().brief();
  const auto* t = TruthAccess::camera_frame(*f.camera, frame->frame_number);
  ASSERT_NE(t, nullptr);
  EXPECT_NEAR((t->scene.true_pointing.centre.dec.deg() + 30.0) * 3600.0, 2.0 * 9.0 / 11.0, 1e-6);
  EXPECT_NEAR(t->scene.true_pointing.centre.ra.deg(), 150.0, 1e-9);
  EXPECT_NEAR(t->scene.true_pointing.pa.deg(), 20.0, 1e-9);
}

// Issue 6: expose while exposing fails with kBusy and changes nothing.
TEST(CameraSim, ExposeWhileExposingIsRefused) {
  Fixture f;
  ASSERT_TRUE(f.camera->expose(5.0));
  f.clock.advance_by(secs(1.0));
  const CameraStatus before = f.camera->status();
  auto second = f.camera->expose(1.0);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, core::ErrorCode::kBusy);
  EXPECT_NE(second.error().message.find("already exposing"), std::string::npos);
  const CameraStatus after = f.camera->status();
  EXPECT_EQ(after.state, before.state);
  EXPECT_EQ(after.exposure_time_s, 5.0);
  EXPECT_EQ(after.remaining_time_s, before.remaining_time_s);
  f.clock.advance_by(secs(4.6));
  auto frame = f.camera->read_frame();
  ASSERT_TRUE(frame);
  EXPECT_DOUBLE_EQ(frame->exposure_s, 5.0);
  auto bad = f.camera->expose(-1.0);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, core::ErrorCode::kInvalidArgument);
}

// The header's WCS is the reported pointing's; the stars are where the true pointing puts them.
TEST(CameraSim, HeaderWcsIsReportedTruthIsTrue) {
  Fixture f;
  f.truth = at(150.0, -30.0 + 3.0 / 60.0, 20.0);  // the true pointing is 3' north
  ASSERT_TRUE(f.camera->expose(1.0));
  f.clock.advance_by(secs(2.0));
  auto frame = f.camera->read_frame();
  ASSERT_TRUE(frame);
  auto header_wcs = astrometry::Wcs::from_header(frame->header);
  ASSERT_TRUE(header_wcs);
  EXPECT_NEAR(header_wcs->tan_parameters().crval_dec_deg, -30.0, 1e-9);
  const auto* truth = TruthAccess::camera_frame(*f.camera, frame->frame_number);
  ASSERT_NE(truth, nullptr);
  ASSERT_GT(truth->stars.size(), 5u);
  auto true_wcs = astrometry::Wcs::from_header(truth->true_header);
  ASSERT_TRUE(true_wcs);
  for (const TruthStar& s : truth->stars) {
    const core::SkyPosition sky{Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg)};
    auto xy_true = true_wcs->sky_to_pixel(sky);
    auto xy_header = header_wcs->sky_to_pixel(sky);
    ASSERT_TRUE(xy_true && xy_header);
    EXPECT_NEAR((*xy_true)[0], s.x_px, 1e-6);
    EXPECT_NEAR((*xy_true)[1], s.y_px, 1e-6);
    // The reported WCS misses the stars by the 3' pointing error (180" / 1.009"/px).
    const double miss = std::hypot((*xy_header)[0] - s.x_px, (*xy_header)[1] - s.y_px);
    EXPECT_NEAR(miss, 180.0 / 1.00899, 0.5);
  }
}

TEST(CameraSim, FaultsMakeItFailAndRecover) {
  Fixture f;
  ASSERT_TRUE(f.camera->expose(2.0));
  f.camera->inject_fault("GigE link down");
  f.clock.advance_by(secs(3.0));
  auto failed = f.camera->read_frame();
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error().code, core::ErrorCode::kUnavailable);
  auto refused = f.camera->expose(1.0);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("GigE link down"), std::string::npos);
  f.camera->clear_fault();
  ASSERT_TRUE(f.camera->expose(1.0));
  f.clock.advance_by(secs(2.0));
  EXPECT_TRUE(f.camera->read_frame());
}

TEST(CameraSim, BiasHasNoExposureTimeAndNoStars) {
  Fixture f;
  ASSERT_TRUE(f.camera->expose(5.0, ImageType::kBias));
  EXPECT_EQ(f.camera->status().exposure_time_s, 0.0);
  f.clock.advance_by(secs(0.6));
  auto frame = f.camera->read_frame();
  ASSERT_TRUE(frame);
  EXPECT_TRUE(TruthAccess::camera_frame(*f.camera, frame->frame_number)->stars.empty());
}

TEST(CameraSim, NoisyFramesAreDeterministicForASeed) {
  auto take = [] {
    Fixture f(false);
    EXPECT_TRUE(f.camera->expose(1.0));
    f.clock.advance_by(secs(2.0));
    return std::move(f.camera->read_frame()->image);
  };
  const auto a = take(), b = take();
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(std::equal(a.pixels().begin(), a.pixels().end(), b.pixels().begin()));
}

}  // namespace
}  // namespace lvmagp::sim
