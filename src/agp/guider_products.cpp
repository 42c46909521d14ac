#include "agp/guider_products.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <system_error>

#include <fmt/format.h>

#include "agp/telescope_unit.hpp"
#include "core/time.hpp"

namespace lvmagp::agp {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// lvmguider writes None for an unknown value; a FITS header cannot hold NaN, so the card is left
// out instead.
void set_finite(image::Header& h, const std::string& key, double v, const std::string& comment) {
  if (std::isfinite(v)) h.set(key, v, comment);
}

bool guiding(const GuideIteration& it) {
  return (it.status & kGuiding) != 0;
}

std::string file_of(const GuideIteration& it, const std::string& camera) {
  for (const auto& c : it.field.cameras)
    if (c.camera == camera) return c.filename;
  return "";
}

int n_solved(const GuideIteration& it) {
  return static_cast<int>(std::count_if(it.field.cameras.begin(), it.field.cameras.end(),
                                        [](const CameraSolution& c) { return c.solved; }));
}

image::FitsColumn col(std::string name, std::string unit, double v) {
  return {std::move(name), std::move(unit), std::vector<double>{v}};
}
image::FitsColumn col(std::string name, std::int64_t v) {
  return {std::move(name), "", std::vector<std::int64_t>{v}};
}
image::FitsColumn col(std::string name, bool v) {
  return {std::move(name), "", std::vector<bool>{v}};
}
image::FitsColumn col(std::string name, std::string v) {
  return {std::move(name), "", std::vector<std::string>{std::move(v)}};
}

}  // namespace

std::string iso_utc(core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return "";
  auto s = time->to_iso(3);
  return s ? *s : "";
}

std::uint64_t guide_frame_number(const GuideIteration& it) {
  std::uint64_t seqno = 0;
  for (const auto& c : it.field.cameras) seqno = std::max(seqno, c.frame_number);
  return seqno;
}

double guide_fwhm_arcsec(const GuideIteration& it, double scale) {
  double sum = 0.0;
  int n = 0;
  for (const auto& c : it.field.cameras) {
    if (std::isfinite(c.fwhm_px) && c.fwhm_px > 0.0) {
      sum += c.fwhm_px;
      ++n;
    }
  }
  return n > 0 && scale > 0.0 ? sum / n * scale : kNaN;
}

std::string guider_frame_name(const std::string& telescope, std::uint64_t seqno) {
  return fmt::format("lvm.{}.guider_{:08d}.fits", telescope, seqno);
}

image::Header guider_primary_header(const GuideIteration& it, const GuiderProductContext& ctx) {
  image::Header h;
  h.set("TELESCOP", ctx.telescope, "Telescope that took the images");
  h.set("GUIDERV", ctx.guider_version, "Version of the guider");
  h.set("FRAMENO", guide_frame_number(it), "Frame number");
  h.set("DATE-OBS", iso_utc(it.time), "Exposure start (UTC)");
  return h;
}

image::Header guider_data_header(const GuideIteration& it, const GuiderProductContext& ctx) {
  image::Header h;
  h.set("GUIDERV", ctx.guider_version, "Version of the guider");
  h.set("TELESCOP", ctx.telescope, "Telescope that took the images");
  h.set("GUIDMODE", guiding(it) ? "guide" : "acquisition", "Acquisition or guiding?");
  h.set("DATE-OBS", iso_utc(it.time), "Exposure start (UTC)");
  h.set("FRAMENO", guide_frame_number(it), "Frame number");
  if (auto f = file_of(it, "east"); !f.empty()) h.set("FILEEAST", f, "AG east camera file");
  if (auto f = file_of(it, "west"); !f.empty()) h.set("FILEWEST", f, "AG west camera file");
  for (const auto& c : it.field.cameras) {
    if (c.filename.empty()) continue;
    const auto dir = std::filesystem::path(c.filename).parent_path().string();
    if (!dir.empty()) h.set("DIRNAME", dir, "Original file directory");
    break;
  }
  h.set("SOLVED", it.field.solved, "Astrometric solution found?");
  h.set("NCAMSOL", n_solved(it), "Number of cameras combined for the WCS");
  h.set("MEASURED", it.measured, "A usable measurement?");
  if (it.field.solved) {
    h.set("RAMEAS", it.field.pointing.ra.deg(), "[deg] Measured RA position (boresight)");
    h.set("DECMEAS", it.field.pointing.dec.deg(), "[deg] Measured Dec position (boresight)");
    h.set("PAMEAS", it.field.pa_deg, "[deg] Position angle from full frame WCS");
  }
  set_finite(h, "OFFRAMEA", it.error_ra_arcsec, "[arcsec] RA measured offset");
  set_finite(h, "OFFDEMEA", it.error_dec_arcsec, "[arcsec] Dec measured offset");
  set_finite(h, "OFFA0MEA", it.correction_axis0_arcsec, "[arcsec] Motor axis 0 measured offset");
  set_finite(h, "OFFA1MEA", it.correction_axis1_arcsec, "[arcsec] Motor axis 1 measured offset");
  set_finite(h, "OFFPAMEA", it.error_pa_deg, "[deg] PA measured offset");
  set_finite(h, "SEPARAT", std::hypot(it.error_ra_arcsec, it.error_dec_arcsec),
             "[arcsec] Separation from the target");
  h.set("CORRAPPL", it.corrected, "Was the correction sent to the telescope?");
  const double on = it.corrected ? 1.0 : 0.0;
  set_finite(h, "RACORR", on * it.correction_ra_arcsec, "[arcsec] RA applied correction");
  set_finite(h, "DECORR", on * it.correction_dec_arcsec, "[arcsec] Dec applied correction");
  set_finite(h, "PACORR", on * it.correction_pa_deg, "[deg] PA applied correction");
  set_finite(h, "AX0CORR", on * it.correction_axis0_arcsec, "[arcsec] Motor axis 0 applied offset");
  set_finite(h, "AX1CORR", on * it.correction_axis1_arcsec, "[arcsec] Motor axis 1 applied offset");
  set_finite(h, "FWHM", guide_fwhm_arcsec(it, ctx.scale_arcsec_per_px),
             "[arcsec] FWHM from sources");
  if (!it.note.empty()) h.set("NOTE", it.note, "Why the iteration measured or sent nothing");
  if (it.field.solved) it.field.wcs.to_header(h);
  return h;
}

