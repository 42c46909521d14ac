#include "devices_indi/indi_focuser.hpp"

#include <fmt/format.h>

namespace lvmagp::devices_indi {

using core::ErrorCode;
using devices::FocuserState;

namespace {
constexpr const char* kPosition = "ABS_FOCUS_POSITION";
constexpr const char* kPositionElement = "FOCUS_ABSOLUTE_POSITION";
}  // namespace

core::Status IndiFocuserOptions::validate() const {
  if (auto s = link.validate(); !s) return s;
  if (!(steps_per_dt > 0.0) || !std::isfinite(steps_per_dt))
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("IndiFocuserOptions.steps_per_dt = {} must be finite and > 0", steps_per_dt));
  if (!(move_timeout_s > 0.0) || !std::isfinite(move_timeout_s))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiFocuserOptions.move_timeout_s = {} must be finite and > 0",
                                  move_timeout_s));
  return core::ok();
}

core::Result<std::unique_ptr<IndiFocuser>> IndiFocuser::create(const IndiFocuserOptions& options,
                                                               actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto link = IndiLink::create(options.link, executor);
  if (!link) return tl::unexpected(link.error());
  return std::unique_ptr<IndiFocuser>(new IndiFocuser(options, std::move(*link)));
}

IndiFocuser::IndiFocuser(const IndiFocuserOptions& options, std::unique_ptr<IndiLink> link)
    : options_(options), link_(std::move(link)) {}

core::Result<FocuserState> IndiFocuser::read() const {
  auto p = link_->require(kPosition, kPositionElement);
  if (!p) return tl::unexpected(p.error());
  const IndiElement& e = (*p)->elements.at(kPositionElement);
  const double k = options_.steps_per_dt;
  FocuserState st;
  st.position_dt = e.value / k;
  st.moving = (*p)->state == IndiState::kBusy;
  st.min_dt = e.min / k;
  st.max_dt = e.max / k;
  st.at_limit = e.value <= e.min || e.value >= e.max;
  st.at_home = e.value <= e.min;
  st.bench_temperature_degc = std::nan("");
  if (const IndiProperty* t = link_->property("FOCUS_TEMPERATURE"))
    if (auto it = t->elements.find("TEMPERATURE"); it != t->elements.end())
      st.bench_temperature_degc = it->second.value;
  return st;
}

devices::Async<FocuserState> IndiFocuser::status() {
  auto ready = link_->ensure_property(kPosition, "focuser");
  if (core::Status s = co_await std::move(ready); !s) co_return tl::unexpected(s.error());
  co_return read();
}

devices::Async<FocuserState> IndiFocuser::move_absolute_dt(double position_dt) {
  auto st_op = status();
  auto st = co_await std::move(st_op);
  if (!st) co_return st;
  if (!std::isfinite(position_dt))
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("focuser {}: target {} DT is not finite", options_.link.where(), position_dt));
  if (st->moving)
    co_return core::fail(ErrorCode::kBusy,
                         fmt::format("focuser {} is still moving", options_.link.where()));
  if (position_dt < st->min_dt || position_dt > st->max_dt)
    co_return core::fail(ErrorCode::kOutOfRange,
                         fmt::format("focuser {}: target {} DT is beyond the travel [{}, {}] DT",
                                     options_.link.where(), position_dt, st->min_dt, st->max_dt));
  const double steps = std::round(position_dt * options_.steps_per_dt);
  if (auto s = link_->send_numbers(kPosition, {{kPositionElement, steps}}); !s)
    co_return tl::unexpected(s.error());
  auto moved = link_->wait_for(
      kPosition,
      [steps](const IndiProperty& p) {
        return p.state == IndiState::kOk &&
               std::abs(p.elements.at(kPositionElement).value - steps) <= 0.5;
      },
      options_.move_timeout_s, fmt::format("moving to {} steps", steps));
  if (core::Status s = co_await std::move(moved); !s) co_return tl::unexpected(s.error());
  co_return read();
}

devices::Async<FocuserState> IndiFocuser::move_relative_dt(double delta_dt) {
  auto st_op = status();
  auto st = co_await std::move(st_op);
  if (!st) co_return st;
  auto move = move_absolute_dt(st->position_dt + delta_dt);
  co_return co_await std::move(move);
}

devices::Async<FocuserState> IndiFocuser::move_to_home() {
  auto st_op = status();
  auto st = co_await std::move(st_op);
  if (!st) co_return st;
  auto move = move_absolute_dt(st->min_dt);
  co_return co_await std::move(move);
}

devices::AsyncStatus IndiFocuser::stop() {
  auto c = link_->ensure_connected();
  if (core::Status s = co_await std::move(c); !s) co_return s;
  if (link_->property("FOCUS_ABORT_MOTION") == nullptr)
    co_return core::fail(
        ErrorCode::kUnavailable,
        fmt::format("focuser {} cannot stop: it has no FOCUS_ABORT_MOTION", options_.link.where()));
  co_return link_->send_switch("FOCUS_ABORT_MOTION", "ABORT");
}

}  // namespace lvmagp::devices_indi
