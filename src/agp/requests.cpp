// agp/requests.cpp: the requests of the sequences (agp/acquisition.hpp, agp/guide.hpp): their
// validation, the guide mode's names and the guide log's rows.
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "agp/guide.hpp"
#include "agp/unit_impl.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

bool finite_all(std::initializer_list<double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

bool on_full_frame(std::array<double, 2> pixel) {
  const optics::FullFrame frame;
  return pixel[0] >= 0.5 && pixel[0] <= frame.width_px + 0.5 && pixel[1] >= 0.5 &&
         pixel[1] <= frame.height_px + 0.5;
}

namespace {

// A reference pixel must lie on the full frame the cameras and fibres are placed on.
core::Status check_reference_pixel(const std::optional<std::array<double, 2>>& p, const char* who) {
  if (!p || on_full_frame(*p)) return core::ok();
  return fail(ErrorCode::kOutOfRange,
              fmt::format("{}.reference_pixel ({}, {}) is outside the 5000 x 2000 full frame", who,
                          (*p)[0], (*p)[1]));
}

}  // namespace

std::string_view to_string(GuideMode mode) {
  return mode == GuideMode::kPaper ? "paper" : "full";
}

core::Result<GuideMode> parse_guide_mode(std::string_view s) {
  if (s == "paper") return GuideMode::kPaper;
  if (s == "full") return GuideMode::kFull;
  return fail(ErrorCode::kInvalidArgument,
              fmt::format("guide mode '{}' is not one of paper, full", s));
}

core::Status AcquireRequest::validate() const {
  if (!finite_all({target.ra.deg(), target.dec.deg(), pa_deg, exptime_s, tolerance_arcsec,
                   pa_tolerance_deg}))
    return fail(ErrorCode::kInvalidArgument, "AcquireRequest: every number must be finite");
  if (std::abs(target.dec.deg()) > 90.0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.target Dec {} is outside [-90, 90]", target.dec.deg()));
  if (!(exptime_s > 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.exptime_s {} must be > 0", exptime_s));
  if (max_iterations < 1)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.max_iterations {} must be >= 1", max_iterations));
  if (drift_exposures < 1)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.drift_exposures {} must be >= 1", drift_exposures));
  if (pa_tolerance_deg <= 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.pa_tolerance_deg {} must be > 0", pa_tolerance_deg));
  if (clear_sky_stars < 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquireRequest.clear_sky_stars {} must be >= 0", clear_sky_stars));
  return check_reference_pixel(reference_pixel, "AcquireRequest");
}

core::Status GuideRequest::validate() const {
  if (!finite_all({target.ra.deg(), target.dec.deg(), pa_deg, exptime_s, max_exptime_s,
                   revert_threshold_arcsec, pa_deadband_deg, duration_s, acquire_tolerance_arcsec}))
    return fail(ErrorCode::kInvalidArgument, "GuideRequest: every number must be finite");
  if (std::abs(target.dec.deg()) > 90.0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideRequest.target Dec {} is outside [-90, 90]", target.dec.deg()));
  if (!(exptime_s > 0) || max_exptime_s < exptime_s)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideRequest.exptime_s {} must be > 0 and <= max_exptime_s {}",
                            exptime_s, max_exptime_s));
  if (!(revert_threshold_arcsec > 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideRequest.revert_threshold_arcsec {} must be > 0",
                            revert_threshold_arcsec));
  if (max_iterations < 0 || duration_s < 0 || pa_deadband_deg < 0)
    return fail(ErrorCode::kInvalidArgument,
                "GuideRequest.max_iterations, duration_s and pa_deadband_deg must be >= 0");
  return check_reference_pixel(reference_pixel, "GuideRequest");
}

core::Status GuideOffset::validate() const {
  if (!finite_all({ra_arcsec, dec_arcsec, pa_arcsec, dx_px, dy_px}))
    return fail(ErrorCode::kInvalidArgument, "GuideOffset: every number must be finite");
  if (std::hypot(ra_arcsec, dec_arcsec) > 3600.0 || std::abs(pa_arcsec) > 3600.0)
    return fail(ErrorCode::kOutOfRange,
                fmt::format("GuideOffset ({:.1f}, {:.1f}, PA {:.1f}) arcsec exceeds 3600 arcsec",
                            ra_arcsec, dec_arcsec, pa_arcsec));
  if (std::abs(dx_px) > 2000.0 || std::abs(dy_px) > 2000.0)
    return fail(ErrorCode::kOutOfRange,
                fmt::format("GuideOffset ({:.1f}, {:.1f}) px exceeds 2000 px", dx_px, dy_px));
  return core::ok();
}

std::string guide_log_header() {
  return "iteration,time_unix_s,mode,status,measured,n_matched,ra_deg,dec_deg,pa_deg,scale,"
         "error_ra_arcsec,error_dec_arcsec,error_pa_deg,corrected,corr_ra_arcsec,corr_dec_arcsec,"
         "corr_axis0_arcsec,corr_axis1_arcsec,corr_pa_deg,failed_cameras,note";
}

std::string GuideIteration::csv_row() const {
  std::string failed;
  for (const auto& c : failed_cameras) failed += (failed.empty() ? "" : ";") + c;
  std::string clean_note = note;
  std::replace(clean_note.begin(), clean_note.end(), ',', ';');
  const double t = std::chrono::duration<double>(time.time_since_epoch()).count();
  return fmt::format(
      "{},{:.3f},{},0x{:x},{},{},{:.7f},{:.7f},{:.5f},{:.6f},{:.3f},{:.3f},{:.5f},{},{:.3f},{:.3f},"
      "{:.3f},{:.3f},{:.5f},{},{}",
      iteration, t, to_string(mode), status, measured ? 1 : 0, field.n_matched,
      field.pointing.ra.deg(), field.pointing.dec.deg(), field.pa_deg, scale_arcsec_per_px,
      error_ra_arcsec, error_dec_arcsec, error_pa_deg, corrected ? 1 : 0, correction_ra_arcsec,
      correction_dec_arcsec, correction_axis0_arcsec, correction_axis1_arcsec, correction_pa_deg,
      failed, clean_note);
}

}  // namespace lvmagp::agp
