// agp/telescope_unit.cpp: the unit, its state, exposures and the full-frame field solution.
#include "agp/telescope_unit.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <optional>

#include <fmt/format.h>
#include <asio/co_spawn.hpp>

#include "actor/deadline.hpp"
#include "agp/placements.hpp"

#include "agp/unit_impl.hpp"
#include "astrometry/fit_tan.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

namespace {
constexpr std::uint32_t kNonIdle = ~(kIdle | kFailed);
}  // namespace

std::string status_labels(std::uint32_t status) {
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {kIdle, "IDLE"},         {kAcquiring, "ACQUIRING"},   {kGuiding, "GUIDING"},
      {kExposing, "EXPOSING"}, {kProcessing, "PROCESSING"}, {kCorrecting, "CORRECTING"},
      {kStopping, "STOPPING"}, {kFailed, "FAILED"},         {kWaiting, "WAITING"},
      {kDrifting, "DRIFTING"}, {kFocusing, "FOCUSING"},     {kSlewing, "SLEWING"},
      {kPaused, "PAUSED"}};
  std::string out;
  for (const auto& [bit, name] : kNames) {
    if ((status & bit) == 0) continue;
    if (!out.empty()) out += ",";
    out += name;
  }
  return out;
}

core::Status UnitOptions::validate() const {
  if (!(placement_learning_gain >= 0 && placement_learning_gain <= 1))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("UnitOptions.placement_learning_gain {} must be in [0, 1]",
                            placement_learning_gain));
  if (!(solve_search_radius_deg > 0 && solve_search_radius_deg <= 10))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("UnitOptions.solve_search_radius_deg {} must be in (0, 10]",
                            solve_search_radius_deg));
  if (!(min_altitude_deg >= 0 && min_altitude_deg < 90))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("UnitOptions.min_altitude_deg {} must be in [0, 90)", min_altitude_deg));
  if (!(settle_axis_error_arcsec > 0) || !(settle_timeout_s > 0) || !(guide_offset_timeout_s > 0))
    return fail(ErrorCode::kInvalidArgument,
                "UnitOptions.settle_axis_error_arcsec, settle_timeout_s and guide_offset_timeout_s "
                "must be > 0");
  for (const auto& [name, p] : fiber_pixels) {
    if (!finite_all({p[0], p[1]}))
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("UnitOptions.fiber_pixels[{}] must be finite", name));
  }
  if (!(solve_sharp_hi > 0 && std::isfinite(solve_sharp_hi)))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("UnitOptions.solve_sharp_hi {} must be finite and > 0", solve_sharp_hi));
  if (!(max_kernel_fwhm_px == 0 ||
        (std::isfinite(max_kernel_fwhm_px) && max_kernel_fwhm_px >= find_stars.daofind.fwhm_px)))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("UnitOptions.max_kernel_fwhm_px {} must be 0 or finite and >= "
                            "find_stars.daofind.fwhm_px {}",
                            max_kernel_fwhm_px, find_stars.daofind.fwhm_px));
  if (!(kmirror_settle_s >= 0 && std::isfinite(kmirror_settle_s)))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("UnitOptions.kmirror_settle_s {} must be finite and >= 0", kmirror_settle_s));
  if (!(expose_timeout_exptimes >= 0 && std::isfinite(expose_timeout_exptimes)) ||
      !(expose_timeout_min_s > 0 && std::isfinite(expose_timeout_min_s)) ||
      !(expose_timeout_readouts >= 1 && std::isfinite(expose_timeout_readouts)) ||
      !(unanswering_grace_s > 0 && std::isfinite(unanswering_grace_s)) ||
      !(correction_timeout_exptimes > 0 && std::isfinite(correction_timeout_exptimes)))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("UnitOptions.expose_timeout_exptimes {} (>= 0), expose_timeout_min_s "
                            "{} (> 0), expose_timeout_readouts {} (>= 1), unanswering_grace_s {} "
                            "(> 0) and correction_timeout_exptimes {} (> 0) must be finite",
                            expose_timeout_exptimes, expose_timeout_min_s, expose_timeout_readouts,
                            unanswering_grace_s, correction_timeout_exptimes));
  if (!(focuser_timeout_min_s > 0 && std::isfinite(focuser_timeout_min_s)) ||
      !(focuser_timeout_factor > 0 && std::isfinite(focuser_timeout_factor)) ||
      !(focuser_prior_s_per_dt > 0 && std::isfinite(focuser_prior_s_per_dt)))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("UnitOptions.focuser_timeout_min_s {}, focuser_timeout_factor {} and "
                            "focuser_prior_s_per_dt {} must be finite and > 0",
                            focuser_timeout_min_s, focuser_timeout_factor, focuser_prior_s_per_dt));
  if (auto s = acquisition.validate(); !s) return s;
  if (auto s = guide.validate(); !s) return s;
  return find_stars.validate();
}

// --- the unit ---------------------------------------------------------------------------------

