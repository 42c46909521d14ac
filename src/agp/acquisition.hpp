// agp/acquisition.hpp: field acquisition (Reqs. 9, 11, 12) as a state value and pure steps.
//
// TelescopeUnit::acquire (agp/telescope_unit.hpp) slews, starts the K-mirror, settles, then loops:
// expose every camera, solve the frames into one full-frame field at the reference pixel
// (FieldSolution), judge it (acquisition_judge), and when a correction is due send it
// (acquisition_plan_offset: the error less the drift led to the next exposure's middle). The
// steps here hold every rule of that loop; the coroutine only sequences the devices. Units: sky
// offsets on-sky arcsec (east = dRA cos Dec, north), PA deg east of north of the full-frame +y
// axis, pixels FITS full-frame (IFU centre (2501, 1001)). Pure functions: no clock, no device, no
// shared state; thread-safe on distinct states.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "astrometry/solver.hpp"
#include "astrometry/wcs.hpp"
#include "control/drift.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::agp {

// How a translation correction is sent to the mount.
enum class OffsetAxes {
  kRaDec,      // MountOffset::ra_arcsec / dec_arcsec (PWI4 ra/dec_add_arcsec)
  kMountAxes,  // MountOffset::axis0/axis1_arcsec through control's siderostat Jacobian
};

struct AcquireRequest {
  core::SkyPosition target;  // ICRS
  double pa_deg = 0.0;       // wanted PA of the full-frame +y axis, east of north
  double exptime_s = 5.0;    // > 0
  // Tolerance on the target-to-reference-pixel separation, arcsec; <= 0 takes the config's
  // thresholds.acquisition_tolerance_arcsec (1", paper).
  double tolerance_arcsec = 0.0;
  // PA tolerance, deg (lvmguider pa_tolerance 0.012). Only with a K-mirror.
  double pa_tolerance_deg = 0.012;
  // Corrections, >= 1 (an unsolved frame is not one; AcquisitionOptions::max_unsolved_in_a_row
  // in a row end it).
  int max_iterations = 5;
  // Solved exposures at each pointing before a correction, >= 1. The unguided drift (~0.1"/s)
  // is led to the next exposure by a velocity; from two exposures at one pointing it is free of
  // the execution error of the offset before them (0.1 % of a 5' first offset is 0.3", 0.03"/s
  // over 10 s). Costs an exposure per correction; 1 = one per correction. Default 2.
  int drift_exposures = 2;
  OffsetAxes offset_axes = OffsetAxes::kRaDec;
  // spec: the fiber to put the target on (fiber selector moved first); empty = IFU centre.
  std::string fiber;
  // Explicit reference pixel (FITS full frame); overrides fiber and the IFU centre.
  std::optional<std::array<double, 2>> reference_pixel;
  bool slew = true;  // false: start from where the mount points (re-acquisition while guiding)
  // The detections, over all cameras, of a clear frame of this field (a guide's re-acquisition
  // passes its clearest); 0 = none known yet: the acquisition's own solved frames set it. An
  // unsolved frame below AcquisitionOptions::cloud_star_fraction of it is clouded. >= 0.
  int clear_sky_stars = 0;

  core::Status validate() const;
};

// Learning the pointing on the night (Req. 11): an acquisition's first solve after a slew, no
// offset sent yet, is a free pointing sample. It goes to the mount's model
// (Mount::model_add_point; the mount refits) unless it is an outlier: farther from the target
// than max(outlier_factor x the model's rms, outlier_floor_arcsec) once the model has
// min_model_points points, else than blind_limit_arcsec (no model to judge it by yet).
struct LearnPointingOptions {
  bool enabled = true;
  int min_matched = 20;                // stars matched over all cameras, >= 1
  double outlier_factor = 6.0;         // > 0
  double outlier_floor_arcsec = 30.0;  // > 0
  int min_model_points = 12;           // >= 4
  double blind_limit_arcsec = 900.0;   // > 0: 15', past the siderostat's 10' worst
  core::Status validate() const;
};

