// agp/guide.hpp: the guide loop (Reqs. 10, 12, 13) as a state value and pure steps.
//
// TelescopeUnit::guide (agp/telescope_unit.hpp) runs, per frame: take the requests made while
// guiding (guide_take_offset, guide_take_pixel); re-acquire when the state asks (guide_reacquire_
// request, guide_acquired); expose every camera; solve or track each camera; on the first frame
// after an acquisition set the reference (guide_set_reference); measure the error (guide_measure_
// full / guide_measure_paper); plan the correction (guide_plan: drift feed-forward, PIDs,
// deadbands, the revert rule); apply it (the mount offset, the K-mirror) and book what the devices
// did (guide_offset_applied, guide_pa_applied). Every rule lives in these steps; the coroutine
// only sequences the devices.
//
// Modes. full: per camera, the frame's stars are matched to the catalog through that camera's
// previous WCS, all matches go to the full frame and control::solve_guide fits translation,
// rotation and scale against the reference WCS (the target at the reference pixel, the wanted
// PA). paper: the image::find_stars selection of each camera on the reference frame (the paper's
// 3 isolated bright stars) is re-found in search boxes; a frame whose fluxes changed by more than
// thresholds.max_flux_change_fraction is rejected; the triangle centroid's shift is corrected
// through Eqs. 1-2. In both, stars lost pause the corrections (kPaused) until the field is
// identified again.
//
// Units: errors and corrections on-sky arcsec (east = dRA cos Dec, north) with the sign of the
// correction (target - measured), PA deg; pixels FITS full-frame. Pure functions over the state:
// no clock (times are passed in), no device; thread-safe on distinct states.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "agp/acquisition.hpp"
#include "astrometry/tracking.hpp"
#include "control/drift.hpp"
#include "control/guide_solution.hpp"
#include "control/offsets.hpp"
#include "control/pid.hpp"
#include "core/config.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::agp {

enum class GuideMode {
  kPaper,  // 3 isolated bright stars per camera, 30x30 windows, triangle centroid (paper Sec. 4)
  kFull,   // all good stars of all cameras matched to the catalog, RA/Dec/PA/scale every frame
};
std::string_view to_string(GuideMode mode);                    // "paper" | "full"
core::Result<GuideMode> parse_guide_mode(std::string_view s);  // kInvalidArgument otherwise

struct GuideRequest {
  core::SkyPosition target;  // ICRS
  double pa_deg = 0.0;
  GuideMode mode = GuideMode::kFull;
  // > 0; grown by GuideLoopOptions::exptime_growth (up to max_exptime_s) while the reference
  // field does not solve.
  double exptime_s = 5.0;
  double max_exptime_s = 18.0;  // lvmguider
  // Acquire first (iterations until acquire_tolerance_arcsec) before guiding. Default true.
  bool acquire = true;
  // The first acquisition slews the mount and starts the K-mirror first. false: the mount and
  // K-mirror are where somebody else put them (lvmgort slews before it sends guide). Default true.
  bool slew = true;
  // The separation at which the first acquisition hands over to guiding, arcsec (lvmguider's
  // guide_tolerance); <= 0: the config's acquisition tolerance. Default 0.
  double acquire_tolerance_arcsec = 0.0;
  OffsetAxes offset_axes = OffsetAxes::kRaDec;
  std::optional<std::array<double, 2>> reference_pixel;  // default as AcquireRequest
  std::string fiber;
  // Full mode: revert to acquisition above this error, arcsec (lvmguider 2).
  double revert_threshold_arcsec = 2.0;
  // Full mode: correct the PA with the K-mirror when |error| exceeds this, deg. Default 0.002.
  double pa_deadband_deg = 0.002;
  bool apply_corrections = true;
  // Stop after this many iterations (0 = until stop()) or this much clock time (0 = no limit).
  int max_iterations = 0;
  double duration_s = 0.0;

  core::Status validate() const;
};