namespace {

// The telescope's pointing a frame header names in its RA/DEC cards (degrees, as lvmcam's
// scraper and INDI write them; lvmcam's -999 when unknown), or nullopt.
std::optional<core::SkyPosition> header_pointing(const image::Header& header) {
  const double ra = header.get_double_or("RA", std::nan(""));
  const double dec = header.get_double_or("DEC", std::nan(""));
  if (!(ra >= 0.0 && ra < 360.0 && dec >= -90.0 && dec <= 90.0)) return std::nullopt;
  return core::SkyPosition{core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
}

}  // namespace

core::Result<std::unique_ptr<TelescopeUnit>> TelescopeUnit::create(
    devices::TelescopeDevices devices, const core::ObservatoryConfig& config,
    actor::Executor& executor, std::shared_ptr<const astrometry::Solver> solver,
    std::shared_ptr<const astrometry::Catalog> catalog, UnitOptions options) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto it = config.telescopes.find(devices.telescope);
  if (it == config.telescopes.end())
    return fail(ErrorCode::kNotFound,
                fmt::format("telescope '{}' is not in the config", devices.telescope));
  const core::TelescopeConfig& tc = it->second;
  // A config built in code has not been through the parser's checks.
  if (auto s = tc.validate("telescopes." + devices.telescope); !s) return tl::unexpected(s.error());
  if (!devices.mount || !devices.focuser)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("telescope '{}': mount and focuser are required", devices.telescope));
  if (tc.has_kmirror != (devices.kmirror != nullptr))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("telescope '{}': config has_kmirror {} but the devices {} one",
                    devices.telescope, tc.has_kmirror, devices.kmirror ? "have" : "have no"));
  if (tc.has_fiber_selector != (devices.fiber_selector != nullptr))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("telescope '{}': config has_fiber_selector {} but the devices {} one",
                            devices.telescope, tc.has_fiber_selector,
                            devices.fiber_selector ? "have" : "have no"));
  if (devices.cameras.size() != tc.cameras.size())
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("telescope '{}': {} cameras configured, {} given", devices.telescope,
                            tc.cameras.size(), devices.cameras.size()));
  if (!solver || !catalog)
    return fail(ErrorCode::kInvalidArgument, "TelescopeUnit needs a solver and a catalog");
  auto impl = std::make_unique<Impl>(executor);
  for (std::size_t i = 0; i < devices.cameras.size(); ++i) {
    if (!devices.cameras[i] || devices.cameras[i]->name() != tc.cameras[i])
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("telescope '{}': camera {} should be '{}'", devices.telescope, i,
                              tc.cameras[i]));
    auto p = optics::configured_camera_placement(devices.telescope, tc, tc.cameras[i]);
    if (!p) return tl::unexpected(p.error());
    impl->placements.push_back(*p);
  }
  // The paper's thresholds from the config drive the star selection.
  options.find_stars.select.saturation_adu = config.thresholds.saturation_adu;
  options.find_stars.select.edge_px = config.thresholds.edge_margin_px;
  options.find_stars.select.isolation_fwhm = config.thresholds.isolation_fwhm;
  options.find_stars.select.n_best = config.thresholds.guide_star_count;
  impl->devices = std::move(devices);
  impl->config = config;
  impl->telescope = tc;
  impl->solver = std::move(solver);
  impl->catalog = std::move(catalog);
  impl->options = std::move(options);
  impl->kernel_fwhm.assign(impl->placements.size(), impl->options.find_stars.daofind.fwhm_px);
  return std::unique_ptr<TelescopeUnit>(new TelescopeUnit(std::move(impl)));
}

