#include "core/observed.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace lvmagp::core {
namespace {

constexpr double kPi = std::numbers::pi;

Time must(Result<Time> t) {
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().brief());
  return t ? *t : Time{};
}

ObservationContext context_or_die(const Time& t, const Site& site,
                                  const ObservingConditions& conditions = {}) {
  auto c = ObservationContext::make(t, site, conditions);
  EXPECT_TRUE(c.has_value()) << (c ? "" : c.error().brief());
  if (!c) std::abort();
  return *c;
}

ObservedPlace place_or_die(const ObservationContext& context, const IcrsStar& star) {
  auto p = context.icrs_to_observed(star);
  EXPECT_TRUE(p.has_value()) << (p ? "" : p.error().brief());
  if (!p) std::abort();
  return *p;
}

// ---- ERFA's published cases (liberfa/erfa src/t_erfa_c.c, t_atco13 and t_atoc13) ----------
// Site, weather, polar motion and UT1-UTC exactly as ERFA's test gives them, passed through
// lvmagp's types: the proper motion in RA is converted from ERFA's dRA/dt (1e-5 rad/yr) to the
// catalogue convention pmra*cos(Dec) in mas/yr, and back inside icrs_to_observed.

constexpr double kMasPerRad = 180.0 / kPi * 3.6e6;

Site erfa_test_site() {
  return Site{"erfa", Angle::from_rad(-1.2345856), Angle::from_rad(-0.527800806), 2738.0};
}

ObservingConditions erfa_test_conditions() {
  ObservingConditions c;
  c.pressure_hpa = 731.0;
  c.temperature_degc = 12.8;
  c.relative_humidity = 0.59;
  c.wavelength_um = 0.55;
  c.dut1_s = 0.1550675;
  c.polar_motion_x = Angle::from_rad(2.47230737e-7);
  c.polar_motion_y = Angle::from_rad(1.82640464e-6);
  return c;
}

Time erfa_test_time() {
  return must(Time::from_jd(2456384.5, 0.969254051, TimeScale::kUtc));
}

TEST(ObservedErfa, Atco13) {
  IcrsStar star;
  star.ra = Angle::from_rad(2.71);
  star.dec = Angle::from_rad(0.174);
  star.pmra_cosdec_mas_per_yr = 1e-5 * std::cos(0.174) * kMasPerRad;
  star.pmdec_mas_per_yr = 5e-6 * kMasPerRad;
  star.parallax_mas = 100.0;  // 0.1 arcsec
  star.rv_km_s = 55.0;
  const auto context = context_or_die(erfa_test_time(), erfa_test_site(), erfa_test_conditions());
  const ObservedPlace p = place_or_die(context, star);
  // One tolerance per output, as t_atco13: 1e-12 rad for the angles, 1e-14 for eo.
  EXPECT_NEAR(p.az.rad(), 0.9251774485485515207e-1, 1e-12) << "aob got " << p.az.rad();
  EXPECT_NEAR(p.zenith_distance.rad(), 1.407661405256499357, 1e-12) << "zob";
  EXPECT_NEAR(p.alt.rad(), kPi / 2 - 1.407661405256499357, 1e-12) << "90 deg - zob";
  EXPECT_NEAR(p.ha.rad(), -0.9265154431529724692e-1, 1e-12) << "hob got " << p.ha.rad();
  EXPECT_NEAR(p.dec.rad(), 0.1716626560072526200, 1e-12) << "dob got " << p.dec.rad();
  EXPECT_NEAR(p.ra_observed.rad(), 2.710260453504961012, 1e-12) << "rob";
  EXPECT_NEAR(context.equation_of_origins().rad(), -0.003020548354802412839, 1e-14) << "eo";
  // The one-shot form is the same computation.
  const auto once =
      icrs_to_observed(star, erfa_test_time(), erfa_test_site(), erfa_test_conditions());
  ASSERT_TRUE(once.has_value());
  EXPECT_EQ(once->az.rad(), p.az.rad());
  EXPECT_EQ(once->zenith_distance.rad(), p.zenith_distance.rad());
}

