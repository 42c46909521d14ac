// core/angle.hpp: a plane angle with its unit in the type.
//
// An Angle is made only through from_deg/from_rad/from_arcsec/from_hours, and read through
// deg()/rad()/arcsec()/hours(), so a unit mistake does not compile. It stores radians in a
// double, unwrapped: wrap explicitly with wrap_0_360()/wrap_pm180(). Conventions for the whole
// project: longitude east-positive, position angle (PA) east of north, azimuth from north
// through east (ERFA Note 6). Constexpr and allocation-free; safe to share between threads.
#pragma once

#include <cmath>
#include <numbers>

namespace lvmagp::core {

class Angle {
 public:
  constexpr Angle() = default;

  static constexpr Angle from_rad(double rad) { return Angle(rad); }
  static constexpr Angle from_deg(double deg) { return Angle(deg * kDegToRad); }
  static constexpr Angle from_arcmin(double arcmin) { return Angle(arcmin * kDegToRad / 60.0); }
  static constexpr Angle from_arcsec(double arcsec) { return Angle(arcsec * kDegToRad / 3600.0); }
  static constexpr Angle from_mas(double mas) { return Angle(mas * kDegToRad / 3.6e6); }
  // Hours of right ascension or hour angle: 24 h = 360 deg.
  static constexpr Angle from_hours(double hours) { return Angle(hours * 15.0 * kDegToRad); }

  constexpr double rad() const { return rad_; }
  constexpr double deg() const { return rad_ / kDegToRad; }
  constexpr double arcmin() const { return deg() * 60.0; }
  constexpr double arcsec() const { return deg() * 3600.0; }
  constexpr double mas() const { return deg() * 3.6e6; }
  constexpr double hours() const { return deg() / 15.0; }

  // The same direction in [0, 360) deg.
  Angle wrap_0_360() const {
    double r = std::fmod(rad_, kTwoPi);
    if (r < 0) r += kTwoPi;
    return Angle(r);
  }
  // The same direction in [-180, 180) deg.
  Angle wrap_pm180() const {
    double r = std::fmod(rad_ + std::numbers::pi, kTwoPi);
    if (r < 0) r += kTwoPi;
    return Angle(r - std::numbers::pi);
  }

  double sin() const { return std::sin(rad_); }
  double cos() const { return std::cos(rad_); }
  double tan() const { return std::tan(rad_); }

  constexpr Angle operator-() const { return Angle(-rad_); }
  constexpr Angle operator+(Angle o) const { return Angle(rad_ + o.rad_); }
  constexpr Angle operator-(Angle o) const { return Angle(rad_ - o.rad_); }
  constexpr Angle operator*(double k) const { return Angle(rad_ * k); }
  constexpr Angle operator/(double k) const { return Angle(rad_ / k); }
  constexpr double operator/(Angle o) const { return rad_ / o.rad_; }
  constexpr Angle& operator+=(Angle o) { rad_ += o.rad_; return *this; }
  constexpr Angle& operator-=(Angle o) { rad_ -= o.rad_; return *this; }
  constexpr auto operator<=>(const Angle&) const = default;

 private:
  static constexpr double kDegToRad = std::numbers::pi / 180.0;
  static constexpr double kTwoPi = 2.0 * std::numbers::pi;
  constexpr explicit Angle(double rad) : rad_(rad) {}
  double rad_ = 0.0;
};

constexpr Angle operator*(double k, Angle a) { return a * k; }

// Great-circle separation of two directions given as (longitude, latitude), e.g. (RA, Dec);
// Vincenty's formula, accurate at all separations.
Angle separation(Angle lon1, Angle lat1, Angle lon2, Angle lat2);

// Position angle of direction 2 as seen from direction 1, east of north, in [0, 360).
Angle position_angle(Angle lon1, Angle lat1, Angle lon2, Angle lat2);

// A direction on the sky: RA/Dec (or any longitude/latitude pair) in one value.
struct SkyPosition {
  Angle ra;
  Angle dec;
};

}  // namespace lvmagp::core
