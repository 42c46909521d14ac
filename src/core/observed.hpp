// core/observed.hpp: ICRS star places to the observed place at a site, and back (ERFA, IAU 2013).
//
// icrs_to_observed gives azimuth/altitude (refracted), HA/Dec, apparent RA/Dec, parallactic
// angle and airmass of a star; observed_to_icrs inverts az/alt or HA/Dec. The star-independent
// work (ERFA's eraApco13 -> eraASTROM) is an ObservationContext built once per instant, site and
// weather, and applied to many stars (eraAtciq/eraAtioq, eraAtoiq/eraAticq), as eraAtco13 does
// internally. Conventions: azimuth from north through east in [0, 360); HA west-positive in
// [-180, 180); altitude and zenith distance include refraction; parallactic angle is the PA of
// the zenith seen from the star, east of north, in (-180, 180]. Contexts are immutable values,
// safe to share between threads. Bad input is a core::Error naming the field and the rule.
// Notes:
//   1. Accuracy is ERFA's: about 0.05 arcsec in the optical for zenith distances below 70 deg
//      (eraAtco13 Note 5); refraction uses eraRefco's A tan z + B tan^3 z model.
//   2. ICRS positions are at epoch J2000.0 (TDB), as eraAtco13 expects; propagate catalogues
//      with other epochs (Gaia DR3 is J2016.0) before use.
//   3. observed_to_icrs returns the ICRS astrometric place at the instant (proper motion and
//      parallax are not undone: a zero-motion star round-trips to its catalogue position).
//      ERFA's inverse (eraAtoiq) undoes refraction with two fixed iterations, which leaves up to
//      ~9 mas at 10 deg altitude; InverseMethod::kRefined (the default) adds fixed-point steps
//      against the forward transform so that the round trip closes to < 1 uas; kErfa gives
//      eraAtoc13's numbers exactly.
//   4. Pressure 0 switches refraction off (ERFA's convention); altitudes are then geometric.
#pragma once

#include <erfa.h>

#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/site.hpp"
#include "core/time.hpp"

namespace lvmagp::core {

// Pressure of the ICAO-like standard atmosphere at a height, as ERFA suggests for want of a
// barometer (eraAtco13 Note 9): 1013.25 hPa * exp(-h / (29.3 K/m * 288.15 K)). 773 hPa at LCO.
double standard_pressure_hpa(double height_m);

// Weather and Earth orientation at the instant: what refraction and UT1 need.
struct ObservingConditions {
  // Air pressure at the telescope; 0 switches refraction off. Default: the standard pressure at
  // LCO's 2280 m (standard_pressure_hpa), the only number available without a weather station.
  double pressure_hpa = 773.45;
  // Air temperature at the telescope. Default: 10 C, a typical LCO night.
  double temperature_degc = 10.0;
  // Relative humidity as a fraction in [0, 1] (not percent). Default: 0.2, a dry LCO night.
  double relative_humidity = 0.2;
  // Effective wavelength for refraction. Default: 0.62 um, the middle of the guide cameras'
  // unfiltered response. Above 100 um ERFA switches to its radio refraction model.
  double wavelength_um = 0.62;
  // UT1 - UTC from IERS Bulletin A; |DUT1| < 0.9 s. Default 0 (costs up to 13 arcsec in HA).
  double dut1_s = 0.0;
  // Polar motion (IERS xp, yp). Default 0 (costs < 0.5 arcsec).
  Angle polar_motion_x;
  Angle polar_motion_y;

  // The defaults with the pressure of the site's height (standard_pressure_hpa).
  static ObservingConditions for_site(const Site& site);

  // Pressure in [0, 2000] hPa, temperature in [-150, 200] C (eraRefco's range), humidity in
  // [0, 1], wavelength > 0, |DUT1| < 1 s, polar motion below 1 arcsec; all finite.
  Status validate() const;
};

// A star as a catalogue gives it: ICRS, epoch J2000.0 (Note 2).
struct IcrsStar {
  Angle ra;
  Angle dec;
  double pmra_cosdec_mas_per_yr = 0.0;  // proper motion in RA times cos(Dec), as Gaia and Tycho-2
  double pmdec_mas_per_yr = 0.0;
  double parallax_mas = 0.0;
  double rv_km_s = 0.0;  // radial velocity, positive receding