TEST(ObservedErfa, Atoc13HourAngleAndAzimuth) {
  const auto context = context_or_die(erfa_test_time(), erfa_test_site(), erfa_test_conditions());
  const auto from_hadec = context.observed_to_icrs(
      HaDec{Angle::from_rad(-0.09247619879782006106), Angle::from_rad(0.1717653435758265198)},
      InverseMethod::kErfa);
  ASSERT_TRUE(from_hadec.has_value());
  EXPECT_NEAR(from_hadec->ra.rad(), 2.709956744659734086, 1e-12) << "H/rc";
  EXPECT_NEAR(from_hadec->dec.rad(), 0.1741696500898471362, 1e-12) << "H/dc";
  // ERFA gives the zenith distance; lvmagp takes the altitude (90 deg - zd, exact to 1 ulp).
  const AzAlt azalt{Angle::from_rad(0.09233952224794989993),
                    Angle::from_rad(kPi / 2 - 1.407758704513722461)};
  const auto from_azalt = context.observed_to_icrs(azalt, InverseMethod::kErfa);
  ASSERT_TRUE(from_azalt.has_value());
  EXPECT_NEAR(from_azalt->ra.rad(), 2.709956744659734086, 1e-12) << "A/rc";
  EXPECT_NEAR(from_azalt->dec.rad(), 0.1741696500898471366, 1e-12) << "A/dc";
  const auto once = observed_to_icrs(azalt, erfa_test_time(), erfa_test_site(),
                                     erfa_test_conditions(), InverseMethod::kErfa);
  ASSERT_TRUE(once.has_value());
  EXPECT_EQ(once->ra.rad(), from_azalt->ra.rad());
  // The refined inverse moves ERFA's answer at this 80.7 deg zenith distance by the residual of
  // ERFA's two-step refraction inversion (tens of mas at most), and its forward image is the
  // input to < 1 uas.
  const auto refined = context.observed_to_icrs(azalt);
  ASSERT_TRUE(refined.has_value());
  EXPECT_LT(separation(refined->ra, refined->dec, from_azalt->ra, from_azalt->dec).mas(), 50.0);
  const ObservedPlace back = place_or_die(context, IcrsStar{refined->ra, refined->dec});
  EXPECT_LT(separation(back.az, back.alt, azalt.az, azalt.alt).mas(), 1e-3);
}

// ---- Hand-derived geometry at LCO -------------------------------------------------------

// The time near `start` at which the star's apparent RA equals the local apparent sidereal time
// (its upper transit), found from lst and ra_app alone (never from the HA under test).
Time transit_time(const IcrsStar& star, const Time& start, const ObservingConditions& conditions) {
  Time t = start;
  for (int k = 0; k < 4; ++k) {
    const auto p = place_or_die(context_or_die(t, lco(), conditions), star);
    const double behind_s = (p.ra_app - p.lst).wrap_pm180().hours() * 3600.0 / 1.00273790935;
    t = must(t.plus_seconds(behind_s));
  }
  return t;
}

IcrsStar star_at(double ra_deg, double dec_deg) {
  IcrsStar s;
  s.ra = Angle::from_deg(ra_deg);
  s.dec = Angle::from_deg(dec_deg);
  return s;
}

