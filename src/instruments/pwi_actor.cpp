#include "instruments/pwi_actor.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "core/observed.hpp"
#include "core/time.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace lvmagp::instruments {
namespace {

using actor::CommandContext;
using actor::Json;
using actor::ParamType;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// PWI4's mount.geometry for an equatorial mount (ForceEquatorialMode with a horizontal polar
// axis: the LVM alt-alt siderostat).
constexpr int kGeometryEquatorial = 1;

struct PwiState {
  PwiActorOptions options;
  std::shared_ptr<devices::Mount> mount;
  actor::Executor* executor = nullptr;
  bool connected = true;
  bool axis0_enabled = true;
  bool axis1_enabled = true;
};
using StatePtr = std::shared_ptr<PwiState>;

double unix_s(core::TimePoint t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

Json axis_json(const devices::MountAxisState& a, bool enabled, double timestamp) {
  return Json{{"dist_to_target_arcsec", a.dist_to_target_arcsec},
              {"is_enabled", enabled},
              {"position_degs", a.position_deg},
              {"rms_error_arcsec", a.rms_error_arcsec},
              {"servo_error_arcsec", a.rms_error_arcsec},
              {"position_timestamp", timestamp}};
}

// Geocentric apparent place of date of a J2000 (ICRS) position.
core::Result<core::SkyPosition> apparent(const PwiState& s, core::SkyPosition j2000,
                                         core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  core::IcrsStar star;
  star.ra = j2000.ra;
  star.dec = j2000.dec;
  auto place = core::icrs_to_observed(star, *time, s.options.site);
  if (!place) return tl::unexpected(place.error());
  return core::SkyPosition{place->ra_app, place->dec_app};
}

// lvmpwi's _model_status (pointing_model.py:17-25).
Json model_json(const devices::PointingModelState& m) {
  return Json{{"filename", m.filename},
              {"num_points_enabled", m.num_points_enabled},
              {"num_points_total", m.num_points_total},
              {"rms_error_arcsec", m.rms_error_arcsec}};
}

Json status_json(const PwiState& s, const devices::MountState& m) {
  const bool connected = s.connected && m.connected;
  const bool a0 = s.axis0_enabled && m.axis0.enabled;
  const bool a1 = s.axis1_enabled && m.axis1.enabled;
  const double ts = unix_s(m.timestamp);
  double ra_app_h = kNaN, dec_app_deg = kNaN;
  if (auto app = apparent(s, m.j2000, m.timestamp)) {
    ra_app_h = app->ra.wrap_0_360().hours();
    dec_app_deg = app->dec.deg();
  }
  return Json{{"is_tracking", m.tracking},
              {"is_connected", connected},
              {"is_slewing", m.slewing},
              {"is_enabled", a0 && a1},
              {"ra_j2000_hours", m.j2000.ra.wrap_0_360().hours()},
              {"dec_j2000_degs", m.j2000.dec.deg()},
              {"ra_apparent_hours", ra_app_h},
              {"dec_apparent_degs", dec_app_deg},
              {"altitude_degs", m.altitude.deg()},
              {"azimuth_degs", m.azimuth.wrap_0_360().deg()},
              {"field_angle_rate_at_target_degs_per_sec", m.field_angle_rate_deg_per_s},
              {"field_angle_here_degs", m.field_angle.deg()},
              {"field_angle_at_target_degs", m.field_angle.deg()},
              {"axis0", axis_json(m.axis0, a0, ts)},
              {"axis1", axis_json(m.axis1, a1, ts)},
              {"model", model_json(m.model)},
              {"geometry", kGeometryEquatorial}};
}

// The subset of the status lvmpwi's statusTick broadcasts.
Json broadcast_json(const Json& full) {
  Json out = Json::object();
  for (const char* k : {"is_slewing", "is_enabled", "is_tracking", "ra_j2000_hours",
                        "dec_j2000_degs", "ra_apparent_hours", "dec_apparent_degs", "altitude_degs",
                        "azimuth_degs", "field_angle_here_degs",
                        "field_angle_rate_at_target_degs_per_sec", "field_angle_at_target_degs"}) {
    out[k] = full[k];
  }
  for (const char* a : {"axis0", "axis1"}) {
    out[a] = Json{{"position_degs", full[a]["position_degs"]},
                  {"position_timestamp", full[a]["position_timestamp"]}};
  }
  return out;
}

asio::awaitable<core::Result<Json>> read_status(StatePtr s) {
  auto op = s->mount->status();
  auto st = co_await std::move(op);
  if (!st) co_return tl::unexpected(st.error());
  co_return status_json(*s, *st);
}

// Finishes `c` with the full status (or fails with the driver's error).
asio::awaitable<void> finish_with_status(StatePtr s, CommandContext& c, Json extra = {}) {
  auto op = read_status(s);
  auto st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  if (extra.is_object()) {
    for (auto it = extra.begin(); it != extra.end(); ++it) (*st)[it.key()] = it.value();
  }
  c.finish(std::move(*st));
}

// lvmpwi's check before moving: connected and both axes enabled.
bool check_ready(const StatePtr& s, CommandContext& c) {
  if (!s->connected) {
    c.fail("PwiActorMountNotConnected: the mount is not connected (send setConnected 1).");
    return false;
  }
  if (!s->axis0_enabled || !s->axis1_enabled) {
    c.fail("PwiActorMountAxisNotEnabled: the mount axes are not enabled (send setEnabled 1).");
    return false;
  }
  return true;
}

std::function<asio::awaitable<void>()> status_ticker(StatePtr s, CommandContext& c) {
  return [s, &c]() -> asio::awaitable<void> {
    auto op = read_status(s);
    auto st = co_await std::move(op);
    if (st) c.info(std::move(*st));
  };
}

asio::awaitable<void> run_goto(StatePtr s, CommandContext& c, devices::AsyncStatus op) {
  auto streamed = with_status_stream(std::move(op), *s->executor, s->options.slew_stream_period_s,
                                     status_ticker(s, c));
  core::Status st = co_await std::move(streamed);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_with_status(s, c);
}

asio::awaitable<void> cmd_status(StatePtr s, CommandContext& c) {
  co_await finish_with_status(s, c);
}

asio::awaitable<void> cmd_goto_radec(StatePtr s, CommandContext& c, bool apparent_input) {
  const double ra_h = c.param("ra_h").get<double>();
  const double dec_d = c.param("deg_d").get<double>();
  if (!std::isfinite(ra_h) || ra_h < 0.0 || ra_h >= 24.0) {
    c.fail("RA " + std::to_string(ra_h) + " h is outside [0, 24) hours.");
    co_return;
  }
  if (!std::isfinite(dec_d) || dec_d < -90.0 || dec_d > 90.0) {
    c.fail("Dec " + std::to_string(dec_d) + " deg is outside [-90, 90] degrees.");
    co_return;
  }
  if (!check_ready(s, c)) co_return;
  core::SkyPosition target{core::Angle::from_hours(ra_h), core::Angle::from_deg(dec_d)};
  if (apparent_input) {
    // Invert the J2000 -> apparent transform by fixed-point iteration (converges to < 1 mas in
    // three steps: the transform is a near-identity rotation).
    core::SkyPosition guess = target;
    for (int i = 0; i < 3; ++i) {
      auto app = apparent(*s, guess, c.now());
      if (!app) {
        c.fail(error_text(app.error()));
        co_return;
      }
      guess.ra = guess.ra + (target.ra - app->ra).wrap_pm180();
      guess.dec = guess.dec + (target.dec - app->dec);
    }
    target = core::SkyPosition{guess.ra.wrap_0_360(), guess.dec};
  }
  co_await run_goto(s, c, s->mount->goto_ra_dec_j2000(target));
}

asio::awaitable<void> cmd_goto_altaz(StatePtr s, CommandContext& c) {
  const double alt = c.param("alt_d").get<double>();
  const double az = c.param("az_d").get<double>();
  if (!std::isfinite(alt) || alt < -90.0 || alt > 90.0) {
    c.fail("Altitude " + std::to_string(alt) + " deg is outside [-90, 90] degrees.");
    co_return;
  }
  if (!std::isfinite(az)) {
    c.fail("Azimuth is not a finite number.");
    co_return;
  }
  if (!check_ready(s, c)) co_return;
  co_await run_goto(s, c,
                    s->mount->goto_alt_az(core::Angle::from_deg(alt), core::Angle::from_deg(az)));
}

const std::vector<std::string>& offset_axes() {
  static const std::vector<std::string> v{"ra", "dec", "axis0", "axis1", "path", "transverse"};
  return v;
}
const std::vector<std::string>& offset_ops() {
  static const std::vector<std::string> v{"reset", "stop_rate", "add_arcsec",
                                          "set_rate_arcsec_per_sec"};
  return v;
}

asio::awaitable<void> cmd_offset(StatePtr s, CommandContext& c) {
  auto given = [&](const std::string& key) {
    Json v = c.param(key);
    return v.is_number() && std::isfinite(v.get<double>());
  };
  auto value = [&](const std::string& key) { return c.param(key).get<double>(); };
  // What the Mount interface cannot do.
  for (const auto& axis : offset_axes()) {
    for (const auto& op : offset_ops()) {
      const std::string key = axis + "_" + op;
      if (!given(key)) continue;
      const bool supported =
          (axis == "ra" || axis == "dec" || axis == "axis0" || axis == "axis1") &&
          (op == "add_arcsec" || op == "reset");
      if (!supported) {
        c.fail("offset --" + key + " is not supported by this driver.");
        co_return;
      }
    }
  }
  if (!check_ready(s, c)) co_return;
  const double axis_error = c.param("axis_error", 0.4).get<double>();
  const double timeout = c.param("timeout", 30.0).get<double>();
  if (!(axis_error > 0.0)) {
    c.fail("offset --axis_error must be > 0 arcsec.");
    co_return;
  }
  if (!(timeout >= 0.0) || !std::isfinite(timeout)) {
    c.fail("offset --timeout must be a finite number of seconds >= 0.");
    co_return;
  }
  devices::MountOffset off;
  off.axis_error_arcsec = axis_error;
  off.timeout_s = timeout;
  bool any_reset = false;
  for (const char* a : {"ra", "dec", "axis0", "axis1"}) {
    if (given(std::string(a) + "_reset")) any_reset = true;
  }
  devices::MountState before;
  if (any_reset) {
    auto op = s->mount->status();
    auto st = co_await std::move(op);
    if (!st) {
      c.fail(error_text(st.error()));
      co_return;
    }
    before = *st;
  }
  auto add = [&](const char* axis, double& field, double current) {
    const std::string a(axis);
    if (given(a + "_reset")) field -= current;
    if (given(a + "_add_arcsec")) field += value(a + "_add_arcsec");
  };
  add("ra", off.ra_arcsec, before.offset_ra_arcsec);
  add("dec", off.dec_arcsec, before.offset_dec_arcsec);
  add("axis0", off.axis0_arcsec, before.offset_axis0_arcsec);
  add("axis1", off.axis1_arcsec, before.offset_axis1_arcsec);
  auto op = s->mount->offset(off);
  core::Status st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  auto sop = s->mount->status();
  auto after = co_await std::move(sop);
  if (!after) {
    c.fail(error_text(after.error()));
    co_return;
  }
  if (!(after->axis0.rms_error_arcsec < axis_error && after->axis1.rms_error_arcsec < axis_error)) {
    c.warning("Timed out applying offset.");
  }
  c.finish(status_json(*s, *after));
}

asio::awaitable<void> cmd_simple(StatePtr s, CommandContext& c, devices::AsyncStatus op,
                                 bool needs_ready) {
  if (needs_ready && !check_ready(s, c)) co_return;
  core::Status st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_with_status(s, c);
}

asio::awaitable<void> cmd_set_tracking(StatePtr s, CommandContext& c) {
  const bool on = c.param("enable").get<bool>();
  if (on && !check_ready(s, c)) co_return;
  co_await cmd_simple(s, c, s->mount->set_tracking(on), false);
}

asio::awaitable<void> cmd_set_enabled(StatePtr s, CommandContext& c) {
  const bool on = c.param("enable").get<bool>();
  const bool a0 = c.param("axis0", on).get<bool>();
  const bool a1 = c.param("axis1", on).get<bool>();
  if ((a0 || a1) && !s->connected) {
    c.fail("PwiActorMountNotConnected: the mount is not connected (send setConnected 1).");
    co_return;
  }
  if (!a0 || !a1) {
    // Disabling an axis stops the mount (PWI4 drops the servo).
    auto op = s->mount->stop();
    core::Status st = co_await std::move(op);
    if (!st) {
      c.fail(error_text(st.error()));
      co_return;
    }
  }
  s->axis0_enabled = a0;
  s->axis1_enabled = a1;
  co_await finish_with_status(s, c);
}

asio::awaitable<void> cmd_set_connected(StatePtr s, CommandContext& c) {
  const bool on = c.param("enable").get<bool>();
  if (!on && s->connected) {
    auto op = s->mount->stop();
    core::Status st = co_await std::move(op);
    if (!st) {
      c.fail(error_text(st.error()));
      co_return;
    }
  }
  s->connected = on;
  auto op = read_status(s);
  auto st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  c.finish(Json{{"is_connected", (*st)["is_connected"]}});
}

asio::awaitable<void> cmd_find_home(StatePtr s, CommandContext& c) {
  if (!check_ready(s, c)) co_return;
  // The Mount interface has no homing routine: the driver's axes are referenced when it
  // connects. Stop any motion (homing would) and report the state.
  auto op = s->mount->stop();
  core::Status st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  c.info("This driver keeps its axes referenced; findHome only stops the mount.");
  co_await finish_with_status(s, c);
}

void cmd_site(const StatePtr& s, CommandContext& c) {
  auto time = core::Time::from_time_point(c.now());
  double lmst_h = kNaN;
  if (time) {
    if (auto lmst = core::local_mean_sidereal_time(*time, s->options.site)) lmst_h = lmst->hours();
  }
  c.finish(Json{{"height_meters", s->options.site.height_m},
                {"latitude_degs", s->options.site.latitude.deg()},
                {"lmst_hours", lmst_h},
                {"longitude_degs", s->options.site.longitude.deg()}});
}

asio::awaitable<void> cmd_model(StatePtr s, CommandContext& c) {
  auto op = s->mount->status();
  auto st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  c.finish(Json{{"model", model_json(st->model)}});
}

// Finishes a pointing-model command with lvmpwi's `model` keyword, or fails it. Callers name
// both awaitables first: GCC 12 mishandles by-value temporaries inside a co_await expression.
asio::awaitable<void> reply_model(CommandContext& c,
                                  devices::Async<devices::PointingModelState> op) {
  auto m = co_await std::move(op);
  if (!m) {
    c.fail(error_text(m.error()));
    co_return;
  }
  c.finish(Json{{"model", model_json(*m)}});
}

// lvmpwi modelAddPoint ra_j2000_hours dec_j2000_degs (pointing_model.py:44-63): `:` model.
asio::awaitable<void> cmd_model_add_point(StatePtr s, CommandContext& c) {
  const double ra_h = c.param("ra_j2000_hours").get<double>();
  const double dec_d = c.param("dec_j2000_degs").get<double>();
  if (!std::isfinite(ra_h) || ra_h < 0.0 || ra_h >= 24.0) {
    c.fail("RA " + std::to_string(ra_h) + " h is outside [0, 24) hours; no point was added.");
    co_return;
  }
  if (!std::isfinite(dec_d) || dec_d < -90.0 || dec_d > 90.0) {
    c.fail("Dec " + std::to_string(dec_d) +
           " deg is outside [-90, 90] degrees; no point was added.");
    co_return;
  }
  if (!check_ready(s, c)) co_return;
  auto op = s->mount->model_add_point(
      core::SkyPosition{core::Angle::from_hours(ra_h), core::Angle::from_deg(dec_d)});
  auto reply = reply_model(c, std::move(op));
  co_await std::move(reply);
}

// Python's str() of a tuple of ints: "()", "(3,)", "(1, 3)" (lvmpwi echoes the POINTS so).
std::string python_tuple(const std::vector<int>& v) {
  std::string out = "(";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + std::to_string(v[i]);
  return out + (v.size() == 1 ? ",)" : ")");
}

// lvmpwi modelEnablePoint / modelDisablePoint POINTS... (pointing_model.py:92-151): the disable
// echoes the points as `i` text first; both finish with the model.
asio::awaitable<void> cmd_model_enable(StatePtr s, CommandContext& c, bool enabled) {
  std::vector<int> points;
  for (const auto& p : c.param("points", Json::array())) points.push_back(p.get<int>());
  if (!enabled) c.info(Json{{"text", python_tuple(points)}});
  auto op = s->mount->model_set_enabled(points, enabled);
  auto reply = reply_model(c, std::move(op));
  co_await std::move(reply);
}

// lvmpwi modelDeletePoint POINTS... echoes the points as modelDisablePoint does;
// modelClearPoints: both finish with the model.
asio::awaitable<void> cmd_model_delete(StatePtr s, CommandContext& c) {
  std::vector<int> points;
  for (const auto& p : c.param("points", Json::array())) points.push_back(p.get<int>());
  c.info(Json{{"text", python_tuple(points)}});
  auto op = s->mount->model_delete_points(points);
  auto reply = reply_model(c, std::move(op));
  co_await std::move(reply);
}

asio::awaitable<void> cmd_model_clear(StatePtr s, CommandContext& c) {
  auto op = s->mount->model_clear();
  auto reply = reply_model(c, std::move(op));
  co_await std::move(reply);
}

// lvmpwi modelSave FILENAME / modelLoad FILENAME (pointing_model.py:177-217): finish with the
// model, its filename the file.
asio::awaitable<void> cmd_model_file(StatePtr s, CommandContext& c, bool save) {
  std::string filename = c.param("filename").get<std::string>();
  auto op =
      save ? s->mount->model_save(std::move(filename)) : s->mount->model_load(std::move(filename));
  auto reply = reply_model(c, std::move(op));
  co_await std::move(reply);
}

void not_supported(CommandContext& c) {
  c.fail(c.path().back() +
         " is not supported by this driver (the Mount interface has no "
         "pointing-model or slew-time-constant calls).");
}

asio::awaitable<void> broadcast_loop(StatePtr s, actor::Actor* a, std::shared_ptr<bool> stopped) {
  co_await asio::this_coro::throw_if_cancelled(false);
  for (;;) {
    auto wait = actor::sleep_for(*s->executor, actor::seconds(s->options.status_period_s));
    core::Status w = co_await std::move(wait);
    if (!w || *stopped) co_return;
    auto op = read_status(s);
    auto st = co_await std::move(op);
    if (*stopped) co_return;
    if (st) a->broadcast(actor::MessageCode::kInfo, broadcast_json(*st));
  }
}

actor::Param float_arg(const char* name) {
  return actor::argument(name, {.type = ParamType::float_type()});
}
actor::Param bool_arg(const char* name) {
  return actor::argument(name, {.type = ParamType::bool_type()});
}

}  // namespace

core::Status PwiActorOptions::validate() const {
  if (name.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "PwiActorOptions.name is empty");
  if (!(status_period_s >= 0.0) || !std::isfinite(status_period_s)) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "PwiActorOptions.status_period_s = " + std::to_string(status_period_s) +
                          " must be finite and >= 0");
  }
  if (!(slew_stream_period_s > 0.0) || !std::isfinite(slew_stream_period_s)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "PwiActorOptions.slew_stream_period_s = " +
                                                             std::to_string(slew_stream_period_s) +
                                                             " must be finite and > 0");
  }
  return core::ok();
}