// The constants of the acquisition loop (UnitOptions::acquisition).
struct AcquisitionOptions {
  // Unsolved frames in a row (clouds, a failed solve) that end the acquisition, >= 1. An unsolved
  // frame costs an exposure, not a correction. Default 3.
  int max_unsolved_in_a_row = 3;
  // Exposures on which no camera delivered a frame (hung, disconnected or unwritable cameras)
  // are neither unsolved nor corrections: the acquisition exposes again each exposure time, and
  // after max_blind_wait_s of them in a row fails kUnavailable with the cameras' errors, s, > 0.
  // Default 600.
  double max_blind_wait_s = 600.0;
  // An unsolved exposure whose cameras detect under cloud_star_fraction of the stars of a clear
  // frame of the field (AcquireRequest::clear_sky_stars, or the clearest solved exposure of this
  // acquisition) is clouded: it is not an unsolved frame, the acquisition exposes again, and
  // after max_cloud_wait_s of clouds in a row it fails kNotConverged ("clouds: ..."). (0, 1) and
  // > 0; defaults 0.25 and 1800 s, as the guide loop's.
  double cloud_star_fraction = 0.25;
  double max_cloud_wait_s = 1800.0;
  // The next exposure starts this long after a translation is sent, s, >= 0: small offsets settle
  // in 0-1 s, and an exposure started at once would come up to a second early (0.1" of drift
  // off the lead). Default 1.
  double offset_settle_s = 1.0;
  // A large offset that settles past offset_settle_s (a 5' one ~8 s) gets a top-up of the same
  // correction when done, leading the drift of that time too, unless it is below this, arcsec,
  // >= 0 (0.14"/s x 7 s left 0.8" to the next correction without it). Default 0.02.
  double top_up_min_arcsec = 0.02;
  // The drift fit through every solved exposure (control/drift.hpp): the noise of one solved
  // exposure and the mount's offset accuracy weigh the velocity taken at one pointing against
  // the one across an offset.
  control::DriftFitOptions drift;
  LearnPointingOptions learn_pointing;

  core::Status validate() const;  // kInvalidArgument naming the field
};

// One camera's solve of one frame.
// A detection on a camera's frame as the operator's view marks it (FITS pixels, 1-based).
struct SourceMark {
  double x_px = 0.0;
  double y_px = 0.0;
  double flux = 0.0;
  bool used = false;  // matched to the catalogue
};

struct CameraSolution {
  std::string camera;
  std::uint64_t frame_number = 0;
  std::string filename;  // the camera's file of the frame ("" when it wrote none)
  double focus_dt = std::numeric_limits<double>::quiet_NaN();  // the frame's FOCUSDT card
  bool solved = false;
  std::string reason;  // why not, when not solved
  int n_stars = 0;     // sources the solver was given (detections the star rules kept)
  int n_matched = 0;
  double rms_arcsec = 0.0;
  double fwhm_px = 0.0;  // frame FWHM (NaN when none measured)
  // The camera's own solution (camera pixels) when solved: the guider writes it into the frame's
  // PROC HDU, where lvmguider keeps each camera's WCS.
  std::optional<astrometry::Wcs> wcs;
  // How wcs was found, in lvmguider's WCSMODE words: "astrometrynet" for a solve of the frame's
  // own stars against the catalogue (astrometry.net's role there), "gaia" for stars tracked
  // through the reference frame's WCS and matched to the catalogue, "none" when unsolved.
  std::string wcs_mode = "none";
  // For the operator's view (the guider's sources keyword): the brightest detections, the frame's
  // size and the reference pixel (IFU or fibre) in this camera's pixels, on the chip or off it
  // (LVM's IFU lies between its cameras).
  std::vector<SourceMark> sources;
  int width_px = 0;
  int height_px = 0;
  std::optional<std::array<double, 2>> target_px;
};

// One camera's stars, matches and WCS of one frame (camera pixels).
struct CameraMatches {
  int index = -1;  // into the unit's placements
  CameraSolution solution;
  std::vector<astrometry::ImageStar> stars;  // brightest first
  std::vector<astrometry::StarMatch> matches;
  std::optional<astrometry::Wcs> wcs;
  // How wcs was found, in lvmguider's WCSMODE words: "astrometrynet" for a solve of the frame's
  // own stars against the catalogue (astrometry.net's role there), "gaia" for stars tracked
  // through the reference frame's WCS and matched to the catalogue, "none" when unsolved.
  std::string wcs_mode = "none";
};

