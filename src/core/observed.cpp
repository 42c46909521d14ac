#include "core/observed.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

namespace lvmagp::core {
namespace {

constexpr double kHalfPi = std::numbers::pi / 2.0;

Status require(bool condition, const std::string& message) {
  if (condition) return ok();
  return fail(ErrorCode::kInvalidArgument, message);
}

Status check_declination(Angle dec, const char* what) {
  return require(std::isfinite(dec.rad()) && std::abs(dec.deg()) <= 90.0,
                 fmt::format("{} {} deg is outside [-90, 90]", what, dec.deg()));
}

}  // namespace

double standard_pressure_hpa(double height_m) {
  return 1013.25 * std::exp(-height_m / (29.3 * 288.15));
}

ObservingConditions ObservingConditions::for_site(const Site& site) {
  ObservingConditions conditions;
  conditions.pressure_hpa = standard_pressure_hpa(site.height_m);
  return conditions;
}

Status ObservingConditions::validate() const {
  const auto finite = [](double x) { return std::isfinite(x); };
  if (auto s = require(finite(pressure_hpa) && pressure_hpa >= 0.0 && pressure_hpa <= 2000.0,
                       fmt::format("ObservingConditions.pressure_hpa {} is outside [0, 2000] hPa "
                                   "(0 switches refraction off)",
                                   pressure_hpa));
      !s)
    return s;
  if (auto s = require(
          finite(temperature_degc) && temperature_degc >= -150.0 && temperature_degc <= 200.0,
          fmt::format("ObservingConditions.temperature_degc {} is outside [-150, 200] C",
                      temperature_degc));
      !s)
    return s;
  if (auto s =
          require(finite(relative_humidity) && relative_humidity >= 0.0 && relative_humidity <= 1.0,
                  fmt::format("ObservingConditions.relative_humidity {} is outside [0, 1] "
                              "(a fraction, not percent)",
                              relative_humidity));
      !s)
    return s;
  if (auto s =
          require(finite(wavelength_um) && wavelength_um > 0.0,
                  fmt::format("ObservingConditions.wavelength_um {} must be > 0", wavelength_um));
      !s)
    return s;
  if (auto s =
          require(finite(dut1_s) && std::abs(dut1_s) < 1.0,
                  fmt::format("ObservingConditions.dut1_s {} must satisfy |DUT1| < 1 s", dut1_s));
      !s)
    return s;
  return require(finite(polar_motion_x.rad()) && finite(polar_motion_y.rad()) &&
                     std::abs(polar_motion_x.arcsec()) < 1.0 &&
                     std::abs(polar_motion_y.arcsec()) < 1.0,
                 fmt::format("ObservingConditions.polar_motion_x/y ({}, {}) arcsec must be below "
                             "1 arcsec in size",
                             polar_motion_x.arcsec(), polar_motion_y.arcsec()));
}

Status IcrsStar::validate() const {
  if (auto s =
          require(std::isfinite(ra.rad()), fmt::format("IcrsStar.ra {} is not finite", ra.deg()));
      !s)
    return s;
  if (auto s = check_declination(dec, "IcrsStar.dec"); !s) return s;
  return require(std::isfinite(pmra_cosdec_mas_per_yr) && std::isfinite(pmdec_mas_per_yr) &&
                     std::isfinite(parallax_mas) && std::isfinite(rv_km_s),
                 fmt::format("IcrsStar proper motion ({}, {}) mas/yr, parallax {} mas or radial "
                             "velocity {} km/s is not finite",
                             pmra_cosdec_mas_per_yr, pmdec_mas_per_yr, parallax_mas, rv_km_s));
}

double airmass_pickering2002(Angle observed_altitude) {
  const double h = observed_altitude.deg();
  if (!(h >= 0.0)) return std::numeric_limits<double>::quiet_NaN();
  const double h_eff_deg = h + 244.0 / (165.0 + 47.0 * std::pow(h, 1.1));
  return 1.0 / std::sin(h_eff_deg * std::numbers::pi / 180.0);
}

Result<ObservationContext> ObservationContext::make(const Time& time, const Site& site,
                                                    const ObservingConditions& conditions) {
  if (auto s = conditions.validate(); !s) return tl::unexpected(s.error());
  if (auto s = check_declination(site.latitude, ("Site '" + site.name + "' latitude").c_str()); !s)
    return tl::unexpected(s.error());
  if (auto s = require(std::isfinite(site.longitude.rad()) && std::isfinite(site.height_m),
                       "Site '" + site.name + "' longitude or height is not finite");
      !s)
    return tl::unexpected(s.error());

  auto utc = time.to(TimeScale::kUtc, conditions.dut1_s);
  if (!utc) return tl::unexpected(utc.error());

  ObservationContext context;
  context.utc_ = *utc;
  context.site_ = site;
  context.conditions_ = conditions;
  double eo = 0.0;
  // Star-independent parameters: Earth's position and velocity, precession-nutation, Earth
  // rotation, site, refraction constants (eraApco13; +1 = dubious year is accepted, time.hpp).
  const int status = eraApco13(utc->jd1(), utc->jd2(), conditions.dut1_s, site.longitude.rad(),
                               site.latitude.rad(), site.height_m, conditions.polar_motion_x.rad(),
                               conditions.polar_motion_y.rad(), conditions.pressure_hpa,
                               conditions.temperature_degc, conditions.relative_humidity,
                               conditions.wavelength_um, &context.astrom_, &eo);
  if (status < 0)
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("eraApco13 cannot use the date JD {:.6f} UTC (unacceptable date)", utc->jd()));
  context.equation_of_origins_ = Angle::from_rad(eo);
  return context;
}

