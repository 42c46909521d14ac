// tests/instruments/fakes.hpp: small device drivers for the instrument-actor tests, each a
// hand-written model with known answers on the Executor's (virtual) clock: moves take a known
// time, limits are fixed, bad input fails as the interfaces say.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "actor/executor.hpp"
#include "core/observed.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "devices/camera.hpp"
#include "devices/fiber_selector.hpp"
#include "devices/focuser.hpp"
#include "devices/kmirror.hpp"
#include "devices/mount.hpp"

namespace lvmagp::instruments::testing {

using core::ErrorCode;

class FakeMount final : public devices::Mount {
 public:
  explicit FakeMount(actor::Executor& ex) : ex_(ex) {
    state_.connected = true;
    state_.axis0.enabled = state_.axis1.enabled = true;
    state_.j2000 = {core::Angle::from_deg(0.0), core::Angle::from_deg(-60.0)};
    state_.altitude = core::Angle::from_deg(60.0);
    state_.azimuth = core::Angle::from_deg(180.0);
  }
  double slew_s = 5.0;
  double altitude_limit_deg = 30.0;
  double rms_after_offset_arcsec = 0.1;
  int gotos = 0;
  devices::MountOffset last_offset;

  devices::Async<devices::MountState> status() override {
    state_.timestamp = ex_.now();
    co_return state_;
  }
  devices::AsyncStatus goto_ra_dec_j2000(core::SkyPosition t) override {
    if (t.dec.deg() > 90.0 || t.dec.deg() < -90.0) {
      co_return core::fail(ErrorCode::kInvalidArgument, "Dec outside [-90, 90]");
    }
    auto time = core::Time::from_time_point(ex_.now());
    core::IcrsStar star;
    star.ra = t.ra;
    star.dec = t.dec;
    auto place = core::icrs_to_observed(star, *time, core::lco());
    if (!place) co_return tl::unexpected(place.error());
    if (place->alt.deg() < altitude_limit_deg) {
      co_return core::fail(ErrorCode::kOutOfRange, "target altitude " +
                                                       std::to_string(place->alt.deg()) +
                                                       " deg is below the altitude limit 30 deg");
    }
    co_await move(place->alt, place->az);
    state_.j2000 = t;
    state_.tracking = true;
    co_return core::ok();
  }
  devices::AsyncStatus goto_alt_az(core::Angle alt, core::Angle az) override {
    if (alt.deg() < altitude_limit_deg) {
      co_return core::fail(ErrorCode::kOutOfRange, "below the altitude limit");
    }
    co_await move(alt, az);
    state_.tracking = false;
    co_return core::ok();
  }
  devices::AsyncStatus offset(const devices::MountOffset& o) override {
    last_offset = o;
    state_.offset_ra_arcsec += o.ra_arcsec;
    state_.offset_dec_arcsec += o.dec_arcsec;
    state_.offset_axis0_arcsec += o.axis0_arcsec;
    state_.offset_axis1_arcsec += o.axis1_arcsec;
    auto w = actor::sleep_for(ex_, actor::seconds(std::min(1.0, o.timeout_s)));
    co_await std::move(w);
    state_.axis0.rms_error_arcsec = state_.axis1.rms_error_arcsec = rms_after_offset_arcsec;
    co_return core::ok();
  }
  devices::AsyncStatus wait_settled(double, double) override { co_return core::ok(); }
  devices::AsyncStatus set_tracking(bool on) override {
    state_.tracking = on;
    co_return core::ok();
  }
  devices::AsyncStatus park() override {
    co_await move(core::Angle::from_deg(30.0), core::Angle::from_deg(180.0));
    state_.tracking = false;
    co_return core::ok();
  }
  devices::AsyncStatus stop() override {
    state_.tracking = false;
    co_return core::ok();
  }
  const devices::MountState& state() const { return state_; }

