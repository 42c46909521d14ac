// agp/telescope_unit.hpp: one LVM telescope unit (the paper's LVMTelescopeUnit) and its sequences.
//
// A TelescopeUnit holds the devices of one telescope (devices::TelescopeDevices: mount, focuser,
// K-mirror or fiber selector, cameras), its config, the Executor everything waits on (so on the
// injected clock), a plate solver and the camera placements on the full frame (optics). It runs
// the field acquisition (acquire) and the guide loop (guide, modes paper and full); autofocus is
// agp2's and lives in agp/autofocus.hpp (it uses the public helpers below: begin_sequence,
// expose_all, run_cancellable, stop_requested). Pixels are FITS full-frame pixels (IFU centre
// (2501, 1001)); sky offsets on-sky arcsec (ra towards east = dRA cos Dec); PA east of north of
// the full-frame +y axis, deg. The unit never reads the simulator's truth: only frames, device
// status and replies. Threads: every member runs on the executor's thread (one sequence at a
// time; a second one fails kBusy). Failures: core::Result; stop() ends a running sequence at its
// next await with kCancelled (stop(soft) ends the guide loop after the current iteration).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <asio/awaitable.hpp>
#include <asio/bind_cancellation_slot.hpp>
#include <asio/cancellation_signal.hpp>
#include <asio/co_spawn.hpp>
#include <asio/this_coro.hpp>
#include <asio/use_awaitable.hpp>

#include "actor/executor.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/solver.hpp"
#include "astrometry/wcs.hpp"
#include "control/drift.hpp"
#include "core/angle.hpp"
#include "core/config.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "devices/telescope.hpp"
#include "image/background.hpp"
#include "image/image.hpp"
#include "image/select.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::agp {

// State bits as lvmguider's maskbits.py (IDLE 1 ... DRIFTING 512), plus this project's FOCUSING,
// SLEWING and PAUSED (stars lost: corrections paused until the field is re-identified).
enum GuiderStatus : std::uint32_t {
  kIdle = 1u << 0,
  kAcquiring = 1u << 1,
  kGuiding = 1u << 2,
  kExposing = 1u << 3,
  kProcessing = 1u << 4,
  kCorrecting = 1u << 5,
  kStopping = 1u << 6,
  kFailed = 1u << 7,
  kWaiting = 1u << 8,
  kDrifting = 1u << 9,
  kFocusing = 1u << 10,
  kSlewing = 1u << 11,
  kPaused = 1u << 12,
};
// "IDLE", "ACQUIRING,EXPOSING", ... in bit order.
std::string status_labels(std::uint32_t status);

enum class GuideMode {
  kPaper,  // 3 isolated bright stars per camera, 30x30 windows, triangle centroid (paper Sec. 4)
  kFull,   // all good stars of all cameras matched to the catalog, RA/Dec/PA/scale every frame
};
std::string_view to_string(GuideMode mode);                    // "paper" | "full"
core::Result<GuideMode> parse_guide_mode(std::string_view s);  // kInvalidArgument otherwise

// How a translation correction is sent to the mount.
enum class OffsetAxes {
  kRaDec,      // MountOffset::ra_arcsec / dec_arcsec (PWI4 ra/dec_add_arcsec)
  kMountAxes,  // MountOffset::axis0/axis1_arcsec through control's siderostat Jacobian
};

struct UnitOptions {
  // Star finding on every frame (image/select.hpp); the selection thresholds are taken from the
  // config's ThresholdsConfig at construction (saturation, edge, isolation, guide_star_count).
  image::FindStarsOptions find_stars;
  // DAOFIND's sharp_hi of a second try when a frame does not solve blind (acquisition, a guide
  // reference); not above find_stars' own = no second try. In 1" seeing LVM's 1.01"/px guiders
  // see FWHM ~1 px stars, which sharp_hi = 1 cuts by pixel phase (image/daofind.hpp), and the
  // solver failed ("no verified match") without the brightest stars its quads are built from;
  // 2 keeps them (hot pixels stay rejected by hot_pixel_ratio). Default 2.
  double solve_sharp_hi = 2.0;
  // The acquisition's drift fit (control/drift.hpp): the noise of one solved exposure and the
  // mount's offset accuracy weigh the velocity taken at one pointing against the one across an
  // offset.
  control::DriftFitOptions acquisition_drift;
  // Plate-solver hints: scale and its tolerance, and the search radius around the pointing the
  // frame header reports. Default radius 0.4 deg: blind-pointing errors up to 10' plus the
  // camera's half-diagonal margin. > 0.
  double solve_search_radius_deg = 0.4;
  double scale_arcsec_per_px = 1.009;
  // Catalog depth for matching (tracking reference), mag. Default 17.
  double catalog_mag_limit = 17.0;
  // Lowest target altitude accepted, deg (PWI4 at LVM refuses below 20). Targets below it fail
  // kOutOfRange before any device moves.
  double min_altitude_deg = 20.0;
  // Settle: both axes' RMS error below this, arcsec, waiting at most settle_timeout_s (lvmpwi
  // 0.4" / gort 1.0"). Defaults 0.4 and 60.
  double settle_axis_error_arcsec = 0.4;
  double settle_timeout_s = 60.0;
  // Offsets while guiding wait for the axes up to this, s (lvmguider: 5). Default 5.
  double guide_offset_timeout_s = 5.0;
  // Full-frame pixel of each spec fiber (FITS); gort's named_pixels + 1. Unknown fibers fail.
  std::map<std::string, std::array<double, 2>, std::less<>> fiber_pixels = {
      {"P1-1", {2659.7, 1571.6}}, {"P2-12", {2310.8, 1737.5}}};

