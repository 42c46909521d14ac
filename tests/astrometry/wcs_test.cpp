#include "astrometry/wcs.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "image/fits.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;
using core::SkyPosition;

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// The LVM guide camera: 1600 x 1100 px of 9 um at 1.009 arcsec/px (DESIGN.md).
constexpr int kWidth = 1600;
constexpr int kHeight = 1100;
constexpr double kScale = 1.009;
constexpr double kCrpixX = 800.5;  // the chip centre in FITS pixels
constexpr double kCrpixY = 550.5;

SkyPosition sky_deg(double ra, double dec) {
  return {Angle::from_deg(ra), Angle::from_deg(dec)};
}

// Angle between two directions, from unit vectors (independent of the code under test).
double separation_deg(double ra1, double dec1, double ra2, double dec2) {
  auto unit = [](double ra, double dec) {
    return std::array<double, 3>{std::cos(dec * kDeg) * std::cos(ra * kDeg),
                                 std::cos(dec * kDeg) * std::sin(ra * kDeg), std::sin(dec * kDeg)};
  };
  auto a = unit(ra1, dec1);
  auto b = unit(ra2, dec2);
  std::array<double, 3> cross = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                 a[0] * b[1] - a[1] * b[0]};
  const double s = std::hypot(cross[0], cross[1], cross[2]);
  const double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::atan2(s, c) / kDeg;
}

double separation_deg(const SkyPosition& a, const SkyPosition& b) {
  return separation_deg(a.ra.deg(), a.dec.deg(), b.ra.deg(), b.dec.deg());
}

// Bearing of 2 seen from 1, east of north, in degrees (textbook spherical trigonometry).
double bearing_deg(const SkyPosition& p1, const SkyPosition& p2) {
  const double d1 = p1.dec.rad(), d2 = p2.dec.rad(), da = p2.ra.rad() - p1.ra.rad();
  double pa = std::atan2(std::sin(da) * std::cos(d2),
                         std::cos(d1) * std::sin(d2) - std::sin(d1) * std::cos(d2) * std::cos(da));
  pa /= kDeg;
  return pa < 0 ? pa + 360.0 : pa;
}

double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180) d -= 360;
  if (d < -180) d += 360;
  return d;
}

// The gnomonic projection by hand: standard coordinates (xi, eta) = CD (x - crpix) in radians,
// then the textbook inverse (e.g. Calabretta & Greisen 2002, eqs. 54-55 with R = cot theta).
SkyPosition hand_tan(const TanParameters& p, double x, double y) {
  const double u = x - p.crpix_x, v = y - p.crpix_y;
  const double xi = (p.cd[0] * u + p.cd[1] * v) * kDeg;
  const double eta = (p.cd[2] * u + p.cd[3] * v) * kDeg;
  const double a0 = p.crval_ra_deg * kDeg, d0 = p.crval_dec_deg * kDeg;
  const double denom = std::cos(d0) - eta * std::sin(d0);
  const double ra = a0 + std::atan2(xi, denom);
  const double dec = std::atan2(std::sin(d0) + eta * std::cos(d0), std::hypot(xi, denom));
  return {Angle::from_rad(ra).wrap_0_360(), Angle::from_rad(dec)};
}

// Pixels over the whole chip, corners and edges included.
std::vector<std::array<double, 2>> chip_grid() {
  std::vector<std::array<double, 2>> points;
  for (int i = 0; i <= 16; ++i) {
    for (int j = 0; j <= 11; ++j) {
      points.push_back({0.5 + i * kWidth / 16.0, 0.5 + j * kHeight / 11.0});
    }
  }
  points.push_back({1.0, 1.0});
  points.push_back({kWidth, kHeight});
  return points;
}

struct Pointing {
  double ra_deg, dec_deg, pa_deg;
  int parity;
};

// Declinations from pole to pole (|dec| = 89.9 puts the pole itself on the chip, 6' from the
// centre) and RAs on both sides of 0/360.
std::vector<Pointing> pointings() {
  std::vector<Pointing> out;
  for (double dec : {-90.0, -89.9, -60.0, -29.0, 0.0, 30.0, 75.0, 89.9, 90.0}) {
    for (double ra : {0.002, 359.998, 123.4}) {
      for (double pa : {0.0, 37.0, 180.0, 301.5}) {
        for (int parity : {1, -1}) out.push_back({ra, dec, pa, parity});
      }
    }
  }
  return out;
}