 private:
  asio::awaitable<void> move(core::Angle alt, core::Angle az) {
    ++gotos;
    state_.slewing = true;
    auto w = actor::sleep_for(ex_, actor::seconds(slew_s));
    co_await std::move(w);
    state_.slewing = false;
    state_.altitude = alt;
    state_.azimuth = az;
    state_.offset_ra_arcsec = state_.offset_dec_arcsec = 0.0;
    state_.offset_axis0_arcsec = state_.offset_axis1_arcsec = 0.0;
  }
  actor::Executor& ex_;
  devices::MountState state_;
};

// Travel -2 ... 82 DT (lvmtan's -21000 ... 21000 steps), 10 DT/s, home 40 DT.
class FakeFocuser final : public devices::Focuser {
 public:
  explicit FakeFocuser(actor::Executor& ex) : ex_(ex) {}
  devices::Async<devices::FocuserState> status() override { co_return state(); }
  devices::Async<devices::FocuserState> move_absolute_dt(double p) override {
    if (moving_) co_return core::fail(ErrorCode::kBusy, "focuser is moving");
    if (p < -2.0 || p > 82.0) co_return core::fail(ErrorCode::kOutOfRange, "beyond the travel");
    moving_ = true;
    auto w = actor::sleep_for(ex_, actor::seconds(std::abs(p - pos_) / 10.0));
    co_await std::move(w);
    moving_ = false;
    pos_ = p;
    co_return state();
  }
  devices::Async<devices::FocuserState> move_relative_dt(double d) override {
    auto op = move_absolute_dt(pos_ + d);
    co_return co_await std::move(op);
  }
  devices::Async<devices::FocuserState> move_to_home() override {
    auto op = move_absolute_dt(40.0);
    co_return co_await std::move(op);
  }
  devices::AsyncStatus stop() override { co_return core::ok(); }
  double position() const { return pos_; }

 private:
  devices::FocuserState state() const {
    devices::FocuserState s;
    s.position_dt = pos_;
    s.moving = moving_;
    s.at_home = !moving_ && pos_ == 40.0;
    s.at_limit = pos_ <= -2.0 || pos_ >= 82.0;
    s.min_dt = -2.0;
    s.max_dt = 82.0;
    s.bench_temperature_degc = 12.5;
    return s;
  }
  actor::Executor& ex_;
  double pos_ = 40.0;
  bool moving_ = false;
};

// 5 deg/s mechanical; home -135 deg.
class FakeKMirror final : public devices::KMirror {
 public:
  explicit FakeKMirror(actor::Executor& ex) : ex_(ex) {}
  devices::Async<devices::KMirrorState> status() override { co_return s_; }
  devices::Async<devices::KMirrorState> move_absolute_deg(double p) override {
    if (s_.moving) co_return core::fail(ErrorCode::kBusy, "K-mirror is moving");
    s_.moving = true;
    auto w = actor::sleep_for(ex_, actor::seconds(std::abs(p - s_.position_deg) / 5.0));
    co_await std::move(w);
    s_.moving = false;
    s_.position_deg = p;
    co_return s_;
  }
  devices::AsyncStatus slew_start(core::SkyPosition, double offset) override {
    s_.slewing = true;
    s_.sky_pa_deg = offset;
    s_.offset_in_sky_deg = 0.0;
    co_return core::ok();
  }
  devices::AsyncStatus slew_adjust(double offset) override {
    if (!s_.slewing) co_return core::fail(ErrorCode::kInvalidArgument, "no slew running");
    s_.offset_in_sky_deg += offset;
    co_return core::ok();
  }
  devices::AsyncStatus slew_stop() override {
    s_.slewing = false;
    co_return core::ok();
  }
  devices::Async<devices::KMirrorState> move_to_home() override {
    auto op = move_absolute_deg(-135.0);
    co_return co_await std::move(op);
  }
  devices::AsyncStatus park() override {
    auto op = move_absolute_deg(90.0);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return core::ok();
  }
  const devices::KMirrorState& state() const { return s_; }

