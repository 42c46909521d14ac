// agp/unit_impl.hpp: the state of a TelescopeUnit, shared by its sources (not a public API).
//
// Everything here runs on the unit's executor thread. The sequences (acquisition.cpp, guide.cpp)
// are coroutines over (TelescopeUnit&, Impl&) around the pure steps of agp/acquisition.hpp and
// agp/guide.hpp.
#pragma once

#include <array>
#include <deque>
#include <initializer_list>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "agp/telescope_unit.hpp"
#include "astrometry/tracking.hpp"
#include "control/guide_solution.hpp"

namespace lvmagp::agp {

struct TelescopeUnit::Impl {
  explicit Impl(actor::Executor& ex) : executor(ex) {}

  actor::Executor& executor;
  devices::TelescopeDevices devices;
  core::ObservatoryConfig config;
  core::TelescopeConfig telescope;
  std::shared_ptr<const astrometry::Solver> solver;
  std::shared_ptr<const astrometry::Catalog> catalog;
  UnitOptions options;
  std::vector<optics::CameraPlacement> placements;

  std::uint32_t status = kIdle;
  std::function<void(std::uint32_t)> status_cb;
  std::function<void(const GuideIteration&)> iteration_cb;
  std::function<void(const AcquisitionStep&)> step_cb;

  asio::cancellation_signal cancel;
  std::vector<std::shared_ptr<asio::cancellation_signal>> child_signals;
  bool in_sequence = false;  // between begin_sequence and the guard's end
  bool stop_hard = false;
  bool stop_soft = false;
  bool corrections = true;

  struct Dark {
    image::ImageF image;
    double exptime_s = 0.0;
  };
  std::map<std::string, Dark, std::less<>> darks;
  std::map<std::string, image::Mask, std::less<>> masks;
  std::vector<PointingRecord> records;

  // Where the unit last slewed and the corrections of the acquisition that followed that slew,
  // so that a mount that lost its target (a dropped connection stops it) can be put back on the
  // same field by a slew and the same corrections, without a new acquisition: the same target
  // through the same pointing model lands with the same error, which these corrections removed.
  // The guide's corrections since are not in it: they took out the tracking's drift, which a new
  // slew starts afresh. Set by every slew that reached its target, and by the first acquisition
  // of a guide that does not slew (the mount was sent to the target by someone else: lvmgort);
  // offsets and K-mirror turns count while `counting` (until that acquisition ends) and only
  // when the device answered them.
  struct Pointed {
    core::SkyPosition target;
    double pa_deg = 0.0;
    std::array<double, 2> offset_arcsec{0.0, 0.0};  // mount offsets sent, east and north
    double kmirror_deg = 0.0;                       // field turns applied (sky deg)
    bool counting = true;
  };
  std::optional<Pointed> pointed;
  void offset_sent(double east_arcsec, double north_arcsec) {
    if (!pointed || !pointed->counting) return;
    pointed->offset_arcsec[0] += east_arcsec;
    pointed->offset_arcsec[1] += north_arcsec;
  }
  void kmirror_turned(double sky_deg) {
    if (pointed && pointed->counting) pointed->kmirror_deg += sky_deg;
  }

  // Requests while guiding, taken at the next iteration.
  std::deque<GuideOffset> pending_offsets;
  std::optional<std::array<double, 2>> pending_pixel;