// c.solution with the marks of the operator's view filled from c's stars (at most `max_sources`,
// brightest first) and matches, on camera `placement`, with the full-frame pixel `ref`.
CameraSolution with_source_marks(const CameraMatches& c, const optics::CameraPlacement& placement,
                                 std::array<double, 2> ref, std::size_t max_sources = 150);

// The field of all cameras of one exposure, as one full-frame solution.
struct FieldSolution {
  core::TimePoint time{};  // exposure start
  bool solved = false;
  std::string reason;
  astrometry::Wcs wcs;         // full-frame TAN WCS (valid when solved)
  core::SkyPosition pointing;  // ICRS at the reference pixel
  double pa_deg = 0.0;         // of the full-frame +y axis, [0, 360)
  double scale_arcsec_per_px = 0.0;
  int parity = 0;
  int n_matched = 0;  // over all cameras
  double rms_arcsec = 0.0;
  std::vector<CameraSolution> cameras;
};

// One acquisition step: what was commanded and what the frames said.
struct AcquisitionStep {
  int iteration = 0;  // 0 = after the slew, k = after k corrections
  core::TimePoint time{};
  core::SkyPosition commanded;   // where the mount was told to point (target + offsets)
  core::SkyPosition reported;    // where the mount said it pointed
  FieldSolution field;           // solved pointing at the reference pixel
  double error_ra_arcsec = 0.0;  // target - solved, on sky (east)
  double error_dec_arcsec = 0.0;
  double error_arcsec = 0.0;      // separation
  double pa_error_deg = 0.0;      // solved PA - wanted PA, wrapped to +-180
  double offset_ra_arcsec = 0.0;  // the correction then sent (0 when within tolerance)
  double offset_dec_arcsec = 0.0;
  double kmirror_adjust_deg = 0.0;  // slew_adjust sent
  bool blind = false;               // no camera delivered a frame (field.reason says why)
  bool clouded = false;             // unsolved under clouds (field.reason says how many stars)
};

struct AcquisitionResult {
  bool converged = false;  // within tolerance (position and, with a K-mirror, PA)
  int corrections = 0;     // offsets sent
  double seconds = 0.0;    // clock time from the start to the end
  double final_error_arcsec = 0.0;
  double final_pa_error_deg = 0.0;
  std::array<double, 2> reference_pixel{2501.0, 1001.0};
  std::vector<AcquisitionStep> steps;
  // The unguided drift the acquisition measured: d(target - pointing)/dt, (east, north) arcsec/s.
  std::optional<std::array<double, 2>> drift_arcsec_per_s;
  // The last solved exposure: its error at its middle and the offsets sent after it (east,
  // north arcsec). The guide's drift estimate starts from it, so that its first frame gives a
  // velocity of its own.
  struct LastMeasurement {
    core::TimePoint mid{};
    std::array<double, 2> error{0.0, 0.0};
    std::array<double, 2> sent_after{0.0, 0.0};
  };
  std::optional<LastMeasurement> last_measurement;
};

// A (commanded, solved) pair for the pointing model (kept over the unit's life).
struct PointingRecord {
  core::TimePoint time{};
  core::SkyPosition commanded;              // mount target incl. offsets (what the mount believed)
  core::SkyPosition solved;                 // solved pointing at the reference pixel
  core::Angle altitude, azimuth;            // reported
  double axis0_deg = 0.0, axis1_deg = 0.0;  // reported mechanical
};

// Target - pointing on the sky (east, north), arcsec, through the tangent plane at `pointing`
// (NaN when the target is on the far hemisphere).
std::array<double, 2> sky_error_arcsec(core::SkyPosition target, core::SkyPosition pointing);
// The sky position (east_arcsec, north_arcsec) away from p on the tangent plane at p.
core::SkyPosition shifted(core::SkyPosition p, double east_arcsec, double north_arcsec);

