// astrometry/fit_tan.hpp: gnomonic projection and the least-squares TAN(-SIP) fit of matched stars.
//
// TangentPlane projects ICRS RA/Dec (deg) onto the gnomonic plane at a tangent point: xi towards
// east, eta towards north, in degrees (wcs.hpp Note 1). fit_tan fits CRVAL and CD (and SIP A/B
// up to order 3) to pairs of FITS pixel (x, y) and RA/Dec with CRPIX fixed, rejecting outliers
// by iterated clipping at clip_sigma robust sigmas (1.4826 MAD). Pure functions of their inputs;
// thread-safe. Errors: too few points for the model, a degenerate (collinear) point set.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "astrometry/wcs.hpp"
#include "core/result.hpp"

namespace lvmagp::astrometry {

class TangentPlane {
 public:
  TangentPlane() = default;
  TangentPlane(double ra0_deg, double dec0_deg);
  // False when the point is 90 deg or more from the tangent point (xi/eta undefined).
  bool sky_to_plane(double ra_deg, double dec_deg, double& xi_deg, double& eta_deg) const;
  void plane_to_sky(double xi_deg, double eta_deg, double& ra_deg, double& dec_deg) const;
  double ra0_deg() const { return ra0_deg_; }
  double dec0_deg() const { return dec0_deg_; }

 private:
  double ra0_deg_ = 0.0, dec0_deg_ = 0.0;
  double sin_dec0_ = 0.0, cos_dec0_ = 1.0;
};

// A TAN model in plain numbers for hot loops (no wcslib, no lock): (xi, eta) = CD (x - crpix) +
// offset on the plane at `plane`; offset is 0 for a fitted model (the tangent point is CRVAL).
struct TanModel {
  TangentPlane plane;
  double crpix_x = 0.0, crpix_y = 0.0;
  std::array<double, 4> cd{};  // CD1_1, CD1_2, CD2_1, CD2_2, deg/px
  double offset_xi_deg = 0.0, offset_eta_deg = 0.0;

  void pixel_to_sky(double x, double y, double& ra_deg, double& dec_deg) const;
  bool sky_to_pixel(double ra_deg, double dec_deg, double& x, double& y) const;
  TanParameters tan_parameters() const;  // requires offset == 0
};

struct FitPoint {
  double x_px = 0.0;  // FITS pixel
  double y_px = 0.0;
  double ra_deg = 0.0;
  double dec_deg = 0.0;
};

struct TanFitOptions {
  // Fixed reference pixel (FITS), normally the image centre ((W + 1) / 2, (H + 1) / 2).
  double crpix_x = 800.5;
  double crpix_y = 550.5;
  // Image size, used to fit the SIP inverse (AP/BP) over the frame. Only read when sip_order > 0.
  int width_px = 1600;
  int height_px = 1100;
  // 0 (pure TAN), 2 or 3. Needs at least 3 + (terms of orders 2..sip_order) points per axis.
  int sip_order = 0;
  // Starting tangent point; the fit iterates CRVAL from here (the first point when absent).
  std::optional<core::SkyPosition> crval_guess;
  // Outlier rejection: drop points beyond max(clip_sigma * robust sigma, min_clip_arcsec) and
  // refit, at most max_clip_rounds times. clip_sigma <= 0 disables rejection.
  double clip_sigma = 3.0;
  double min_clip_arcsec = 0.5;
  int max_clip_rounds = 5;
};

struct TanFit {
  TanModel model;                       // the linear part (CRVAL, CD), offset 0
  std::optional<Sip> sip;               // when sip_order > 0
  std::vector<double> residual_arcsec;  // per input point, under the final model
  std::vector<bool> inlier;             // per input point
  int n_inliers = 0;
  double rms_arcsec = 0.0;  // over the inliers

  // The Wcs of the fit (wcslib, SIP included).
  core::Result<Wcs> wcs() const;
};

// Minimum number of points fit_tan needs for a SIP order (3 for pure TAN).
int min_points_for_sip_order(int sip_order);

core::Result<TanFit> fit_tan(std::span<const FitPoint> points, const TanFitOptions& options);

}  // namespace lvmagp::astrometry
