// lvmguider's products of one guide iteration (agp/guider_products.hpp): the guider frame's name
// and cards, and the PROC update of an agcam frame written as the agcam actor writes it, read
// back through image::read_fits_header and astrometry::Wcs::from_header.
#include "agp/guider_products.hpp"

#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "../support/temp_dir.hpp"
#include "astrometry/wcs.hpp"
#include "image/fits.hpp"

namespace lvmagp::agp {
namespace {

class GuiderProducts : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return dir_.file(name); }
  lvmagp::testing::TempDir dir_{"lvmagp_products"};
};

astrometry::Wcs camera_wcs() {
  auto w =
      astrometry::Wcs::from_pointing({core::Angle::from_deg(140.25), core::Angle::from_deg(-55.5)},
                                     800.5, 600.5, 1.009, core::Angle::from_deg(33.0), 1);
  EXPECT_TRUE(w) << w.error().brief();
  return *w;
}

CameraSolution camera(std::string name, std::uint64_t frame_number, std::string filename = {}) {
  CameraSolution c;
  c.camera = std::move(name);
  c.frame_number = frame_number;
  c.filename = std::move(filename);
  return c;
}

const GuiderProductContext kContext{"sci", "0.8.2+lvmagp", 1.009};

TEST(GuiderProductNames, GuiderFrameIsNamedByTheAgFrameNumber) {
  GuideIteration it;
  it.field.cameras.push_back(camera("east", 41));
  it.field.cameras.push_back(camera("west", 42));
  EXPECT_EQ(guide_frame_number(it), 42u);
  EXPECT_EQ(guider_frame_name("sci", 42), "lvm.sci.guider_00000042.fits");
  EXPECT_EQ(guide_frame_number(GuideIteration{}), 0u);
}

// An unknown value is no card (lvmguider writes None), never a NaN a FITS header cannot hold.
TEST(GuiderProductNames, UnknownValuesAreLeftOutOfTheHeader) {
  GuideIteration it;
  it.error_ra_arcsec = std::nan("");
  it.field.cameras.push_back(camera("east", 7));
  it.field.cameras.back().fwhm_px = std::nan("");
  const auto h = guider_data_header(it, kContext);
  EXPECT_FALSE(h.contains("OFFRAMEA"));
  EXPECT_FALSE(h.contains("RAMEAS"));  // unsolved
  EXPECT_FALSE(h.contains("FWHM"));
  EXPECT_FALSE(h.contains("FILEEAST"));  // the camera wrote no file
  EXPECT_EQ(h.get_int("FRAMENO").value(), 7);
  EXPECT_EQ(h.get_string("GUIDMODE").value(), "acquisition");
  EXPECT_FALSE(h.get_bool("CORRAPPL").value());
}

TEST_F(GuiderProducts, ProcUpdateOfASolvedFrameRoundTripsTheWcs) {
  const std::string file = path("lvm.sci.agcam.east_00000042.fits");
  image::Header raw;
  raw.set("CAMNAME", "east");
  raw.set("FRAMENO", 42);
  image::Header proc;  // as the agcam actor writes it, before the guider has seen the frame
  proc.set("TELESCOP", "sci");
  proc.set("CAMNAME", "east");
  proc.set("SOLVED", false);
  proc.set("WCSMODE", "none");
  ASSERT_TRUE(image::write_lvmcam_fits(file, image::ImageU16(1600, 1100, 1000), raw, proc));

  CameraSolution c = camera("east", 42, file);
  c.solved = true;
  c.fwhm_px = 2.5;
  c.wcs = camera_wcs();
  c.wcs_mode = "astrometrynet";
  ASSERT_TRUE(image::update_fits_header(file, "PROC", proc_update_cards(c, kContext)));

  auto read = image::read_fits_header(file, "PROC");
  ASSERT_TRUE(read) << read.error().brief();
  const auto& h = read->header;
  EXPECT_TRUE(h.get_bool("SOLVED").value());
  EXPECT_EQ(h.get_string("WCSMODE").value(), "astrometrynet");
  EXPECT_EQ(h.get_string("GUIDERV").value(), "0.8.2+lvmagp");
  EXPECT_NEAR(h.get_double("FWHM").value(), 2.5 * 1.009, 1e-12);
  EXPECT_NEAR(h.get_double("PA").value(), 33.0, 1e-9);
  EXPECT_EQ(h.get_string("CAMNAME").value(), "east");  // the agcam's cards stay
  int solved_cards = 0;
  for (const auto& card : h.cards()) solved_cards += card.key == "SOLVED";
  EXPECT_EQ(solved_cards, 1);  // replaced, not appended twice

  auto w = astrometry::Wcs::from_header(h);
  ASSERT_TRUE(w) << w.error().brief();
  const auto want = camera_wcs();
  for (auto [x, y] : {std::pair{1.0, 1.0}, std::pair{800.5, 600.5}, std::pair{1600.0, 1100.0}}) {
    auto a = w->pixel_to_sky(x, y);
    auto b = want.pixel_to_sky(x, y);
    ASSERT_TRUE(a && b);
    EXPECT_NEAR(a->ra.deg(), b->ra.deg(), 1e-12) << x << "," << y;
    EXPECT_NEAR(a->dec.deg(), b->dec.deg(), 1e-12) << x << "," << y;
  }
  // The pixels are untouched.
  auto img = image::read_fits_image(file, "RAW");
  ASSERT_TRUE(img) << img.error().brief();
  EXPECT_EQ(img->pixels.at(10, 10), 1000.0f);
}

TEST_F(GuiderProducts, ProcUpdateOfAnUnsolvedFrameSaysSoWithoutAWcs) {
  const std::string file = path("lvm.sci.agcam.west_00000043.fits");
  ASSERT_TRUE(
      image::write_lvmcam_fits(file, image::ImageU16(16, 16), image::Header{}, image::Header{}));
  CameraSolution c = camera("west", 43, file);
  c.reason = "3 stars (need 4)";
  ASSERT_TRUE(image::update_fits_header(file, "PROC", proc_update_cards(c, kContext)));
  auto read = image::read_fits_header(file, "PROC");
  ASSERT_TRUE(read);
  EXPECT_FALSE(read->header.get_bool("SOLVED").value());
  EXPECT_EQ(read->header.get_string("WCSMODE").value(), "none");
  EXPECT_FALSE(read->header.contains("CRVAL1"));
  EXPECT_FALSE(astrometry::Wcs::from_header(read->header));
}

// A frame the guider cannot update is an error naming it (the actor turns it into a warning).
TEST_F(GuiderProducts, ProcUpdateOfAMissingFrameNamesIt) {
  CameraSolution c = camera("east", 44, path("gone.fits"));
  auto st = image::update_fits_header(c.filename, "PROC", proc_update_cards(c, kContext));
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("gone.fits"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::agp