// The constants of the guide loop (UnitOptions::guide).
struct GuideLoopOptions {
  // The PIDs per axis (lvmguider's config `pid`: Kp 0.99 translation, 0.9 rotation).
  control::GuidePidOptions pid;
  // Feed-forward of the unguided drift (LVM: ~0.1-0.3"/s, linear over minutes), exponentially
  // smoothed so each correction leads it by one frame cycle: smoothing 0.3 weighs the newest
  // frame pair's velocity; pairs closer than 0.5 s are noise.
  control::DriftOptions drift{0.3, 0.5};
  // Full mode: matched star pairs over all cameras needed for a measurement, >= 3 (the guide
  // fit's rotation and scale need more than a translation). Default 6.
  int min_pairs = 6;
  // Factor on the exposure time while the reference field does not solve, >= 1. Default 1.5.
  double exptime_growth = 1.5;
  // The axes' error the mount waits for after a guide offset, arcsec (lvmguider's
  // offset.axis_error). Default 1.
  double offset_axis_error_arcsec = 1.0;
  // The next frame's middle before a frame cycle is known: the offset's settling plus half an
  // exposure after now, s, >= 0. Default 1 (a small offset settles in 0-1 s).
  double first_cycle_settle_s = 1.0;
  // A frame cycle shorter than this is not one (the drift is led from now instead), s. Default 0.5.
  double min_cycle_s = 0.5;
  // Re-acquisition while guiding (an error above the revert threshold, a new pixel or offset):
  // back inside the guide loop's reach quickly; the guide loop then holds position and PA.
  // Tolerance = this x revert_threshold_arcsec (default 0.5), PA tolerance = this x the
  // acquisition's (default 10), at most this many corrections (default 2).
  double reacquire_tolerance_fraction = 0.5;
  double reacquire_pa_tolerance_factor = 10.0;
  int reacquire_max_iterations = 2;
  // Escalation instead of a silent pause: this many frames in a row without a measurement
  // (stars lost, the reference unsolved, every camera failed) re-acquire, >= 1 (default 3);
  // after max_reacquisitions_in_a_row re-acquisitions in a row with no frame held inside the
  // revert threshold, the next one is not made: the guide ends with kNotConverged and the reason,
  // >= 1 (default 3).
  int max_unmeasured_frames = 3;
  int max_reacquisitions_in_a_row = 3;
  // Clouds: a frame on which every camera that answered (and measured since the reference)
  // detects fewer than cloud_star_fraction of the stars of its clearest measured frame since the
  // reference is clouded, in (0, 1) (default 0.25). The loop then keeps its reference, WCS and
  // catalog stars and goes on exposing (PAUSED), so that the first clear frame measures and
  // corrects; it does not re-acquire (a field without stars cannot be acquired) and the frame
  // does not count towards max_unmeasured_frames. Meanwhile the drift is fed forward from the
  // last velocity measured (cloud_feed_forward, default true), so the field stays inside the
  // revert threshold through a passing cloud. After max_cloud_wait_s of clouds in a row the guide
  // ends, kNotConverged (> 0, default 1800: a cloud bank the operator should see).
  double cloud_star_fraction = 0.25;
  bool cloud_feed_forward = true;
  double max_cloud_wait_s = 1800.0;
  // Frames on which no camera delivered a frame (hung, disconnected or paused cameras, frames
  // that could not be written) wait, exposing every frame time, with the drift fed forward as
  // under clouds: a re-acquisition needs frames too, and the next exposure is the probe. After
  // max_blind_wait_s of them in a row the guide ends, kUnavailable, with the cameras' errors
  // (> 0, default 600: a fault the operator must clear).
  double max_blind_wait_s = 600.0;
  // A re-acquisition that fails on a device (kUnavailable or kTimeout: disconnected, not
  // answering) is made again after a back-off of one exposure time, doubling each time up to
  // retry_backoff_max_exptimes exposure times, at most max_device_retries times in a row (then
  // the guide ends with that error). >= 0 (default 6) and >= 1 (default 8).
  int max_device_retries = 6;
  double retry_backoff_max_exptimes = 8.0;
  // During a back-off the mount and K-mirror are asked for their status this often (or every
  // exposure time, when shorter), s > 0: the first answer after they failed ends the wait.
  double device_probe_s = 1.0;
  // Tracking refits (astrometry/tracking.hpp): a refit is a chance alignment when its RMS exceeds
  // the larger of tracking.max_rms_arcsec and tracking_rms_factor x the RMS of the camera's
  // last fresh solve, so defocused or blurred stars (centroid errors of 1-2") are still tracked.
  // A rejected refit solves that camera afresh. Factor >= 1, default 3.
  astrometry::TrackingOptions tracking;
  double tracking_rms_factor = 3.0;

  core::Status validate() const;  // kInvalidArgument naming the field
};