  core::Status validate() const;
};

// --- acquisition ------------------------------------------------------------------------------

struct AcquireRequest {
  core::SkyPosition target;  // ICRS
  double pa_deg = 0.0;       // wanted PA of the full-frame +y axis, east of north
  double exptime_s = 5.0;    // > 0
  // Tolerance on the target-to-reference-pixel separation, arcsec; <= 0 takes the config's
  // thresholds.acquisition_tolerance_arcsec (1", paper).
  double tolerance_arcsec = 0.0;
  // PA tolerance, deg (lvmguider pa_tolerance 0.012). Only with a K-mirror.
  double pa_tolerance_deg = 0.012;
  int max_iterations = 5;  // corrections, >= 1 (an unsolved frame is not one; 3 in a row end it)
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

  core::Status validate() const;
};

// One camera's solve of one frame.
struct CameraSolution {
  std::string camera;
  std::uint64_t frame_number = 0;
  bool solved = false;
  std::string reason;  // why not, when not solved
  int n_stars = 0;     // detected
  int n_matched = 0;
  double rms_arcsec = 0.0;
  double fwhm_px = 0.0;  // frame FWHM (NaN when none measured)
};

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
};

// A (commanded, solved) pair for the pointing model (kept over the unit's life).
struct PointingRecord {
  core::TimePoint time{};
  core::SkyPosition commanded;              // mount target incl. offsets (what the mount believed)
  core::SkyPosition solved;                 // solved pointing at the reference pixel
  core::Angle altitude, azimuth;            // reported
  double axis0_deg = 0.0, axis1_deg = 0.0;  // reported mechanical
};

// --- guiding ----------------------------------------------------------------------------------

struct GuideRequest {
  core::SkyPosition target;  // ICRS
  double pa_deg = 0.0;
  GuideMode mode = GuideMode::kFull;
  double exptime_s = 5.0;       // > 0; multiplied by 1.5 (up to max_exptime_s) when too few stars
  double max_exptime_s = 18.0;  // lvmguider
  // Acquire first (slew + iterations) before guiding. Default true.
  bool acquire = true;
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

// --- the unit ---------------------------------------------------------------------------------

class TelescopeUnit {
 public:
  // Devices must match config.telescopes[devices.telescope] (cameras by name; K-mirror / fiber
  // selector presence). solver and catalog are shared (immutable). Errors: kInvalidArgument /
  // kNotFound naming the mismatch.
  static core::Result<std::unique_ptr<TelescopeUnit>> create(
      devices::TelescopeDevices devices, const core::ObservatoryConfig& config,
      actor::Executor& executor, std::shared_ptr<const astrometry::Solver> solver,
      std::shared_ptr<const astrometry::Catalog> catalog, UnitOptions options = {});
  ~TelescopeUnit();
  TelescopeUnit(const TelescopeUnit&) = delete;
  TelescopeUnit& operator=(const TelescopeUnit&) = delete;

  const std::string& name() const;
  const core::TelescopeConfig& telescope_config() const;
  const core::ObservatoryConfig& config() const;
  const UnitOptions& options() const;
  devices::TelescopeDevices& devices();
  actor::Executor& executor();
  const std::vector<optics::CameraPlacement>& placements() const;  // in camera order

  std::uint32_t status() const;
  bool idle() const;
  // Called on every status change (lvmguider broadcasts it as a `status` keyword).
  void on_status(std::function<void(std::uint32_t)> callback);
  // Called after every guide iteration, and after every acquisition step.
  void on_guide_iteration(std::function<void(const GuideIteration&)> callback);
  void on_acquisition_step(std::function<void(const AcquisitionStep&)> callback);

