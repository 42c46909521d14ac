// The mount proxy: lvm.<tel>.pwi (lvmpwi's command set and status keywords).
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "actor/parser.hpp"
#include "devices/proxy_common.hpp"

namespace lvmagp::devices {

namespace {

using core::ErrorCode;
using detail::as_bool;
using detail::as_number;
using detail::last_keyword;
using detail::member;

double num_or(const actor::Json* v, double fallback) {
  auto n = as_number(v);
  return n ? *n : fallback;
}

class ProxyMount final : public Mount {
 public:
  ProxyMount(actor::Client& client, actor::Executor& ex, std::string actor,
             const ProxyOptions& options)
      : link_{client, ex, std::move(actor), options} {}

  Async<MountState> status() override {
    auto op = detail::send(link_, "status", link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return parse(*r);
  }

  AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) override {
    const double ra_h = target.ra.wrap_0_360().hours(), dec = target.dec.deg();
    if (!std::isfinite(ra_h) || !(dec >= -90.0 && dec <= 90.0))
      co_return core::fail(
          ErrorCode::kInvalidArgument,
          fmt::format("goto target Dec {} deg is outside [-90, 90] (RA {} h)", dec, ra_h));
    std::string cmd = fmt::format("gotoRaDecJ2000 {} {}", detail::token(ra_h), detail::token(dec));
    auto op = motion(std::move(cmd));
    co_return co_await std::move(op);
  }

  AsyncStatus goto_alt_az(core::Angle altitude, core::Angle azimuth) override {
    const double alt = altitude.deg(), az = azimuth.wrap_0_360().deg();
    if (!(alt >= -90.0 && alt <= 90.0) || !std::isfinite(az))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("goto altitude {} deg is outside [-90, 90]", alt));
    std::string cmd = fmt::format("gotoAltAzJ2000 {} {}", detail::token(alt), detail::token(az));
    auto op = motion(std::move(cmd));
    co_return co_await std::move(op);
  }

  AsyncStatus offset(const MountOffset& offset) override {
    const MountOffset o = offset;  // copied before the first suspension
    for (double v : {o.ra_arcsec, o.dec_arcsec, o.axis0_arcsec, o.axis1_arcsec})
      if (!std::isfinite(v))
        co_return core::fail(ErrorCode::kInvalidArgument,
                             fmt::format("offset {} arcsec is not finite", v));
    if (!(o.axis_error_arcsec > 0.0) || !(o.timeout_s >= 0.0) || !std::isfinite(o.timeout_s))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("offset axis_error {} arcsec must be > 0 and timeout {} s "
                                       ">= 0",
                                       o.axis_error_arcsec, o.timeout_s));
    std::string cmd = "offset";
    auto add = [&cmd](const char* axis, double v) {
      if (v != 0.0) cmd += fmt::format(" --{}_add_arcsec {}", axis, detail::token(v));
    };
    add("ra", o.ra_arcsec);
    add("dec", o.dec_arcsec);
    add("axis0", o.axis0_arcsec);
    add("axis1", o.axis1_arcsec);
    cmd += fmt::format(" --axis_error {} --timeout {}", detail::token(o.axis_error_arcsec),
                       detail::token(o.timeout_s));
    auto op = detail::send(link_, std::move(cmd), o.timeout_s + link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    off_ra_ += o.ra_arcsec;
    off_dec_ += o.dec_arcsec;
    off_axis0_ += o.axis0_arcsec;
    off_axis1_ += o.axis1_arcsec;
    co_return core::ok();
  }

  AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) override {
    return detail::poll_settled(
        link_.ex, [this] { return status(); }, axis_error_arcsec, timeout_s,
        link_.options.settle_poll_s, link_.actor);
  }