// --- the loop as a state and steps ------------------------------------------------------------

// What the acquisition loop carries between exposures.
struct AcquisitionState {
  explicit AcquisitionState(const control::DriftFitOptions& drift_options) : drift(drift_options) {}
  AcquisitionResult result;
  double offset_east_arcsec = 0.0, offset_north_arcsec = 0.0;  // offsets sent so far, on sky
  // One fit through every solved exposure; each correction leads it to the next exposure.
  control::DriftFit drift;
  int unsolved_in_a_row = 0;
  int solved_here = 0;                         // solved exposures since the last correction
  std::optional<core::TimePoint> blind_since;  // the first of the blind steps in a row
  int clear_stars = 0;  // detections of the clearest solved exposure (or the request's)
  std::optional<core::TimePoint> clouded_since;  // the first of the clouded steps in a row
};

// What to do after one exposure.
struct AcquisitionVerdict {
  bool last = false;     // the loop ends after this step (converged, out of corrections, unsolved)
  bool correct = false;  // send a translation now
  bool correct_pa = false;  // turn the K-mirror by -step.pa_error_deg (before the translation, or
                            // alone when the position is within tolerance)
};

// Judges one exposure: fills the step's errors from its field (target - solved, PA error), the
// result's final errors and convergence, feeds the drift fit with the error at the exposure's
// middle, counts unsolved frames (a blind or a clouded step is not one: it starts or continues
// its wait); decides whether this is the last step and whether to correct.
// tolerance_arcsec > 0; has_kmirror: the PA is judged and corrected too.
AcquisitionVerdict acquisition_judge(AcquisitionState& state, AcquisitionStep& step,
                                     const AcquireRequest& request,
                                     const AcquisitionOptions& options, double tolerance_arcsec,
                                     bool has_kmirror);

// The translation to send at `now` (east, north arcsec): the drift fit's error expected at the
// middle of the next exposure (which starts options.offset_settle_s after it is sent). part 1 is
// the top-up after a long settle: nullopt when it is below options.top_up_min_arcsec.
std::optional<std::array<double, 2>> acquisition_plan_offset(const AcquisitionState& state,
                                                             const AcquireRequest& request,
                                                             const AcquisitionOptions& options,
                                                             core::TimePoint now, int part);
// The seconds since `since` at `now` when they exceed limit_s (a wait given up on); nullopt while
// within it, or without a `since`. The acquisition's and the guide loop's waits share it.
std::optional<double> waited_past(std::optional<core::TimePoint> since, core::TimePoint now,
                                  double limit_s);
// Why the acquisition gives up on cameras that deliver no frame (blind for longer than
// options.max_blind_wait_s at `now`); nullopt to go on.
std::optional<std::string> acquisition_blind_give_up(const AcquisitionState& state,
                                                     const AcquisitionStep& step,
                                                     const AcquisitionOptions& options,
                                                     core::TimePoint now);
// Why the acquisition gives up on clouds (clouded for longer than options.max_cloud_wait_s at
// `now`); nullopt to go on.
std::optional<std::string> acquisition_cloud_give_up(const AcquisitionState& state,
                                                     const AcquisitionStep& step,
                                                     const AcquisitionOptions& options,
                                                     core::TimePoint now);
// Books an offset that the mount executed (east, north arcsec) into the drift fit.
void acquisition_offset_sent(AcquisitionState& state, std::array<double, 2> offset);
// Books a K-mirror turn sent alone (a correction; the exposures at this pointing go on counting).
void acquisition_pa_corrected(AcquisitionState& state);
// Books the end of a correction: the step's offsets, the running sum, the correction count.
void acquisition_corrected(AcquisitionState& state, AcquisitionStep& step,
                           std::array<double, 2> sent);

// Whether `first` (iteration 0 of an acquisition that slewed) goes to the mount's model, which
// now has `model_points` points at `model_rms_arcsec`.
bool acquisition_learns_pointing(const AcquisitionStep& first, int model_points,
                                 double model_rms_arcsec, const LearnPointingOptions& options);

}  // namespace lvmagp::agp
