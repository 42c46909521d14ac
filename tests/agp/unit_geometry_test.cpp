// The telescope's geometry as the unit takes it from the config: camera placements from
// `camera_placements` (else LVM's), the solver's scale from `plate_scale_arcsec_per_px`; and the
// plate solver's hint for a frame without a WCS (INDI's and the Aravis cameras' frames): the
// pointing its RA/DEC cards give (lvmcam and INDI write the telescope's), the search widened by
// the chip centre's distance from the IFU pixel; a frame with neither is refused naming why. The
// frames are the simulator's (sci east, ~29' from the IFU), their WCS cards removed.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "astrometry/wcs.hpp"
#include "optics/focal_plane.hpp"
#include "sim_unit_fixture.hpp"

namespace lvmagp::agp {
namespace {

using sim_devices::testutil::icrs_at;
using sim_devices::testutil::run;
using sim_devices::testutil::secs;

// The header without its WCS and without the telescope's RA/DEC the simulator writes (as
// lvmcam's scraper does).
void strip_wcs(image::Header& h) {
  for (const char* key :
       {"WCSAXES", "CTYPE1",  "CTYPE2",  "CRVAL1",  "CRVAL2", "CRPIX1",  "CRPIX2",
        "CD1_1",   "CD1_2",   "CD2_1",   "CD2_2",   "CDELT1", "CDELT2",  "PC1_1",
        "PC1_2",   "PC2_1",   "PC2_2",   "CUNIT1",  "CUNIT2", "LONPOLE", "LATPOLE",
        "RADESYS", "EQUINOX", "A_ORDER", "B_ORDER", "RA",     "DEC"})
    h.erase(key);
}

TEST(UnitGeometry, AFrameWithoutAWcsSolvesAroundItsRaDecCards) {
  testutil::SimUnit su;
  const core::SkyPosition field = icrs_at(200.0, 60.0, su.clock.now() + secs(30));
  su.point(field);
  auto shot = run(su.ex, su.clock, su.unit->devices().cameras[0]->expose({5.0}), 60.0);
  ASSERT_TRUE(shot.value && *shot.value);
  devices::Frame frame = **shot.value;
  ASSERT_EQ(frame.camera, "east");
  const CameraMatches with_wcs = su.unit->solve_camera(frame);
  ASSERT_TRUE(with_wcs.solution.solved) << with_wcs.solution.reason;

  strip_wcs(frame.header);
  ASSERT_FALSE(astrometry::Wcs::from_header(frame.header));
  const CameraMatches bare = su.unit->solve_camera(frame);
  EXPECT_FALSE(bare.solution.solved);
  EXPECT_NE(bare.solution.reason.find("no RA/DEC"), std::string::npos) << bare.solution.reason;

  // The telescope's pointing as lvmcam's scraper writes it (the mount's, degrees): the east
  // chip's centre lies ~29' from it, beyond the 0.4 deg search radius on its own.
  auto st = run(su.ex, su.clock, su.unit->devices().mount->status());
  ASSERT_TRUE(st.value && *st.value);
  const core::SkyPosition pointing = (*st.value)->j2000;
  frame.header.set("RA", pointing.ra.wrap_0_360().deg());
  frame.header.set("DEC", pointing.dec.deg());
  const CameraMatches hinted = su.unit->solve_camera(frame);
  ASSERT_TRUE(hinted.solution.solved) << hinted.solution.reason;
  ASSERT_TRUE(hinted.wcs && with_wcs.wcs);
  auto a = with_wcs.wcs->pixel_to_sky(800.5, 550.5);
  auto b = hinted.wcs->pixel_to_sky(800.5, 550.5);
  ASSERT_TRUE(a && b);
  EXPECT_LT(core::separation(a->ra, a->dec, b->ra, b->dec).arcsec(), 0.05);

  // lvmcam's "unknown" (-999) is no pointing.
  frame.header.set("RA", -999.0);
  EXPECT_FALSE(su.unit->solve_camera(frame).solution.solved);
}

// The simulator's camera with its frames' WCS and RA/DEC removed: a GigE or INDI camera whose
// frames name no pointing.
class BareCamera final : public devices::Camera {
 public:
  explicit BareCamera(std::shared_ptr<devices::Camera> inner) : inner_(std::move(inner)) {}
  const std::string& name() const override { return inner_->name(); }
  devices::Async<devices::CameraState> status() override { return inner_->status(); }
  devices::Async<devices::Frame> expose(devices::ExposeRequest request) override {
    auto op = inner_->expose(request);
    auto frame = co_await std::move(op);
    if (frame) strip_wcs(frame->header);
    co_return frame;
  }

