#include "sim_devices/sim_drivers.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

namespace lvmagp::sim_devices {

using devices::Async;
using devices::AsyncStatus;
using devices::CameraState;
using devices::ExposeRequest;
using devices::FiberSelectorState;
using devices::FocuserState;
using devices::Frame;
using devices::ImageType;
using devices::KMirrorState;
using devices::MountAxisState;
using devices::MountOffset;
using devices::MountState;
using devices::TelescopeDevices;

namespace {

using core::ErrorCode;

constexpr core::Duration kSettleMargin = std::chrono::milliseconds(1);

// Waits until `end()` says no motion is running: one clock timer per known end time (an end
// that moves, e.g. a new command, is waited for again).
template <typename EndFn>
asio::awaitable<core::Status> wait_until_idle(actor::Executor& ex, EndFn end) {
  for (;;) {
    const std::optional<core::TimePoint> when = end();
    if (!when || *when <= ex.now()) co_return core::ok();
    auto op = actor::sleep_until(ex, *when);
    core::Status s = co_await std::move(op);
    if (!s) co_return s;
  }
}

// Waits for the motion `started` began (if it did) to end, then returns the device's state.
template <typename Sim, typename StateFn>
Async<std::invoke_result_t<StateFn>> finish_motion(actor::Executor& ex, Sim& sim,
                                                   core::Status started, StateFn state) {
  if (!started) co_return tl::unexpected(started.error());
  auto op = wait_until_idle(ex, [&sim] { return sim.motion_end(); });
  if (core::Status s = co_await std::move(op); !s) co_return tl::unexpected(s.error());
  co_return state();
}

core::Status check_finite(std::string_view what, double v) {
  if (!std::isfinite(v))
    return core::fail(ErrorCode::kInvalidArgument, fmt::format("{} {} is not finite", what, v));
  return core::ok();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Mount

Async<MountState> SimMount::status() {
  const sim::MountStatus st = mount_.status();
  MountState m;
  m.timestamp = st.timestamp;
  m.connected = st.is_connected;
  m.slewing = st.is_slewing;
  m.tracking = st.is_tracking;
  m.j2000 = st.j2000;
  m.altitude = st.altitude;
  m.azimuth = st.azimuth;
  m.field_angle = st.field_angle_here;
  m.field_angle_rate_deg_per_s = st.field_angle_rate_deg_per_s;
  auto axis = [](const sim::MountAxisStatus& a) {
    return MountAxisState{a.is_enabled, a.position.deg(), a.rms_error_arcsec,
                          a.dist_to_target_arcsec};
  };
  m.axis0 = axis(st.axis0);
  m.axis1 = axis(st.axis1);
  m.offset_ra_arcsec = st.offset_ra_arcsec;
  m.offset_dec_arcsec = st.offset_dec_arcsec;
  m.offset_axis0_arcsec = st.offset_axis0_arcsec;
  m.offset_axis1_arcsec = st.offset_axis1_arcsec;
  m.model = model();
  co_return m;
}

devices::PointingModelState SimMount::model() const {
  const sim::MountStatus st = mount_.status();
  devices::PointingModelState m;
  m.num_points_total = st.model_points_total;
  m.num_points_enabled = st.model_points_enabled;
  m.rms_error_arcsec = st.model_rms_arcsec;
  m.filename = st.model_filename;
  return m;
}

Async<devices::PointingModelState> SimMount::model_add_point(core::SkyPosition actual) {
  if (core::Status s = mount_.model_add_point(actual); !s) co_return tl::unexpected(s.error());
  co_return model();
}

Async<devices::PointingModelState> SimMount::model_set_enabled(std::vector<int> points,
                                                               bool enabled) {
  if (core::Status s = mount_.model_set_enabled(points, enabled); !s)
    co_return tl::unexpected(s.error());
  co_return model();
}

Async<devices::PointingModelState> SimMount::model_delete_points(std::vector<int> points) {
  if (core::Status s = mount_.model_delete_points(points); !s) co_return tl::unexpected(s.error());
  co_return model();
}

Async<devices::PointingModelState> SimMount::model_clear() {
  mount_.model_clear();
  co_return model();
}

Async<devices::PointingModelState> SimMount::model_save(std::string filename) {
  if (core::Status s = mount_.model_save(filename); !s) co_return tl::unexpected(s.error());
  co_return model();
}

Async<devices::PointingModelState> SimMount::model_load(std::string filename) {
  if (core::Status s = mount_.model_load(filename); !s) co_return tl::unexpected(s.error());
  co_return model();
}

asio::awaitable<core::Status> SimMount::wait_motion() {
  return wait_until_idle(ex_, [this] { return mount_.motion_end(); });
}

AsyncStatus SimMount::goto_ra_dec_j2000(core::SkyPosition target) {
  if (core::Status s = mount_.goto_ra_dec_j2000(target); !s) co_return s;
  co_return co_await wait_motion();
}

AsyncStatus SimMount::goto_alt_az(core::Angle altitude, core::Angle azimuth) {
  if (core::Status s = mount_.goto_alt_az(altitude, azimuth); !s) co_return s;
  co_return co_await wait_motion();
}

asio::awaitable<core::Status> SimMount::wait_settled_until(double axis_error_arcsec,
                                                           core::TimePoint deadline) {
  for (;;) {
    const core::TimePoint now = ex_.now();
    const std::optional<core::TimePoint> end = mount_.motion_end();
    const std::optional<core::TimePoint> at =
        end ? std::nullopt : mount_.settled_at(axis_error_arcsec);
    // ex_.now() again: settled_at() is never before the clock's now at its call, which on a
    // real or scaled clock is later than `now` (comparing with `now` waited out the deadline).
    if (at && *at <= ex_.now()) co_return core::ok();
    if (now >= deadline)
      co_return core::fail(
          ErrorCode::kTimeout,
          fmt::format("mount axes not below {:.2f} arcsec rms error in time", axis_error_arcsec));
    // Slewing: wake at the slew end; settling: a millisecond after settled_at() (the instant the
    // envelope crosses the threshold; lvmpwi wants it below); never: at the deadline.
    const core::TimePoint wake = std::min(end  ? *end
                                          : at ? *at + kSettleMargin
                                               : deadline,
                                          deadline);
    auto op = actor::sleep_until(ex_, wake);
    if (core::Status s = co_await std::move(op); !s) co_return s;
  }
}

AsyncStatus SimMount::offset(const MountOffset& offset) {
  const MountOffset o = offset;  // the caller's object may not outlive the first suspension
  if (!(o.axis_error_arcsec > 0.0))
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("offset axis_error {} arcsec must be > 0", o.axis_error_arcsec));
  if (!(o.timeout_s >= 0.0))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("offset timeout {} s must be >= 0", o.timeout_s));
  const core::TimePoint deadline = ex_.now() + actor::seconds(o.timeout_s);
  if (core::Status s =
          mount_.offset_add_arcsec(o.ra_arcsec, o.dec_arcsec, o.axis0_arcsec, o.axis1_arcsec);
      !s)
    co_return s;
  auto op = wait_settled_until(o.axis_error_arcsec, deadline);
  core::Status s = co_await std::move(op);
  // lvmpwi: "Timed out applying offset." is a warning; the offset stays applied.
  if (!s && s.error().code == ErrorCode::kTimeout) co_return core::ok();
  co_return s;
}

AsyncStatus SimMount::wait_settled(double axis_error_arcsec, double timeout_s) {
  if (!(axis_error_arcsec > 0.0))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("axis_error {} arcsec must be > 0", axis_error_arcsec));
  if (!(timeout_s >= 0.0))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("timeout {} s must be >= 0", timeout_s));
  auto op = wait_settled_until(axis_error_arcsec, ex_.now() + actor::seconds(timeout_s));
  co_return co_await std::move(op);
}

