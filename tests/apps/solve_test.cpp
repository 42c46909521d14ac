// lvmagp solve, driven in-process through lvmagp::app::run on FITS frames rendered by
// sim::Renderer into a temporary directory: the printed centre, PA and parity against the
// renderer's true pointing, the JSON fields of issue 4, exit codes, the astrometry.net backend.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_table.hpp"
#include "astrometry/index_builder.hpp"
#include "astrometry/wcs.hpp"
#include "core/sexagesimal.hpp"
#include "image/fits.hpp"
#include "sim/renderer.hpp"
#include "sim/sky_export.hpp"

#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

namespace fs = std::filesystem;
using core::Angle;

double separation_arcsec(double ra1, double dec1, double ra2, double dec2) {
  return core::separation(Angle::from_deg(ra1), Angle::from_deg(dec1), Angle::from_deg(ra2),
                          Angle::from_deg(dec2))
      .arcsec();
}

// An empty catalog: a frame of sky and noise only.
class EmptyCatalog final : public astrometry::Catalog {
 public:
  core::Result<std::vector<astrometry::CatalogStar>> cone(
      const astrometry::ConeQuery&) const override {
    return std::vector<astrometry::CatalogStar>{};
  }
  std::string name() const override { return "empty"; }
};

class SolveCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string tmpl = (fs::temp_directory_path() / "lvmagp-solve-cli-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) != nullptr) dir_ = new std::string(tmpl);
    auto c = astrometry::simulated_sky(astrometry::CatalogOptions{});
    if (c) catalog_ = new std::shared_ptr<const astrometry::Catalog>(c->catalog);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (dir_) fs::remove_all(*dir_, ec);
    delete dir_;
    delete catalog_;
    dir_ = nullptr;
    catalog_ = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(dir_, nullptr);
    ASSERT_NE(catalog_, nullptr);
  }

  // Renders the pointing on a camera of width x height (odd sizes: the centre pixel
  // ((NAXIS1 + 1) / 2, (NAXIS2 + 1) / 2) is then a whole pixel, unlike 800.5, 550.5) and writes
  // it as uint16 FITS; extra header cards may be added. Returns the path.
  static std::string render(const std::string& name, const sim::Pointing& p, int width, int height,
                            const astrometry::Catalog* catalog = nullptr,
                            const image::Header& extra = {}) {
    sim::CameraModel cam;
    cam.width_px = width;
    cam.height_px = height;
    auto renderer = sim::Renderer::create(cam);
    EXPECT_TRUE(renderer) << renderer.error().brief();
    if (!renderer) return {};
    sim::Rng rng(std::hash<std::string>{}(name));
    auto f = renderer->render(catalog ? *catalog : **catalog_, p, sim::RenderOptions{},
                              std::nullopt, rng);
    EXPECT_TRUE(f) << f.error().brief();
    if (!f) return {};
    for (const auto& c : extra.cards()) f->header.set(c.key, c.value);
    const std::string path = *dir_ + "/" + name + ".fits";
    auto s = image::write_fits(path, f->image, f->header);
    EXPECT_TRUE(s) << s.error().brief();
    return path;
  }

  // The rendered sky around (ra, dec) as a survey lists it (sim::export_sky), written as a
  // Gaia-style table: what a user passes with --catalog. Returns the path.
  static std::string export_catalog(const std::string& name, double ra_deg, double dec_deg) {
    const astrometry::ConeQuery cone{ra_deg, dec_deg, 1.5, 17.0};
    auto stars = sim::export_sky(**catalog_, std::span(&cone, 1));
    EXPECT_TRUE(stars) << stars.error().brief();
    if (!stars) return {};
    const std::string path = *dir_ + "/" + name + ".fits";
    auto w = astrometry::write_catalog_table(path, *stars);
    EXPECT_TRUE(w) << w.error().brief();
    return path;
  }

  static std::string* dir_;
  static std::shared_ptr<const astrometry::Catalog>* catalog_;
};
std::string* SolveCommandTest::dir_ = nullptr;
std::shared_ptr<const astrometry::Catalog>* SolveCommandTest::catalog_ = nullptr;

