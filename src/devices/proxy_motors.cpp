// The lvmtan proxies: lvm.<tel>.foc, lvm.<tel>.km and lvm.spec.fibsel (status keywords Position,
// DeviceEncoder{Position, Unit}, Moving, AtHome, AtLimit, Reachable; K-mirror SkyPA,
// OffsetInSkyDeg).
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "devices/proxy_common.hpp"

namespace lvmagp::devices {

namespace {

using core::ErrorCode;
using detail::as_bool;
using detail::as_number;
using detail::last_keyword;
using detail::member;

// Position in the device unit: DeviceEncoder steps through `steps_to_unit` when the actor gives
// them in STEPS, else `Position`.
template <typename F>
double position(const actor::CommandResult& r, F steps_to_unit) {
  const actor::Json* enc = last_keyword(r, "DeviceEncoder");
  const actor::Json* unit = member(enc, "Unit");
  if (auto steps = as_number(member(enc, "Position")); steps && std::isfinite(*steps) && unit &&
                                                       unit->is_string() &&
                                                       unit->get<std::string>() == "STEPS")
    return steps_to_unit(*steps);
  auto p = as_number(last_keyword(r, "Position"));
  return p ? *p : std::nan("");
}

core::Status check_reachable(const detail::ProxyLink& link, const actor::CommandResult& r) {
  if (!as_bool(last_keyword(r, "Reachable"), true))
    return core::fail(ErrorCode::kUnavailable, link.actor + " reports the device unreachable");
  return core::ok();
}

asio::awaitable<core::Result<actor::CommandResult>> command(detail::ProxyLink& link,
                                                            std::string cmd, bool motion) {
  const double limit =
      motion ? link.options.motion_time_limit_s : link.options.command_time_limit_s;
  auto op = detail::send(link, std::move(cmd), limit);
  co_return co_await std::move(op);
}

// ---------------------------------------------------------------------------------------------

class ProxyFocuser final : public Focuser {
 public:
  ProxyFocuser(actor::Client& client, actor::Executor& ex, std::string actor,
               const ProxyOptions& options)
      : link_{client, ex, std::move(actor), options} {}

  Async<FocuserState> status() override {
    auto op = run("status", false);
    co_return co_await std::move(op);
  }
  Async<FocuserState> move_absolute_dt(double position_dt) override {
    const core::FocuserConfig& c = link_.options.focuser;
    if (!std::isfinite(position_dt))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("focuser target {} DT is not finite", position_dt));
    if (position_dt < c.travel_min_dt || position_dt > c.travel_max_dt)
      co_return core::fail(ErrorCode::kOutOfRange,
                           fmt::format("focuser target {} DT is beyond the travel [{}, {}] DT",
                                       position_dt, c.travel_min_dt, c.travel_max_dt));
    auto op = run(fmt::format("moveAbsolute {} DT", detail::token(position_dt)), true);
    co_return co_await std::move(op);
  }
  Async<FocuserState> move_relative_dt(double delta_dt) override {
    if (!std::isfinite(delta_dt))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("focuser step {} DT is not finite", delta_dt));
    auto op = run(fmt::format("moveRelative {} DT", detail::token(delta_dt)), true);
    co_return co_await std::move(op);
  }
  Async<FocuserState> move_to_home() override {
    auto op = run("moveToHome", true);
    co_return co_await std::move(op);
  }
  AsyncStatus stop() override {
    auto op = run("stop", false);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return core::ok();
  }

 private:
  Async<FocuserState> run(std::string cmd, bool motion) {
    auto op = command(link_, std::move(cmd), motion);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    if (auto s = check_reachable(link_, *r); !s) co_return tl::unexpected(s.error());
    FocuserState f;
    // lvmtan TRANS.DT = [0.002, -20000]: DT = 0.002 (steps + 20000).
    f.position_dt = position(*r, [](double steps) { return 0.002 * (steps + 20000.0); });
    f.moving = as_bool(last_keyword(*r, "Moving"));
    f.at_home = as_bool(last_keyword(*r, "AtHome"));
    f.at_limit = as_bool(last_keyword(*r, "AtLimit"));
    f.min_dt = link_.options.focuser.travel_min_dt;
    f.max_dt = link_.options.focuser.travel_max_dt;
    f.bench_temperature_degc = std::nan("");  // lvmtan has no bench sensor
    co_return f;
  }
  detail::ProxyLink link_;
};

