#include "devices_indi/indi_rotator.hpp"

#include <fmt/format.h>

#include <cmath>

#include "core/angle.hpp"

namespace lvmagp::devices_indi {

using core::ErrorCode;
using devices::KMirrorState;

namespace {
constexpr const char* kAngle = "ABS_ROTATOR_ANGLE";
constexpr const char* kAngleElement = "ANGLE";
constexpr double kAtTargetDeg = 0.01;

double wrap_360(double deg) {
  return core::Angle::from_deg(deg).wrap_0_360().deg();
}
double distance_deg(double a, double b) {
  return std::abs(core::Angle::from_deg(a - b).wrap_pm180().deg());
}
}  // namespace

core::Status IndiRotatorOptions::validate() const {
  if (auto s = link.validate(); !s) return s;
  if (!std::isfinite(zero_point_deg) || !std::isfinite(home_deg) || !std::isfinite(park_deg))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiRotatorOptions: zero_point_deg {}, home_deg {} and "
                                  "park_deg {} must be finite",
                                  zero_point_deg, home_deg, park_deg));
  if (sense != 1 && sense != -1)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiRotatorOptions.sense = {} must be +1 or -1", sense));
  if (!(move_timeout_s > 0.0) || !std::isfinite(move_timeout_s))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiRotatorOptions.move_timeout_s = {} must be finite and > 0",
                                  move_timeout_s));
  return core::ok();
}

core::Result<std::unique_ptr<IndiRotator>> IndiRotator::create(const IndiRotatorOptions& options,
                                                               actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto link = IndiLink::create(options.link, executor);
  if (!link) return tl::unexpected(link.error());
  return std::unique_ptr<IndiRotator>(new IndiRotator(options, std::move(*link)));
}

IndiRotator::IndiRotator(const IndiRotatorOptions& options, std::unique_ptr<IndiLink> link)
    : options_(options), link_(std::move(link)) {}

core::Result<KMirrorState> IndiRotator::read() const {
  auto p = link_->require(kAngle, kAngleElement);
  if (!p) return tl::unexpected(p.error());
  KMirrorState st;
  st.position_deg =
      core::Angle::from_deg((*p)->elements.at(kAngleElement).value).wrap_pm180().deg();
  st.moving = (*p)->state == IndiState::kBusy;
  st.slewing = slewing_;
  st.sky_pa_deg = sky_pa_deg_;
  st.offset_in_sky_deg = offset_in_sky_deg_;
  return st;
}

devices::Async<KMirrorState> IndiRotator::status() {
  auto ready = link_->ensure_property(kAngle, "rotator");
  if (core::Status s = co_await std::move(ready); !s) co_return tl::unexpected(s.error());
  co_return read();
}

devices::Async<KMirrorState> IndiRotator::turn_to(double angle_deg) {
  if (!std::isfinite(angle_deg))
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("rotator {}: angle {} deg is not finite", options_.link.where(), angle_deg));
  // A move in flight is refused before the server has echoed it Busy, too.
  if (moving_)
    co_return core::fail(ErrorCode::kBusy,
                         fmt::format("rotator {} is still moving", options_.link.where()));
  moving_ = true;
  auto st_op = status();
  auto st = co_await std::move(st_op);
  if (st && st->moving)
    st = core::fail(ErrorCode::kBusy,
                    fmt::format("rotator {} is still moving", options_.link.where()));
  const double target = wrap_360(angle_deg);
  if (st) {
    if (auto s = link_->send_numbers(kAngle, {{kAngleElement, target}}); !s)
      st = tl::unexpected(s.error());
  }
  if (st) {
    auto moved = link_->wait_for(
        kAngle,
        [target](const IndiProperty& p) {
          return p.state == IndiState::kOk &&
                 distance_deg(p.elements.at(kAngleElement).value, target) <= kAtTargetDeg;
        },
        options_.move_timeout_s, fmt::format("turning to {:.3f} deg", target));
    if (core::Status s = co_await std::move(moved); !s) st = tl::unexpected(s.error());
  }
  moving_ = false;
  if (!st) co_return st;
  co_return read();
}