// The issue's JSON: every field present; ra/dec = the printed WCS at the frame's centre pixel and
// the true pointing within 0.5" (the issue's bound for any solution; the rendered-frame survey in
// tests/sim holds the median to 0.05"); PA and parity the truth's.
TEST_F(SolveCommandTest, SolvesARenderedFrameAndPrintsTheIssuesJson) {
  const sim::Pointing p{
      {Angle::from_deg(83.82), Angle::from_deg(-5.39)}, Angle::from_deg(117.0), -1};
  const std::string path = render("orion", p, 1401, 1001);
  ASSERT_FALSE(path.empty());
  const CliRun r = run_cli({"solve", path, "--ra", "84.2", "--dec", "-5.0", "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"solved", "ra", "dec", "pa", "scale", "parity", "rms_arcsec", "n_matched",
                          "time_ms", "wcs"})
    EXPECT_TRUE(j.contains(key)) << key << " missing from " << r.out;
  EXPECT_TRUE(j["solved"].get<bool>());
  EXPECT_EQ(j["backend"], "builtin");
  // Orion's field has enough Tycho-2 stars for the default catalog alone.
  EXPECT_EQ(j["catalog"], "tycho2");
  const double ra = j["ra"].get<double>(), dec = j["dec"].get<double>();
  EXPECT_LT(separation_arcsec(ra, dec, 83.82, -5.39), 0.5) << r.out;
  EXPECT_LT(std::abs(std::remainder(j["pa"].get<double>() - 117.0, 360.0)), 0.01) << r.out;
  EXPECT_EQ(j["parity"].get<int>(), -1);
  // The renderer's plate scale, 9 um at 1839.8 mm = 1.00898"/px; 0.1 % is the fit's spread.
  EXPECT_NEAR(j["scale"].get<double>(), 1.00898, 1e-3);
  EXPECT_GE(j["n_matched"].get<int>(), 6);
  EXPECT_GT(j["rms_arcsec"].get<double>(), 0.0);
  EXPECT_LT(j["rms_arcsec"].get<double>(), 1.0);
  EXPECT_GE(j["time_ms"].get<double>(), 0.0);

  // The printed WCS, read back as a header, puts ra/dec at ((1401 + 1) / 2, (1001 + 1) / 2).
  image::Header h;
  for (const auto& [key, value] : j["wcs"].items()) {
    if (value.is_string())
      h.set(key, value.get<std::string>());
    else if (value.is_number_integer())
      h.set(key, value.get<long long>());
    else if (value.is_number())
      h.set(key, value.get<double>());
  }
  auto wcs = astrometry::Wcs::from_header(h);
  ASSERT_TRUE(wcs) << wcs.error().brief() << "\n" << j["wcs"].dump();
  auto c = wcs->pixel_to_sky(701.0, 501.0);
  ASSERT_TRUE(c);
  EXPECT_LT(separation_arcsec(c->ra.deg(), c->dec.deg(), ra, dec), 1e-3);
}