// What the unit did with one guide frame.
struct GuideIteration {
  std::uint64_t iteration = 0;
  core::TimePoint time{};  // exposure start
  GuideMode mode = GuideMode::kFull;
  std::uint32_t status = 0;  // GuiderStatus bits during the iteration
  bool measured = false;     // a usable measurement (else paused or failed, see note)
  std::string note;          // "stars lost: corrections paused", "camera west: ...", ...
  FieldSolution field;       // full mode; paper mode fills pointing-free fields only
  // Measured error: where the target lies with respect to the reference pixel, on sky arcsec
  // (target - measured pointing), and the PA error, deg.
  double error_ra_arcsec = 0.0, error_dec_arcsec = 0.0, error_pa_deg = 0.0;
  double scale_arcsec_per_px = 0.0;  // full mode
  // Applied corrections.
  bool corrected = false;
  double correction_ra_arcsec = 0.0, correction_dec_arcsec = 0.0;
  double correction_axis0_arcsec = 0.0, correction_axis1_arcsec = 0.0;
  double correction_pa_deg = 0.0;
  std::vector<std::string> failed_cameras;
  // One CSV row (guide_log_header() names the columns).
  std::string csv_row() const;
};
std::string guide_log_header();

struct GuideSummary {
  std::uint64_t iterations = 0;
  std::uint64_t measured = 0;
  std::uint64_t reacquisitions = 0;
  double rms_ra_arcsec = 0.0, rms_dec_arcsec = 0.0, rms_pa_deg = 0.0;  // of measured errors
  // Clock time of the frames that measured nothing and of the re-acquisitions, s.
  double seconds_not_guiding = 0.0;
  std::uint64_t clouded_frames =
      0;                   // frames judged clouded (GuideLoopOptions::cloud_star_fraction)
  std::string end_reason;  // "stopped", "max iterations", "duration"
};

// An offset requested while guiding (Req. 10), applied at the next iteration: it moves the
// reference (target stays), so the guide loop then holds the new position.
struct GuideOffset {
  double ra_arcsec = 0.0, dec_arcsec = 0.0;  // on sky
  double pa_arcsec = 0.0;                    // PA, arcsec
  double dx_px = 0.0, dy_px = 0.0;           // full-frame pixels (reference pixel moves)
  core::Status validate() const;             // finite, |on-sky| <= 3600", |px| <= 2000
};

// --- the loop as a state and steps ------------------------------------------------------------

// What the steps read of the unit; fixed for one guide.
struct GuideContext {
  std::span<const optics::CameraPlacement> placements;  // in camera order
  bool has_kmirror = false;
  core::ThresholdsConfig thresholds;  // paper mode: search box, flux change, correction threshold
  GuideLoopOptions options;
};

// Paper mode: one camera's registered stars (camera pixels).
struct RegisteredStars {
  int camera = -1;
  std::vector<control::GuideStar> stars;
};

// What the guide loop carries between frames.
struct GuideState {
  GuideState(const GuideRequest& request, const GuideLoopOptions& options,
             std::array<double, 2> reference_pixel, std::size_t n_cameras);