devices::Async<KMirrorState> IndiRotator::move_absolute_deg(double position_deg) {
  auto move = turn_to(position_deg);
  auto st = co_await std::move(move);
  if (st) slewing_ = false;
  co_return st;
}

devices::AsyncStatus IndiRotator::slew_start(core::SkyPosition /*target*/,
                                             double offset_angle_deg) {
  if (!std::isfinite(offset_angle_deg))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("rotator {}: offset angle {} deg is not finite",
                                     options_.link.where(), offset_angle_deg));
  auto move = turn_to(options_.zero_point_deg + options_.sense * offset_angle_deg);
  auto st = co_await std::move(move);
  if (!st) co_return tl::unexpected(st.error());
  slewing_ = true;
  sky_pa_deg_ = offset_angle_deg;
  offset_in_sky_deg_ = 0.0;
  co_return core::ok();
}

devices::AsyncStatus IndiRotator::slew_adjust(double offset_angle_deg) {
  if (!std::isfinite(offset_angle_deg))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("rotator {}: adjustment {} deg is not finite",
                                     options_.link.where(), offset_angle_deg));
  // As the K-mirror's: no derotation to adjust is kUnavailable (kInvalidArgument would ask the
  // guider to restart one, kmirror.hpp).
  if (!slewing_)
    co_return core::fail(
        ErrorCode::kUnavailable,
        fmt::format("rotator {}: not slewing; slewStart first", options_.link.where()));
  const double total = offset_in_sky_deg_ + offset_angle_deg;
  auto move = turn_to(options_.zero_point_deg + options_.sense * (sky_pa_deg_ + total));
  auto st = co_await std::move(move);
  if (!st) co_return tl::unexpected(st.error());
  offset_in_sky_deg_ = total;
  co_return core::ok();
}

devices::AsyncStatus IndiRotator::slew_stop() {
  slewing_ = false;
  auto c = link_->ensure_property(kAngle, "rotator");
  if (core::Status s = co_await std::move(c); !s) co_return s;
  const IndiProperty* p = link_->property(kAngle);
  if (p->state != IndiState::kBusy || link_->property("ROTATOR_ABORT_MOTION") == nullptr)
    co_return core::ok();
  co_return link_->send_switch("ROTATOR_ABORT_MOTION", "ABORT");
}

devices::Async<KMirrorState> IndiRotator::move_to_home() {
  auto ready = link_->ensure_property(kAngle, "rotator");
  if (core::Status s = co_await std::move(ready); !s) co_return tl::unexpected(s.error());
  const IndiProperty* home = link_->property("ROTATOR_HOME");
  if (home == nullptr) {
    auto move = turn_to(options_.home_deg);
    auto st = co_await std::move(move);
    if (st) slewing_ = false;
    co_return st;
  }
  if (moving_)
    co_return core::fail(ErrorCode::kBusy,
                         fmt::format("rotator {} is still moving", options_.link.where()));
  const std::uint64_t sent_at = home->updates;
  if (auto s = link_->send_switch("ROTATOR_HOME", "HOME"); !s) co_return tl::unexpected(s.error());
  moving_ = true;
  // Ok from an earlier homing reads as done: only a state the server sent after this one counts.
  auto homed = link_->wait_for(
      "ROTATOR_HOME",
      [sent_at](const IndiProperty& p) { return p.updates > sent_at && p.state == IndiState::kOk; },
      options_.move_timeout_s, "homing");
  core::Status s = co_await std::move(homed);
  moving_ = false;
  if (!s) co_return tl::unexpected(s.error());
  slewing_ = false;
  co_return read();
}

devices::AsyncStatus IndiRotator::park() {
  auto move = turn_to(options_.park_deg);
  auto st = co_await std::move(move);
  if (!st) co_return tl::unexpected(st.error());
  slewing_ = false;
  co_return core::ok();
}

}  // namespace lvmagp::devices_indi