// ---------------------------------------------------------------------------------------------

class ProxyKMirror final : public KMirror {
 public:
  ProxyKMirror(actor::Client& client, actor::Executor& ex, std::string actor,
               const ProxyOptions& options)
      : link_{client, ex, std::move(actor), options} {}

  Async<KMirrorState> status() override {
    auto op = run("status", false);
    co_return co_await std::move(op);
  }
  Async<KMirrorState> move_absolute_deg(double position_deg) override {
    if (!std::isfinite(position_deg))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("K-mirror target {} deg is not finite", position_deg));
    auto op = run(fmt::format("moveAbsolute {} DEG", detail::token(position_deg)), true);
    auto r = co_await std::move(op);
    if (r) slewing_ = false;
    co_return r;
  }
  AsyncStatus slew_start(core::SkyPosition target, double offset_angle_deg) override {
    const double ra_h = target.ra.wrap_0_360().hours(), dec = target.dec.deg();
    if (!(dec >= -90.0 && dec <= 90.0) || !std::isfinite(ra_h))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("slewStart Dec {} deg is outside [-90, 90]", dec));
    if (!std::isfinite(offset_angle_deg))
      co_return core::fail(
          ErrorCode::kInvalidArgument,
          fmt::format("slewStart offset_angle {} is not finite", offset_angle_deg));
    auto op = run(fmt::format("slewStart {} {} --offset_angle {}", detail::token(ra_h),
                              detail::token(dec), detail::token(offset_angle_deg)),
                  true);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    slewing_ = true;
    sky_pa_ = offset_angle_deg;
    adjust_ = 0.0;
    co_return core::ok();
  }
  AsyncStatus slew_adjust(double offset_angle_deg) override {
    if (!std::isfinite(offset_angle_deg))
      co_return core::fail(
          ErrorCode::kInvalidArgument,
          fmt::format("slewAdjust offset_angle {} is not finite", offset_angle_deg));
    auto op =
        run(fmt::format("slewAdjust --offset_angle {}", detail::token(offset_angle_deg)), true);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    adjust_ += offset_angle_deg;
    co_return core::ok();
  }
  AsyncStatus slew_stop() override {
    auto op = run("slewStop", true);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    slewing_ = false;
    co_return core::ok();
  }
  Async<KMirrorState> move_to_home() override {
    auto op = run("moveToHome", true);
    auto r = co_await std::move(op);
    if (r) slewing_ = false;
    co_return r;
  }
  AsyncStatus park() override {
    auto op = move_absolute_deg(link_.options.kmirror_park_deg);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return core::ok();
  }

 private:
  Async<KMirrorState> run(std::string cmd, bool motion) {
    auto op = command(link_, std::move(cmd), motion);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    if (auto s = check_reachable(link_, *r); !s) co_return tl::unexpected(s.error());
    KMirrorState k;
    // lvmtan TRANS.DEG = [1/18000, -135].
    k.position_deg = position(*r, [](double steps) { return steps / 18000.0 - 135.0; });
    k.moving = as_bool(last_keyword(*r, "Moving"));
    // lvmtan reports SkyPA / OffsetInSkyDeg once a slew has been adjusted; before, the proxy's own.
    const actor::Json* pa = last_keyword(*r, "SkyPA");
    const actor::Json* off = last_keyword(*r, "OffsetInSkyDeg");
    // lvmtan has no keyword for it; our lvm.<tel>.km adds `Slewing`, read when present.
    const actor::Json* slewing = last_keyword(*r, "Slewing");
    k.slewing = slewing != nullptr ? as_bool(slewing) : slewing_;
    k.sky_pa_deg = as_number(pa).value_or(sky_pa_);
    k.offset_in_sky_deg = as_number(off).value_or(adjust_);
    co_return k;
  }
  detail::ProxyLink link_;
  bool slewing_ = false;
  double sky_pa_ = 0.0, adjust_ = 0.0;
};

