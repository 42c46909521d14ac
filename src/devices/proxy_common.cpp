#include "devices/proxy_common.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include <fmt/format.h>

namespace lvmagp::devices {

core::Status ProxyOptions::validate() const {
  auto positive = [](const char* field, double v) -> core::Status {
    if (!(v > 0.0) || !std::isfinite(v))
      return core::fail(core::ErrorCode::kInvalidArgument,
                        fmt::format("ProxyOptions.{} = {} must be finite and > 0", field, v));
    return core::ok();
  };
  if (auto s = positive("command_time_limit_s", command_time_limit_s); !s) return s;
  if (auto s = positive("motion_time_limit_s", motion_time_limit_s); !s) return s;
  if (auto s = positive("settle_poll_s", settle_poll_s); !s) return s;
  if (auto s = positive("expose_margin_s", expose_margin_s); !s) return s;
  if (!std::isfinite(kmirror_park_deg))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("ProxyOptions.kmirror_park_deg = {} must be finite", kmirror_park_deg));
  if (auto s = focuser.validate("ProxyOptions.focuser"); !s) return s;
  return fiber_selector.validate("ProxyOptions.fiber_selector");
}

std::string pwi_actor(std::string_view tel) {
  return fmt::format("lvm.{}.pwi", tel);
}
std::string focuser_actor(std::string_view tel) {
  return fmt::format("lvm.{}.foc", tel);
}
std::string kmirror_actor(std::string_view tel) {
  return fmt::format("lvm.{}.km", tel);
}
std::string agcam_actor(std::string_view tel) {
  return fmt::format("lvm.{}.agcam", tel);
}

namespace detail {

namespace {
std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}
bool has(const std::string& text, std::initializer_list<const char*> words) {
  return std::any_of(words.begin(), words.end(),
                     [&](const char* w) { return text.find(w) != std::string::npos; });
}
}  // namespace

core::ErrorCode guess_code(std::string_view text) {
  const std::string t = lower(text);
  using core::ErrorCode;
  if (has(t, {"stillmoving", "still moving", "already running", "busy", "is exposing",
              "offsetnotdone"}))
    return ErrorCode::kBusy;
  if (has(t, {"not found", "unknown", "does not exist", "no such", "not one of"}))
    return ErrorCode::kNotFound;
  if (has(t, {"below", "beyond", "limit", "travel", "out of range", "exceeds", "unreachable"}))
    return ErrorCode::kOutOfRange;
  if (has(t, {"must be", "invalid", "outside", "not finite", "bad "}))
    return ErrorCode::kInvalidArgument;
  return ErrorCode::kUnavailable;
}

std::string token(double v) {
  return fmt::format("{}", v);
}

asio::awaitable<core::Result<actor::CommandResult>> send(ProxyLink& link, std::string command,
                                                         double time_limit_s) {
  actor::SendOptions options;
  options.time_limit_s = time_limit_s;
  std::string consumer = link.actor;
  auto op = link.client.send_command(std::move(consumer), command, std::move(options));
  actor::CommandResult r = co_await std::move(op);
  if (r.ok()) co_return r;
  const std::string verb = command.substr(0, command.find(' '));
  if (r.timed_out || r.status == actor::CommandStatus::kTimedOut)
    co_return core::fail(core::ErrorCode::kTimeout, fmt::format("{} {}: no reply within {} s",
                                                                link.actor, verb, time_limit_s));
  if (r.status == actor::CommandStatus::kCancelled)
    co_return core::fail(core::ErrorCode::kCancelled,
                         fmt::format("{} {}: cancelled", link.actor, verb));
  std::string text = r.error_text();
  if (text.empty()) text = "failed without an error text";
  const core::ErrorCode code = text.find("Failed routing message") != std::string::npos
                                   ? core::ErrorCode::kUnavailable
                                   : guess_code(text);
  co_return core::fail(code, fmt::format("{} {}: {}", link.actor, verb, text));
}

asio::awaitable<core::Status> poll_settled(actor::Executor& ex,
                                           std::function<Async<MountState>()> status,
                                           double axis_error_arcsec, double timeout_s,
                                           double poll_s, std::string who) {
  if (!(axis_error_arcsec > 0.0) || !(timeout_s >= 0.0))
    co_return core::fail(core::ErrorCode::kInvalidArgument,
                         fmt::format("axis_error {} arcsec must be > 0 and timeout {} s >= 0",
                                     axis_error_arcsec, timeout_s));
  const core::TimePoint deadline = ex.now() + actor::seconds(timeout_s);
  for (;;) {
    auto op = status();
    auto st = co_await std::move(op);
    if (!st) co_return tl::unexpected(st.error());
    if (!st->slewing && st->axis0.rms_error_arcsec < axis_error_arcsec &&
        st->axis1.rms_error_arcsec < axis_error_arcsec)
      co_return core::ok();
    const core::TimePoint now = ex.now();
    if (now >= deadline)
      co_return core::fail(core::ErrorCode::kTimeout,
                           fmt::format("{}: axes not below {} arcsec rms error within {} s", who,
                                       axis_error_arcsec, timeout_s));
    auto sleep = actor::sleep_until(ex, std::min(deadline, now + actor::seconds(poll_s)));
    if (core::Status s = co_await std::move(sleep); !s) co_return s;
  }
}

const actor::Json* last_keyword(const actor::CommandResult& r, std::string_view name) {
  for (auto it = r.replies.rbegin(); it != r.replies.rend(); ++it)
    if (const actor::Json* v = it->keyword(name)) return v;
  return nullptr;
}

std::optional<double> as_number(const actor::Json* v) {
  if (v == nullptr) return std::nullopt;
  if (v->is_number()) return v->get<double>();
  if (v->is_string()) {
    const std::string s = lower(v->get<std::string>());
    if (s == "nan" || s == "unknown") return std::nan("");
  }
  return std::nullopt;
}

bool as_bool(const actor::Json* v, bool fallback) {
  if (v == nullptr) return fallback;
  if (v->is_boolean()) return v->get<bool>();
  if (v->is_number()) return v->get<double>() != 0.0;
  if (v->is_string()) {
    const std::string s = lower(v->get<std::string>());
    if (s == "true" || s == "1" || s == "yes") return true;
    if (s == "false" || s == "0" || s == "no") return false;
  }
  return fallback;
}

const actor::Json* member(const actor::Json* object, std::string_view key) {
  if (object == nullptr || !object->is_object()) return nullptr;
  auto it = object->find(std::string(key));
  return it == object->end() ? nullptr : &*it;
}

}  // namespace detail
}  // namespace lvmagp::devices