Json pwi_schema() {
  auto num = [] { return Json{{"type", "number"}}; };
  auto boolean = [] { return Json{{"type", "boolean"}}; };
  Json axis = {{"type", "object"},
               {"properties",
                {{"dist_to_target_arcsec", num()},
                 {"is_enabled", boolean()},
                 {"position_degs", num()},
                 {"rms_error_arcsec", num()},
                 {"servo_error_arcsec", num()},
                 {"position_timestamp", num()}}},
               {"additionalProperties", false}};
  Json model = {{"type", "object"},
                {"properties",
                 {{"filename", {{"type", "string"}}},
                  {"num_points_enabled", {{"type", "integer"}}},
                  {"num_points_total", {{"type", "integer"}}},
                  {"rms_error_arcsec", num()}}},
                {"additionalProperties", false}};
  Json p = Json::object();
  for (const char* k : {"is_tracking", "is_connected", "is_slewing", "is_enabled"})
    p[k] = boolean();
  for (const char* k :
       {"ra_j2000_hours", "dec_j2000_degs", "ra_apparent_hours", "dec_apparent_degs",
        "altitude_degs", "azimuth_degs", "field_angle_rate_at_target_degs_per_sec",
        "field_angle_here_degs", "field_angle_at_target_degs", "height_meters", "latitude_degs",
        "lmst_hours", "longitude_degs"}) {
    p[k] = num();
  }
  p["axis0"] = axis;
  p["axis1"] = axis;
  p["model"] = model;
  p["geometry"] = {{"type", "integer"}};
  return Json{{"$schema", "http://json-schema.org/draft-07/schema#"},
              {"type", "object"},
              {"properties", p},
              {"additionalProperties", false}};
}