Wcs make(const Pointing& p) {
  auto w = Wcs::from_pointing(sky_deg(p.ra_deg, p.dec_deg), kCrpixX, kCrpixY, kScale,
                              Angle::from_deg(p.pa_deg), p.parity);
  EXPECT_TRUE(w) << w.error().brief();
  return *w;
}

std::string label(const Pointing& p) {
  std::ostringstream s;
  s << "ra " << p.ra_deg << " dec " << p.dec_deg << " pa " << p.pa_deg << " parity " << p.parity;
  return s.str();
}

TEST(Wcs, PixelToSkyToPixelRoundTripOverTheChip) {
  // Tolerance 1e-6 px (the figure); double precision gives ~1e-10.
  for (const auto& p : pointings()) {
    const Wcs wcs = make(p);
    double worst = 0;
    for (auto [x, y] : chip_grid()) {
      auto sky = wcs.pixel_to_sky(x, y);
      ASSERT_TRUE(sky) << label(p);
      EXPECT_GE(sky->ra.deg(), 0.0);
      EXPECT_LT(sky->ra.deg(), 360.0);
      auto back = wcs.sky_to_pixel(*sky);
      ASSERT_TRUE(back) << label(p);
      worst = std::max(worst, std::hypot((*back)[0] - x, (*back)[1] - y));
    }
    EXPECT_LT(worst, 1e-6) << label(p);
  }
}

TEST(Wcs, MatchesAHandDerivedGnomonicProjection) {
  for (const auto& p : pointings()) {
    const Wcs wcs = make(p);
    for (auto [x, y] : chip_grid()) {
      auto sky = wcs.pixel_to_sky(x, y);
      ASSERT_TRUE(sky);
      const SkyPosition want = hand_tan(wcs.tan_parameters(), x, y);
      ASSERT_LT(separation_deg(want, *sky), 1e-9)
          << label(p) << " pixel " << x << "," << y << ": want " << want.ra.deg() << " "
          << want.dec.deg() << " got " << sky->ra.deg() << " " << sky->dec.deg();
    }
  }
}

TEST(Wcs, ReferencePixelIsTheCentre) {
  const Wcs wcs = make({359.998, -29.0, 37.0, 1});
  auto sky = wcs.pixel_to_sky(kCrpixX, kCrpixY);
  ASSERT_TRUE(sky);
  EXPECT_LT(separation_deg(*sky, sky_deg(359.998, -29.0)), 1e-12);
}

TEST(Wcs, FromPointingRecoversPaParityAndScale) {
  for (double pa : {0.0, 10.0, 90.0, 179.0, 180.0, 270.0, 345.5}) {
    for (int parity : {1, -1}) {
      for (double dec : {-60.0, 0.0, 45.0}) {
        const Pointing pt{200.0, dec, pa, parity};
        const Wcs wcs = make(pt);
        EXPECT_NEAR(angle_diff_deg(wcs.position_angle().deg(), pa), 0.0, 1e-12) << label(pt);
        EXPECT_EQ(wcs.parity(), parity) << label(pt);
        EXPECT_NEAR(wcs.scale_arcsec_per_px(), kScale, 1e-12);
        const auto& cd = wcs.tan_parameters().cd;
        EXPECT_EQ(cd[0] * cd[3] - cd[1] * cd[2] < 0, parity == 1);

        // The geometry on the sky, by hand: +y points to PA pa; -x (left) points to pa + 90
        // (east, 90 deg counter-clockwise from north) for parity +1, pa - 90 for parity -1.
        // Lines through the tangent point are great circles, so the bearings are exact.
        const SkyPosition c = *wcs.pixel_to_sky(kCrpixX, kCrpixY);
        const SkyPosition up = *wcs.pixel_to_sky(kCrpixX, kCrpixY + 400);
        const SkyPosition left = *wcs.pixel_to_sky(kCrpixX - 400, kCrpixY);
        EXPECT_NEAR(angle_diff_deg(bearing_deg(c, up), pa), 0.0, 1e-9) << label(pt);
        EXPECT_NEAR(angle_diff_deg(bearing_deg(c, left), pa + 90.0 * parity), 0.0, 1e-9)
            << label(pt);
        // 400 px along +y from the tangent point: TAN's angular distance is atan(r) for
        // r = 400 px * 1.009"/px in radians (it differs from r itself by r^3/3 = 1.4e-7 deg).
        const double r = 400 * kScale / 3600.0 * kDeg;
        EXPECT_NEAR(separation_deg(c, up), std::atan(r) / kDeg, 1e-12);
      }
    }
  }
}