// At transit HA = 0 and, without refraction, alt = 90 - |lat - dec|. Two stars: south of the
// zenith (Dec -60, az 180) and north of it (Dec +10, az 0).
TEST(ObservedGeometry, TransitAtLstEqualsApparentRa) {
  ObservingConditions vacuum;
  vacuum.pressure_hpa = 0.0;  // refraction off
  const Time start = must(Time::from_iso("2026-12-13T04:00:00Z"));
  const double lat_deg = lco().latitude.deg();
  for (const double dec_deg : {-60.0, 10.0}) {
    const auto lst0 = context_or_die(start, lco(), vacuum).local_apparent_sidereal_time();
    const IcrsStar star = star_at(lst0.deg() + 5.0, dec_deg);  // transits ~20 min after start
    const Time t = transit_time(star, start, vacuum);
    const ObservedPlace p = place_or_die(context_or_die(t, lco(), vacuum), star);
    // Diurnal aberration (0.32" cos lat) pushes the star towards the east point, i.e. along the
    // hour circle at transit: HA is off by up to 0.3"/cos(Dec) in arc, so 0.5" of arc.
    EXPECT_NEAR(p.ha.arcsec() * std::cos(p.dec.rad()), 0.0, 0.5) << "Dec " << dec_deg;
    // That displacement has no component along the meridian, and stars have no geocentric
    // parallax: the altitude is exact geometry, to 10 mas.
    EXPECT_NEAR(p.alt.deg(), 90.0 - std::abs(lat_deg - p.dec_app.deg()), 1e-2 / 3600.0)
        << "Dec " << dec_deg << " want " << 90.0 - std::abs(lat_deg - p.dec_app.deg()) << " got "
        << p.alt.deg();
    EXPECT_NEAR(p.dec.deg(), p.dec_app.deg(), 1e-2 / 3600.0);
    // The meridian: south of the zenith az = 180, north of it az = 0. An HA error of 0.5" moves
    // the azimuth by 0.5"/sin(zd); allow 2".
    const double want_az = dec_deg < lat_deg ? 180.0 : 0.0;
    EXPECT_NEAR((p.az - Angle::from_deg(want_az)).wrap_pm180().arcsec(), 0.0, 2.0)
        << "Dec " << dec_deg << " az " << p.az.deg();
  }
}

// Refraction raises the star by R. In a plane-parallel atmosphere Snell's law between layers
// gives exactly n0 sin z = sin z_vacuum, so R = (n0 - 1) tan z to first order, with n0 the
// index of the air at the telescope. n0 - 1 comes from Edlen's dispersion of standard air
// (15 C, 1013.25 hPa) as revised by Birch & Downs (1993), scaled by density (P/T). Earth's
// curvature (~0.1 %), the tan^3 z term (< 0.3" for z < 60 deg) and 20 % humidity (-0.05 %) are
// what the 0.5 % + 0.1" tolerance allows for.
TEST(ObservedGeometry, RefractionMatchesAirIndex) {
  const Time t = must(Time::from_iso("2026-12-13T04:00:00Z"));
  ObservingConditions vacuum;
  vacuum.pressure_hpa = 0.0;
  const ObservingConditions air = ObservingConditions::for_site(lco());
  const auto in_vacuum = context_or_die(t, lco(), vacuum);
  const auto in_air = context_or_die(t, lco(), air);
  const double lst_deg = in_vacuum.local_apparent_sidereal_time().deg();
  int checked = 0;
  for (double dec_deg = -85.0; dec_deg <= 30.0; dec_deg += 5.0) {
    const IcrsStar star = star_at(lst_deg + 40.0, dec_deg);
    const ObservedPlace geometric = place_or_die(in_vacuum, star);
    const ObservedPlace refracted = place_or_die(in_air, star);
    if (refracted.zenith_distance.deg() > 60.0) continue;
    const double sigma2 = 1.0 / (air.wavelength_um * air.wavelength_um);  // um^-2
    const double n_standard_minus_1 =
        (8342.54 + 2406147.0 / (130.0 - sigma2) + 15998.0 / (38.9 - sigma2)) * 1e-8;
    const double n0_minus_1 = n_standard_minus_1 * (air.pressure_hpa / 1013.25) *
                              (288.15 / (273.15 + air.temperature_degc));
    const double r_arcsec = Angle::from_rad(n0_minus_1 * refracted.zenith_distance.tan()).arcsec();
    const double got = (refracted.alt - geometric.alt).arcsec();
    EXPECT_NEAR(got, r_arcsec, 0.005 * r_arcsec + 0.1)
        << "zenith distance " << refracted.zenith_distance.deg() << " deg";
    // Refraction is vertical: the azimuth does not move (to the 1 mas level of the model).
    EXPECT_NEAR((refracted.az - geometric.az).wrap_pm180().arcsec() *
                    std::sin(refracted.zenith_distance.rad()),
                0.0, 1e-3);
    ++checked;
  }
  EXPECT_GE(checked, 8);
}

