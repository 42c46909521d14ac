#include "image/measure.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace lvmagp::image {

core::Status MeasureOptions::validate() const {
  auto bad = [](std::string what) {
    return core::fail(core::ErrorCode::kInvalidArgument, std::move(what));
  };
  if (auto s = fit.validate(); !s) return bad("MeasureOptions.fit: " + s.error().message);
  if (!(fwhm_guess_px >= 0.5 && fwhm_guess_px <= 40))
    return bad(
        fmt::format("MeasureOptions.fwhm_guess_px = {} must be in [0.5, 40]", fwhm_guess_px));
  if (cutout_half_px < 0 || (cutout_half_px > 0 && cutout_half_px < 3) || cutout_half_px > 100)
    return bad(fmt::format("MeasureOptions.cutout_half_px = {} must be 0 (auto) or in [3, 100]",
                           cutout_half_px));
  if (!(moffat_aic_margin >= 0))
    return bad(
        fmt::format("MeasureOptions.moffat_aic_margin = {} must be >= 0", moffat_aic_margin));
  return core::ok();
}

int MeasureOptions::cutout_half() const {
  if (cutout_half_px > 0) return cutout_half_px;
  return std::max(5, int(std::ceil(2.0 * fwhm_guess_px)) + 1);
}

double half_flux_radius(const Cutout& c, double cx, double cy, double background_adu) {
  std::vector<std::pair<double, double>> rf;
  rf.reserve(c.data.size());
  double total = 0.0;
  for (int j = 0; j < c.height; ++j)
    for (int i = 0; i < c.width; ++i) {
      const int k = j * c.width + i;
      if (!c.good[k]) continue;
      const double f = c.data[k] - background_adu;
      rf.emplace_back(std::hypot(i - cx, j - cy), f);
      total += f;
    }
  if (!(total > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  std::sort(rf.begin(), rf.end());
  double cum = 0.0, prev_r = 0.0;
  for (const auto& [r, f] : rf) {
    const double next = cum + f;
    if (next >= 0.5 * total && f > 0) {
      // A pixel's flux is spread over [prev_r, r]: interpolate inside it.
      return prev_r + (r - prev_r) * (0.5 * total - cum) / f;
    }
    cum = next;
    prev_r = r;
  }
  return rf.back().first;
}

namespace {

// Copies the better usable fit into the star's reported values.
void report(Star& s, const Cutout& c, const MeasureOptions& o) {
  const bool g_ok = s.gaussian.usable(), m_ok = s.moffat.usable();
  if (!g_ok && !m_ok) {
    s.flags |= kStarFitFailed;
    return;
  }
  s.flags &= ~std::uint32_t(kStarFitFailed);
  const bool use_moffat = m_ok && (!g_ok || s.moffat.chi2 + o.moffat_aic_margin < s.gaussian.chi2);
  const PsfFit& f = use_moffat ? s.moffat : s.gaussian;
  s.model = use_moffat ? PsfModel::kMoffat : PsfModel::kGaussian;
  s.x_px = f.x_px;
  s.y_px = f.y_px;
  s.x_err_px = f.x_err_px;
  s.y_err_px = f.y_err_px;
  s.flux_adu = f.flux_adu;
  s.flux_err_adu = f.flux_err_adu;
  const PsfFit& fs = g_ok ? s.gaussian : f;
  s.snr = fs.flux_err_adu > 0 ? fs.flux_adu / fs.flux_err_adu : s.detection.snr;
  s.fwhm_px = f.fwhm_px;
  s.fwhm_x_px = f.fwhm_major_px;
  s.fwhm_y_px = f.fwhm_minor_px;
  s.angle_deg = f.angle_deg;
  s.background_adu = f.background_adu;
  s.hfr_px =
      half_flux_radius(c, from_fits(f.x_px) - c.x0, from_fits(f.y_px) - c.y0, f.background_adu);
  s.hfd_px = 2.0 * s.hfr_px;
}

Cutout star_cutout(const ImageF& image, const Background& bkg, const Mask* mask,
                   const Detection& det, const MeasureOptions& o) {
  return make_cutout(image, bkg, mask, det.peak_ix, det.peak_iy, o.cutout_half());
}

// Fits the Moffat from the Gaussian solution (or from the peak when the Gaussian failed).
void fit_moffat_into(Star& s, const Cutout& c, const MeasureOptions& o) {
  PsfStart start{to_fits(s.detection.peak_ix), to_fits(s.detection.peak_iy), o.fwhm_guess_px};
  if (s.gaussian.usable()) {
    // A Gaussian fit reads a beta = 3 Moffat ~10 % wide: start the Moffat 10 % narrower.
    start = PsfStart{s.gaussian.x_px,          s.gaussian.y_px,           0.9 * s.gaussian.fwhm_px,
                     s.gaussian.amplitude_adu, s.gaussian.background_adu, 3.0};
  }
  s.moffat = fit_psf(c, PsfModel::kMoffat, start, o.fit);
  s.flags |= kStarMoffatTried;
  if (!s.moffat.usable()) s.flags |= kStarMoffatFailed;
}

}  // namespace

Star measure_star(const ImageF& image, const Background& bkg, const Mask* mask,
                  const Detection& det, const MeasureOptions& o) {
  Star s;
  s.detection = det;
  s.x_px = det.x_px;
  s.y_px = det.y_px;
  s.flux_adu = det.flux_adu;
  s.snr = det.snr;
  s.peak_adu = det.peak_adu;
  s.background_adu = det.background_adu;
  s.fwhm_px = s.fwhm_x_px = s.fwhm_y_px = std::numeric_limits<double>::quiet_NaN();
  s.hfr_px = s.hfd_px = std::numeric_limits<double>::quiet_NaN();
  s.moffat.model = PsfModel::kMoffat;
  s.moffat.message = "not fitted";
  if (!o.validate()) {
    s.flags |= kStarFitFailed;
    return s;
  }
  const int half = o.cutout_half();
  const Cutout c = star_cutout(image, bkg, mask, det, o);
  if (c.width < 2 * half + 1 || c.height < 2 * half + 1) s.flags |= kStarTruncated;
  if (std::find(c.good.begin(), c.good.end(), 0) != c.good.end()) s.flags |= kStarMasked;
  // Start at the peak pixel: the fit does not need DAOFIND's centroid.
  const PsfStart start{to_fits(det.peak_ix), to_fits(det.peak_iy), o.fwhm_guess_px};
  s.gaussian = fit_psf(c, PsfModel::kGaussian, start, o.fit);
  if (o.fit_moffat) fit_moffat_into(s, c, o);
  report(s, c, o);
  return s;
}

void add_moffat_fit(const ImageF& image, const Background& bkg, const Mask* mask, Star& s,
                    const MeasureOptions& o) {
  if (!s.gaussian.usable() || (s.flags & kStarMoffatTried) || !o.validate()) return;
  const Cutout c = star_cutout(image, bkg, mask, s.detection, o);
  fit_moffat_into(s, c, o);
  report(s, c, o);
}

std::vector<Star> measure_stars(const ImageF& image, const Background& bkg, const Mask* mask,
                                std::span<const Detection> detections, const MeasureOptions& o) {
  std::vector<Star> out;
  out.reserve(detections.size());
  for (const Detection& d : detections) out.push_back(measure_star(image, bkg, mask, d, o));
  return out;
}

}  // namespace lvmagp::image