AsyncStatus SimMount::set_tracking(bool on) {
  co_return mount_.set_tracking(on);
}

AsyncStatus SimMount::park() {
  if (core::Status s = mount_.park(); !s) co_return s;
  co_return co_await wait_motion();
}

AsyncStatus SimMount::stop() {
  co_return mount_.stop();
}

// ---------------------------------------------------------------------------------------------
// Focuser

FocuserState SimFocuser::state() const {
  const sim::FocuserStatus st = focuser_.status();
  FocuserState f;
  f.position_dt = st.position_dt;
  f.moving = st.moving;
  f.at_home = st.at_home;
  f.at_limit = st.at_limit;
  f.min_dt = focuser_.config().travel_min_dt;
  f.max_dt = focuser_.config().travel_max_dt;
  f.bench_temperature_degc = bench_ ? bench_(ex_.now()) : std::nan("");
  return f;
}

Async<FocuserState> SimFocuser::status() {
  co_return state();
}

Async<FocuserState> SimFocuser::finish(core::Status started) {
  return finish_motion(ex_, focuser_, std::move(started), [this] { return state(); });
}

Async<FocuserState> SimFocuser::move_absolute_dt(double position_dt) {
  auto op = finish(focuser_.move_absolute(position_dt));
  co_return co_await std::move(op);
}