// Parallactic angle q: the PA of the zenith seen from the star (eraHd2pa). Derived by hand for
// LCO (latitude -29 deg):
//  - on the meridian south of the zenith (Dec < lat, e.g. -60) the zenith lies due north of the
//    star, like the pole: q = 0;
//  - on the meridian north of the zenith (Dec > lat, e.g. +10) the zenith lies due south: q = 180;
//  - west of the meridian (HA > 0) the zenith lies towards the meridian, i.e. east of the star's
//    north: 0 < q < 90 for the southern star. (sin q ~ sin HA cos lat / sin zd > 0.)
// Off the meridian the value is checked against the PA of the zenith computed with eraPas in the
// (-HA, Dec) frame, an independent route to the same spherical triangle.
TEST(ObservedGeometry, ParallacticAngleSigns) {
  const Time start = must(Time::from_iso("2026-12-13T04:00:00Z"));
  const double lst0 = context_or_die(start, lco()).local_apparent_sidereal_time().deg();
  const IcrsStar south = star_at(lst0 + 5.0, -60.0), north = star_at(lst0 + 5.0, 10.0);
  const Time transit = transit_time(south, start, ObservingConditions{});
  // HA is within 0.5" of 0 at each star's transit (see above): q within a few arcsec of 0 or 180.
  EXPECT_NEAR(place_or_die(context_or_die(transit, lco()), south).parallactic_angle.arcsec(), 0.0,
              5.0);
  const auto north_transit = context_or_die(transit_time(north, start, {}), lco());
  EXPECT_NEAR(std::abs(place_or_die(north_transit, north).parallactic_angle.wrap_pm180().deg()),
              180.0, 5.0 / 3600.0);
  // Two sidereal hours later (HA = +2 h, west).
  const auto later = context_or_die(must(transit.plus_seconds(7200.0 / 1.00273790935)), lco());
  const ObservedPlace west = place_or_die(later, south);
  EXPECT_NEAR(west.ha.hours(), 2.0, 1e-3);
  EXPECT_GT(west.parallactic_angle.deg(), 0.0);
  EXPECT_LT(west.parallactic_angle.deg(), 90.0);
  const Angle zenith_pa = position_angle(-west.ha, west.dec, Angle{}, lco().latitude);
  EXPECT_NEAR((west.parallactic_angle - zenith_pa).wrap_pm180().arcsec(), 0.0, 1e-3);
  // East of the meridian the sign flips.
  const auto earlier = context_or_die(must(transit.plus_seconds(-7200.0 / 1.00273790935)), lco());
  EXPECT_LT(place_or_die(earlier, south).parallactic_angle.deg(), 0.0);
}

// ---- Round trips --------------------------------------------------------------------------