core::Result<std::unique_ptr<InstrumentActor>> make_pwi_actor(const PwiActorOptions& options,
                                                              std::shared_ptr<devices::Mount> mount,
                                                              actor::Transport& transport,
                                                              actor::Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!mount) return core::fail(core::ErrorCode::kInvalidArgument, "make_pwi_actor: no mount");
  auto s = std::make_shared<PwiState>();
  s->options = options;
  s->mount = std::move(mount);
  s->executor = &executor;
  s->connected = s->axis0_enabled = s->axis1_enabled = options.start_connected;

  using actor::make_command;
  using actor::make_sync_command;
  using actor::option;
  std::vector<actor::CommandDef> cmds;
  cmds.push_back(make_command("status", "Returns the mount status.", {},
                              [s](CommandContext& c) { return cmd_status(s, c); }));
  cmds.push_back(make_sync_command("site", "Returns the site of the mount.", {},
                                   [s](CommandContext& c) { cmd_site(s, c); }));
  cmds.push_back(make_command("setConnected", "Connects or disconnects the mount.",
                              {bool_arg("ENABLE")},
                              [s](CommandContext& c) { return cmd_set_connected(s, c); }));
  cmds.push_back(
      make_command("setEnabled", "Enables or disables the mount axes.",
                   {bool_arg("ENABLE"), option({"--axis0"}, {.type = ParamType::bool_type()}),
                    option({"--axis1"}, {.type = ParamType::bool_type()})},
                   [s](CommandContext& c) { return cmd_set_enabled(s, c); }));
  cmds.push_back(make_command("setTracking", "Turns tracking on or off.", {bool_arg("ENABLE")},
                              [s](CommandContext& c) { return cmd_set_tracking(s, c); }));
  cmds.push_back(make_command("gotoRaDecJ2000", "Slews to J2000 coordinates (RA in hours).",
                              {float_arg("RA_H"), float_arg("DEG_D")},
                              [s](CommandContext& c) { return cmd_goto_radec(s, c, false); }));
  cmds.push_back(make_command("gotoRaDecApparent",
                              "Slews to apparent coordinates of date (RA in hours).",
                              {float_arg("RA_H"), float_arg("DEG_D")},
                              [s](CommandContext& c) { return cmd_goto_radec(s, c, true); }));
  cmds.push_back(make_command("gotoAltAzJ2000", "Slews to altitude and azimuth (degrees).",
                              {float_arg("ALT_D"), float_arg("AZ_D")},
                              [s](CommandContext& c) { return cmd_goto_altaz(s, c); }));
  std::vector<actor::Param> offset_params;
  for (const auto& axis : offset_axes()) {
    for (const auto& op : offset_ops()) {
      actor::Param p = option({"--" + axis + "_" + op},
                              {.type = ParamType::float_type(), .default_value = kNaN});
      offset_params.push_back(std::move(p));
    }
  }
  offset_params.push_back(option({"--axis_error"}, {.type = ParamType::float_type(),
                                                    .default_value = 0.4,
                                                    .help = "axis RMS error to wait for, arcsec"}));
  offset_params.push_back(option({"--timeout"}, {.type = ParamType::float_type(),
                                                 .default_value = 30.0,
                                                 .help = "longest wait for the axes, s"}));
  cmds.push_back(make_command("offset", "Offsets the mount (arcsec).", std::move(offset_params),
                              [s](CommandContext& c) { return cmd_offset(s, c); }));
  cmds.push_back(make_command("park", "Parks the mount.", {}, [s](CommandContext& c) {
    return cmd_simple(s, c, s->mount->park(), true);
  }));
  cmds.push_back(make_command("findHome", "Finds the home position of the axes.", {},
                              [s](CommandContext& c) { return cmd_find_home(s, c); }));
  cmds.push_back(make_command("stop", "Stops the mount.", {}, [s](CommandContext& c) {
    return cmd_simple(s, c, s->mount->stop(), false);
  }));
  cmds.push_back(make_command("model", "Returns the pointing model.", {},
                              [s](CommandContext& c) { return cmd_model(s, c); }));
  // lvmpwi's click declarations (pointing_model.py:45-46, :93, :119): lower-case argument
  // names, POINTS Int nargs=-1.
  cmds.push_back(make_command("modelAddPoint",
                              "Adds the current pointing as a point at J2000 RA (hours) and Dec.",
                              {float_arg("ra_j2000_hours"), float_arg("dec_j2000_degs")},
                              [s](CommandContext& c) { return cmd_model_add_point(s, c); }));
  auto points_arg = [] {
    return actor::argument("POINTS", {.type = ParamType::int_type(), .nargs = -1});
  };
  cmds.push_back(make_command("modelEnablePoint", "Enables points (0-based) of the pointing model.",
                              {points_arg()},
                              [s](CommandContext& c) { return cmd_model_enable(s, c, true); }));
  cmds.push_back(make_command("modelDisablePoint",
                              "Disables points (0-based) of the pointing model.", {points_arg()},
                              [s](CommandContext& c) { return cmd_model_enable(s, c, false); }));
  auto unsupported = [&](const char* name, const char* help, std::vector<actor::Param> params) {
    cmds.push_back(make_sync_command(name, help, std::move(params),
                                     [](CommandContext& c) { not_supported(c); }));
  };
  cmds.push_back(make_command("modelDeletePoint", "Deletes points (0-based) of the pointing model.",
                              {points_arg()},
                              [s](CommandContext& c) { return cmd_model_delete(s, c); }));
  cmds.push_back(make_command("modelClearPoints", "Clears the pointing model.", {},
                              [s](CommandContext& c) { return cmd_model_clear(s, c); }));
  cmds.push_back(make_command("modelSave", "Saves the pointing model to a file.",
                              {actor::argument("filename")},
                              [s](CommandContext& c) { return cmd_model_file(s, c, true); }));
  cmds.push_back(make_command("modelLoad", "Loads a pointing model from a file.",
                              {actor::argument("filename")},
                              [s](CommandContext& c) { return cmd_model_file(s, c, false); }));
  unsupported("parkHere", "Sets the park position here.", {});
  unsupported("setSlewTimeConstant", "Sets the slew time constant.", {float_arg("TIME")});

  auto a = make_actor(options.name, kInstrumentsVersion, pwi_schema(), std::move(cmds), transport,
                      executor);
  if (!a) return tl::unexpected(a.error());
  actor::Actor* raw = a->get();
  InstrumentActor::Background bg;
  if (options.status_period_s > 0.0) {
    bg = [s, raw](std::shared_ptr<bool> stopped) { return broadcast_loop(s, raw, stopped); };
  }
  return std::make_unique<InstrumentActor>(std::move(*a), s, std::move(bg));
}

}  // namespace lvmagp::instruments