TEST(Wcs, ParityPlusOneLooksLikeTheSky) {
  // North up, east left: at PA 0 parity +1 a star east of the centre (higher RA) sits at
  // smaller x, a star north at larger y.
  const Wcs wcs = make({150.0, 20.0, 0.0, 1});
  auto east = wcs.sky_to_pixel(sky_deg(150.05, 20.0));
  auto north = wcs.sky_to_pixel(sky_deg(150.0, 20.05));
  ASSERT_TRUE(east && north);
  EXPECT_LT((*east)[0], kCrpixX - 100);
  EXPECT_NEAR((*east)[1], kCrpixY, 1.0);
  EXPECT_GT((*north)[1], kCrpixY + 100);
  EXPECT_NEAR((*north)[0], kCrpixX, 1e-9);
}

image::Header cd_header(const TanParameters& p) {
  image::Header h;
  h.set("CTYPE1", "RA---TAN");
  h.set("CTYPE2", "DEC--TAN");
  h.set("CRVAL1", p.crval_ra_deg);
  h.set("CRVAL2", p.crval_dec_deg);
  h.set("CRPIX1", p.crpix_x);
  h.set("CRPIX2", p.crpix_y);
  h.set("CD1_1", p.cd[0]);
  h.set("CD1_2", p.cd[1]);
  h.set("CD2_1", p.cd[2]);
  h.set("CD2_2", p.cd[3]);
  return h;
}

void expect_same_transform(const Wcs& a, const Wcs& b, double tolerance_deg) {
  for (auto [x, y] : chip_grid()) {
    auto sa = a.pixel_to_sky(x, y);
    auto sb = b.pixel_to_sky(x, y);
    ASSERT_TRUE(sa && sb);
    ASSERT_LT(separation_deg(*sa, *sb), tolerance_deg) << "pixel " << x << "," << y;
  }
}

TEST(Wcs, CdPcCdeltAndCrota2HeadersGiveTheSameTransform) {
  const double pa = 30.0, s = kScale / 3600.0;
  const Wcs reference = make({83.6, -5.4, pa, 1});
  const TanParameters& p = reference.tan_parameters();

  auto from_cd = Wcs::from_header(cd_header(p));
  ASSERT_TRUE(from_cd) << from_cd.error().brief();

  // PC + CDELT: CD_ij = CDELT_i PC_ij.
  image::Header pc = cd_header(p);
  for (const char* k : {"CD1_1", "CD1_2", "CD2_1", "CD2_2"}) pc.erase(k);
  pc.set("CDELT1", -s);
  pc.set("CDELT2", s);
  pc.set("PC1_1", p.cd[0] / -s);
  pc.set("PC1_2", p.cd[1] / -s);
  pc.set("PC2_1", p.cd[2] / s);
  pc.set("PC2_2", p.cd[3] / s);
  auto from_pc = Wcs::from_header(pc);
  ASSERT_TRUE(from_pc) << from_pc.error().brief();

  // AIPS CROTA2 rho with CDELT1 = -s, CDELT2 = s: CD = [[-s cos rho, -s sin rho],
  // [-s sin rho, s cos rho]], which is from_pointing's parity +1 matrix for rho = -pa.
  image::Header crota = pc;
  for (const char* k : {"PC1_1", "PC1_2", "PC2_1", "PC2_2"}) crota.erase(k);
  crota.set("CROTA2", -pa);
  auto from_crota = Wcs::from_header(crota);
  ASSERT_TRUE(from_crota) << from_crota.error().brief();

  for (const Wcs* w : {&*from_cd, &*from_pc, &*from_crota}) {
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(w->tan_parameters().cd[i], p.cd[i], 1e-18) << i;
    EXPECT_NEAR(w->position_angle().deg(), pa, 1e-10);
    EXPECT_EQ(w->parity(), 1);
    expect_same_transform(reference, *w, 1e-12);
  }
}

// A quadratic SIP: f(u, v) = A_2_0 u^2 + A_1_1 u v, g(u, v) = B_0_2 v^2 + B_2_0 u^2.
Sip quadratic_sip() {
  Sip sip;
  sip.order = 2;
  sip.a.assign(3, std::vector<double>(3, 0.0));
  sip.b.assign(3, std::vector<double>(3, 0.0));
  sip.a[2][0] = 2e-6;
  sip.a[1][1] = -1e-6;
  sip.b[0][2] = 3e-6;
  sip.b[2][0] = 5e-7;
  return sip;
}