  // Slew, derotate, settle, expose, solve, correct until within tolerance (Reqs. 9, 11, 12).
  // Bad targets (Dec outside [-90, 90], below min_altitude_deg, unknown fiber): kInvalidArgument
  // / kOutOfRange / kNotFound before any device moves. Not converged within max_iterations is a
  // result with converged = false. Busy (another sequence): kBusy.
  asio::awaitable<core::Result<AcquisitionResult>> acquire(AcquireRequest request);
  // The guide loop (Reqs. 10, 12, 13) until stop(), max_iterations or duration_s.
  asio::awaitable<core::Result<GuideSummary>> guide(GuideRequest request);
  // Ends the running sequence: at once (the await in progress is cancelled) or, soft, after the
  // current guide iteration.
  void stop(bool soft = false);

  // While guiding (else kUnavailable): offsets, guide pixel, corrections on/off.
  core::Status offset(const GuideOffset& offset);
  core::Status set_pixel(double x_px, double z_px);  // reverts to acquisition, as lvmguider
  core::Status reset_pixel();
  void set_corrections_enabled(bool enabled);
  bool corrections_enabled() const;

  // Calibration applied to every guide frame of a camera: a dark (ADU, same size; scaled by
  // exposure time) and a bad-pixel mask (non-zero = bad). kNotFound for an unknown camera,
  // kInvalidArgument for a size mismatch.
  core::Status set_dark(std::string_view camera, image::ImageF dark, double exptime_s);
  core::Status set_bad_pixel_mask(std::string_view camera, image::Mask mask);

  // Every (commanded, solved) pair recorded by acquisitions so far.
  const std::vector<PointingRecord>& pointing_records() const;

  // --- building blocks, for the sequences of agp/autofocus.hpp and the guider actor ---
  // Marks a sequence as running with `bit` (kFocusing, ...): kBusy when one runs already. The
  // returned guard clears the bit (back to IDLE, or FAILED when fail() was called) when it dies.
  class SequenceGuard {
   public:
    SequenceGuard(SequenceGuard&& o) noexcept;
    SequenceGuard& operator=(SequenceGuard&&) = delete;
    ~SequenceGuard();
    void fail() { failed_ = true; }

   private:
    friend class TelescopeUnit;
    SequenceGuard(TelescopeUnit* unit, std::uint32_t bit) : unit_(unit), bit_(bit) {}
    TelescopeUnit* unit_;
    std::uint32_t bit_;
    bool failed_ = false;
  };
  core::Result<SequenceGuard> begin_sequence(std::uint32_t bit);
  // Sets/clears status bits (e.g. kExposing) without a sequence check.
  void set_status_bits(std::uint32_t set, std::uint32_t clear);

  // Exposes every camera at once; one result per camera in camera order (a failing camera is
  // its own error, the others still deliver). Sets kExposing while it runs.
  asio::awaitable<std::vector<core::Result<devices::Frame>>> expose_all(
      devices::ExposeRequest request);
  // Calibrated float image of a frame (dark subtracted when set) and the camera's mask (or null).
  image::ImageF calibrated(const devices::Frame& frame) const;
  const image::Mask* mask(std::string_view camera) const;

  // Solves the frames (one per camera, any subset) into one full-frame solution at
  // reference_pixel: hinted solve per camera (hint from each frame header's WCS), all matches
  // moved to the full frame, one TAN fit. Not solved (with reasons) is a value, not an error.
  FieldSolution solve_field(std::span<const devices::Frame> frames,
                            std::array<double, 2> reference_pixel) const;

  // True once stop() was called for the running sequence; check_stop() is then kCancelled.
  bool stop_requested() const;
  core::Status check_stop() const;
  // Runs `body` so that stop() cancels the await in progress inside it (a unit-owned
  // cancellation signal bound to it).
  template <class T>
  asio::awaitable<core::Result<T>> run_cancellable(asio::awaitable<core::Result<T>> body);

  // The implementation (agp/unit_impl.hpp: for agp's own sources and bench/agp_bench.cpp).
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  explicit TelescopeUnit(std::unique_ptr<Impl> impl);
  asio::cancellation_slot cancel_slot();
  void begin_cancellable();
  void end_cancellable();
  std::unique_ptr<Impl> impl_;
};

template <class T>
asio::awaitable<core::Result<T>> TelescopeUnit::run_cancellable(
    asio::awaitable<core::Result<T>> body) {
  begin_cancellable();
  // Device calls report cancellation as kCancelled: the spawned thread must not throw.
  auto wrapped = [](asio::awaitable<core::Result<T>> b) -> asio::awaitable<core::Result<T>> {
    co_await asio::this_coro::throw_if_cancelled(false);
    co_return co_await std::move(b);
  };
  auto op = asio::co_spawn(executor().get_executor(), wrapped(std::move(body)),
                           asio::bind_cancellation_slot(cancel_slot(), asio::use_awaitable));
  core::Result<T> r = co_await std::move(op);
  end_cancellable();
  co_return r;
}

// Autofocus (Req. 8) is agp2's: see agp/autofocus.hpp (a function taking a TelescopeUnit&).

}  // namespace lvmagp::agp