Angle ObservationContext::local_apparent_sidereal_time() const {
  return (Angle::from_rad(astrom_.eral) - equation_of_origins_).wrap_0_360();
}

Result<ObservedPlace> ObservationContext::icrs_to_observed(const IcrsStar& star) const {
  if (auto s = star.validate(); !s) return tl::unexpected(s.error());
  // ERFA wants dRA/dt (not times cos Dec) in rad/yr and parallax in arcsec. At the poles
  // pmra_cosdec is a direction, not a rate; cos(dec) is clamped to keep the value finite.
  const double cos_dec = std::max(std::cos(star.dec.rad()), 1e-12);
  const double pm_ra_rad = Angle::from_mas(star.pmra_cosdec_mas_per_yr).rad() / cos_dec;
  const double pm_dec_rad = Angle::from_mas(star.pmdec_mas_per_yr).rad();
  const double parallax_arcsec = star.parallax_mas * 1e-3;

  // ICRS -> CIRS (space motion, parallax, light deflection, aberration, precession-nutation).
  // ERFA's quick routines take a non-const eraASTROM* but only read it; a local copy (~300
  // bytes) keeps this method const and the context safe to share between threads.
  eraASTROM astrom = astrom_;
  double ri = 0, di = 0;
  eraAtciq(star.ra.rad(), star.dec.rad(), pm_ra_rad, pm_dec_rad, parallax_arcsec, star.rv_km_s,
           &astrom, &ri, &di);
  // CIRS -> observed (Earth rotation, polar motion, diurnal aberration, refraction).
  double aob = 0, zob = 0, hob = 0, dob = 0, rob = 0;
  eraAtioq(ri, di, &astrom, &aob, &zob, &hob, &dob, &rob);

  ObservedPlace place;
  place.az = Angle::from_rad(aob).wrap_0_360();
  place.zenith_distance = Angle::from_rad(zob);
  place.alt = Angle::from_rad(kHalfPi - zob);
  place.ha = Angle::from_rad(hob).wrap_pm180();
  place.dec = Angle::from_rad(dob);
  place.ra_observed = Angle::from_rad(rob).wrap_0_360();
  // Equinox-based apparent RA: the CIO-based RA minus the equation of the origins.
  place.ra_app = (Angle::from_rad(ri) - equation_of_origins_).wrap_0_360();
  place.dec_app = Angle::from_rad(di);
  place.parallactic_angle = Angle::from_rad(eraHd2pa(hob, dob, site_.latitude.rad()));
  place.airmass = airmass_pickering2002(place.alt);
  place.lst = local_apparent_sidereal_time();
  return place;
}

