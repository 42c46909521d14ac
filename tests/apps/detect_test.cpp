// lvmagp detect and lvmagp darkmap, driven in-process through lvmagp::app::run on frames of the
// sky renderer written to a temporary directory; the JSON is checked against the truth table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fitsio.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "../sim/rendered_field.hpp"
#include "astrometry/catalog_table.hpp"
#include "cli_test_util.hpp"
#include "image/fits.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::app {
namespace {

using namespace sim::rendered;

class DetectCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("lvmagp_detect_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    auto r = sim::Renderer::create(cam_);
    ASSERT_TRUE(r);
    renderer_ = std::make_unique<sim::Renderer>(std::move(*r));
    opt_.seeing_fwhm_arcsec = 2.5;
    opt_.mag_limit = 30.0;  // the placed stars go fainter than the survey's G 17
    auto psf = renderer_->psf_for(opt_);
    ASSERT_TRUE(psf);
    psf_ = std::make_unique<sim::PixelPsf>(std::move(*psf));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  sim::RenderedFrame render(const std::vector<astrometry::CatalogStar>& stars,
                            const sim::RenderOptions& o, std::uint64_t seed) const {
    const ListCatalog catalog(stars);
    sim::Rng rng(seed);
    auto f = renderer_->render(catalog, pointing(), o, std::nullopt, rng);
    EXPECT_TRUE(f) << (f ? "" : f.error().brief());
    return f ? std::move(*f) : sim::RenderedFrame{};
  }
  double background_e() const { return render({}, opt_, 1).background_e; }

  // An uncrowded 10 x 6 grid of stars of PSF-fit SNR 15-1500 (peaks below 60000 ADU).
  std::vector<astrometry::CatalogStar> grid() const {
    const auto wcs = field_wcs(cam_);
    const double bkg = background_e();
    std::vector<astrometry::CatalogStar> stars;
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 10; ++i) {
        const int k = j * 10 + i;
        const double snr = 15.0 * std::pow(100.0, double((k * 23) % 60) / 59);
        const double flux = flux_for_snr(*psf_, snr, bkg, cam_.read_noise_e);
        stars.push_back(star_at(wcs, k + 1, 100.0 + 155.0 * i + 0.31 * (k % 3),
                                100.0 + 170.0 * j + 0.57 * (k % 4),
                                mag_for_flux(cam_, flux, opt_.exposure_s)));
      }
    return stars;
  }

  std::filesystem::path dir_;
  sim::CameraModel cam_;
  std::unique_ptr<sim::Renderer> renderer_;
  std::unique_ptr<sim::PixelPsf> psf_;
  sim::RenderOptions opt_;
};

double fwhm_px_of(const sim::PixelPsf& psf) {
  return psf.options().fwhm_px;
}

