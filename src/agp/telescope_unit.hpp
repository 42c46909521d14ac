// agp/telescope_unit.hpp: one LVM telescope unit (the paper's LVMTelescopeUnit) and its sequences.
//
// A TelescopeUnit holds the devices of one telescope (devices::TelescopeDevices: mount, focuser,
// K-mirror or fiber selector, cameras), its config, the Executor everything waits on (so on the
// injected clock), a plate solver and the camera placements on the full frame (optics). It runs
// the field acquisition (acquire) and the guide loop (guide, modes paper and full); autofocus is
// agp2's and lives in agp/autofocus.hpp (it uses the public helpers below: begin_sequence,
// expose_all, run_cancellable, stop_requested). Pixels are FITS full-frame pixels (IFU centre at
// the config's ifu_pixel, design (2501, 1001)); sky offsets on-sky arcsec (ra towards east = dRA
// cos Dec); PA east of north of the full-frame +y axis, deg. The unit never reads the simulator's
// truth: only frames, device status and replies. Threads: every member runs on the executor's
// thread (one sequence at a time; a second one fails kBusy). Failures: core::Result; stop() ends a
// running sequence at its next await with kCancelled (stop(soft) ends the guide loop after the
// current iteration).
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
#include "agp/acquisition.hpp"
#include "agp/guide.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/solver.hpp"
#include "astrometry/tracking.hpp"
#include "astrometry/wcs.hpp"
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
  // Each camera's frames are detected for astrometry with a DAOFIND kernel matched to the FWHM
  // its stars last showed (find_stars' robust frame FWHM), between find_stars.daofind.fwhm_px and
  // this, px; 0 keeps find_stars' kernel. A fixed 3 px kernel on stars 1.5 DT from focus (5-6 px
  // rings) found 16-26 of them, centroided to 0.6-0.9" (the solver's 1 px RMS limit refused a
  // third of the frames); at their own FWHM it found 70-80 at 0.23". Default 12 (4x the
  // default kernel; past it the stars are too faint to guide on anyway).
  double max_kernel_fwhm_px = 12.0;
  // The constants of the acquisition loop and of the guide loop (agp/acquisition.hpp,
  // agp/guide.hpp).
  AcquisitionOptions acquisition;
  GuideLoopOptions guide;
  // The field turns this long after a K-mirror correction is sent, s, >= 0: lvmtan adds an
  // adjustment to the segment it computes segment_min_num (3) segments of 1 s ahead; a restart
  // takes up the backlash in about as long. Default 4.
  double kmirror_settle_s = 4.0;
  // Plate-solver hint: the search radius around the pointing the frame header reports (its WCS
  // at the chip centre; else its RA/DEC cards, the telescope's pointing, with the radius grown by
  // the chip centre's distance from the IFU pixel). Default 0.4 deg: blind-pointing errors up to
  // 10' plus the camera's half-diagonal margin. In (0, 10]. The scale hint is the telescope's
  // plate_scale_arcsec_per_px (core/config.hpp).
  double solve_search_radius_deg = 0.4;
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
  // A camera that has not answered an exposure of t seconds within t x (1 + expose_timeout_
  // exptimes) + the larger of expose_timeout_min_s and expose_timeout_readouts x the slowest
  // read-out it showed (answer time - t) has stopped answering: the exposure fails kTimeout and
  // the other cameras' frames go on. Defaults 1, 10 s and 3 (>= 0, > 0, >= 1).
  double expose_timeout_exptimes = 1.0;
  double expose_timeout_min_s = 10.0;
  double expose_timeout_readouts = 3.0;
  // A camera whose last exposure timed out is waited for only t + the larger of this and
  // expose_timeout_readouts x its slowest read-out, s, so that the other cameras keep their frame
  // time while it hangs; one answer and it has the full deadline again. > 0, default 2.
  double unanswering_grace_s = 2.0;
  // A guide correction (mount offset, K-mirror turn) that has not answered within guide_offset_
  // timeout_s + this many guide exposure times has hung: the iteration books it failed and the
  // loop goes on. Default 2 (> 0).
  double correction_timeout_exptimes = 2.0;
  // A focuser move of d DT that has not ended within the larger of focuser_timeout_min_s and
  // focuser_timeout_factor x d x the slowest rate a move of this focuser showed (s per DT, over
  // moves of at least half a DT; before one, focuser_prior_s_per_dt) has hung: it fails kTimeout
  // naming the focuser. Defaults 20 s, 3 and 10 s/DT (a stage of 50 steps/s), all > 0.
  double focuser_timeout_min_s = 20.0;
  double focuser_timeout_factor = 3.0;
  double focuser_prior_s_per_dt = 10.0;
  // The cameras' placements are learnt from solved fields outside the guide loop
  // (agp/placements.hpp) as a running mean over exposures whose weight never falls below this,
  // [0, 1]; 0 keeps the config's placements. Default 0.05: after twenty exposures a frame's noise
  // moves them a twentieth of itself, and they still follow a slow change (flexure).
  double placement_learning_gain = 0.05;
  // Full-frame pixel of each spec fiber (FITS); gort's named_pixels + 1. Unknown fibers fail.
  std::map<std::string, std::array<double, 2>, std::less<>> fiber_pixels = {
      {"P1-1", {2659.7, 1571.6}}, {"P2-12", {2310.8, 1737.5}}};

  core::Status validate() const;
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

  // The IFU's full-frame pixel (the config's ifu_pixel until an IFU registration sets it): where
  // acquisition and guiding put the target. Outside the 5000 x 2000 frame: kOutOfRange.
  core::Status set_ifu_pixel(std::array<double, 2> pixel);
  // The catalog the unit solves and tracks against.
  const astrometry::Catalog& catalog() const;

  // Every (commanded, solved) pair recorded by acquisitions so far.
  const std::vector<PointingRecord>& pointing_records() const;

  // --- building blocks, for the sequences of agp/autofocus.hpp and the guider actor ---
  // Marks a sequence as running with `bit` (kFocusing, ...): kBusy when one runs already. The
  // returned guard clears the bit when it dies: back to IDLE, or FAILED when fail() was called, or
  // to the status before the sequence (IDLE or FAILED) when refuse() was (bad input: a refused
  // request leaves the operator's status as it found it).
  class SequenceGuard {
   public:
    SequenceGuard(SequenceGuard&& o) noexcept;
    SequenceGuard& operator=(SequenceGuard&&) = delete;
    ~SequenceGuard();
    void fail() { failed_ = true; }
    void refuse() { refused_ = true; }

   private:
    friend class TelescopeUnit;
    SequenceGuard(TelescopeUnit* unit, std::uint32_t bit, std::uint32_t prior)
        : unit_(unit), bit_(bit), prior_(prior) {}
    TelescopeUnit* unit_;
    std::uint32_t bit_;
    std::uint32_t prior_;
    bool failed_ = false;
    bool refused_ = false;
  };
  core::Result<SequenceGuard> begin_sequence(std::uint32_t bit);
  // Sets/clears status bits (e.g. kExposing) without a sequence check.
  void set_status_bits(std::uint32_t set, std::uint32_t clear);

  // Slews the mount to `target`, starts the K-mirror's derotation for `pa_deg` (when there is
  // one) and waits for the axes to settle (options().settle_*; a settle time-out is not a
  // failure). Sets kSlewing while it runs (left set when the goto or the K-mirror fails).
  asio::awaitable<core::Status> slew_and_settle(core::SkyPosition target, double pa_deg);
  // Exposes every camera at once; one result per camera in camera order (a failing camera is
  // its own error, the others still deliver). Sets kExposing while it runs.
  asio::awaitable<std::vector<core::Result<devices::Frame>>> expose_all(
      devices::ExposeRequest request);
  // Moves the focuser to target_dt (its status first, for the distance); the reported state
  // after the move. Each call is bounded by options().focuser_timeout_* (kTimeout: "focuser TEL
  // did not answer within S s"); kUnavailable without a focuser.
  asio::awaitable<core::Result<devices::FocuserState>> move_focuser(double target_dt);
  // The focuser's status, bounded by options().focuser_timeout_min_s.
  asio::awaitable<core::Result<devices::FocuserState>> focuser_status();
  // Calibrated float image of a frame (dark subtracted when set) and the camera's mask (or null).
  image::ImageF calibrated(const devices::Frame& frame) const;
  const image::Mask* mask(std::string_view camera) const;

  // Solves the frames (one per camera, any subset) into one full-frame solution at
  // reference_pixel: hinted solve per camera (hint from each frame header's WCS), all matches
  // moved to the full frame, one TAN fit. Not solved (with reasons) is a value, not an error.
  // With two or more cameras solved it also refines the unit's camera placements
  // (agp/placements.hpp; placements() returns the refined ones).
  FieldSolution solve_field(std::span<const devices::Frame> frames,
                            std::array<double, 2> reference_pixel);

  // True once stop() was called for the running sequence; check_stop() is then kCancelled.
  bool stop_requested() const;
  core::Status check_stop() const;
  // Runs `body` so that stop() cancels the await in progress inside it (a unit-owned
  // cancellation signal bound to it).
  template <class T>
  asio::awaitable<core::Result<T>> run_cancellable(asio::awaitable<core::Result<T>> body);

  // One camera's frame: its stars (image::find_sources on the calibrated frame, with the camera's
  // kernel matched to the frame's FWHM first: UnitOptions::max_kernel_fwhm_px) solved with the
  // hint of the frame header's WCS; a frame that does not solve is tried again with DAOFIND's
  // sharp_hi widened to UnitOptions::solve_sharp_hi. Not solved (with the reason) is a value.
  CameraMatches solve_camera(const devices::Frame& frame) const;
  // The DAOFIND kernel FWHM the camera's frames are detected with now, px (find_stars' own for
  // an unknown camera).
  double kernel_fwhm_px(std::string_view camera) const;
  // options().find_stars with the camera's kernel (what the guider's expose measures with).
  // Autofocus keeps find_stars' own: at a sweep's defocused steps a followed kernel widened the
  // isolation rule with the FWHM, the usable stars there vanished and the ring fragments far out
  // won the fit (lco seed 2 skye: 14x the minimum FWHM).
  image::FindStarsOptions find_stars_options(std::string_view camera) const;
  // One camera's frame (camera `index`) tracked: its stars matched to `reference` through the
  // camera's previous WCS (astrometry::track); no matching when reference is null (paper mode).
  CameraMatches track_camera(const devices::Frame& frame, int index,
                             const astrometry::Wcs& previous,
                             const astrometry::TrackingReference* reference,
                             const astrometry::TrackingOptions& tracking = {}) const;
  // The catalog stars a solved camera is tracked against (to catalog_mag_limit); nullopt when
  // the camera has no WCS or the catalog fails.
  std::optional<astrometry::TrackingReference> tracking_reference(const CameraMatches& c) const;
  // Paper mode: the guide stars of one camera's frame, image::find_stars' selection (the paper's
  // rules: isolated, unsaturated, off the edge, best SNR, thresholds.guide_star_count of them),
  // each at the position and flux of its detection in c.stars (what the next frames re-find).
  std::vector<control::GuideStar> paper_guide_stars(const devices::Frame& frame,
                                                    const CameraMatches& c) const;

  struct Impl;  // agp/unit_impl.hpp: agp's own sources only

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

// Ends the guard of a sequence that returned `e`: bad input (kOutOfRange, kInvalidArgument,
// kNotFound) is refused, a stop (kCancelled) ends as IDLE, anything else is FAILED.
void refuse_or_fail(TelescopeUnit::SequenceGuard& guard, const core::Error& e);

}  // namespace lvmagp::agp