TelescopeUnit::TelescopeUnit(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TelescopeUnit::~TelescopeUnit() = default;

const std::string& TelescopeUnit::name() const {
  return impl_->devices.telescope;
}
const core::TelescopeConfig& TelescopeUnit::telescope_config() const {
  return impl_->telescope;
}
const core::ObservatoryConfig& TelescopeUnit::config() const {
  return impl_->config;
}
const UnitOptions& TelescopeUnit::options() const {
  return impl_->options;
}
devices::TelescopeDevices& TelescopeUnit::devices() {
  return impl_->devices;
}
actor::Executor& TelescopeUnit::executor() {
  return impl_->executor;
}
const std::vector<optics::CameraPlacement>& TelescopeUnit::placements() const {
  return impl_->placements;
}

std::uint32_t TelescopeUnit::status() const {
  return impl_->status;
}
bool TelescopeUnit::idle() const {
  return (impl_->status & kNonIdle) == 0;
}
void TelescopeUnit::on_status(std::function<void(std::uint32_t)> callback) {
  impl_->status_cb = std::move(callback);
}
void TelescopeUnit::on_guide_iteration(std::function<void(const GuideIteration&)> callback) {
  impl_->iteration_cb = std::move(callback);
}
void TelescopeUnit::on_acquisition_step(std::function<void(const AcquisitionStep&)> callback) {
  impl_->step_cb = std::move(callback);
}

void TelescopeUnit::set_status_bits(std::uint32_t set, std::uint32_t clear) {
  impl_->set_status((impl_->status & ~clear) | set);
}

void UnitImpl::set_status(std::uint32_t s) {
  // Between two steps of a sequence the unit is WAITING, never IDLE.
  if ((s & kNonIdle) == 0 && in_sequence) s = kWaiting;
  if (s == 0) s = kIdle;
  if ((s & kNonIdle) != 0) s &= ~(kIdle | kFailed);
  if (s == status) return;
  status = s;
  if (status_cb) status_cb(status);
}

core::Result<TelescopeUnit::SequenceGuard> TelescopeUnit::begin_sequence(std::uint32_t bit) {
  if (!idle())
    return fail(ErrorCode::kBusy, fmt::format("telescope {} is busy ({}); stop it first", name(),
                                              status_labels(status())));
  impl_->stop_hard = false;
  impl_->stop_soft = false;
  const std::uint32_t prior = impl_->status;
  impl_->in_sequence = true;
  impl_->set_status(bit);
  return SequenceGuard(this, bit, prior);
}

void refuse_or_fail(TelescopeUnit::SequenceGuard& guard, const core::Error& e) {
  if (e.code == ErrorCode::kOutOfRange || e.code == ErrorCode::kInvalidArgument ||
      e.code == ErrorCode::kNotFound)
    guard.refuse();
  else if (e.code != ErrorCode::kCancelled)
    guard.fail();
}

TelescopeUnit::SequenceGuard::SequenceGuard(SequenceGuard&& o) noexcept
    : unit_(o.unit_), bit_(o.bit_), prior_(o.prior_), failed_(o.failed_), refused_(o.refused_) {
  o.unit_ = nullptr;
}

TelescopeUnit::SequenceGuard::~SequenceGuard() {
  if (unit_ == nullptr) return;
  unit_->impl_->in_sequence = false;
  unit_->impl_->set_status(failed_ ? kFailed : refused_ ? prior_ : kIdle);
}

void TelescopeUnit::stop(bool soft) {
  if (soft) {
    impl_->stop_soft = true;
    if (!idle()) set_status_bits(kStopping, 0);
    return;
  }
  impl_->stop_hard = true;
  if (!idle()) set_status_bits(kStopping, 0);
  impl_->cancel.emit(asio::cancellation_type::terminal);
  for (auto& s : impl_->child_signals) s->emit(asio::cancellation_type::terminal);
}

bool TelescopeUnit::stop_requested() const {
  return impl_->stop_hard;
}
core::Status TelescopeUnit::check_stop() const {
  if (impl_->stop_hard) return fail(ErrorCode::kCancelled, "stopped");
  return core::ok();
}
asio::cancellation_slot TelescopeUnit::cancel_slot() {
  return impl_->cancel.slot();
}
void TelescopeUnit::begin_cancellable() {}
void TelescopeUnit::end_cancellable() {
  impl_->cancel.slot().clear();
}

core::Status TelescopeUnit::offset(const GuideOffset& o) {
  if ((impl_->status & kGuiding) == 0 && (impl_->status & kAcquiring) == 0)
    return fail(ErrorCode::kUnavailable, fmt::format("telescope {} is not guiding", name()));
  if (auto s = o.validate(); !s) return s;
  impl_->pending_offsets.push_back(o);
  return core::ok();
}

core::Status TelescopeUnit::set_pixel(double x_px, double z_px) {
  if (!finite_all({x_px, z_px}) || x_px < 1 || z_px < 1 || x_px > 5000 || z_px > 2000)
    return fail(
        ErrorCode::kOutOfRange,
        fmt::format("set-pixel ({}, {}) is outside the 5000 x 2000 full frame", x_px, z_px));
  impl_->pending_pixel = std::array<double, 2>{x_px, z_px};
  return core::ok();
}

core::Status TelescopeUnit::set_ifu_pixel(std::array<double, 2> pixel) {
  if (!on_full_frame(pixel))
    return fail(ErrorCode::kOutOfRange,
                fmt::format("IFU pixel ({}, {}) is outside the 5000 x 2000 full frame", pixel[0],
                            pixel[1]));
  impl_->telescope.ifu_pixel = pixel;
  return core::ok();
}

const astrometry::Catalog& TelescopeUnit::catalog() const {
  return *impl_->catalog;
}

core::Status TelescopeUnit::reset_pixel() {
  impl_->pending_pixel = impl_->telescope.ifu_pixel;
  return core::ok();
}

void TelescopeUnit::set_corrections_enabled(bool enabled) {
  impl_->corrections = enabled;
}
bool TelescopeUnit::corrections_enabled() const {
  return impl_->corrections;
}

int UnitImpl::camera_index(std::string_view camera) const {
  for (std::size_t i = 0; i < placements.size(); ++i)
    if (placements[i].camera == camera) return static_cast<int>(i);
  return -1;
}

core::Status TelescopeUnit::set_dark(std::string_view camera, image::ImageF dark,
                                     double exptime_s) {
  const int i = impl_->camera_index(camera);
  if (i < 0) return fail(ErrorCode::kNotFound, fmt::format("no camera '{}' on {}", camera, name()));
  const auto& p = impl_->placements[i];
  if (dark.width() != p.width_px || dark.height() != p.height_px || !(exptime_s >= 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("dark of {}x{} px, {} s: must be {}x{} px and exptime >= 0",
                            dark.width(), dark.height(), exptime_s, p.width_px, p.height_px));
  impl_->darks[std::string(camera)] = Impl::Dark{std::move(dark), exptime_s};
  return core::ok();
}

core::Status TelescopeUnit::set_bad_pixel_mask(std::string_view camera, image::Mask mask) {
  const int i = impl_->camera_index(camera);
  if (i < 0) return fail(ErrorCode::kNotFound, fmt::format("no camera '{}' on {}", camera, name()));
  const auto& p = impl_->placements[i];
  if (mask.width() != p.width_px || mask.height() != p.height_px)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("mask of {}x{} px must be {}x{} px", mask.width(), mask.height(),
                            p.width_px, p.height_px));
  impl_->masks[std::string(camera)] = std::move(mask);
  return core::ok();
}

const std::vector<PointingRecord>& TelescopeUnit::pointing_records() const {
  return impl_->records;
}

image::ImageF TelescopeUnit::calibrated(const devices::Frame& frame) const {
  auto it = impl_->darks.find(frame.camera);
  if (it == impl_->darks.end() || it->second.image.width() != frame.image.width() ||
      it->second.image.height() != frame.image.height())
    return image::to_float(frame.image);
  // A dark of another exposure time is scaled (dark current dominates the guide cameras' dark;
  // the bias is a small constant the background estimate takes up). One pass: conversion and
  // subtraction together.
  const double k = it->second.exptime_s > 0 ? frame.exptime_s / it->second.exptime_s : 1.0;
  return image::to_float(frame.image, it->second.image, k);
}

const image::Mask* TelescopeUnit::mask(std::string_view camera) const {
  auto it = impl_->masks.find(camera);
  return it == impl_->masks.end() ? nullptr : &it->second;
}

asio::awaitable<core::Status> TelescopeUnit::slew_and_settle(core::SkyPosition target,
                                                             double pa_deg) {
  devices::Mount& mount = *impl_->devices.mount;
  set_status_bits(kSlewing, 0);
  auto go = mount.goto_ra_dec_j2000(target);
  if (auto st = co_await std::move(go); !st) co_return tl::unexpected(st.error());
  // A goto that failed leaves the memory: its corrections still belong to its target.
  impl_->pointed = UnitImpl::Pointed{target, pa_deg};
  if (impl_->devices.kmirror) {
    auto km = impl_->devices.kmirror->slew_start(target, pa_deg);
    if (auto ks = co_await std::move(km); !ks) co_return tl::unexpected(ks.error());
  }
  auto settle =
      mount.wait_settled(impl_->options.settle_axis_error_arcsec, impl_->options.settle_timeout_s);
  auto ss = co_await std::move(settle);
  set_status_bits(0, kSlewing);
  if (!ss && ss.error().code != core::ErrorCode::kTimeout) co_return tl::unexpected(ss.error());
  co_return core::ok();
}

core::TimePoint UnitImpl::focuser_deadline(double distance_dt) const {
  const double rate =
      slowest_focuser_s_per_dt > 0 ? slowest_focuser_s_per_dt : options.focuser_prior_s_per_dt;
  return executor.now() +
         actor::seconds(std::max(options.focuser_timeout_min_s,
                                 options.focuser_timeout_factor * rate * std::abs(distance_dt)));
}

asio::awaitable<core::Result<devices::FocuserState>> TelescopeUnit::focuser_status() {
  UnitImpl& impl = *impl_;
  if (!impl.devices.focuser)
    co_return core::fail(ErrorCode::kUnavailable, impl.devices.telescope + " has no focuser");
  auto op = actor::with_deadline(impl.executor, impl.devices.focuser->status(),
                                 impl.focuser_deadline(0.0), "focuser " + impl.devices.telescope);
  co_return co_await std::move(op);
}

asio::awaitable<core::Result<devices::FocuserState>> TelescopeUnit::move_focuser(double target_dt) {
  UnitImpl& impl = *impl_;
  auto status_op = focuser_status();
  auto state = co_await std::move(status_op);
  if (!state) co_return state;
  const std::string what = "focuser " + impl.devices.telescope;
  const double distance = std::abs(target_dt - state->position_dt);
  const core::TimePoint t0 = impl.executor.now();
  auto move_op =
      actor::with_deadline(impl.executor, impl.devices.focuser->move_absolute_dt(target_dt),
                           impl.focuser_deadline(distance), what);
  auto moved = co_await std::move(move_op);
  constexpr double kTimedDistanceDt = 0.5;  // shorter moves are mostly the call's own latency
  if (moved && distance >= kTimedDistanceDt)
    impl.slowest_focuser_s_per_dt =
        std::max(impl.slowest_focuser_s_per_dt,
                 std::chrono::duration<double>(impl.executor.now() - t0).count() / distance);
  co_return moved;
}

core::TimePoint UnitImpl::expose_deadline(std::size_t camera, core::TimePoint start,
                                          double exptime_s) const {
  const double readout = camera < slowest_readout_s.size() ? slowest_readout_s[camera] : 0.0;
  const double t = std::max(exptime_s, 0.0);
  const double margin = options.expose_timeout_readouts * readout;
  if (camera < unanswering.size() && unanswering[camera])
    return start + actor::seconds(t + std::max(options.unanswering_grace_s, margin));
  return start + actor::seconds(t * (1.0 + options.expose_timeout_exptimes) +
                                std::max(options.expose_timeout_min_s, margin));
}

void UnitImpl::answered(std::size_t camera, core::TimePoint start, double exptime_s,
                        const core::Result<devices::Frame>& outcome) {
  if (slowest_readout_s.size() <= camera) slowest_readout_s.resize(camera + 1, 0.0);
  if (unanswering.size() <= camera) unanswering.resize(camera + 1, false);
  if (!outcome) {
    if (outcome.error().code == ErrorCode::kTimeout) unanswering[camera] = true;
    return;
  }
  unanswering[camera] = false;
  const double readout =
      std::chrono::duration<double>(executor.now() - start).count() - std::max(exptime_s, 0.0);
  if (std::isfinite(readout))
    slowest_readout_s[camera] = std::max(slowest_readout_s[camera], readout);
}

asio::awaitable<std::vector<core::Result<devices::Frame>>> TelescopeUnit::expose_all(
    devices::ExposeRequest request) {
  const std::size_t n = impl_->devices.cameras.size();
  struct Shared {
    std::vector<core::Result<devices::Frame>> results;
    std::size_t pending = 0;
    actor::Event done;
  };
  auto shared = std::make_shared<Shared>();
  shared->results.assign(n, fail(ErrorCode::kCancelled, "not exposed"));
  shared->pending = n;
  set_status_bits(kExposing, 0);
  impl_->child_signals.clear();
  for (std::size_t i = 0; i < n; ++i) {
    auto sig = std::make_shared<asio::cancellation_signal>();
    impl_->child_signals.push_back(sig);
    auto cam = impl_->devices.cameras[i];
    auto op = [](std::shared_ptr<devices::Camera> c,
                 devices::ExposeRequest r) -> devices::Async<devices::Frame> {
      co_await asio::this_coro::throw_if_cancelled(false);
      auto e = c->expose(r);
      co_return co_await std::move(e);
    };
    const core::TimePoint t0 = impl_->executor.now();
    auto bounded = actor::with_deadline(
        impl_->executor, op(cam, request), impl_->expose_deadline(i, t0, request.exptime_s),
        fmt::format("camera {}.{}", impl_->devices.telescope, impl_->placements[i].camera));
    asio::co_spawn(
        impl_->executor.get_executor(), std::move(bounded),
        asio::bind_cancellation_slot(
            sig->slot(), [shared, i, sig, t0, exptime = request.exptime_s, impl = impl_.get()](
                             std::exception_ptr e, core::Result<devices::Frame> r) {
              if (e) {
                shared->results[i] = fail(ErrorCode::kInternal, "exposure threw");
              } else {
                impl->answered(i, t0, exptime, r);
                shared->results[i] = std::move(r);
              }
              if (--shared->pending == 0) shared->done.set();
            }));
  }
  if (n > 0) {
    auto w = shared->done.wait(impl_->executor);
    core::Status st = co_await std::move(w);
    if (!st) {
      for (auto& s : impl_->child_signals) s->emit(asio::cancellation_type::terminal);
    }
  }
  impl_->child_signals.clear();
  set_status_bits(0, kExposing);
  for (std::size_t i = 0; i < n; ++i) {
    auto& r = shared->results[i];
    if (r && r->camera.empty()) r->camera = impl_->placements[i].camera;
  }
  // A frame that names no pointing (no WCS, no RA/DEC: a camera without lvmcam's scraper, as the
  // GigE and INDI drivers' own frames can be) gets the mount's reported place, as lvmcam writes
  // it, for the solver's hint (hint_from_header).
  auto bare = [](const core::Result<devices::Frame>& r) {
    return r && !r->header.contains("CRVAL1") && !header_pointing(r->header);
  };
  if (std::any_of(shared->results.begin(), shared->results.end(), bare)) {
    auto st_op = impl_->devices.mount->status();
    auto st = co_await std::move(st_op);
    for (auto& r : shared->results) {
      if (!st || !bare(r)) continue;
      r->header.set("RA", st->j2000.ra.wrap_0_360().deg(), "[deg] the mount's pointing (J2000)");
      r->header.set("DEC", st->j2000.dec.deg(), "[deg] the mount's pointing (J2000)");
    }
  }
  co_return shared->results;
}

// --- star lists and solving --------------------------------------------------------------------

namespace {
// The sources as the solver's stars; *n_sources their count: what clouds dim. The detections
// the rules left out are not counted: a warm column's tens of detections, a trail's, the
// saturated and the edge ones shine through a cloud and hid it from the star-count rules.
std::vector<astrometry::ImageStar> image_stars(const image::SourceList& list, int* n_sources) {
  std::vector<astrometry::ImageStar> stars;
  stars.reserve(list.sources.size());
  for (const auto& d : list.sources) stars.push_back({d.x_px, d.y_px, d.flux_adu});
  if (n_sources) *n_sources = static_cast<int>(list.sources.size());
  return stars;
}
}  // namespace

image::FindStarsOptions UnitImpl::find_stars_for(int camera) const {
  image::FindStarsOptions fo = options.find_stars;
  if (camera >= 0 && camera < static_cast<int>(kernel_fwhm.size()))
    fo.daofind.fwhm_px = kernel_fwhm[camera];
  return fo;
}

core::Result<std::vector<astrometry::ImageStar>> UnitImpl::detect(const image::ImageF& img,
                                                                  const image::Mask* m,
                                                                  int* n_sources, int camera,
                                                                  bool blind_solve) const {
  image::FindStarsOptions fo = find_stars_for(camera);
  if (blind_solve) fo.daofind.sharp_hi = std::max(fo.daofind.sharp_hi, options.solve_sharp_hi);
  auto list = image::find_sources(img, fo, m);
  if (!list) return tl::unexpected(list.error());
  return image_stars(*list, n_sources);
}

core::Result<std::vector<astrometry::ImageStar>> UnitImpl::detect_matched(const image::ImageF& img,
                                                                          const image::Mask* m,
                                                                          int* n_sources,
                                                                          int camera) const {
  const double base = options.find_stars.daofind.fwhm_px;
  if (camera < 0 || camera >= static_cast<int>(kernel_fwhm.size()) ||
      options.find_stars.detector != image::DetectorKind::kDaofind ||
      !(options.max_kernel_fwhm_px > base))
    return detect(img, m, n_sources, camera);
  auto list = image::find_stars(img, find_stars_for(camera), m);
  if (!list) return detect(img, m, n_sources, camera);
  const double fwhm = list->selection.frame_fwhm_px;
  if (std::isfinite(fwhm) && fwhm > 0.0) {
    const double wanted = std::clamp(fwhm, base, options.max_kernel_fwhm_px);
    constexpr double kHysteresis = 1.3;  // a frame's FWHM varies by 10-20 % with the seeing
    double& now = kernel_fwhm[camera];
    if (wanted >= now * kHysteresis || wanted <= now / kHysteresis) {
      now = wanted;
      return detect(img, m, n_sources, camera);
    }
  }
  // The kernel stays: the measurement's own detections are the frame's.
  return image_stars(
      image::sources_of(list->detections, img.width(), img.height(), options.find_stars.select),
      n_sources);
}

image::FindStarsOptions TelescopeUnit::find_stars_options(std::string_view camera) const {
  return impl_->find_stars_for(impl_->camera_index(camera));
}

namespace {
// The middle of a frame's exposure: the epoch its stars are seen at.
core::TimePoint mid_exposure(const devices::Frame& frame) {
  return frame.start + std::chrono::duration_cast<core::Duration>(
                           std::chrono::duration<double>(0.5 * frame.exptime_s));
}
}  // namespace

astrometry::SolveOptions UnitImpl::solve_options(const optics::CameraPlacement& p,
                                                 core::TimePoint when) const {
  astrometry::SolveOptions so;
  so.epoch_jyear = core::julian_epoch(when);
  so.width_px = p.width_px;
  so.height_px = p.height_px;
  so.scale_arcsec_per_px = telescope.plate_scale_arcsec_per_px;
  so.search_radius_deg = options.solve_search_radius_deg;
  so.max_sip_order = 0;
  return so;
}

FieldSolution UnitImpl::combine(std::span<const CameraMatches> cams, std::array<double, 2> ref,
                                core::TimePoint time, bool learn) {
  FieldSolution out;
  out.time = time;
  std::vector<astrometry::FitPoint> pts;
  std::optional<core::SkyPosition> guess;
  for (const auto& c : cams) {
    const bool placed = c.index >= 0 && static_cast<std::size_t>(c.index) < placements.size();
    out.cameras.push_back(placed ? with_source_marks(c, placements[c.index], ref) : c.solution);
    if (!c.solution.solved) continue;
    const auto& p = placements[c.index];
    for (const auto& m : c.matches) {
      auto ff = optics::camera_to_full_frame(p, m.x_px, m.y_px);
      pts.push_back({ff[0], ff[1], m.ra_deg, m.dec_deg});
    }
    if (!guess && c.wcs) {
      auto ff_to_cam = optics::full_frame_to_camera(p, ref[0], ref[1]);
      if (auto s = c.wcs->pixel_to_sky(ff_to_cam[0], ff_to_cam[1])) guess = *s;
    }
  }
  if (pts.size() < 6) {
    out.reason = fmt::format("{} matched stars over all cameras (need 6)", pts.size());
    for (const auto& c : out.cameras)
      if (!c.solved) out.reason += fmt::format("; {}: {}", c.camera, c.reason);
    return out;
  }
  astrometry::TanFitOptions to;
  to.crpix_x = ref[0];
  to.crpix_y = ref[1];
  to.crval_guess = guess;
  auto fit = astrometry::fit_tan(pts, to);
  if (!fit) {
    out.reason = "full-frame fit: " + fit.error().message;
    return out;
  }
  auto wcs = fit->wcs();
  if (!wcs) {
    out.reason = "full-frame WCS: " + wcs.error().message;
    return out;
  }
  out.solved = true;
  out.wcs = std::move(*wcs);
  const auto tp = out.wcs.tan_parameters();
  out.pointing = {core::Angle::from_deg(tp.crval_ra_deg), core::Angle::from_deg(tp.crval_dec_deg)};
  out.pa_deg = out.wcs.position_angle().wrap_0_360().deg();
  out.scale_arcsec_per_px = out.wcs.scale_arcsec_per_px();
  out.parity = out.wcs.parity();
  out.n_matched = fit->n_inliers;
  out.rms_arcsec = fit->rms_arcsec;
  // Not while guiding (a re-acquisition inside the guide loop): the loop's references are
  // full-frame positions through the placements it started with.
  if (!learn || !(options.placement_learning_gain > 0.0) || (status & kGuiding) != 0) return out;
  const auto deviations = placement_deviations(placements, cams, out.wcs);
  if (deviations.size() < 2) return out;
  const double gain = std::max(options.placement_learning_gain, 1.0 / ++placement_updates);
  // In place: the guide loop's context holds a span over the placements.
  const auto refined = refine_placements(placements, deviations, gain, telescope.ifu_pixel);
  std::copy(refined.begin(), refined.end(), placements.begin());
  return out;
}

core::Status UnitImpl::hint_from_header(const image::Header& header,
                                        const optics::CameraPlacement& p,
                                        astrometry::SolveOptions& so) const {
  const double cx = 0.5 * (p.width_px + 1), cy = 0.5 * (p.height_px + 1);
  auto header_wcs = astrometry::Wcs::from_header(header);
  if (header_wcs) {
    auto hint = header_wcs->pixel_to_sky(cx, cy);
    if (!hint) return tl::unexpected(hint.error());
    so.hint = *hint;
    return core::ok();
  }
  // The telescope's pointing is the IFU's: the chip centre lies its full-frame distance from it,
  // in a direction that depends on the field's orientation, so the search grows by that distance.
  const std::optional<core::SkyPosition> pointing = header_pointing(header);
  if (!pointing)
    return fail(ErrorCode::kNotFound,
                fmt::format("no WCS in the frame header ({}) and no RA/DEC of the pointing",
                            header_wcs.error().message));
  const auto centre = optics::camera_to_full_frame(p, cx, cy);
  const double off_px =
      std::hypot(centre[0] - telescope.ifu_pixel[0], centre[1] - telescope.ifu_pixel[1]);
  so.hint = *pointing;
  so.search_radius_deg =
      std::min(10.0, so.search_radius_deg + off_px * telescope.plate_scale_arcsec_per_px / 3600.0);
  return core::ok();
}

CameraMatches UnitImpl::solve_camera(const devices::Frame& frame, const image::ImageF& img,
                                     const image::Mask* m) const {
  CameraMatches cm;
  cm.index = camera_index(frame.camera);
  cm.solution.camera = frame.camera;
  cm.solution.frame_number = frame.frame_number;
  cm.solution.filename = frame.filename;
  cm.solution.focus_dt =
      frame.header.get_double_or("FOCUSDT", std::numeric_limits<double>::quiet_NaN());
  if (cm.index < 0) {
    cm.solution.reason = "unknown camera";
    return cm;
  }
  auto stars = detect_matched(img, m, &cm.solution.n_stars, cm.index);
  if (!stars) {
    cm.solution.reason = stars.error().message;
    return cm;
  }
  cm.stars = *stars;
  const auto& p = placements[cm.index];
  auto so = solve_options(p, mid_exposure(frame));
  if (core::Status h = hint_from_header(frame.header, p, so); !h) {
    cm.solution.reason = h.error().message;
    return cm;
  }
  if (cm.stars.size() < 4) {
    cm.solution.reason = fmt::format("{} stars (need 4)", cm.stars.size());
    return cm;
  }
  auto r = solver->solve(cm.stars, so);
  if (r && !r->solved && options.find_stars.detector == image::DetectorKind::kDaofind &&
      options.solve_sharp_hi > options.find_stars.daofind.sharp_hi) {
    // Unsolved: again with the undersampled stars of good seeing (UnitOptions::solve_sharp_hi).
    int n_wide = 0;
    auto wide = detect(img, m, &n_wide, cm.index, true);
    if (wide && wide->size() > cm.stars.size()) {
      auto r2 = solver->solve(*wide, so);
      if (r2 && r2->solved) {
        cm.stars = std::move(*wide);
        cm.solution.n_stars = n_wide;
        r = std::move(r2);
      }
    }
  }
  if (!r) {
    cm.solution.reason = r.error().message;
    return cm;
  }
  take(cm, std::move(*r));
  if (cm.solution.solved) cm.solution.wcs_mode = "astrometrynet";
  return cm;
}

double TelescopeUnit::kernel_fwhm_px(std::string_view camera) const {
  return impl_->find_stars_for(impl_->camera_index(camera)).daofind.fwhm_px;
}

CameraMatches TelescopeUnit::solve_camera(const devices::Frame& frame) const {
  return impl_->solve_camera(frame, calibrated(frame), mask(frame.camera));
}

CameraMatches TelescopeUnit::track_camera(const devices::Frame& frame, int index,
                                          const astrometry::Wcs& previous,
                                          const astrometry::TrackingReference* reference,
                                          const astrometry::TrackingOptions& tracking) const {
  CameraMatches cm;
  cm.index = index;
  cm.solution.camera = frame.camera;
  cm.solution.frame_number = frame.frame_number;
  cm.solution.filename = frame.filename;
  cm.solution.focus_dt =
      frame.header.get_double_or("FOCUSDT", std::numeric_limits<double>::quiet_NaN());
  auto st = impl_->detect(calibrated(frame), mask(frame.camera), &cm.solution.n_stars, index);
  if (st) cm.stars = std::move(*st);
  if (reference == nullptr) return cm;
  if (cm.stars.size() < 4) {
    cm.solution.reason = fmt::format("{} stars", cm.stars.size());
    return cm;
  }
  auto so = impl_->solve_options(impl_->placements[index], mid_exposure(frame));
  auto r = astrometry::track(*reference, previous, cm.stars, so, tracking);
  if (r) {
    impl_->take(cm, std::move(*r));
    if (cm.solution.solved) cm.solution.wcs_mode = "gaia";
  } else
    cm.solution.reason = r.error().message;
  return cm;
}

std::optional<astrometry::TrackingReference> TelescopeUnit::tracking_reference(
    const CameraMatches& c) const {
  if (!c.wcs || c.index < 0) return std::nullopt;
  auto so = impl_->solve_options(impl_->placements[c.index], impl_->executor.now());
  auto tr = astrometry::make_tracking_reference(*impl_->catalog, *c.wcs, so,
                                                impl_->options.catalog_mag_limit);
  if (!tr) return std::nullopt;
  return std::move(*tr);
}

std::vector<control::GuideStar> TelescopeUnit::paper_guide_stars(const devices::Frame& frame,
                                                                 const CameraMatches& c) const {
  std::vector<control::GuideStar> out;
  auto list = image::find_stars(calibrated(frame), impl_->options.find_stars, mask(frame.camera));
  if (!list) return out;
  // Each selected star at its detection among c.stars: the next frames re-find detections, so a
  // fitted centre would show its offset from the detector's centroid as a motion.
  constexpr double kSameStarPx = 1.5;
  for (int k : list->selection.selected) {
    const image::Star& s = list->stars[k];
    const astrometry::ImageStar* best = nullptr;
    double best_d = kSameStarPx;
    for (const auto& d : c.stars) {
      const double r = std::hypot(d.x_px - s.x_px, d.y_px - s.y_px);
      if (r < best_d) {
        best_d = r;
        best = &d;
      }
    }
    if (best) out.push_back({best->x_px, best->y_px, best->flux});
  }
  return out;
}

void UnitImpl::take(CameraMatches& cm, astrometry::SolveResult r) const {
  if (!r.solved) {
    cm.solution.solved = false;
    cm.solution.reason = r.reason;
    return;
  }
  cm.solution.solved = true;
  cm.solution.reason.clear();
  cm.solution.n_matched = r.n_matched();
  cm.solution.rms_arcsec = r.rms_arcsec;
  cm.matches = std::move(r.matches);
  cm.solution.wcs = r.wcs;
  cm.wcs = std::move(r.wcs);
}

FieldSolution TelescopeUnit::solve_field(std::span<const devices::Frame> frames,
                                         std::array<double, 2> reference_pixel) {
  std::vector<CameraMatches> cams;
  core::TimePoint t{};
  for (const auto& f : frames) {
    if (t == core::TimePoint{}) t = f.start;
    cams.push_back(impl_->solve_camera(f, calibrated(f), mask(f.camera)));
  }
  return impl_->combine(cams, reference_pixel, t, true);
}

}  // namespace lvmagp::agp