Async<FocuserState> SimFocuser::move_relative_dt(double delta_dt) {
  auto op = finish(focuser_.move_relative(delta_dt));
  co_return co_await std::move(op);
}

Async<FocuserState> SimFocuser::move_to_home() {
  auto op = finish(focuser_.move_to_home());
  co_return co_await std::move(op);
}

AsyncStatus SimFocuser::stop() {
  co_return focuser_.stop();
}

// ---------------------------------------------------------------------------------------------
// K-mirror

KMirrorState SimKMirror::state() const {
  const sim::KMirrorStatus st = kmirror_.status();
  KMirrorState k;
  k.position_deg = st.position_deg;
  k.moving = st.moving;
  k.slewing = st.slewing;
  k.sky_pa_deg = st.sky_pa_deg;
  k.offset_in_sky_deg = st.offset_in_sky_deg;
  return k;
}

Async<KMirrorState> SimKMirror::status() {
  co_return state();
}

Async<KMirrorState> SimKMirror::finish(core::Status started) {
  return finish_motion(ex_, kmirror_, std::move(started), [this] { return state(); });
}

Async<KMirrorState> SimKMirror::move_absolute_deg(double position_deg) {
  auto op = finish(kmirror_.move_absolute_deg(position_deg));
  co_return co_await std::move(op);
}

AsyncStatus SimKMirror::slew_start(core::SkyPosition target, double offset_angle_deg) {
  const double ra_h = target.ra.wrap_0_360().hours();
  core::Status st = kmirror_.slew_start(ra_h, target.dec.deg(), offset_angle_deg);
  if (!st) co_return st;
  // The approach move first: the field is derotated from trajectory_start() on.
  if (auto when = kmirror_.trajectory_start(); when && *when > ex_.now()) {
    auto op = actor::sleep_until(ex_, *when);
    if (core::Status s = co_await std::move(op); !s) co_return s;
  }
  co_return core::ok();
}

AsyncStatus SimKMirror::slew_adjust(double offset_angle_deg) {
  co_return kmirror_.slew_adjust(offset_angle_deg);
}

AsyncStatus SimKMirror::slew_stop() {
  co_return kmirror_.slew_stop();
}

Async<KMirrorState> SimKMirror::move_to_home() {
  auto op = finish(kmirror_.move_to_home());
  co_return co_await std::move(op);
}

AsyncStatus SimKMirror::park() {
  auto op = finish(kmirror_.park());
  auto r = co_await std::move(op);
  if (!r) co_return tl::unexpected(r.error());
  co_return core::ok();
}

// ---------------------------------------------------------------------------------------------
// Fiber selector

FiberSelectorState SimFiberSelector::state() const {
  const sim::FiberSelectorStatus st = selector_.status();
  return FiberSelectorState{static_cast<double>(st.position_steps), st.named_position, st.moving,
                            selector_.full_turn_steps()};
}

Async<FiberSelectorState> SimFiberSelector::status() {
  co_return state();
}

Async<FiberSelectorState> SimFiberSelector::move_to(std::string position) {
  auto op = finish_motion(ex_, selector_, selector_.move_to_named_position(position),
                          [this] { return state(); });
  co_return co_await std::move(op);
}

Async<FiberSelectorState> SimFiberSelector::move_absolute_steps(double steps) {
  auto op = finish_motion(ex_, selector_, selector_.move_absolute_steps(steps),
                          [this] { return state(); });
  co_return co_await std::move(op);
}

Async<FiberSelectorState> SimFiberSelector::move_relative_steps(double steps) {
  auto op = finish_motion(ex_, selector_, selector_.move_relative_steps(steps),
                          [this] { return state(); });
  co_return co_await std::move(op);
}

Async<std::vector<std::string>> SimFiberSelector::positions() {
  std::vector<std::string> names;
  for (const core::FiberPosition& p : selector_.positions()) names.push_back(p.name);
  co_return names;
}

// ---------------------------------------------------------------------------------------------
// Camera

Async<CameraState> SimCamera::status() {
  const sim::CameraStatus st = camera_.status();
  CameraState c;
  c.camera = name_;
  c.exposing = st.state == sim::CameraState::kIntegrating || st.state == sim::CameraState::kReading;
  c.temperature_degc = st.temperature_degc;
  c.fault = st.fault;
  co_return c;
}