 private:
  std::shared_ptr<devices::Camera> inner_;
};

// expose_all gives a frame that names no pointing the mount's reported place, so it solves.
TEST(UnitGeometry, FramesThatNameNoPointingGetTheMountsAndSolve) {
  testutil::SimUnit su;
  auto devices = sim_devices::make_sim_devices(*su.obs, su.ex, "sci");
  ASSERT_TRUE(devices);
  for (auto& c : devices->cameras) c = std::make_shared<BareCamera>(c);
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, su.catalog);
  ASSERT_TRUE(solver);
  auto unit =
      TelescopeUnit::create(std::move(*devices), su.obs->config(), su.ex, *solver, su.catalog);
  ASSERT_TRUE(unit) << unit.error().brief();
  su.unit = std::move(*unit);
  su.point(icrs_at(200.0, 60.0, su.clock.now() + secs(30)));
  auto shot = run(su.ex, su.clock, su.unit->expose_all({5.0}), 60.0);
  ASSERT_TRUE(shot.value);
  ASSERT_EQ(shot.value->size(), 2u);
  auto st = run(su.ex, su.clock, su.unit->devices().mount->status());
  ASSERT_TRUE(st.value && *st.value);
  for (const auto& frame : *shot.value) {
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_FALSE(frame->header.contains("CRVAL1"));
    EXPECT_NEAR(frame->header.get_double_or("DEC", 99.0), (*st.value)->j2000.dec.deg(), 1e-3);
    const CameraMatches m = su.unit->solve_camera(*frame);
    EXPECT_TRUE(m.solution.solved) << frame->camera << ": " << m.solution.reason;
  }
}

TEST(UnitGeometry, CameraPlacementsComeFromTheConfigElseLvms) {
  testutil::SimUnit su;
  core::ObservatoryConfig config = su.obs->config();
  config.telescopes.at("sci").camera_placements["west"] = {12.5, 100.0, 200.0, 1280, 1024};
  auto devices = sim_devices::make_sim_devices(*su.obs, su.ex, "sci");
  ASSERT_TRUE(devices);
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, su.catalog);
  ASSERT_TRUE(solver);
  auto unit = TelescopeUnit::create(std::move(*devices), config, su.ex, *solver, su.catalog);
  ASSERT_TRUE(unit) << unit.error().brief();
  const auto& p = (*unit)->placements();
  ASSERT_EQ(p.size(), 2u);
  auto lvm_east = optics::lvm_camera_placement("sci", "east");
  ASSERT_TRUE(lvm_east);
  EXPECT_EQ(p[0].camera, "east");
  EXPECT_DOUBLE_EQ(p[0].rotation_deg, lvm_east->rotation_deg);
  EXPECT_DOUBLE_EQ(p[0].shift_x_px, lvm_east->shift_x_px);
  EXPECT_EQ(p[1].camera, "west");
  EXPECT_DOUBLE_EQ(p[1].rotation_deg, 12.5);
  EXPECT_DOUBLE_EQ(p[1].shift_x_px, 100.0);
  EXPECT_DOUBLE_EQ(p[1].shift_z_px, 200.0);
  EXPECT_EQ(p[1].width_px, 1280);
  EXPECT_EQ(p[1].height_px, 1024);
}

}  // namespace
}  // namespace lvmagp::agp