// ---------------------------------------------------------------------------------------------

class ProxyFiberSelector final : public FiberSelector {
 public:
  ProxyFiberSelector(actor::Client& client, actor::Executor& ex, std::string actor,
                     const ProxyOptions& options)
      : link_{client, ex, std::move(actor), options}, wheel_(options.fiber_selector) {}

  Async<FiberSelectorState> status() override {
    auto op = run("status", false);
    co_return co_await std::move(op);
  }
  Async<FiberSelectorState> move_to(std::string position) override {
    if (wheel_.find(position) == nullptr)
      co_return core::fail(
          ErrorCode::kNotFound,
          fmt::format("unknown fiber position '{}'; known: {}", position, wheel_.names()));
    auto op = run("moveToNamedPosition " + position, true);
    co_return co_await std::move(op);
  }
  Async<FiberSelectorState> move_absolute_steps(double steps) override {
    return move_steps("moveAbsolute", steps);
  }
  Async<FiberSelectorState> move_relative_steps(double steps) override {
    return move_steps("moveRelative", steps);
  }
  Async<std::vector<std::string>> positions() override {
    std::vector<std::string> names;
    for (const core::FiberPosition& p : wheel_.positions) names.push_back(p.name);
    co_return names;
  }

 private:
  Async<FiberSelectorState> run(std::string cmd, bool motion) {
    auto op = command(link_, std::move(cmd), motion);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    if (auto s = check_reachable(link_, *r); !s) co_return tl::unexpected(s.error());
    FiberSelectorState f;
    // The wheel's unit is steps (DeviceEncoder or Position); TRANS.DEG = 49.8296 steps/deg.
    const actor::Json* enc = last_keyword(*r, "DeviceEncoder");
    f.position_steps = as_number(member(enc, "Position"))
                           .value_or(as_number(last_keyword(*r, "Position")).value_or(NAN));
    f.moving = as_bool(last_keyword(*r, "Moving"));
    f.full_turn_steps = wheel_.full_turn_steps;
    // Our lvm.spec.fibsel adds `NamedPosition`; lvmtan's status does not, so the configured
    // wheel's table is matched against the steps.
    const actor::Json* np = last_keyword(*r, "NamedPosition");
    if (!f.moving && np != nullptr && np->is_string()) {
      f.named_position = np->get<std::string>();
    } else if (const core::FiberPosition* p = wheel_.at_steps(f.position_steps);
               !f.moving && p != nullptr) {
      f.named_position = p->name;
    }
    co_return f;
  }
  // lvmtan's `moveAbsolute N STEPS` / `moveRelative N STEPS`.
  Async<FiberSelectorState> move_steps(std::string verb, double steps) {
    if (!std::isfinite(steps))
      co_return core::fail(
          ErrorCode::kInvalidArgument,
          fmt::format("fiber selector {} of {} steps: not a finite number", verb, steps));
    auto op = run(fmt::format("{} {} STEPS", verb, detail::token(steps)), true);
    co_return co_await std::move(op);
  }
  detail::ProxyLink link_;
  core::FiberSelectorConfig wheel_;
};

}  // namespace

std::shared_ptr<Focuser> make_proxy_focuser(actor::Client& client, actor::Executor& executor,
                                            std::string actor, const ProxyOptions& options) {
  return std::make_shared<ProxyFocuser>(client, executor, std::move(actor), options);
}

std::shared_ptr<KMirror> make_proxy_kmirror(actor::Client& client, actor::Executor& executor,
                                            std::string actor, const ProxyOptions& options) {
  return std::make_shared<ProxyKMirror>(client, executor, std::move(actor), options);
}

std::shared_ptr<FiberSelector> make_proxy_fiber_selector(actor::Client& client,
                                                         actor::Executor& executor,
                                                         std::string actor,
                                                         const ProxyOptions& options) {
  return std::make_shared<ProxyFiberSelector>(client, executor, std::move(actor), options);
}

}  // namespace lvmagp::devices