  // |Dec| <= 90 deg; every field finite.
  Status validate() const;
};

// Directions in the two observed frames, as observed_to_icrs takes them.
struct AzAlt {
  Angle az;   // from north through east
  Angle alt;  // observed (refracted) altitude
};
struct HaDec {
  Angle ha;   // observed hour angle, west positive
  Angle dec;  // observed declination (refracted)
};

// How observed_to_icrs inverts the forward transform (Note 3).
enum class InverseMethod {
  kRefined,  // eraAtoiq, then corrected until the forward transform reproduces the input
  kErfa,     // eraAtoiq + eraAticq as eraAtoc13 does
};

// Where a star is seen from the site at the instant.
struct ObservedPlace {
  Angle az;                 // observed azimuth, [0, 360), N through E
  Angle alt;                // observed altitude, refracted: 90 deg - zenith_distance
  Angle zenith_distance;    // observed (refracted) zenith distance
  Angle ha;                 // observed hour angle, [-180, 180), west positive
  Angle dec;                // observed declination (includes refraction)
  Angle ra_observed;        // observed right ascension, CIO-based (ERFA's "rob"), [0, 360)
  Angle ra_app;             // geocentric apparent RA, equinox-based: CIRS RA - eo, [0, 360)
  Angle dec_app;            // geocentric apparent Dec
  Angle parallactic_angle;  // PA of the zenith from the star, east of north (eraHd2pa)
  // Relative air mass from the observed altitude, Pickering (2002, DIO 12, 3):
  // 1 / sin(h + 244 / (165 + 47 h^1.1)), h in degrees. 1 at the zenith, ~38.7 at the horizon;
  // NaN below it.
  double airmass = 1.0;
  Angle lst;  // local apparent sidereal time of the instant, [0, 360)
};

// Pickering (2002) air mass for an observed (refracted) altitude; NaN for altitudes below 0.
double airmass_pickering2002(Angle observed_altitude);

// The star-independent part of the transform: one instant, one site, one weather.
class ObservationContext {
 public:
  // Builds the context (eraApco13). `time` may be in any scale; it is converted to UTC with the
  // conditions' DUT1. Fails on invalid conditions, a site with |latitude| > 90 deg or a
  // non-finite height, and dates ERFA cannot use.
  static Result<ObservationContext> make(const Time& time, const Site& site,
                                         const ObservingConditions& conditions = {});

  // ICRS -> observed (eraAtciq, eraAtioq, eraHd2pa). Fails on an invalid star.
  Result<ObservedPlace> icrs_to_observed(const IcrsStar& star) const;
  // Observed -> ICRS astrometric place (eraAtoiq "A" or "H", eraAticq), Note 3.
  Result<SkyPosition> observed_to_icrs(const AzAlt& observed,
                                       InverseMethod method = InverseMethod::kRefined) const;
  Result<SkyPosition> observed_to_icrs(const HaDec& observed,
                                       InverseMethod method = InverseMethod::kRefined) const;

  const Time& utc() const { return utc_; }
  const Site& site() const { return site_; }
  const ObservingConditions& conditions() const { return conditions_; }
  // Local apparent sidereal time used by the transform: local Earth rotation angle minus the
  // equation of the origins (equals GAST + longitude; includes polar motion when given).
  Angle local_apparent_sidereal_time() const;
  // Equation of the origins, ERA - GST (ERFA's "eo").
  Angle equation_of_origins() const { return equation_of_origins_; }
  // ERFA's star-independent parameters, for callers that use other ERFA "quick" routines.
  const eraASTROM& astrom() const { return astrom_; }

 private:
  ObservationContext() = default;
  SkyPosition invert(const char* type, double ob1, double ob2, InverseMethod method) const;
  Time utc_;
  Site site_;
  ObservingConditions conditions_;
  eraASTROM astrom_{};
  Angle equation_of_origins_;
};

// One-shot forms (an eraAtco13/eraAtoc13 equivalent): build a context and apply it once.
Result<ObservedPlace> icrs_to_observed(const IcrsStar& star, const Time& time, const Site& site,
                                       const ObservingConditions& conditions = {});
Result<SkyPosition> observed_to_icrs(const AzAlt& observed, const Time& time, const Site& site,
                                     const ObservingConditions& conditions = {},
                                     InverseMethod method = InverseMethod::kRefined);
Result<SkyPosition> observed_to_icrs(const HaDec& observed, const Time& time, const Site& site,
                                     const ObservingConditions& conditions = {},
                                     InverseMethod method = InverseMethod::kRefined);

}  // namespace lvmagp::core