TEST(Wcs, SipMovesAPixelByTheExpectedAmount) {
  const Wcs plain = make({10.0, -40.0, 20.0, 1});
  const Sip sip = quadratic_sip();
  auto distorted = Wcs::tan(plain.tan_parameters(), sip);
  ASSERT_TRUE(distorted) << distorted.error().brief();
  ASSERT_TRUE(distorted->sip());
  for (auto [x, y] : chip_grid()) {
    const double u = x - kCrpixX, v = y - kCrpixY;
    const double f = 2e-6 * u * u - 1e-6 * u * v;  // up to 0.96 px at the corners
    const double g = 3e-6 * v * v + 5e-7 * u * u;
    auto sky = distorted->pixel_to_sky(x, y);
    ASSERT_TRUE(sky);
    // The distorted WCS sees at (x, y) what the plain one sees at (x + f, y + g).
    auto moved = plain.sky_to_pixel(*sky);
    ASSERT_TRUE(moved);
    EXPECT_NEAR((*moved)[0], x + f, 1e-8) << x << "," << y;
    EXPECT_NEAR((*moved)[1], y + g, 1e-8) << x << "," << y;
    // wcslib inverts SIP iteratively: the round trip holds to the same 1e-6 px.
    auto back = distorted->sky_to_pixel(*sky);
    ASSERT_TRUE(back);
    EXPECT_LT(std::hypot((*back)[0] - x, (*back)[1] - y), 1e-6);
  }
  // At the reference pixel SIP does nothing (u = v = 0).
  auto c1 = plain.pixel_to_sky(kCrpixX, kCrpixY);
  auto c2 = distorted->pixel_to_sky(kCrpixX, kCrpixY);
  EXPECT_LT(separation_deg(*c1, *c2), 1e-13);
}

// The largest difference, in pixels, between two transforms that should be the same: both
// directions, each compared on the same input (so the round-trip error of one transform does
// not count).
double worst_pixel_difference(const Wcs& a, const Wcs& b) {
  double worst = 0;
  const double scale_deg = a.scale_arcsec_per_px() / 3600.0;
  for (auto [x, y] : chip_grid()) {
    auto sa = a.pixel_to_sky(x, y);
    auto sb = b.pixel_to_sky(x, y);
    EXPECT_TRUE(sa && sb);
    worst = std::max(worst, separation_deg(*sa, *sb) / scale_deg);
    auto pa = a.sky_to_pixel(*sa);
    auto pb = b.sky_to_pixel(*sa);
    EXPECT_TRUE(pa && pb);
    worst = std::max(worst, std::hypot((*pa)[0] - (*pb)[0], (*pa)[1] - (*pb)[1]));
  }
  return worst;
}

TEST(Wcs, HeaderRoundTripPreservesTheTransform) {
  for (bool with_sip : {false, true}) {
    const Wcs plain = make({359.998, 89.9, 301.5, -1});
    std::optional<Sip> sip;
    if (with_sip) {
      sip = quadratic_sip();
      sip->inverse_order = 2;  // an approximate inverse, written and read back unchanged
      sip->ap = {{0, 0, -3e-6}, {0, 1e-6, 0}, {-2e-6, 0, 0}};
      sip->bp = {{0, 0, -3e-6}, {0, 0, 0}, {-5e-7, 0, 0}};
    }
    auto original = Wcs::tan(plain.tan_parameters(), sip);
    ASSERT_TRUE(original) << original.error().brief();

    image::Header header;
    header.set("EXPTIME", 5.0);
    header.set("PC1_1", 99.0);  // stale cards that to_header must remove
    header.set("A_3_0", 1.0);
    original->to_header(header);
    EXPECT_FALSE(header.contains("PC1_1"));
    EXPECT_FALSE(header.contains("A_3_0"));
    EXPECT_EQ(*header.get_string("CTYPE1"), with_sip ? "RA---TAN-SIP" : "RA---TAN");
    EXPECT_EQ(*header.get_string("CTYPE2"), with_sip ? "DEC--TAN-SIP" : "DEC--TAN");
    EXPECT_EQ(*header.get_double("EXPTIME"), 5.0);

    auto parsed = Wcs::from_header(header);
    ASSERT_TRUE(parsed) << parsed.error().brief();
    EXPECT_LT(worst_pixel_difference(*original, *parsed), 1e-10);
    const auto& a = original->tan_parameters();
    const auto& b = parsed->tan_parameters();
    EXPECT_EQ(a.crval_ra_deg, b.crval_ra_deg);  // 17 significant digits: exact
    EXPECT_EQ(a.crval_dec_deg, b.crval_dec_deg);
    EXPECT_EQ(a.crpix_x, b.crpix_x);
    EXPECT_EQ(a.cd, b.cd);
    EXPECT_EQ(parsed->sip().has_value(), with_sip);
    if (with_sip) {
      EXPECT_EQ(parsed->sip()->a, sip->a);
      EXPECT_EQ(parsed->sip()->b, sip->b);
      EXPECT_EQ(parsed->sip()->ap, sip->ap);
      EXPECT_EQ(parsed->sip()->inverse_order, 2);
    }
  }
}

class WcsFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("lvmagp_wcs_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(WcsFileTest, RoundTripThroughAFitsFile) {
  auto original = Wcs::tan(make({0.002, -29.0, 37.0, 1}).tan_parameters(), quadratic_sip());
  ASSERT_TRUE(original);
  image::Header header;
  original->to_header(header);
  const std::string path = (dir_ / "wcs.fits").string();
  ASSERT_TRUE(image::write_fits(path, image::ImageU16(16, 11), header));
  auto read = image::read_fits_header(path);
  ASSERT_TRUE(read) << read.error().brief();
  auto parsed = Wcs::from_header(read->header);
  ASSERT_TRUE(parsed) << parsed.error().brief();
  EXPECT_LT(worst_pixel_difference(*original, *parsed), 1e-10);
}

// Runs astropy (through the system Python that has it) on a written file; skipped when absent.
TEST_F(WcsFileTest, AgreesWithAstropy) {
  if (std::system("/usr/bin/python3 -c 'import astropy.wcs' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "/usr/bin/python3 with astropy is not available";
  }
  auto wcs = Wcs::tan(make({359.998, 60.0, 123.0, -1}).tan_parameters(), quadratic_sip());
  ASSERT_TRUE(wcs);
  image::Header header;
  wcs->to_header(header);
  const std::string fits = (dir_ / "wcs.fits").string();
  ASSERT_TRUE(image::write_fits(fits, image::ImageU16(kWidth, kHeight), header));

  const auto grid = chip_grid();
  const std::string pixels = (dir_ / "pixels.txt").string();
  {
    std::ofstream out(pixels);
    out.precision(17);
    for (auto [x, y] : grid) out << x << " " << y << "\n";
  }
  const std::string script = (dir_ / "astropy_wcs.py").string();
  {
    std::ofstream out(script);
    out << "import sys, numpy as np\n"
           "from astropy.io import fits\nfrom astropy.wcs import WCS\n"
           "w = WCS(fits.getheader(sys.argv[1], 0))\n"
           "p = np.loadtxt(sys.argv[2], ndmin=2)\n"
           "ra, dec = w.all_pix2world(p[:, 0], p[:, 1], 1)\n"  // origin 1: FITS pixels
           "for a, d in zip(ra, dec): print(repr(float(a)), repr(float(d)))\n";
  }
  const std::string out_path = (dir_ / "astropy.txt").string();
  const std::string command =
      "/usr/bin/python3 " + script + " " + fits + " " + pixels + " > " + out_path + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "astropy failed; see " << out_path;
  std::ifstream in(out_path);
  for (auto [x, y] : grid) {
    double ra = 0, dec = 0;
    ASSERT_TRUE(in >> ra >> dec) << "short astropy output";
    auto sky = wcs->pixel_to_sky(x, y);
    ASSERT_TRUE(sky);
    // astropy applies SIP itself (sip.c) and then wcslib's TAN: agreement to 1e-10 deg
    // (0.4 uas) checks our header cards, their parsing and the FITS pixel origin.
    EXPECT_LT(separation_deg(ra, dec, sky->ra.deg(), sky->dec.deg()), 1e-10)
        << "pixel " << x << "," << y;
  }
}

TEST(Wcs, CopiesAreIndependentDeepCopies) {
  auto original = std::make_unique<Wcs>(
      *Wcs::tan(make({45.0, 10.0, 15.0, 1}).tan_parameters(), quadratic_sip()));
  const auto want = *original->pixel_to_sky(1.0, 1.0);
  Wcs copy(*original);
  Wcs assigned;
  assigned = *original;
  original.reset();  // the copies own their wcsprm and distortion tables
  for (const Wcs* w : {&copy, &assigned}) {
    auto got = w->pixel_to_sky(1.0, 1.0);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->ra.deg(), want.ra.deg());
    EXPECT_EQ(got->dec.deg(), want.dec.deg());
    ASSERT_TRUE(w->sip());
  }
  Wcs moved(std::move(copy));
  EXPECT_EQ(moved.pixel_to_sky(1.0, 1.0)->dec.deg(), want.dec.deg());
}