  core::SkyPosition target;     // moved by sky offsets
  double wanted_pa_deg = 0.0;   // moved by PA offsets
  std::array<double, 2> ref{};  // reference pixel, moved by pixel offsets
  double exptime_s = 0.0;
  bool need_acquire = false;
  bool have_reference = false;  // set on the first solved frame after an acquisition
  // Per camera: the last WCS (tracking) and the catalog stars it is tracked against.
  std::vector<std::optional<astrometry::Wcs>> camera_wcs;
  std::vector<std::optional<astrometry::TrackingReference>> camera_reference;
  std::vector<double> camera_solve_rms_arcsec;   // of each camera's last fresh solve
  std::optional<astrometry::Wcs> reference_wcs;  // full frame: target at ref, wanted PA
  std::vector<RegisteredStars> registered;       // paper mode
  // Paper mode: target - pointing when the stars were registered (the acquisition leaves up to
  // its tolerance); the triangles then measure the motion since, so the sum is the error.
  std::array<double, 2> registration_error{0.0, 0.0};
  control::ImageOrientation full_frame_orientation;  // paper mode
  control::DriftEstimator drift;
  int device_failures_in_a_row = 0;  // re-acquisitions failed on a device
  control::Pid pid_ra, pid_dec, pid_rot;
  core::TimePoint last_correction{};
  // When the last K-mirror correction turns the field: a frame exposed before that still sees
  // the old PA error, and correcting it again would overshoot.
  core::TimePoint pa_settled_at{};
  // The last fit on every camera against the current reference (its rotation and scale are held
  // while a camera is missing).
  std::optional<control::GuideSolution> last_full_fit;
  GuideSummary summary;
  std::vector<double> errors_ra, errors_dec, errors_pa;  // measured, for the summary's RMS
  int unmeasured_in_a_row = 0;
  int reacquisitions_in_a_row = 0;  // since the last frame held inside the revert threshold
  // Per camera: detections on its clearest measured frame since the reference (0: none yet).
  std::vector<int> camera_clear_stars;
  std::optional<core::TimePoint> clouded_since;  // the first clouded frame of the current run
  // Whether guide_plan's last frame was measured: the first after a gap has no frame cycle.
  bool last_frame_measured = true;
  // Guide offsets in a row that answered only at their time-out (not settled: stalled in wind,
  // or not executed); while > 0 an error above the revert threshold, up to kGapCatchUpFactor
  // times it, is corrected, not re-acquired (a re-acquisition's offsets would stall the same
  // way). A re-acquisition resets it.
  int stalled_offsets_in_a_row = 0;
  // Frames in a row on which no camera delivered a frame, and the exposure start of the first:
  // for GuideLoopOptions::max_blind_wait_s they wait instead of escalating, so the first frame
  // after them corrects (kGapCatchUpFactor).
  int blind_frames_in_a_row = 0;
  std::optional<core::TimePoint> blind_since;
  // What the next frame's note begins with (a re-pointing made before it).
  std::string next_note;
};

// Why the loop ends before frame `iteration` (1-based): "max iterations", "duration"; nullopt
// to go on. elapsed_s: clock time since the guide started.
std::optional<std::string> guide_end_reason(const GuideRequest& request, std::uint64_t iteration,
                                            double elapsed_s);

// A sky offset moves the target (the field moves by -offset on the frame), a pixel offset the
// reference pixel, a PA offset the wanted PA; each re-acquires. A new guide pixel re-acquires
// too (lvmguider).
void guide_take_offset(GuideState& state, const GuideOffset& offset);
void guide_take_pixel(GuideState& state, std::array<double, 2> pixel);

// The acquisition to run when state.need_acquire: the first one slews (request.acquire); a
// re-acquisition starts from where the mount points, with GuideLoopOptions' reacquire_*, or
// slews again after one that failed on a device.
AcquireRequest guide_reacquire_request(const GuideState& state, const GuideRequest& request,
                                       const GuideLoopOptions& options);
// Whether no frame was guided and nothing acquired yet: the acquisition due is the guide's first.
bool guide_before_any_acquisition(const GuideState& state);
// Whether the re-acquisition due may be a re-pointing instead: after a device failed one (a
// mount that lost its connection stopped and forgot its target), with a reference to go back to
// (full mode). The unit then slews to the target again and repeats the corrections made since
// its last slew there: the same target through the same pointing model lands with the same
// error, which those corrections removed.
bool guide_may_repoint(const GuideState& state, const GuideRequest& request);
// After a re-pointing: the reference, the cameras' WCS and the PIDs are kept and the next
// measured frame is the first after a gap (kGapCatchUpFactor: its error is corrected, not
// re-acquired, up to that factor); the drift estimate forgets its last measurement (the mount
// moved in between), keeping its velocity. Counted as a re-acquisition; the next frame's note
// says what the re-pointing repeated.
void guide_repointed(GuideState& state, std::array<double, 2> offset_arcsec, double kmirror_deg);
// After an acquisition: its drift velocity seeds the feed-forward, and its last solved exposure
// (with the offsets sent after it) is the drift estimate's last measurement, so that the first
// guide frame measures a velocity of its own (replacing the seed when no offset came between:
// a velocity fitted across the acquisition's long offsets carries their execution error); the
// PIDs restart, a new reference is due.
void guide_acquired(GuideState& state, const AcquisitionResult& acquisition);

// The tracking options of camera i: GuideLoopOptions::tracking with its RMS gate widened to the
// camera's own centroid errors.
astrometry::TrackingOptions guide_tracking_options(const GuideState& state,
                                                   const GuideLoopOptions& options,
                                                   std::size_t camera);
// Books a fresh solve of camera i (its RMS sets the tracking gate).
void guide_solved_afresh(GuideState& state, const CameraMatches& c);