  AsyncStatus set_tracking(bool on) override {
    std::string cmd = on ? "setTracking 1" : "setTracking 0";
    auto op = detail::send(link_, std::move(cmd), link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return core::ok();
  }

  AsyncStatus park() override {
    auto op = motion("park");
    co_return co_await std::move(op);
  }

  AsyncStatus stop() override {
    auto op = detail::send(link_, "stop", link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return core::ok();
  }

  Async<PointingModelState> model_add_point(core::SkyPosition actual) override {
    const double ra_h = actual.ra.wrap_0_360().hours(), dec = actual.dec.deg();
    if (!std::isfinite(ra_h) || !(dec >= -90.0 && dec <= 90.0))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("model point Dec {} deg is outside [-90, 90]", dec));
    auto op =
        model_command(fmt::format("modelAddPoint {} {}", detail::token(ra_h), detail::token(dec)));
    co_return co_await std::move(op);
  }

  Async<PointingModelState> model_set_enabled(std::vector<int> points, bool enabled) override {
    auto op =
        model_command(with_points(enabled ? "modelEnablePoint" : "modelDisablePoint", points));
    co_return co_await std::move(op);
  }

  Async<PointingModelState> model_delete_points(std::vector<int> points) override {
    auto op = model_command(with_points("modelDeletePoint", points));
    co_return co_await std::move(op);
  }

  Async<PointingModelState> model_clear() override {
    auto op = model_command("modelClearPoints");
    co_return co_await std::move(op);
  }

  Async<PointingModelState> model_save(std::string filename) override {
    auto op = model_command("modelSave " + actor::shlex_quote(filename));
    co_return co_await std::move(op);
  }

  Async<PointingModelState> model_load(std::string filename) override {
    auto op = model_command("modelLoad " + actor::shlex_quote(filename));
    co_return co_await std::move(op);
  }

 private:
  static std::string with_points(std::string cmd, const std::vector<int>& points) {
    for (int p : points) cmd += " " + std::to_string(p);
    return cmd;
  }

  // A model command: its `model` keyword.
  Async<PointingModelState> model_command(std::string cmd) {
    auto op = detail::send(link_, std::move(cmd), link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    co_return parse_model(last_keyword(*r, "model"));
  }

  static PointingModelState parse_model(const actor::Json* m) {
    PointingModelState s;
    if (m == nullptr || !m->is_object()) return s;
    if (const actor::Json* f = member(m, "filename"); f != nullptr && f->is_string())
      s.filename = f->get<std::string>();
    s.num_points_total = static_cast<int>(num_or(member(m, "num_points_total"), 0));
    s.num_points_enabled = static_cast<int>(num_or(member(m, "num_points_enabled"), 0));
    s.rms_error_arcsec = num_or(member(m, "rms_error_arcsec"), 0.0);
    return s;
  }

  // A command that returns when the motion has ended; a new pointing resets the offsets.
  asio::awaitable<core::Status> motion(std::string cmd) {
    auto op = detail::send(link_, std::move(cmd), link_.options.motion_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    off_ra_ = off_dec_ = off_axis0_ = off_axis1_ = 0.0;
    co_return core::ok();
  }

  MountState parse(const actor::CommandResult& r) const {
    MountState m;
    m.timestamp = link_.ex.now();
    m.connected = as_bool(last_keyword(r, "is_connected"), true);
    m.slewing = as_bool(last_keyword(r, "is_slewing"));
    m.tracking = as_bool(last_keyword(r, "is_tracking"));
    m.j2000.ra = core::Angle::from_hours(num_or(last_keyword(r, "ra_j2000_hours"), NAN));
    m.j2000.dec = core::Angle::from_deg(num_or(last_keyword(r, "dec_j2000_degs"), NAN));
    m.altitude = core::Angle::from_deg(num_or(last_keyword(r, "altitude_degs"), NAN));
    m.azimuth = core::Angle::from_deg(num_or(last_keyword(r, "azimuth_degs"), NAN));
    m.field_angle = core::Angle::from_deg(num_or(last_keyword(r, "field_angle_here_degs"), NAN));
    m.field_angle_rate_deg_per_s =
        num_or(last_keyword(r, "field_angle_rate_at_target_degs_per_sec"), NAN);
    const bool enabled = as_bool(last_keyword(r, "is_enabled"), true);
    auto axis = [&](const char* name) {
      const actor::Json* a = last_keyword(r, name);
      MountAxisState s;
      s.enabled = as_bool(member(a, "is_enabled"), enabled);
      s.position_deg = num_or(member(a, "position_degs"), NAN);
      s.rms_error_arcsec = num_or(member(a, "rms_error_arcsec"), NAN);
      s.dist_to_target_arcsec = num_or(member(a, "dist_to_target_arcsec"), NAN);
      return s;
    };
    m.axis0 = axis("axis0");
    m.axis1 = axis("axis1");
    m.offset_ra_arcsec = off_ra_;
    m.offset_dec_arcsec = off_dec_;
    m.offset_axis0_arcsec = off_axis0_;
    m.offset_axis1_arcsec = off_axis1_;
    m.model = parse_model(last_keyword(r, "model"));
    return m;
  }

  detail::ProxyLink link_;
  double off_ra_ = 0.0, off_dec_ = 0.0, off_axis0_ = 0.0, off_axis1_ = 0.0;
};

}  // namespace

std::shared_ptr<Mount> make_proxy_mount(actor::Client& client, actor::Executor& executor,
                                        std::string actor, const ProxyOptions& options) {
  return std::make_shared<ProxyMount>(client, executor, std::move(actor), options);
}

}  // namespace lvmagp::devices