TEST(Wcs, ConcurrentTransformsOnOneObjectAgree) {
  const Wcs wcs = *Wcs::tan(make({300.0, -70.0, 200.0, 1}).tan_parameters(), quadratic_sip());
  const auto grid = chip_grid();
  std::vector<std::array<double, 2>> want;
  for (auto [x, y] : grid) want.push_back(*wcs.sky_to_pixel(*wcs.pixel_to_sky(x, y)));
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int repeat = 0; repeat < 20; ++repeat) {
        for (std::size_t i = 0; i < grid.size(); ++i) {
          auto got = wcs.sky_to_pixel(*wcs.pixel_to_sky(grid[i][0], grid[i][1]));
          if (!got || *got != want[i]) ++mismatches[t];
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
}

TEST(Wcs, DefaultIsAValidPlaceholder) {
  const Wcs wcs;
  EXPECT_NEAR(wcs.scale_arcsec_per_px(), 1.0, 1e-12);
  EXPECT_EQ(wcs.parity(), 1);
  auto sky = wcs.pixel_to_sky(1.0, 1.0);
  ASSERT_TRUE(sky);
  EXPECT_LT(separation_deg(*sky, sky_deg(0, 0)), 1e-12);
}

TEST(Wcs, BadInputsAreErrors) {
  using core::ErrorCode;
  EXPECT_EQ(Wcs::from_pointing(sky_deg(0, 0), 1, 1, 0.0, Angle{}, 1).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(Wcs::from_pointing(sky_deg(0, 0), 1, 1, -1.0, Angle{}, 1).error().code,
            ErrorCode::kInvalidArgument);
  auto bad_parity = Wcs::from_pointing(sky_deg(0, 0), 1, 1, 1.0, Angle{}, 0);
  ASSERT_FALSE(bad_parity);
  EXPECT_NE(bad_parity.error().message.find("parity"), std::string::npos);
  auto bad_dec = Wcs::from_pointing(sky_deg(0, 95), 1, 1, 1.0, Angle{}, 1);
  ASSERT_FALSE(bad_dec);
  EXPECT_NE(bad_dec.error().message.find("crval_dec_deg"), std::string::npos);

  TanParameters singular;
  singular.cd = {1e-4, 1e-4, 1e-4, 1e-4};
  auto s = Wcs::tan(singular);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("singular"), std::string::npos);

  Sip bad_sip = quadratic_sip();
  bad_sip.a.pop_back();
  EXPECT_FALSE(Wcs::tan(make({0, 0, 0, 1}).tan_parameters(), bad_sip));
  bad_sip = quadratic_sip();
  bad_sip.order = 12;
  EXPECT_FALSE(Wcs::tan(make({0, 0, 0, 1}).tan_parameters(), bad_sip));

  image::Header empty;
  empty.set("EXPTIME", 5.0);
  auto none = Wcs::from_header(empty);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);

  image::Header galactic = cd_header(make({0, 0, 0, 1}).tan_parameters());
  galactic.set("CTYPE1", "GLON-TAN");
  galactic.set("CTYPE2", "GLAT-TAN");
  auto g = Wcs::from_header(galactic);
  ASSERT_FALSE(g);
  EXPECT_NE(g.error().message.find("GLON-TAN"), std::string::npos);

  image::Header sin_header = cd_header(make({0, 0, 0, 1}).tan_parameters());
  sin_header.set("CTYPE1", "RA---SIN");
  sin_header.set("CTYPE2", "DEC--SIN");
  EXPECT_FALSE(Wcs::from_header(sin_header));

  image::Header singular_header = cd_header(singular);
  EXPECT_FALSE(Wcs::from_header(singular_header));

  const Wcs wcs = make({10.0, 20.0, 0.0, 1});
  auto far = wcs.sky_to_pixel(sky_deg(190.0, -20.0));  // the antipode of the tangent point
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(wcs.pixel_to_sky(std::nan(""), 1.0).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(wcs.sky_to_pixel(sky_deg(10.0, 95.0)).error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace lvmagp::astrometry