// ICRS -> observed -> ICRS for seeded random zero-motion stars above 10 deg altitude; the
// inverse must close to < 1 mas (issue 2). The refined inverse closes to ~1 uas everywhere;
// ERFA's own inverse leaves up to ~9 mas at 10 deg (its two-step refraction inversion) and is
// held to 1 mas only above 20 deg.
TEST(ObservedRoundTrip, IcrsObservedIcrsBelowOneMas) {
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Time t = must(Time::from_iso("2026-12-13T04:00:00Z"));
  const auto context = context_or_die(t, lco(), ObservingConditions::for_site(lco()));
  int checked = 0;
  for (int k = 0; k < 2000 && checked < 300; ++k) {
    const IcrsStar star = star_at(360.0 * u01(rng), std::asin(2.0 * u01(rng) - 1.0) * 180.0 / kPi);
    const ObservedPlace p = place_or_die(context, star);
    if (p.alt.deg() < 10.0) continue;
    const auto a = context.observed_to_icrs(AzAlt{p.az, p.alt});
    const auto h = context.observed_to_icrs(HaDec{p.ha, p.dec});
    const auto e = context.observed_to_icrs(AzAlt{p.az, p.alt}, InverseMethod::kErfa);
    ASSERT_TRUE(a && h && e);
    if (p.alt.deg() >= 20.0) {
      EXPECT_LT(separation(e->ra, e->dec, star.ra, star.dec).mas(), 1.0)
          << "ERFA inverse, star " << star.ra.deg() << " " << star.dec.deg();
    }
    EXPECT_LT(separation(a->ra, a->dec, star.ra, star.dec).mas(), 1.0)
        << "az/alt, star " << star.ra.deg() << " " << star.dec.deg() << " alt " << p.alt.deg();
    EXPECT_LT(separation(h->ra, h->dec, star.ra, star.dec).mas(), 1.0)
        << "ha/dec, star " << star.ra.deg() << " " << star.dec.deg() << " alt " << p.alt.deg();
    ++checked;
  }
  EXPECT_GE(checked, 300);
}

// ---- Context, defaults and airmass --------------------------------------------------------

TEST(ObservedContext, SiderealTimeMatchesTimeModule) {
  const Time t = must(Time::from_iso("2026-12-13T04:00:00Z"));
  ObservingConditions c;
  c.dut1_s = 0.12;
  const auto context = context_or_die(t, lco(), c);
  const auto last = local_apparent_sidereal_time(t, lco(), 0.12);
  ASSERT_TRUE(last.has_value());
  // ERA + longitude - eo against eraGst06a + longitude; the only difference is ERFA's s'
  // (TIO locator, ~10 uas), so 0.1 mas.
  EXPECT_NEAR((context.local_apparent_sidereal_time() - *last).wrap_pm180().mas(), 0.0, 0.1);
  EXPECT_EQ(place_or_die(context, star_at(10, -30)).lst.rad(),
            context.local_apparent_sidereal_time().rad());
  // A TT input is converted to the same UTC.
  const auto from_tt = context_or_die(must(t.to(TimeScale::kTt, 0.12)), lco(), c);
  EXPECT_NEAR(from_tt.utc().mjd(), t.mjd(), 1e-11);
}

TEST(ObservedContext, DefaultsAreValidAndLvmLike) {
  const ObservingConditions defaults;
  EXPECT_TRUE(defaults.validate().has_value());
  EXPECT_NEAR(defaults.pressure_hpa, standard_pressure_hpa(lco().height_m), 0.01);
  EXPECT_NEAR(standard_pressure_hpa(0.0), 1013.25, 1e-9);
  EXPECT_EQ(ObservingConditions::for_site(khao()).pressure_hpa, standard_pressure_hpa(119.0));
  // Independent: the ISA (1976) troposphere, 1013.25 (1 - 2.25577e-5 h)^5.25588 hPa; ERFA's
  // isothermal approximation is within 1 % of it up to LCO's height.
  for (double h : {0.0, 119.0, 2280.0}) {
    const double isa = 1013.25 * std::pow(1.0 - 2.25577e-5 * h, 5.25588);
    EXPECT_NEAR(standard_pressure_hpa(h), isa, 0.01 * isa) << "height " << h;
  }
  EXPECT_EQ(defaults.wavelength_um, 0.62);
  EXPECT_EQ(defaults.relative_humidity, 0.2);
  EXPECT_EQ(defaults.temperature_degc, 10.0);
}

