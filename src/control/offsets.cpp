#include "control/offsets.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace lvmagp::control {

namespace {

bool finite(double a, double b) {
  return std::isfinite(a) && std::isfinite(b);
}

core::Status check_direction(const optics::Vector3& direction) {
  if (!direction.allFinite() || direction.norm() < 1e-9) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "pointing direction must be a finite, non-zero vector");
  }
  return core::ok();
}

}  // namespace

core::Status ImageOrientation::validate() const {
  if (!(std::isfinite(scale_arcsec_per_px) && scale_arcsec_per_px > 0.0)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "scale_arcsec_per_px is " +
                                                             std::to_string(scale_arcsec_per_px) +
                                                             ", must be finite and > 0");
  }
  if (!std::isfinite(pa.rad())) {
    return core::fail(core::ErrorCode::kInvalidArgument, "pa must be finite");
  }
  if (parity != 1 && parity != -1) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "parity is " + std::to_string(parity) + ", must be +1 or -1");
  }
  return core::ok();
}

core::Result<SkyOffset> pixel_to_sky_offset(const PixelOffset& d, const ImageOrientation& o) {
  if (auto st = o.validate(); !st) return tl::unexpected(st.error());
  if (!finite(d.dx_px, d.dy_px)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "pixel offset must be finite");
  }
  // The CD matrix of astrometry::Wcs::from_pointing: +x points to PA (pa - 90 * parity).
  const double s = o.scale_arcsec_per_px, c = o.pa.cos(), sn = o.pa.sin();
  const double p = o.parity;
  return SkyOffset{s * (-p * c * d.dx_px + sn * d.dy_px), s * (p * sn * d.dx_px + c * d.dy_px)};
}

core::Result<PixelOffset> sky_to_pixel_offset(const SkyOffset& d, const ImageOrientation& o) {
  if (auto st = o.validate(); !st) return tl::unexpected(st.error());
  if (!finite(d.ra_arcsec, d.dec_arcsec)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "sky offset must be finite");
  }
  // The matrix above is s times an orthogonal matrix of determinant -p: its inverse is its
  // transpose over s.
  const double s = o.scale_arcsec_per_px, c = o.pa.cos(), sn = o.pa.sin();
  const double p = o.parity;
  return PixelOffset{(-p * c * d.ra_arcsec + p * sn * d.dec_arcsec) / s,
                     (sn * d.ra_arcsec + c * d.dec_arcsec) / s};
}

core::Result<double> ra_coordinate_offset_arcsec(const SkyOffset& d, core::Angle dec) {
  if (!finite(d.ra_arcsec, dec.rad())) {
    return core::fail(core::ErrorCode::kInvalidArgument, "offset and Dec must be finite");
  }
  if (std::abs(dec.cos()) < 1e-9) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "the RA coordinate offset is undefined at the pole (Dec " +
                          std::to_string(dec.deg()) + " deg)");
  }
  return d.ra_arcsec / dec.cos();
}

core::Result<Eigen::Matrix2d> axes_per_sky_jacobian(const optics::Siderostat& siderostat,
                                                    const optics::Vector3& direction,
                                                    core::Angle latitude) {
  if (auto st = check_direction(direction); !st) return tl::unexpected(st.error());
  // axes_for checks the singular point; its angles are not needed, only the fixed axes.
  if (auto axes = siderostat.axes_for(direction); !axes) return tl::unexpected(axes.error());
  const optics::Vector3 s = direction.normalized();
  const optics::Vector3 pole = optics::north_celestial_pole(latitude);
  if (std::abs(s.dot(pole)) > 1.0 - 1e-12) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "east/north are undefined at the celestial pole itself");
  }
  const optics::SkyBasis basis = optics::sky_basis(s, latitude);
  // Fixed mount axes (optics/siderostat.hpp): polar axis p (horizontal, at the polar-axis
  // azimuth), axis1 at home b0 = p x up; axis0 = atan2(s.b0, s.up), axis1 = asin(-s.p).
  const optics::Vector3 p = optics::direction_from_altaz(siderostat.geometry().polar_axis_azimuth,
                                                         core::Angle::from_deg(0.0));
  const optics::Vector3 up(0.0, 0.0, 1.0);
  const optics::Vector3 b0 = p.cross(up);
  const double su = s.dot(up), sb = s.dot(b0), sp = s.dot(p);
  const double cos2_a1 = su * su + sb * sb;  // = 1 - (s.p)^2
  Eigen::Matrix2d j;
  const optics::Vector3 dirs[2] = {basis.east, basis.north};
  for (int k = 0; k < 2; ++k) {
    const optics::Vector3& ds = dirs[k];
    j(0, k) = (su * ds.dot(b0) - sb * ds.dot(up)) / cos2_a1;
    j(1, k) = -ds.dot(p) / std::sqrt(std::max(1e-300, 1.0 - sp * sp));
  }
  return j;
}

core::Result<AxisOffset> sky_to_axis_offset(const optics::Siderostat& siderostat,
                                            const optics::Vector3& direction, core::Angle latitude,
                                            const SkyOffset& d) {
  if (!finite(d.ra_arcsec, d.dec_arcsec)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "sky offset must be finite");
  }
  auto j = axes_per_sky_jacobian(siderostat, direction, latitude);
  if (!j) return tl::unexpected(j.error());
  const Eigen::Vector2d a = *j * Eigen::Vector2d(d.ra_arcsec, d.dec_arcsec);
  return AxisOffset{a[0], a[1]};
}

core::Result<SkyOffset> axis_to_sky_offset(const optics::Siderostat& siderostat,
                                           const optics::Vector3& direction, core::Angle latitude,
                                           const AxisOffset& d) {
  if (!finite(d.axis0_arcsec, d.axis1_arcsec)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "axis offset must be finite");
  }
  auto j = axes_per_sky_jacobian(siderostat, direction, latitude);
  if (!j) return tl::unexpected(j.error());
  if (std::abs(j->determinant()) < 1e-12) {
    return core::fail(core::ErrorCode::kOutOfRange, "axis Jacobian is singular here");
  }
  const Eigen::Vector2d s = j->inverse() * Eigen::Vector2d(d.axis0_arcsec, d.axis1_arcsec);
  return SkyOffset{s[0], s[1]};
}

core::Result<optics::Vector3> observed_direction(const core::ObservationContext& context,
                                                 core::SkyPosition icrs) {
  core::IcrsStar star;
  star.ra = icrs.ra;
  star.dec = icrs.dec;
  auto place = context.icrs_to_observed(star);
  if (!place) return tl::unexpected(place.error());
  return optics::direction_from_altaz(place->az, place->alt);
}

core::Result<AxisOffset> sky_to_axis_offset(const optics::Siderostat& siderostat,
                                            const core::ObservationContext& context,
                                            core::SkyPosition pointing, const SkyOffset& d) {
  auto direction = observed_direction(context, pointing);
  if (!direction) return tl::unexpected(direction.error());
  return sky_to_axis_offset(siderostat, *direction, context.site().latitude, d);
}

core::Result<core::Angle> kmirror_turn_for_pa_error(core::Angle pa_error,
                                                    int parity_after_kmirror) {
  if (parity_after_kmirror != 1 && parity_after_kmirror != -1) {
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        "parity_after_kmirror is " + std::to_string(parity_after_kmirror) + ", must be +1 or -1");
  }
  if (!std::isfinite(pa_error.rad())) {
    return core::fail(core::ErrorCode::kInvalidArgument, "pa_error must be finite");
  }
  return pa_error.wrap_pm180() / (2.0 * parity_after_kmirror);
}

}  // namespace lvmagp::control
