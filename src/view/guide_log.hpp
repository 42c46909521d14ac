// view/guide_log.hpp: lvmagp's guide frames written as a PHD2 guide log (log version 2.5), the
// text file PHD2 writes (src/guidinglog.cpp) and PHD2 Log Viewer (phdlogview) reads, so the
// guiding of a night can be browsed, replayed and compared with PHD2 users' tools.
//
// Pure functions of values: no clock, no file, no error. Points with a non-finite time are
// skipped; a point whose offset is not finite is written as a dropped frame. Text is UTF-8, lines
// end in "\n". Thread-safe (no shared state).
//
// Units and signs in the log (PHD2's columns, lvmagp's meaning):
//   - "Mount axes" are the sky's: RA = east on the sky (already dRA cos Dec), Dec = north. The
//     header says so to PHD2's parsers: xAngle = 0.0, yAngle = 90.0, rates 1.000 px/s, parity +/+,
//     so camera and mount coordinates coincide and dx = RARawDistance, dy = DECRawDistance.
//   - Distances are in pixels of the section's pixel scale: arcsec / pixel_scale_arcsec_per_px.
//   - RARawDistance, DECRawDistance: the target star's displacement from the lock position (the
//     guide pixel), east and north. lvmagp's radec_offset is target - measured pointing, which is
//     exactly where the target star sits relative to the pointing, so raw = +radec_offset / scale.
//   - RAGuideDistance, DECGuideDistance: the correction sent after the frame
//     (correction_applied.radec_applied / scale), 0.000 without one. As in PHD2, a guide distance
//     has the sign of the error it removes (PHD2's guideDistanceRA is its guide algorithm's output
//     on the raw distance; the pulse it commands goes the opposite way). lvmagp's radec_applied is
//     the pointing offset sent to the mount, PID output on target - measured: the same sign.
//     So the next raw distance is this one minus the guide distance plus drift, the model
//     phdlogview's drift analysis undoes corrections with (AnalysisWin.cpp).
//   - RADuration, DECDuration: 0 with an empty direction; lvmagp sends offsets, not pulses.
//   - Time: seconds since "Guiding Begins at" (%.3f); StarMass: the frame's n_sources; SNR: 0.00;
//     ErrorCode 0 on a measured frame, DropOptions::error_code on a dropped one.
//   - Frame: lvmagp's frame number (frameno, the AG cameras' sequence number), or the row's
//     1-based position in its section when frameno < 1 (phdlogview reads only rows starting 1-9).
//   - Dates "YYYY-MM-DD HH:MM:SS" are UTC (PHD2 writes local time; the file names no zone).
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "view/observatory_view.hpp"

namespace lvmagp::view {

// A note written as an "INFO: <text>" line before the first row at or after t_unix_s.
struct GuideLogNote {
  double t_unix_s = 0.0;
  std::string text;  // one line; line breaks become spaces
};

// One guide run of one telescope: a "Guiding Begins at" ... "Guiding Ends at" section.
struct GuideLogSection {
  std::string telescope;  // "sci", "spec", "skye", "skyw": profile "lvmagp sci", mount lvm.sci.pwi
  // When guiding began, Unix s (UTC); NaN: the first mode "guide" point's t. Row times count from
  // here. A section with neither is not written.
  double start_unix_s = std::numeric_limits<double>::quiet_NaN();
  // When guiding ended, Unix s; NaN: the last point's t.
  double end_unix_s = std::numeric_limits<double>::quiet_NaN();
  // The AG cameras' scale; not finite or <= 0: "unspecified", and distances stay in arcsec (PHD2
  // and phdlogview then take 1.0). Default 1.009"/px: LVM's 9 um pixels at 1839.8 mm.
  double pixel_scale_arcsec_per_px = 1.009;
  double focal_length_mm = 1839.8;  // LVM telescopes' (f/11.5); <= 0: "unspecified"
  double exposure_s = 5.0;          // the guide exposure; lvmagp's GuideRequest default
  bool corrections_enabled = true;  // "guiding enabled"/"guiding disabled" on the Mount line
  // Pointing when guiding began (lvmpwi's keywords); unknown ones are written as PHD2 does.
  std::optional<double> ra_h, dec_deg, ha_h, alt_deg, az_deg, rotator_deg;
  // The frames in time order. Mode "guide" points are rows; points before the first of them are
  // skipped (the guide command's own acquisition), later mode "acquisition" points become one
  // INFO line per re-acquisition; points of another mode (e.g. "", not yet measured) are skipped.
  std::vector<GuidePoint> points;
  std::vector<GuideLogNote> notes;  // written in time order; non-finite times are skipped
};

struct Phd2LogOptions {
  // The first line's "PHD2 version lvmagp <version>"; the project's VERSION in callers.
  std::string lvmagp_version = "dev";
  // "Log enabled at", Unix s; NaN: the first section's start.
  double log_enabled_unix_s = std::numeric_limits<double>::quiet_NaN();
  // A frame lvmagp did not measure: PHD2's STAR_ERROR (8, src/star.h), which phdlogview counts
  // as a lost star (any code but 0 and 1), and this text (commas and quotes are replaced).
  int drop_error_code = 8;
  std::string drop_text = "lvmagp: not measured";
};

// The whole log: the version line, one section per element (in the given order), then a blank
// line, PHD2's "Log Summary" line and "Log closed at" the last section's end.
std::string phd2_guide_log(const std::vector<GuideLogSection>& sections,
                           const Phd2LogOptions& options = {});

struct GuideRunOptions {
  // Consecutive points further apart than this start a new run, s. Default 60: a guide loop's
  // cycle is its exposure (5-18 s, GuideRequest) plus readout and solve.
  double max_gap_s = 60.0;
  double pixel_scale_arcsec_per_px = 1.009;  // copied into each section (as GuideLogSection)
  double focal_length_mm = 1839.8;
  double exposure_s = 5.0;
};

// A telescope's guide graph cut into runs (sections), oldest first: a run ends at a gap longer
// than max_gap_s; runs without a mode "guide" point are left out. The mount's last reported
// position (devices["mount"]: ra_h, dec_deg, alt_deg, az_deg) goes to the latest run only.
// Note: two guide commands with no gap between them (and a re-acquisition inside one) are one run.
std::vector<GuideLogSection> guide_log_sections(const TelescopeView& telescope,
                                                const GuideRunOptions& options = {});

// "YYYY-MM-DD HH:MM:SS" (UTC, seconds truncated) of a Unix time; "unknown" when not finite.
std::string phd2_date_text(double unix_s);

}  // namespace lvmagp::view