std::vector<image::FitsColumn> guider_data_columns(const GuideIteration& it,
                                                   const GuiderProductContext& ctx) {
  const bool solved = it.field.solved;
  const double on = it.corrected ? 1.0 : 0.0;
  std::vector<image::FitsColumn> c;
  c.push_back(col("frameno", static_cast<std::int64_t>(guide_frame_number(it))));
  c.push_back(col("telescope", ctx.telescope));
  c.push_back(col("date_obs", iso_utc(it.time)));
  c.push_back(col("guide_mode", std::string(guiding(it) ? "guide" : "acquisition")));
  c.push_back(col("measured", it.measured));
  c.push_back(col("solved", solved));
  c.push_back(col("n_cameras_solved", static_cast<std::int64_t>(n_solved(it))));
  c.push_back(col("fwhm", "arcsec", guide_fwhm_arcsec(it, ctx.scale_arcsec_per_px)));
  c.push_back(col("ra", "deg", solved ? it.field.pointing.ra.deg() : kNaN));
  c.push_back(col("dec", "deg", solved ? it.field.pointing.dec.deg() : kNaN));
  c.push_back(col("pa", "deg", solved ? it.field.pa_deg : kNaN));
  c.push_back(col("ra_off", "arcsec", it.error_ra_arcsec));
  c.push_back(col("dec_off", "arcsec", it.error_dec_arcsec));
  c.push_back(col("pa_off", "deg", it.error_pa_deg));
  c.push_back(col("axis0_off", "arcsec", it.correction_axis0_arcsec));
  c.push_back(col("axis1_off", "arcsec", it.correction_axis1_arcsec));
  c.push_back(col("separation", "arcsec", std::hypot(it.error_ra_arcsec, it.error_dec_arcsec)));
  c.push_back(col("applied", it.corrected));
  c.push_back(col("ax0_applied", "arcsec", on * it.correction_axis0_arcsec));
  c.push_back(col("ax1_applied", "arcsec", on * it.correction_axis1_arcsec));
  c.push_back(col("ra_applied", "arcsec", on * it.correction_ra_arcsec));
  c.push_back(col("dec_applied", "arcsec", on * it.correction_dec_arcsec));
  c.push_back(col("rot_applied", "deg", on * it.correction_pa_deg));
  c.push_back(col("file_east", file_of(it, "east")));
  c.push_back(col("file_west", file_of(it, "west")));
  return c;
}

core::Result<std::string> write_guider_frame(const std::string& dir, const GuideIteration& it,
                                             const GuiderProductContext& ctx) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return core::fail(core::ErrorCode::kIo,
                      "guider products directory '" + dir + "': " + ec.message());
  }
  const std::string path =
      (std::filesystem::path(dir) / guider_frame_name(ctx.telescope, guide_frame_number(it)))
          .string();
  if (auto st =
          image::write_fits_table(path, guider_primary_header(it, ctx), "GUIDERDATA",
                                  guider_data_header(it, ctx), guider_data_columns(it, ctx), true);
      !st) {
    return tl::unexpected(st.error());
  }
  return path;
}

image::Header proc_update_cards(const CameraSolution& camera, const GuiderProductContext& ctx) {
  image::Header h;
  h.set("GUIDERV", ctx.guider_version, "Version of the guider");
  h.set("SOLVED", camera.solved && camera.wcs.has_value(), "Was an astrometric solution found?");
  h.set("WCSMODE", camera.solved ? camera.wcs_mode : std::string("none"),
        "Method for fitting the astrometric solution");
  if (std::isfinite(camera.fwhm_px) && camera.fwhm_px > 0.0 && ctx.scale_arcsec_per_px > 0.0)
    h.set("FWHM", camera.fwhm_px * ctx.scale_arcsec_per_px, "[arcsec] FWHM from sources");
  if (camera.solved && camera.wcs) {
    h.set("PA", camera.wcs->position_angle().wrap_0_360().deg(), "[deg] Position angle from WCS");
    camera.wcs->to_header(h);
  }
  return h;
}

}  // namespace lvmagp::agp