TEST_F(DetectCommand, JsonMatchesTheTruthForBothDetectors) {
  const auto frame = render(grid(), opt_, 5);
  ASSERT_EQ(frame.truth.size(), 60u);
  const std::string file = path("frame.fits");
  ASSERT_TRUE(image::write_fits(file, frame.image, frame.header));
  const double fwhm = fwhm_px_of(*psf_);
  const double bkg_e = background_e();
  for (const char* detector : {"daofind", "sep"}) {
    const CliRun r =
        run_cli({"detect", file, "--detector", detector, "--fwhm", std::to_string(fwhm), "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    std::vector<std::string> keys;
    for (const auto& [k, v] : j.items()) keys.push_back(k);
    EXPECT_EQ(keys, (std::vector<std::string>{"fwhm_frame", "n_detected", "n_on_lines", "stars",
                                              "time_ms"}));
    // A field of stars alone: nothing on a trail or a defective column.
    EXPECT_EQ(j["n_on_lines"], 0);
    const auto& stars = j["stars"];
    ASSERT_EQ(stars.size(), j["n_detected"].get<std::size_t>());
    std::vector<std::string> star_keys;
    for (const auto& [k, v] : stars.at(0).items()) star_keys.push_back(k);
    EXPECT_EQ(star_keys,
              (std::vector<std::string>{"flux", "fwhm", "fwhm_x", "fwhm_y", "hfd", "on_line",
                                        "peak", "selected", "snr", "x", "y"}));
    for (const auto& s : stars) EXPECT_FALSE(s["on_line"].get<bool>());
    // Every truth star is reported, at its FITS position: a 0-based slip would be 1 px off.
    // Tolerance 0.15 px: 3x the Cramer-Rao centroid error of the faintest (SNR 15) stars.
    int matched = 0, selected = 0;
    for (const auto& t : frame.truth) {
      const int k = nearest(
          stars, [](const auto& s) { return s["x"].template get<double>(); },
          [](const auto& s) { return s["y"].template get<double>(); }, t.x_px, t.y_px, 0.15);
      if (k < 0) {
        ADD_FAILURE() << detector << ": truth star " << t.id << " at " << t.x_px << ", " << t.y_px
                      << " not reported";
        continue;
      }
      ++matched;
      const auto& s = stars[k];
      EXPECT_GT(s["flux"].get<double>(), 0.0);
      EXPECT_GT(s["peak"].get<double>(), cam_.bias_adu);
      ASSERT_FALSE(s["fwhm"].is_null());
      // Every star carries the FWHM of the model that fits (the Moffat here). The selected ones are
      // the brightest (2 %, the bound); the others of PSF SNR >= 50 within 15 % (their
      // Moffat FWHM scatters by a few per cent; a Gaussian FWHM reads 18-30 % wide). Below SNR 50
      // the FWHM's own error is 5-15 % (beta free): measured 15-38 % wide for 3 stars of SNR 15-25,
      // so those are held to 50 % (a sane width, not a precision).
      const double snr = psf_snr(*psf_, t.flux_e, bkg_e, cam_.read_noise_e);
      const double tol = s["selected"].get<bool>() ? 0.02 : snr >= 50 ? 0.15 : 0.5;
      EXPECT_NEAR(s["fwhm"].get<double>() / fwhm, 1.0, tol)
          << detector << " star " << t.id << ": " << s.dump();
      EXPECT_GT(s["hfd"].get<double>(), 0.5 * fwhm);
      EXPECT_GT(s["snr"].get<double>(), 5.0) << s.dump();
      selected += s["selected"].get<bool>();
    }
    EXPECT_EQ(matched, 60) << detector;
    EXPECT_LE(stars.size(), 61u) << detector << ": spurious detections";  // < 2 %
    EXPECT_EQ(selected, 3) << detector;
    ASSERT_FALSE(j["fwhm_frame"].is_null());
    EXPECT_NEAR(j["fwhm_frame"].get<double>() / fwhm, 1.0, 0.02) << detector;
    EXPECT_GE(j["time_ms"].get<double>(), 0.0);
  }
  // --select N, --threshold, and the lvmcam layout by EXTNAME
  const std::string lvmcam = path("lvmcam.fits");
  ASSERT_TRUE(image::write_lvmcam_fits(lvmcam, frame.image, frame.header, image::Header{}));
  const CliRun r = run_cli({"detect", lvmcam, "--hdu", "RAW", "--select", "5", "--threshold", "20",
                            "--fwhm", std::to_string(fwhm), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  int selected = 0;
  for (const auto& s : j["stars"]) selected += s["selected"].get<bool>();
  EXPECT_EQ(selected, 5);
  // the matched filter reads a star at 0.9-0.97 of its PSF SNR: the SNR 15-20 stars fall below 20
  EXPECT_LT(j["n_detected"].get<int>(), 60);
  EXPECT_GT(j["n_detected"].get<int>(), 40);
}

// --catalog: detections cross-matched through the frame's WCS with a user's table (written here
// as a Gaia-style CSV): the 50 listed stars of the 60 rendered are matched by id within the
// centroid error, the 10 unlisted ones are not, and 5 listed stars where the frame has none are on
// the chip but unmatched. Without a WCS in the header, or with a catalog that does not open, a
// clear error (exit 2).
TEST_F(DetectCommand, CatalogCrossMatchThroughTheHeaderWcs) {
  const auto stars = grid();
  const auto frame = render(stars, opt_, 5);
  const std::string file = path("frame.fits");
  ASSERT_TRUE(image::write_fits(file, frame.image, frame.header));
  std::vector<astrometry::CatalogStar> listed(stars.begin(), stars.begin() + 50);
  const auto wcs = field_wcs(cam_);
  for (int k = 0; k < 5; ++k)
    listed.push_back(star_at(wcs, 1000 + k, 180.0 + 155.0 * k, 1050.0, 12.0));
  const std::string csv = path("mine.csv");
  ASSERT_TRUE(astrometry::write_catalog_table(csv, listed));
  const CliRun r = run_cli({"detect", file, "--catalog", csv, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["n_catalog_on_chip"].get<int>(), 55);
  EXPECT_EQ(j["n_catalog_matched"].get<int>(), 50);
  EXPECT_NE(j["catalog"].get<std::string>().find("mine.csv"), std::string::npos);
  for (const auto& t : frame.truth) {
    const int k = nearest(
        j["stars"], [](const auto& s) { return s["x"].template get<double>(); },
        [](const auto& s) { return s["y"].template get<double>(); }, t.x_px, t.y_px, 0.5);
    ASSERT_GE(k, 0) << "truth star " << t.id;
    const auto& c = j["stars"][k]["catalog"];
    if (t.id <= 50) {
      ASSERT_FALSE(c.is_null()) << t.id;
      EXPECT_EQ(c["id"].get<std::uint64_t>(), t.id);
      EXPECT_LT(c["sep_arcsec"].get<double>(), 0.3);
    } else {
      EXPECT_TRUE(c.is_null()) << t.id << ": " << c.dump();
    }
  }
  const std::string bare = path("bare.fits");
  ASSERT_TRUE(image::write_fits(bare, frame.image, image::Header{}));
  CliRun bad = run_cli({"detect", bare, "--catalog", csv});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("needs a WCS"), std::string::npos) << bad.err;
  bad = run_cli({"detect", file, "--catalog", path("none.csv")});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("none.csv"), std::string::npos) << bad.err;
}

// darkmap flags the renderer's hot pixels; detect --mask then never reports one, even with
// the frame's stars absent (a blank sky: an empty list, exit 0).
TEST_F(DetectCommand, DarkmapMaskAndAnEmptyFrame) {
  sim::RenderOptions dark = opt_;
  dark.image_type = sim::ImageType::kDark;
  std::vector<std::string> args{"darkmap"};
  for (int k = 0; k < 3; ++k) {
    const std::string f = path("dark" + std::to_string(k) + ".fits");
    ASSERT_TRUE(image::write_fits(f, render({}, dark, 70 + k).image, image::Header{}));
    args.push_back(f);
  }
  const std::string mask = path("mask.fits");
  args.insert(args.end(), {"-o", mask, "--json"});
  const CliRun d = run_cli(args);
  ASSERT_EQ(d.code, 0) << d.err;
  const auto dj = nlohmann::json::parse(d.out);
  const auto& hot = renderer_->hot_pixels();
  EXPECT_GE(dj["n_hot"].get<int>(), int(hot.size()));
  EXPECT_LT(dj["n_hot"].get<int>(), int(hot.size()) + 5);
  auto m = image::read_fits_image(mask);
  ASSERT_TRUE(m) << m.error().brief();
  for (const auto& h : hot) EXPECT_EQ(m->pixels.at(h.x_px - 1, h.y_px - 1), 1.0f);

  const std::string blank = path("blank.fits");
  ASSERT_TRUE(image::write_fits(blank, render({}, opt_, 80).image, image::Header{}));
  for (bool with_mask : {false, true}) {
    std::vector<std::string> a{"detect", blank, "--json"};
    if (with_mask) a.insert(a.end(), {"--mask", mask});
    const CliRun r = run_cli(a);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["n_detected"].get<int>(), 0) << r.out;
    EXPECT_TRUE(j["stars"].is_array());
    EXPECT_TRUE(j["stars"].empty());
    EXPECT_TRUE(j["fwhm_frame"].is_null());
  }
}

// Bad input: a clear line on stderr and exit 2, or a valid (empty) answer; never a crash.
TEST_F(DetectCommand, BadInput) {
  auto expect_error = [&](const std::vector<std::string>& args, const std::string& word) {
    const CliRun r = run_cli(args);
    EXPECT_EQ(r.code, 2) << args[1] << ": " << r.out;
    EXPECT_NE(r.err.find(word), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  };
  const std::string frame = path("frame.fits");
  ASSERT_TRUE(image::write_fits(frame, render({}, opt_, 90).image, image::Header{}));
  expect_error({"detect", path("missing.fits"), "--json"}, "missing.fits");
  { std::ofstream(path("text.fits")) << "not a FITS file\n"; }
  expect_error({"detect", path("text.fits"), "--json"}, "text.fits");
  expect_error({"detect", frame, "--hdu", "7", "--json"}, "HDU");
  expect_error({"detect", frame, "--detector", "sextractor", "--json"}, "--detector");
  expect_error({"detect", frame, "--fwhm", "0", "--json"}, "fwhm");
  expect_error({"detect", frame, "--select", "0", "--json"}, "n_best");
  expect_error({"detect", frame, "--mask", path("missing.fits"), "--json"}, "--mask");
  // a mask of the wrong size
  const std::string small = path("small.fits");
  ASSERT_TRUE(image::write_fits(small, image::ImageU16(10, 10, 0), image::Header{}));
  expect_error({"detect", frame, "--mask", small, "--json"}, "10x10");
  // the wrong type: a file whose only data is a binary table
  {
    const std::string table = path("table.fits");
    fitsfile* f = nullptr;
    int status = 0;
    char ttype[] = "X", tform[] = "1E";
    char* types[] = {ttype};
    char* forms[] = {tform};
    fits_create_file(&f, table.c_str(), &status);
    fits_create_tbl(f, BINARY_TBL, 0, 1, types, forms, nullptr, "STARS", &status);
    fits_close_file(f, &status);
    ASSERT_EQ(status, 0);
    expect_error({"detect", table, "--json"}, "table.fits");
    expect_error({"detect", table, "--hdu", "1", "--json"}, "table.fits");
  }
  // a NaN-filled frame: no background, an error that says so
  const std::string nan = path("nan.fits");
  ASSERT_TRUE(image::write_fits(nan, image::ImageF(64, 48, std::nanf("")), image::Header{}));
  expect_error({"detect", nan, "--json"}, "nan.fits");
  // empty answers: all-zero, all-saturated, a 1x1 frame
  for (const auto& [name, im] : {std::pair{"zero.fits", image::ImageU16(64, 48, 0)},
                                 std::pair{"saturated.fits", image::ImageU16(64, 48, 65535)},
                                 std::pair{"one.fits", image::ImageU16(1, 1, 300)}}) {
    const std::string f = path(name);
    ASSERT_TRUE(image::write_fits(f, im, image::Header{}));
    const CliRun r = run_cli({"detect", f, "--json"});
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["n_detected"].get<int>(), 0) << name;
    EXPECT_TRUE(j["stars"].empty()) << name;
  }
  // darkmap errors: no output, darks of different sizes
  const CliRun no_out = run_cli({"darkmap", frame});
  EXPECT_EQ(no_out.code, 2);
  expect_error({"darkmap", frame, small, "-o", path("m.fits")}, "darkmap");
}

}  // namespace
}  // namespace lvmagp::app