// Pickering (2002) against two independent truths: the plane-parallel sec(z) where the
// atmosphere's curvature does not matter (z <= 60 deg: sec z - X < 0.4 %), and Kasten & Young
// (1989), X = 1/(cos z + 0.50572 (96.07995 - z)^-1.6364), within 0.5 % to z = 85 deg and 3 % at
// the horizon (38.7 against 37.9; the two fits differ there).
TEST(ObservedContext, AirmassPickering2002) {
  EXPECT_NEAR(airmass_pickering2002(Angle::from_deg(90.0)), 1.0, 1e-6);
  for (double z = 0.0; z <= 60.0; z += 5.0) {
    const double x = airmass_pickering2002(Angle::from_deg(90.0 - z));
    const double sec_z = 1.0 / std::cos(z * kPi / 180.0);
    EXPECT_LE(x, sec_z * (1.0 + 1e-6)) << "z " << z;  // Pickering is 1 + 2e-7 at the zenith
    EXPECT_NEAR(x, sec_z, 0.004 * sec_z) << "z " << z;
  }
  for (double z = 0.0; z <= 90.0; z += 2.5) {
    const double ky = 1.0 / (std::cos(z * kPi / 180.0) + 0.50572 * std::pow(96.07995 - z, -1.6364));
    const double x = airmass_pickering2002(Angle::from_deg(90.0 - z));
    EXPECT_NEAR(x, ky, (z <= 85.0 ? 0.005 : 0.03) * ky) << "z " << z;
  }
  EXPECT_TRUE(std::isnan(airmass_pickering2002(Angle::from_deg(-1.0))));
  // The place uses the observed altitude.
  const auto context = context_or_die(must(Time::from_iso("2026-12-13T04:00:00Z")), lco());
  const ObservedPlace p = place_or_die(context, star_at(30.0, -40.0));
  EXPECT_EQ(p.airmass, airmass_pickering2002(p.alt));
}

// ---- Bad input ----------------------------------------------------------------------------

void expect_error(const Status& s, const std::string& word) {
  ASSERT_FALSE(s.has_value()) << "want an error naming '" << word << "'";
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find(word), std::string::npos)
      << "want '" << word << "' in: " << s.error().message;
}

template <class T>
Status status_of(const Result<T>& r) {
  if (r) return ok();
  return tl::unexpected(r.error());
}

TEST(ObservedBadInput, NamesTheField) {
  const Time t = must(Time::from_iso("2026-12-13T04:00:00Z"));
  const auto context = context_or_die(t, lco());
  expect_error(status_of(context.icrs_to_observed(star_at(10.0, 95.0))), "IcrsStar.dec 95");
  expect_error(status_of(context.icrs_to_observed(star_at(10.0, -90.5))), "[-90, 90]");
  IcrsStar nan_pm = star_at(10, 10);
  nan_pm.pmdec_mas_per_yr = std::nan("");
  expect_error(status_of(context.icrs_to_observed(nan_pm)), "proper motion");

  ObservingConditions c;
  c.relative_humidity = 1.5;
  expect_error(status_of(ObservationContext::make(t, lco(), c)), "relative_humidity 1.5");
  c = {};
  c.pressure_hpa = -1.0;
  expect_error(status_of(ObservationContext::make(t, lco(), c)), "pressure_hpa -1");
  c = {};
  c.wavelength_um = 0.0;
  expect_error(status_of(ObservationContext::make(t, lco(), c)), "wavelength_um 0");
  c = {};
  c.temperature_degc = 300.0;
  expect_error(c.validate(), "temperature_degc 300");
  c = {};
  c.dut1_s = 1.5;
  expect_error(c.validate(), "dut1_s");

  Site bad_site = lco();
  bad_site.latitude = Angle::from_deg(100.0);
  expect_error(status_of(ObservationContext::make(t, bad_site)), "latitude");

  // A date ERFA's calendar does not reach.
  expect_error(
      status_of(ObservationContext::make(must(Time::from_jd(-1e7, 0.0, TimeScale::kUtc)), lco())),
      "date");
  expect_error(status_of(context.observed_to_icrs(AzAlt{Angle::from_deg(10), Angle::from_deg(95)})),
               "altitude");
  expect_error(
      status_of(context.observed_to_icrs(HaDec{Angle::from_deg(10), Angle::from_deg(-91)})),
      "declination");
}

}  // namespace
}  // namespace lvmagp::core