// Escalation after a frame (measured or not): counts the frames without a measurement and sets
// need_acquire (with a note) at GuideLoopOptions::max_unmeasured_frames; a measured frame held
// inside the revert threshold (not `reverting`) ends a run of re-acquisitions. With corrections
// off (not `correcting`) nothing escalates: the loop only measures and never moves the mount.
void guide_escalate(GuideState& state, const GuideLoopOptions& options, bool measured,
                    bool reference_frame, bool reverting, bool correcting,
                    GuideIteration& iteration);
// Clouds (GuideLoopOptions::cloud_star_fraction): books each camera's detections (a measured
// frame raises its clear-sky count) and tells whether this unmeasured frame is clouded, keeping
// when the clouds began and adding a note; a measured frame ends the clouds.
bool guide_clouded(GuideState& state, const GuideLoopOptions& options,
                   std::span<const CameraMatches> cams, bool measured, core::TimePoint now,
                   GuideIteration& iteration);
// The first measured frame after unmeasured ones (clouds, a paused guider, hung cameras) corrects
// an error past the revert threshold up to this many times it, rather than re-acquiring: the
// unguided drift of the gap, measured on a solved field.
inline constexpr double kGapCatchUpFactor = 10.0;
// Why the guide gives up waiting for the clouds to pass (longer than max_cloud_wait_s); nullopt
// to go on.
std::optional<std::string> guide_cloud_give_up(const GuideState& state,
                                               const GuideLoopOptions& options,
                                               core::TimePoint now);
// After a failed re-acquisition: the back-off before the next, s, when `error` is a device's
// fault with retries left (counted); nullopt to end the guide with it.
std::optional<double> guide_retry_after(GuideState& state, const GuideLoopOptions& options,
                                        const core::Error& error);
// Whether this unmeasured frame, on which no camera delivered a frame (`blind`), waits instead of
// escalating (noted; counted in blind_frames_in_a_row from iteration.time on); a frame that any
// camera delivered ends the run (false).
bool guide_blind_wait(GuideState& state, const GuideLoopOptions& options, bool blind,
                      GuideIteration& iteration);
// Why the guide gives up waiting for a frame (no camera delivered one for longer than
// max_blind_wait_s); nullopt to go on.
std::optional<std::string> guide_blind_give_up(const GuideState& state,
                                               const GuideLoopOptions& options,
                                               core::TimePoint now);
// Why the guide gives up instead of re-acquiring again (max_reacquisitions_in_a_row in a row held
// no frame); nullopt to go on.
std::optional<std::string> guide_give_up(const GuideState& state, const GuideLoopOptions& options);

// Whether camera i is solved afresh (blind, hinted) rather than tracked: before the reference,
// without a WCS, or (full mode) without a tracking reference, so a camera that missed the
// reference frame joins the fit once it solves.
bool guide_solve_afresh(const GuideState& state, GuideMode mode, std::size_t camera);

// The reference from the first solved field after an acquisition: the reference WCS (the target
// at the reference pixel, the wanted PA with a K-mirror, else the measured one: spec's field turns
// and only translation is guided), the per-camera WCS and tracking references
// (tracking_references[k] for cams[k], nullopt when none), and in paper mode the registered stars
// (registered[k] for cams[k], camera pixels). False when the field is unsolved or its WCS
// invalid: then the exposure grows by exptime_growth up to request.max_exptime_s.
bool guide_set_reference(GuideState& state, const GuideContext& context,
                         const GuideRequest& request, const FieldSolution& field,
                         std::span<const CameraMatches> cams,
                         std::span<const std::optional<astrometry::TrackingReference>> references,
                         std::span<const std::vector<control::GuideStar>> registered);

// One frame's measured error.
struct GuideMeasurement {
  bool measured = false;
  double ra_arcsec = 0.0, dec_arcsec = 0.0;  // target - measured, on sky
  double pa_deg = 0.0;                       // full mode with rotation fitted; else 0
  bool rotation_fitted = false;
};

// The reference frame's own measurement: the registration error, corrected at once (the next
// frame would find the drift of a whole cycle more).
GuideMeasurement guide_measure_reference(const GuideState& state);

// Full mode: every solved camera's matches on the full frame against the reference WCS, one
// control::solve_guide at the reference pixel. With one solved camera on a unit of two or more,
// translation only, at the last full fit's rotation and scale (none: the reference's). n_pairs:
// the pairs fitted; rotation_fitted: whether rotation and scale were.
core::Result<control::GuideSolution> fit_guide(std::span<const optics::CameraPlacement> placements,
                                               std::span<const CameraMatches> cams,
                                               const astrometry::Wcs& reference_wcs,
                                               std::array<double, 2> ref,
                                               const control::GuideSolution* last_full = nullptr,
                                               int* n_pairs = nullptr,
                                               bool* rotation_fitted = nullptr);

