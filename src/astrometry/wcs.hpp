// astrometry/wcs.hpp: world coordinate systems through wcslib: TAN, optionally with SIP.
//
// Pixel coordinates are FITS pixels, (1, 1) at the centre of the first pixel, everywhere in this
// API. Sky coordinates are ICRS RA/Dec in degrees. A Wcs is a value: copyable (it deep-copies the
// wcsprm), movable, and const methods are safe to call from several threads at once. Failures
// (a header without a celestial WCS, a singular CD matrix, a point off the projection) return a
// core::Error naming the problem.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"
#include "image/image.hpp"

namespace lvmagp::astrometry {

// Simple Imaging Polynomial distortion (Shupe et al. 2005): forward A/B and optionally inverse
// AP/BP, coefficients a[p][q] of u^p v^q for p + q <= order, order 2..9.
struct Sip {
  int order = 0;
  std::vector<std::vector<double>> a, b;  // (order+1) x (order+1), zero above the order
  int inverse_order = 0;
  std::vector<std::vector<double>> ap, bp;
};

// The defining numbers of a gnomonic (TAN) projection.
struct TanParameters {
  double crval_ra_deg = 0.0;   // sky position of the reference pixel
  double crval_dec_deg = 0.0;
  double crpix_x = 0.0;        // reference pixel, FITS convention
  double crpix_y = 0.0;
  std::array<double, 4> cd{};  // CD1_1, CD1_2, CD2_1, CD2_2 in deg/px
};

class Wcs {
 public:
  Wcs();
  ~Wcs();
  Wcs(const Wcs&);
  Wcs& operator=(const Wcs&);
  Wcs(Wcs&&) noexcept;
  Wcs& operator=(Wcs&&) noexcept;

  // A TAN (or TAN-SIP when sip is given) WCS.
  static core::Result<Wcs> tan(const TanParameters& params, const std::optional<Sip>& sip = {});

  // A TAN WCS from a centre, a scale and a PA: the +y axis of the image points towards position
  // angle pa (east of north); parity +1 means east is to the left of north when +y is up (the
  // sky as seen on the sky, det(CD) < 0), -1 the mirror image.
  static core::Result<Wcs> from_pointing(core::SkyPosition centre, double crpix_x, double crpix_y,
                                         double scale_arcsec_per_px, core::Angle pa, int parity);

  // Reads the celestial WCS of a header (CTYPEi, CRVALi, CRPIXi, CDi_j or PCi_j+CDELTi, SIP).
  static core::Result<Wcs> from_header(const image::Header& header);
  // Writes WCSAXES, CTYPE, CUNIT, CRVAL, CRPIX, CD (and A_/B_ SIP cards) into a header.
  void to_header(image::Header& header) const;

  core::Result<core::SkyPosition> pixel_to_sky(double x, double y) const;
  core::Result<std::array<double, 2>> sky_to_pixel(core::SkyPosition sky) const;

  const TanParameters& tan_parameters() const;
  const std::optional<Sip>& sip() const;
  // Mean pixel scale sqrt(|det CD|) in arcsec/px; PA of +y east of north; parity (+1 or -1).
  double scale_arcsec_per_px() const;
  core::Angle position_angle() const;
  int parity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::astrometry
