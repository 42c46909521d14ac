// astrometry/wcs.hpp: world coordinate systems through wcslib: TAN, optionally with SIP.
//
// Pixel coordinates are FITS pixels, (1, 1) at the centre of the first pixel, everywhere in this
// API (wcslib's pixcrd convention too). Sky coordinates are ICRS RA/Dec in degrees, RA returned in
// [0, 360). A Wcs is a value: copyable (it deep-copies the wcsprm with wcssub), movable (a
// moved-from Wcs may only be assigned or destroyed), and its const methods are safe to call from
// several threads at once: wcsset runs once at construction, and each transform holds a per-object
// mutex because wcslib writes scratch arrays inside the wcsprm during a SIP transform (copy the Wcs
// per thread for parallel throughput). Failures (a header without a celestial TAN WCS, a singular
// CD matrix, a point off the projection) return a core::Error naming the problem.
//
// Notes
//  1. Intermediate world coordinates (xi, eta) = CD (x - CRPIX1, y - CRPIX2) in deg: xi points
//     east and eta north at the reference pixel (LONPOLE = 180, written explicitly by to_header;
//     a header with another LONPOLE is refused).
//  2. Parity: +1 is the sky as seen on the sky, east 90 deg counter-clockwise from north (north
//     up, east left when +y is north), det(CD) < 0; -1 is the mirror image, det(CD) > 0.
//  3. Position angle: of the image +y axis, east of north, at the reference pixel:
//     atan2(CD1_2, CD2_2), in [0, 360). from_pointing(..., pa, parity) gives back pa and parity.
//  4. An AIPS-style header (CDELT1 = -s, CDELT2 = s, CROTA2 = rho) is parity +1 with PA = -rho
//     (tested); mind the sign when comparing with tools that report CROTA2 as "the" PA.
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
// AP/BP, coefficients a[p][q] of u^p v^q for p + q <= order, order 2..9, where (u, v) =
// (x - CRPIX1, y - CRPIX2) in FITS pixels and the distorted pixel is (x + f(u, v), y + g(u, v)).
struct Sip {
  int order = 0;
  std::vector<std::vector<double>> a, b;  // (order+1) x (order+1), zero above the order
  int inverse_order = 0;
  std::vector<std::vector<double>> ap, bp;
};

// The defining numbers of a gnomonic (TAN) projection.
struct TanParameters {
  double crval_ra_deg = 0.0;  // sky position of the reference pixel
  double crval_dec_deg = 0.0;
  double crpix_x = 0.0;  // reference pixel, FITS convention
  double crpix_y = 0.0;
  std::array<double, 4> cd{};  // CD1_1, CD1_2, CD2_1, CD2_2 in deg/px
};

class Wcs {
 public:
  // A placeholder: 1 arcsec/px, parity +1, PA 0, RA = Dec = 0 at CRPIX (1, 1).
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
  // sky as seen on the sky, det(CD) < 0), -1 the mirror image (Notes 2, 3). With s the scale in
  // deg/px and p the parity: CD = [[-p s cos pa, s sin pa], [p s sin pa, s cos pa]].
  static core::Result<Wcs> from_pointing(core::SkyPosition centre, double crpix_x, double crpix_y,
                                         double scale_arcsec_per_px, core::Angle pa, int parity);

  // Reads the celestial WCS of a header (CTYPEi, CRVALi, CRPIXi, CDi_j or PCi_j+CDELTi or
  // CDELTi+CROTA2, SIP when CTYPE ends in -SIP) with wcslib's wcspih on the cards' 80-character
  // records. tan_parameters().cd is then the product diag(CDELT) PC whatever the form.
  static core::Result<Wcs> from_header(const image::Header& header);
  // Writes WCSAXES, CTYPE, CUNIT, CRVAL, CRPIX, CD, LONPOLE, RADESYS (and A_/B_/AP_/BP_ SIP cards,
  // non-zero coefficients only) into a header, first erasing any other WCS cards it held (PC,
  // CDELT, CROTA, stale SIP terms), so the header describes exactly this transform.
  void to_header(image::Header& header) const;

  // FITS pixel (x, y) to RA/Dec; SIP (if any) applied. kInvalidArgument for a non-finite pixel.
  core::Result<core::SkyPosition> pixel_to_sky(double x, double y) const;
  // RA/Dec to FITS pixel (x, y); the SIP inverse is wcslib's iterative one (AP/BP only seed it).
  // kOutOfRange for a position 90 deg or more from the tangent point.
  core::Result<std::array<double, 2>> sky_to_pixel(core::SkyPosition sky) const;

  const TanParameters& tan_parameters() const;
  const std::optional<Sip>& sip() const;
  // Mean pixel scale sqrt(|det CD|) in arcsec/px; PA of +y east of north; parity (+1 or -1).
  double scale_arcsec_per_px() const;
  core::Angle position_angle() const;
  int parity() const;

 private:
  struct Impl;
  explicit Wcs(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::astrometry