 private:
  actor::Executor& ex_;
  devices::KMirrorState s_;
};

class FakeFiberSelector final : public devices::FiberSelector {
 public:
  explicit FakeFiberSelector(actor::Executor& ex) : ex_(ex) {}
  devices::Async<devices::FiberSelectorState> status() override { co_return s_; }
  devices::Async<devices::FiberSelectorState> move_to(std::string name) override {
    auto it = steps_.find(name);
    if (it == steps_.end()) co_return core::fail(ErrorCode::kNotFound, "unknown position " + name);
    s_.moving = true;
    s_.named_position.clear();
    auto w = actor::sleep_for(ex_, actor::seconds(2.0));
    co_await std::move(w);
    s_.moving = false;
    s_.position_steps = it->second;
    s_.named_position = name;
    co_return s_;
  }
  devices::Async<std::vector<std::string>> positions() override {
    std::vector<std::string> out;
    for (const auto& [k, v] : steps_) out.push_back(k);
    co_return out;
  }
  // 1000 steps a second, within one turn of lvmtan's 17939 steps.
  devices::Async<devices::FiberSelectorState> move_absolute_steps(double steps) override {
    const double full = s_.full_turn_steps;
    const double to = std::fmod(std::fmod(std::round(steps), full) + full, full);
    s_.moving = true;
    s_.named_position.clear();
    auto w = actor::sleep_for(ex_, actor::seconds(std::abs(to - s_.position_steps) / 1000.0));
    co_await std::move(w);
    s_.moving = false;
    s_.position_steps = to;
    for (const auto& [k, v] : steps_) {
      if (v == to) s_.named_position = k;
    }
    co_return s_;
  }
  devices::Async<devices::FiberSelectorState> move_relative_steps(double steps) override {
    auto op = move_absolute_steps(s_.position_steps + steps);
    co_return co_await std::move(op);
  }
  const devices::FiberSelectorState& state() const { return s_; }

 private:
  actor::Executor& ex_;
  // Part of lvmtan's table (reference/lvm-software.md §4.2).
  std::map<std::string, double> steps_{{"P1-1", 1650}, {"P1-2", 215}, {"P2-3", 12885}};
  devices::FiberSelectorState s_{1650, "P1-1", false, 17939};
};

// 16 x 8 frames whose pixel values are the frame number; read-out 0.5 s.
class FakeCamera final : public devices::Camera {
 public:
  FakeCamera(std::string name, actor::Executor& ex) : name_(std::move(name)), ex_(ex) {}
  const std::string& name() const override { return name_; }
  devices::Async<devices::CameraState> status() override {
    if (status_fails) co_return core::fail(ErrorCode::kUnavailable, name_ + " did not answer");
    co_return devices::CameraState{name_, exposing_, 20.0, fault};
  }
  bool status_fails = false;  // status() fails, as a camera gone from the network
  devices::Async<devices::Frame> expose(devices::ExposeRequest r) override {
    if (exposing_) co_return core::fail(ErrorCode::kBusy, "camera " + name_ + " is exposing");
    if (!fault.empty()) co_return core::fail(ErrorCode::kUnavailable, name_ + ": " + fault);
    exposing_ = true;
    devices::Frame f;
    f.camera = name_;
    f.start = ex_.now();
    f.exptime_s = r.type == devices::ImageType::kBias ? 0.0 : r.exptime_s;
    auto w = actor::sleep_for(ex_, actor::seconds(f.exptime_s + 0.5));
    co_await std::move(w);
    exposing_ = false;
    f.frame_number = ++frames;
    f.image = image::ImageU16(16, 8, static_cast<std::uint16_t>(frames));
    f.header.set("RA", 10.0);
    f.header.set("DEC", -30.0);
    co_return f;
  }
  std::string fault;
  std::uint64_t frames = 0;

 private:
  std::string name_;
  actor::Executor& ex_;
  bool exposing_ = false;
};

}  // namespace lvmagp::instruments::testing