// Without --ra/--dec the hint is the RA/DEC header cards, here sexagesimal strings 0.3 deg off.
TEST_F(SolveCommandTest, HintFromTheHeaderCards) {
  const sim::Pointing p{{Angle::from_deg(250.0), Angle::from_deg(36.5)}, Angle::from_deg(3.0), 1};
  image::Header extra;
  extra.set("RA", core::format_hours(Angle::from_deg(250.3), 2));
  extra.set("DEC", core::format_degrees(Angle::from_deg(36.6), 1));
  const std::string path = render("hercules", p, 1600, 1100, nullptr, extra);
  const std::string gaia = export_catalog("hercules-gaia", 250.3, 36.6);
  const CliRun r = run_cli({"solve", path, "--catalog", gaia, "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NE(j["catalog"].get<std::string>().find("hercules-gaia.fits"), std::string::npos) << r.out;
  EXPECT_EQ(j["matched"].get<int>(), j["n_matched"].get<int>());
  EXPECT_GE(j["matched"].get<int>(), 20) << r.out;
  EXPECT_LT(separation_arcsec(j["ra"].get<double>(), j["dec"].get<double>(), 250.0, 36.5), 0.5)
      << r.out;
  // Plain text mode: one line naming the file.
  const CliRun t = run_cli({"solve", path, "--catalog", gaia});
  ASSERT_EQ(t.code, 0) << t.err;
  const std::string lead = "hercules.fits: solved: RA ";
  const auto at = t.out.find(lead);
  ASSERT_NE(at, std::string::npos) << t.out;
  // The text line rounds to 1e-6 deg; the frame's true centre is RA 250 (0.5" = 1.4e-4 deg).
  EXPECT_NEAR(std::stod(t.out.substr(at + lead.size())), 250.0, 1.4e-4) << t.out;
}

// Unsolvable frames: "solved": false, a reason, exit status 1.
TEST_F(SolveCommandTest, UnsolvableFramesExitOne) {
  // A frame of the sky 5 deg from the hint (default 1 deg search radius).
  const sim::Pointing p{{Angle::from_deg(140.0), Angle::from_deg(-60.0)}, Angle::from_deg(45.0), 1};
  const std::string far = render("far", p, 1600, 1100);
  CliRun r = run_cli({"solve", far, "--ra", "140", "--dec", "-55", "--json"});
  ASSERT_EQ(r.code, 1) << r.out << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["solved"].get<bool>());
  EXPECT_NE(j["reason"].get<std::string>().find("no verified match within 1 deg"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(j.contains("ra"));

  // A frame with no stars at all (sky, noise and hot pixels only).
  const EmptyCatalog empty;
  const std::string blank = render("blank", p, 1600, 1100, &empty);
  r = run_cli({"solve", blank, "--ra", "140", "--dec", "-60", "--json"});
  ASSERT_EQ(r.code, 1) << r.out << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["solved"].get<bool>());
  EXPECT_FALSE(j["reason"].get<std::string>().empty());
}

// Bad arguments exit 2 with a message, before any solve.
TEST_F(SolveCommandTest, BadArgumentsExitTwo) {
  CliRun r = run_cli({"solve", *dir_ + "/missing.fits", "--ra", "1", "--dec", "2", "--json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("missing.fits"), std::string::npos) << r.err;
  const sim::Pointing p{{Angle::from_deg(10.0), Angle::from_deg(10.0)}, Angle::from_deg(0.0), 1};
  const std::string path = render("args", p, 64, 64);
  r = run_cli({"solve", path, "--ra", "10", "--dec", "95"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("Dec 95"), std::string::npos) << r.err;
  r = run_cli({"solve", path, "--ra", "10", "--dec", "10", "--scale", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("scale_arcsec_per_px 0"), std::string::npos) << r.err;
  r = run_cli({"solve", path, "--ra", "10", "--dec", "10", "--backend", "blind"});
  EXPECT_EQ(r.code, 2);
  r = run_cli({"solve", path, "--ra", "10"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--ra and --dec go together"), std::string::npos) << r.err;
  r = run_cli({"solve", path, "--ra", "10", "--dec", "10", "--catalog", *dir_ + "/nowhere.csv"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nowhere.csv"), std::string::npos) << r.err;
  r = run_cli({"solve", path, "--ra", "10", "--dec", "10", "--catalog", ""});
  EXPECT_EQ(r.code, 2) << r.err;
}

// --backend astrometry.net: Debian's solve-field on the detected stars, with a patch index built
// from the catalog into --index-dir.
TEST_F(SolveCommandTest, AstrometryNetBackend) {
  if (!astrometry::find_program("solve-field", std::nullopt, "astrometry.net") ||
      !astrometry::find_program("build-astrometry-index", std::nullopt, "astrometry.net"))
    GTEST_SKIP() << "Debian's astrometry.net (solve-field) is not installed";
  const sim::Pointing p{
      {Angle::from_deg(201.0), Angle::from_deg(-43.0)}, Angle::from_deg(300.0), 1};
  const std::string path = render("anet", p, 1600, 1100);
  const std::string index_dir = *dir_ + "/index";
  const std::string gaia = export_catalog("anet-gaia", 201.1, -43.1);
  const CliRun r =
      run_cli({"solve", path, "--ra", "201.1", "--dec", "-43.1", "--radius", "0.5", "--backend",
               "astrometry.net", "--index-dir", index_dir, "--catalog", gaia, "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["backend"], "astrometry.net");
  EXPECT_LT(separation_arcsec(j["ra"].get<double>(), j["dec"].get<double>(), 201.0, -43.0), 0.5)
      << r.out;
  EXPECT_EQ(j["parity"].get<int>(), 1);
  EXPECT_LT(std::abs(std::remainder(j["pa"].get<double>() - 300.0, 360.0)), 0.02) << r.out;
  EXPECT_TRUE(fs::exists(index_dir));
}

}  // namespace
}  // namespace lvmagp::app
