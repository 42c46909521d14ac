// control/offsets.hpp: pixel offsets <-> sky offsets (paper Eqs. 1-2), sky offsets <-> siderostat
// axis offsets, and the K-mirror turn that removes a PA error.
//
// Sky offsets are on-sky arcsec: ra_arcsec towards east (already dRA * cos Dec, what
// devices::MountOffset::ra_arcsec takes), dec_arcsec towards north. Pixel offsets are in the
// image axes (x, y), any pixel grid (camera or full frame) with a uniform scale. PA is east of
// north of the image +y axis; parity as astrometry/wcs.hpp (+1: east 90 deg counter-clockwise
// from north, det CD < 0). Axis angles are geometric (optics/siderostat.hpp); an axis offset adds
// to them (as lvmpwi's axis0/axis1 add_arcsec). Pure functions; thread-safe; core::Error on
// non-finite input or at the siderostat's singular point.
// Notes:
//   1. Paper Eqs. 1-2 are the parity -1 case of pixel_to_sky_offset: with theta the sensor PA,
//      dRA = s (dX cos theta + dY sin theta), dDec = s (-dX sin theta + dY cos theta). The paper
//      prints a factor cos(Dec) in Eq. 1; an offset of s * |d| arcsec on the sky is a change of RA
//      *coordinate* of that divided by cos(Dec) (ra_coordinate_offset_arcsec), so the factor is
//      read as a typo and the on-sky form is used here.
//   2. pixel_to_sky_offset gives the sky vector spanned by a pixel vector (sky at p + d minus sky
//      at p). A star that moved on the detector by d means the pointing moved by MINUS that.
//   3. The axis Jacobian ignores the change of refraction across the offset (< 0.1 % of the
//      offset above 20 deg altitude).
#pragma once

#include <Eigen/Core>

#include "core/angle.hpp"
#include "core/observed.hpp"
#include "core/result.hpp"
#include "optics/siderostat.hpp"

namespace lvmagp::control {

// An on-sky offset, arcsec: east (dRA cos Dec) and north.
struct SkyOffset {
  double ra_arcsec = 0.0;
  double dec_arcsec = 0.0;
};

// An offset in image pixels.
struct PixelOffset {
  double dx_px = 0.0;
  double dy_px = 0.0;
};

// The orientation and scale of an image on the sky (what a TAN WCS's CD matrix says).
struct ImageOrientation {
  double scale_arcsec_per_px = 1.009;  // LVM guide camera: 9 um at 8.92 um/arcsec
  core::Angle pa;                      // PA of +y, east of north
  int parity = +1;                     // +1 or -1 (Note 1: the paper's Eqs. 1-2 are parity -1)

  // scale > 0 and finite; parity +1 or -1.
  core::Status validate() const;
};

// Eqs. 1-2 generalised to both parities (Note 1): the sky vector spanned by a pixel vector.
core::Result<SkyOffset> pixel_to_sky_offset(const PixelOffset& d, const ImageOrientation& o);
// The inverse of pixel_to_sky_offset.
core::Result<PixelOffset> sky_to_pixel_offset(const SkyOffset& d, const ImageOrientation& o);

// The change of the RA coordinate for an on-sky offset: ra_arcsec / cos(dec). Fails within
// 1e-9 rad of a pole.
core::Result<double> ra_coordinate_offset_arcsec(const SkyOffset& d, core::Angle dec);

// Offsets along the siderostat's axes, arcsec (geometric = mechanical: the offsets are constant).
struct AxisOffset {
  double axis0_arcsec = 0.0;
  double axis1_arcsec = 0.0;
};

// d(axis0, axis1) / d(east, north) at a pointing direction (local horizontal frame, observed),
// analytic from the axis relations of optics::Siderostat::axes_for. Fails like axes_for (the
// singular point), or at the celestial pole (north undefined).
core::Result<Eigen::Matrix2d> axes_per_sky_jacobian(const optics::Siderostat& siderostat,
                                                    const optics::Vector3& direction,
                                                    core::Angle latitude);

// The axis offsets that move the pointing at `direction` by `d` on the sky (first order; for
// offsets of a few arcmin the second-order error is below 0.01 arcsec), and back.
core::Result<AxisOffset> sky_to_axis_offset(const optics::Siderostat& siderostat,
                                            const optics::Vector3& direction, core::Angle latitude,
                                            const SkyOffset& d);
core::Result<SkyOffset> axis_to_sky_offset(const optics::Siderostat& siderostat,
                                           const optics::Vector3& direction, core::Angle latitude,
                                           const AxisOffset& d);

// The observed (refracted) direction of an ICRS position at the context's instant and site, in
// the local horizontal frame (x east, y north, z up): what the siderostat points at.
core::Result<optics::Vector3> observed_direction(const core::ObservationContext& context,
                                                 core::SkyPosition icrs);

// sky_to_axis_offset for an ICRS pointing at the context's instant (observed_direction first).
core::Result<AxisOffset> sky_to_axis_offset(const optics::Siderostat& siderostat,
                                            const core::ObservationContext& context,
                                            core::SkyPosition pointing, const SkyOffset& d);

// The K-mirror mechanical turn that removes a PA error of the field leaving it: pa_error =
// measured PA - wanted PA (of +y, east of north); parity_after_kmirror is the parity of the image
// after the K-mirror (the full-frame WCS's parity). The image turns by twice the mirror angle, and
// a counter-clockwise image turn lowers the PA of a parity +1 image (raises it for -1), so
// delta = pa_error / (2 * parity). Fails on a parity other than +-1.
core::Result<core::Angle> kmirror_turn_for_pa_error(core::Angle pa_error, int parity_after_kmirror);

}  // namespace lvmagp::control