SkyPosition ObservationContext::invert(const char* type, double ob1, double ob2,
                                       InverseMethod method) const {
  eraASTROM astrom = astrom_;  // see icrs_to_observed
  // Observed -> CIRS (eraAtoiq removes refraction with two fixed iterations).
  double ri0 = 0, di0 = 0;
  eraAtoiq(type, ob1, ob2, &astrom, &ri0, &di0);
  double ri = ri0, di = di0;
  if (method == InverseMethod::kRefined) {
    // Fixed point of ri = ri + (g(ob) - g(f(ri))), f = eraAtioq, g = eraAtoiq: g's error is
    // smooth, so it cancels and f(ri) converges on ob (~1e-4 per step at 12 deg altitude).
    for (int step = 0; step < 3; ++step) {
      double aob = 0, zob = 0, hob = 0, dob = 0, rob = 0;
      eraAtioq(ri, di, &astrom, &aob, &zob, &hob, &dob, &rob);
      const bool azimuth = type[0] == 'A';
      double rg = 0, dg = 0;
      eraAtoiq(type, azimuth ? aob : hob, azimuth ? zob : dob, &astrom, &rg, &dg);
      ri += eraAnpm(ri0 - rg);
      di += di0 - dg;
    }
  }
  // CIRS -> ICRS (eraAticq iterates on light deflection and aberration).
  double rc = 0, dc = 0;
  eraAticq(eraAnp(ri), di, &astrom, &rc, &dc);
  return SkyPosition{Angle::from_rad(rc).wrap_0_360(), Angle::from_rad(dc)};
}

Result<SkyPosition> ObservationContext::observed_to_icrs(const AzAlt& observed,
                                                         InverseMethod method) const {
  if (auto s = require(std::isfinite(observed.az.rad()), "observed azimuth is not finite"); !s)
    return tl::unexpected(s.error());
  if (auto s = check_declination(observed.alt, "observed altitude"); !s)
    return tl::unexpected(s.error());
  return invert("A", observed.az.rad(), kHalfPi - observed.alt.rad(), method);
}

Result<SkyPosition> ObservationContext::observed_to_icrs(const HaDec& observed,
                                                         InverseMethod method) const {
  if (auto s = require(std::isfinite(observed.ha.rad()), "observed hour angle is not finite"); !s)
    return tl::unexpected(s.error());
  if (auto s = check_declination(observed.dec, "observed declination"); !s)
    return tl::unexpected(s.error());
  return invert("H", observed.ha.rad(), observed.dec.rad(), method);
}

Result<ObservedPlace> icrs_to_observed(const IcrsStar& star, const Time& time, const Site& site,
                                       const ObservingConditions& conditions) {
  const auto context = ObservationContext::make(time, site, conditions);
  if (!context) return tl::unexpected(context.error());
  return context->icrs_to_observed(star);
}

Result<SkyPosition> observed_to_icrs(const AzAlt& observed, const Time& time, const Site& site,
                                     const ObservingConditions& conditions, InverseMethod method) {
  const auto context = ObservationContext::make(time, site, conditions);
  if (!context) return tl::unexpected(context.error());
  return context->observed_to_icrs(observed, method);
}

Result<SkyPosition> observed_to_icrs(const HaDec& observed, const Time& time, const Site& site,
                                     const ObservingConditions& conditions, InverseMethod method) {
  const auto context = ObservationContext::make(time, site, conditions);
  if (!context) return tl::unexpected(context.error());
  return context->observed_to_icrs(observed, method);
}

}  // namespace lvmagp::core