  void set_status(std::uint32_t s);
  int camera_index(std::string_view camera) const;
  // options.find_stars with DAOFIND's kernel of camera (an index into placements; -1 or out of
  // range: the configured kernel).
  image::FindStarsOptions find_stars_for(int camera) const;
  // The frame's stars for astrometry (image::find_sources with find_stars_for(camera)),
  // brightest first, and their count in *n_sources; blind_solve widens DAOFIND's sharp_hi to
  // options.solve_sharp_hi (solve_camera's second try).
  core::Result<std::vector<astrometry::ImageStar>> detect(const image::ImageF& img,
                                                          const image::Mask* m, int* n_sources,
                                                          int camera = -1,
                                                          bool blind_solve = false) const;
  // detect() with camera's kernel matched to the frame first: image::find_stars measures the
  // frame's robust FWHM with the present kernel; when that is over 30 % away from the kernel the
  // kernel moves to it (clamped to [find_stars.daofind.fwhm_px, options.max_kernel_fwhm_px]) and
  // the frame is detected again; else the measurement's detections are the answer
  // (image::sources_of), so the frame is detected once.
  core::Result<std::vector<astrometry::ImageStar>> detect_matched(const image::ImageF& img,
                                                                  const image::Mask* m,
                                                                  int* n_sources, int camera) const;
  // Per camera (as placements): the slowest read-out it showed (answer time - exposure time),
  // s, and whether its last exposure timed out; the exposure deadline follows them
  // (UnitOptions::expose_timeout_*, unanswering_grace_s).
  std::vector<double> slowest_readout_s;
  // The slowest rate a focuser move showed, s per DT (0: none timed yet), and the deadline of a
  // move of distance_dt from now (UnitOptions::focuser_timeout_*).
  double slowest_focuser_s_per_dt = 0.0;
  core::TimePoint focuser_deadline(double distance_dt) const;
  std::vector<bool> unanswering;
  core::TimePoint expose_deadline(std::size_t camera, core::TimePoint start,
                                  double exptime_s) const;
  void answered(std::size_t camera, core::TimePoint start, double exptime_s,
                const core::Result<devices::Frame>& outcome);
  // Per camera (as placements): the DAOFIND kernel FWHM its frames are detected with, px. Learnt
  // from the frames by the const solve path, hence mutable (executor thread only).
  mutable std::vector<double> kernel_fwhm;
  // The solver's options for a camera's frame taken at `when` (its proper-motion epoch).
  astrometry::SolveOptions solve_options(const optics::CameraPlacement& p,
                                         core::TimePoint when) const;
  // The solver's position hint for camera p's frame from its header: its WCS at the chip
  // centre, else its RA/DEC cards (the telescope's pointing) with the search radius grown by the
  // chip centre's distance from the IFU pixel. kNotFound when it has neither.
  core::Status hint_from_header(const image::Header& header, const optics::CameraPlacement& p,
                                astrometry::SolveOptions& so) const;
  CameraMatches solve_camera(const devices::Frame& frame, const image::ImageF& img,
                             const image::Mask* m) const;
  void take(CameraMatches& cm, astrometry::SolveResult r) const;
  // One full-frame solution from the cameras' matches; with `learn`, when two or more cameras
  // solve on their own, it also refines the placements (agp/placements.hpp) so the next frame is
  // fitted through better ones. The guide loop does not learn: its references are full-frame
  // positions through the placements of the reference frame.
  FieldSolution combine(std::span<const CameraMatches> cams, std::array<double, 2> ref,
                        core::TimePoint time, bool learn = false);
  // Exposures the placements have learnt from (the gain of the next is 1 / (n + 1), at least
  // UnitOptions::placement_learning_gain: a running mean that keeps following slowly).
  int placement_updates = 0;
};

using UnitImpl = TelescopeUnit::Impl;

// Whether every value is finite (the requests' and options' validation; requests.cpp).
bool finite_all(std::initializer_list<double> v);
// Whether a full-frame FITS pixel (x, z) lies on the 5000 x 2000 full frame (pixel edges
// 0.5 .. N + 0.5; NaN is not on it): the IFU pixel and the requests' reference pixels.
bool on_full_frame(std::array<double, 2> pixel);

// The acquisition body (acquisition.cpp): runs inside a sequence (the caller set the status).
asio::awaitable<core::Result<AcquisitionResult>> acquire_sequence(TelescopeUnit& unit,
                                                                  UnitImpl& impl,
                                                                  AcquireRequest request);
// The reference pixel of a request: explicit, else the fiber's, else the IFU centre.
core::Result<std::array<double, 2>> reference_pixel_for(
    const UnitImpl& impl, const std::optional<std::array<double, 2>>& explicit_pixel,
    const std::string& fiber);
// Fills `out` with the correction (east, north on-sky arcsec at `pointing`) in the requested
// axes: ra/dec_arcsec, or axis0/axis1_arcsec through control::sky_to_axis_offset.
core::Status fill_mount_offset(const UnitImpl& impl, OffsetAxes axes, core::TimePoint now,
                               core::SkyPosition pointing, double east_arcsec, double north_arcsec,
                               devices::MountOffset& out);

// Turns the field by -pa_error_deg with the K-mirror: slew_adjust, or, against the mirror's
// motion (lvmtan refuses those), a new slew_start with the corrected offset angle. Returns the
// sky deg applied; the field turns UnitOptions::kmirror_settle_s later.
asio::awaitable<core::Result<double>> correct_kmirror_pa(UnitImpl& impl, core::SkyPosition target,
                                                         double pa_error_deg);

// The guide loop body (guide.cpp).
asio::awaitable<core::Result<GuideSummary>> guide_sequence(TelescopeUnit& unit, UnitImpl& impl,
                                                           GuideRequest request);

}  // namespace lvmagp::agp