// Full mode: updates each solved camera's WCS (tracking_references[k] for cams[k] that had none),
// fits the guide solution and fills the iteration's field, scale and notes. Fewer than
// options.min_pairs pairs: not measured ("stars lost").
GuideMeasurement guide_measure_full(
    GuideState& state, const GuideContext& context, std::span<const CameraMatches> cams,
    std::span<const std::optional<astrometry::TrackingReference>> references,
    GuideIteration& iteration);

// Paper mode: the registered stars re-found in search boxes among each camera's stars, the
// triangle centroid's shift through Eqs. 1-2, averaged over the cameras whose fluxes held.
GuideMeasurement guide_measure_paper(const GuideState& state, const GuideContext& context,
                                     std::span<const CameraMatches> cams,
                                     GuideIteration& iteration);

// Books a measurement into the iteration and the summary.
void guide_record(GuideState& state, const GuideMeasurement& m, GuideMode mode,
                  bool reference_frame, GuideIteration& iteration);

// The correction of one frame.
struct GuidePlan {
  bool revert = false;  // full mode: the error exceeds the revert threshold: re-acquire
  // The error exceeds the revert threshold (reverting or not): the frame was not held.
  bool over_threshold = false;
  bool send_offset = false;
  double ra_arcsec = 0.0, dec_arcsec = 0.0;  // PID output on the error led to the next frame
  bool send_pa = false;
  double pa_deg = 0.0;  // PID output on the PA error: the K-mirror turns the field by -pa_deg
  std::string note;
};

// Plans the correction of a measured frame (with corrections off: nothing, not even a revert)
// exposed from frame_start for exptime_s, at clock time now: the drift estimator takes the error at
// the frame's middle and predicts it at the next frame's middle (a cycle on; before a cycle is
// known, or after unmeasured frames, first_cycle_settle_s plus half an exposure after now); above
// the revert threshold (full mode) the loop re-acquires, unless offsets are stalling or this is
// the first measured frame after unmeasured ones and the error is within kGapCatchUpFactor times
// the threshold; otherwise, with corrections on, the PIDs run (paper mode: not below
// thresholds.min_correction_px) and the PA is corrected when |error| > request.pa_deadband_deg and
// the last K-mirror correction has settled. Updates the PIDs and the drift estimator; an unmeasured
// frame plans nothing.
GuidePlan guide_plan(GuideState& state, const GuideContext& context, const GuideRequest& request,
                     const GuideMeasurement& m, core::TimePoint frame_start, core::TimePoint now,
                     bool corrections_enabled);
// A clouded frame's plan: with cloud_feed_forward and corrections on, the drift the estimate
// expects by the next frame's middle (`now` + first_cycle_settle_s + half an exposure), sent as
// an offset, when a velocity was measured and the prediction is at least 0.05"; else nothing.
GuidePlan guide_plan_clouded(GuideState& state, const GuideContext& context,
                             const GuideRequest& request, core::TimePoint now,
                             bool corrections_enabled);

// Books the mount offset's outcome (applied: the drift bookkeeping, the iteration's corrections).
void guide_offset_applied(GuideState& state, const GuidePlan& plan, const core::Status& status,
                          double axis0_arcsec, double axis1_arcsec, GuideIteration& iteration);
// Books how long an applied mount offset took: one that answered only at its time-out
// (waited_s >= 0.98 timeout_s, lvmpwi's "Timed out applying offset.") did not settle and may not
// have been executed: counted in stalled_offsets_in_a_row, noted, and the drift estimate forgets
// its last measurement (no velocity is taken across it). Any other ends the run.
void guide_offset_timing(GuideState& state, const core::Status& status, double waited_s,
                         double timeout_s, GuideIteration& iteration);
// Books the K-mirror's outcome (applied: the PA settles kmirror_settle_s after now).
void guide_pa_applied(GuideState& state, const core::Result<double>& applied_deg,
                      core::TimePoint now, double kmirror_settle_s, GuideIteration& iteration);

// The summary at the end: the RMS of the measured errors.
GuideSummary guide_summary(const GuideState& state);

}  // namespace lvmagp::agp