Async<Frame> SimCamera::expose(ExposeRequest request) {
  sim::ImageType type = sim::ImageType::kObject;
  switch (request.type) {
    case ImageType::kObject:
      type = sim::ImageType::kObject;
      break;
    case ImageType::kDark:
      type = sim::ImageType::kDark;
      break;
    case ImageType::kBias:
      type = sim::ImageType::kBias;
      break;
    case ImageType::kFlat:
      co_return core::fail(ErrorCode::kInvalidArgument,
                           "camera " + name_ + ": the simulator has no flat-field source");
  }
  if (auto s = check_finite("exptime (s)", request.exptime_s); !s)
    co_return tl::unexpected(s.error());
  actor::Event done;
  auto on_done = [guard = ex_.guard(), done]() mutable {
    guard->post([done]() mutable { done.set(); });
  };
  if (core::Status s = camera_.expose(request.exptime_s, type, std::move(on_done)); !s)
    co_return tl::unexpected(s.error());
  // The read-out ends exptime + readout after now; the margin only guards against a lost
  // callback (a simulator bug), it is never reached in normal operation.
  const double exptime = type == sim::ImageType::kBias ? 0.0 : request.exptime_s;
  const core::TimePoint deadline = ex_.now() + actor::seconds(exptime + 60.0);
  auto wait = done.wait(ex_, deadline);
  if (core::Status s = co_await std::move(wait); !s) {
    camera_.abort();
    co_return tl::unexpected(s.error());
  }
  auto cf = camera_.read_frame();
  if (!cf) co_return tl::unexpected(cf.error());
  Frame f;
  f.camera = name_;
  f.frame_number = cf->frame_number;
  f.start = cf->start;
  f.exptime_s = cf->exposure_s;
  if (!cf->image.empty() || cf->expected_adu.empty()) {
    f.image = std::move(cf->image);
  } else {  // a noiseless simulator: its expected counts, rounded and clipped to 16 bits
    const image::ImageF& e = cf->expected_adu;
    f.image = image::ImageU16(e.width(), e.height());
    auto out = f.image.pixels();
    auto in = e.pixels();
    for (std::size_t i = 0; i < in.size(); ++i)
      out[i] = static_cast<std::uint16_t>(std::clamp(std::lround(in[i]), 0L, 65535L));
  }
  f.header = std::move(cf->header);
  co_return f;
}

// ---------------------------------------------------------------------------------------------

devices::Async<devices::FibreExposure> SimSpectrograph::expose(double exptime_s) {
  if (!(exptime_s > 0.0 && exptime_s <= 3600.0))
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("spectrograph exposure time {} s must be in (0, 3600]", exptime_s));
  const core::TimePoint start = ex_.now();
  const std::uint64_t n = ++exposures_;
  if (auto s = co_await actor::sleep_for(ex_, std::chrono::duration_cast<core::Duration>(
                                                  std::chrono::duration<double>(exptime_s)));
      !s)
    co_return tl::unexpected(s.error());
  auto counts = observatory_.fibre_exposure(telescope_, start, exptime_s, n);
  if (!counts) co_return tl::unexpected(counts.error());
  devices::FibreExposure e;
  e.start = start;
  e.exptime_s = exptime_s;
  for (const auto& [name, v] : *counts) e.fibres.push_back({name, v[0], v[1]});
  co_return e;
}

core::Result<TelescopeDevices> make_sim_devices(sim::SimulatedObservatory& observatory,
                                                actor::Executor& executor,
                                                std::string_view telescope) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  sim::TelescopeSim& t = **tel;
  TelescopeDevices d;
  d.telescope = t.name;
  d.mount = std::make_shared<SimMount>(*t.mount, executor);
  sim::SimulatedObservatory* obs = &observatory;
  d.focuser = std::make_shared<SimFocuser>(*t.focuser, executor, [obs](core::TimePoint when) {
    return obs->weather_at(when).bench_temperature_degc;
  });
  if (t.kmirror) d.kmirror = std::make_shared<SimKMirror>(*t.kmirror, executor);
  if (t.fiber_selector)
    d.fiber_selector = std::make_shared<SimFiberSelector>(*t.fiber_selector, executor);
  for (const std::string& name : t.config.cameras) {
    auto it = t.cameras.find(name);
    if (it == t.cameras.end())
      return core::fail(ErrorCode::kNotFound,
                        fmt::format("telescope {} has no simulated camera {}", t.name, name));
    d.cameras.push_back(std::make_shared<SimCamera>(name, *it->second, executor));
  }
  if (t.config.has_kmirror || !t.fiber_selector)
    d.spectrograph = std::make_shared<SimSpectrograph>(observatory, t.name, executor);
  return d;
}

}  // namespace lvmagp::sim_devices
