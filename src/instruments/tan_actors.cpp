#include "instruments/tan_actors.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

namespace lvmagp::instruments {
namespace {

using actor::CommandContext;
using actor::Json;
using actor::ParamType;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// lvmtan's K-mirror travel (PI MICOS stage), steps.
constexpr double kKMirrorMinSteps = 0.0;
constexpr double kKMirrorMaxSteps = 4868000.0;

enum class Kind { kFocuser, kKMirror, kWheel };

struct Reading {
  bool reachable = false;
  double steps = kNaN;
  bool moving = false;
  bool at_home = false;
  bool at_limit = false;
  double min_steps = -std::numeric_limits<double>::infinity();
  double max_steps = std::numeric_limits<double>::infinity();
  double full_turn_steps = 0.0;  // the wheel's turn (0: not known or not a wheel)
  Json extra = Json::object();
};

struct TanState {
  TanActorOptions options;
  Kind kind = Kind::kFocuser;
  std::vector<TanUnit> units;
  actor::Executor* executor = nullptr;
  std::shared_ptr<devices::Focuser> focuser;
  std::shared_ptr<devices::KMirror> kmirror;
  std::shared_ptr<devices::FiberSelector> wheel;
  bool busy = false;         // a move command of this actor runs
  double home_steps = kNaN;  // where the last moveToHome ended (K-mirror, wheel)
  double last_steps = kNaN;  // previous reading (direction of motion)
  bool moving_positive = true;
};
using StatePtr = std::shared_ptr<TanState>;

std::string upper(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}

// lvmtan's UNIT is a plain string matched case-insensitively by BASDA; "" (the default) is the
// device's configured unit, `empty_unit` (the first unit, or STEPS for getDeviceEncoderPosition).
const TanUnit* find_unit(const TanState& s, const Json& name, std::string_view empty_unit = {}) {
  const std::string given = name.is_string() ? upper(name.get<std::string>()) : std::string();
  const std::string u = !given.empty()       ? given
                        : empty_unit.empty() ? s.units.front().name
                                             : std::string(empty_unit);
  for (const auto& unit : s.units) {
    if (unit.name == u) return &unit;
  }
  return nullptr;
}

std::string unit_names(const TanState& s) {
  std::string out;
  for (const auto& u : s.units) out += (out.empty() ? "" : ", ") + u.name;
  return out;
}

// The `f` text for a UNIT the device does not know.
std::string unknown_unit(const TanState& s, const Json& name, std::string_view consequence) {
  return "Unknown unit '" + (name.is_string() ? name.get<std::string>() : std::string()) +
         "' (known: " + unit_names(s) + ", in any case)" + std::string(consequence) + ".";
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

asio::awaitable<core::Result<Reading>> read(StatePtr s) {
  Reading r;
  switch (s->kind) {
    case Kind::kFocuser: {
      auto op = s->focuser->status();
      auto st = co_await std::move(op);
      if (!st) co_return tl::unexpected(st.error());
      const TanUnit& dt = s->units.front();
      r.steps = dt.to_steps(st->position_dt);
      r.moving = st->moving;
      r.at_home = st->at_home;
      r.at_limit = st->at_limit;
      r.min_steps = dt.to_steps(st->min_dt);
      r.max_steps = dt.to_steps(st->max_dt);
      r.extra["Travel"] = {{"Min", st->min_dt}, {"Max", st->max_dt}, {"Unit", "DT"}};
      r.extra["BenchTemperature"] = st->bench_temperature_degc;
      break;
    }
    case Kind::kKMirror: {
      auto op = s->kmirror->status();
      auto st = co_await std::move(op);
      if (!st) co_return tl::unexpected(st.error());
      r.steps = s->units.front().to_steps(st->position_deg);
      r.moving = st->moving || st->slewing;
      r.min_steps = kKMirrorMinSteps;
      r.max_steps = kKMirrorMaxSteps;
      r.at_limit = r.steps <= kKMirrorMinSteps || r.steps >= kKMirrorMaxSteps;
      r.at_home =
          !r.moving && std::isfinite(s->home_steps) && std::abs(r.steps - s->home_steps) < 1.0;
      if (std::isfinite(s->last_steps) && r.steps != s->last_steps) {
        s->moving_positive = r.steps > s->last_steps;
      }
      s->last_steps = r.steps;
      r.extra["OffsetInSkyDeg"] = st->offset_in_sky_deg;
      r.extra["MovingInPosDirection"] = s->moving_positive;
      r.extra["SkyPA"] = st->sky_pa_deg;
      r.extra["Slewing"] = st->slewing;
      break;
    }
    case Kind::kWheel: {
      auto op = s->wheel->status();
      auto st = co_await std::move(op);
      if (!st) co_return tl::unexpected(st.error());
      r.steps = st->position_steps;
      r.moving = st->moving;
      r.full_turn_steps = st->full_turn_steps;
      r.at_home =
          !r.moving && std::isfinite(s->home_steps) && std::abs(r.steps - s->home_steps) < 1.0;
      r.extra["NamedPosition"] = st->named_position;
      break;
    }
  }
  r.reachable = true;
  co_return r;
}

Json status_json(const TanState& s, const Reading& r) {
  const TanUnit& u = s.units.front();
  Json j = {{"Reachable", r.reachable},
            {"AtHome", r.at_home},
            {"Moving", r.moving},
            {"AtLimit", r.at_limit},
            {"Position", u.to_unit(r.steps)},
            {"DeviceEncoder", {{"Position", r.steps}, {"Unit", "STEPS"}}},
            {"Velocity", kNaN}};
  for (auto it = r.extra.begin(); it != r.extra.end(); ++it) j[it.key()] = it.value();
  return j;
}

// lvmtan's answer for an unreachable device: Reachable false, NaN values.
Json unreachable_json() {
  return Json{{"Reachable", false}, {"AtHome", false},
              {"Moving", false},    {"AtLimit", false},
              {"Position", kNaN},   {"DeviceEncoder", {{"Position", kNaN}, {"Unit", "STEPS"}}},
              {"Velocity", kNaN}};
}

asio::awaitable<void> finish_status(StatePtr s, CommandContext& c) {
  auto op = read(s);
  auto r = co_await std::move(op);
  if (!r) {
    c.warning(error_text(r.error()));
    c.finish(unreachable_json());
    co_return;
  }
  c.finish(status_json(*s, *r));
}

// One keyword of the status (isMoving -> Moving ...).
asio::awaitable<void> finish_keyword(StatePtr s, CommandContext& c, std::string key) {
  auto op = read(s);
  auto r = co_await std::move(op);
  Json j = r ? status_json(*s, *r) : unreachable_json();
  c.finish(Json{{key, j[key]}});
}

asio::awaitable<void> cmd_get_position(StatePtr s, CommandContext& c, bool encoder) {
  // lvmtan's getDeviceEncoderPosition reads STEPS unless told otherwise.
  const TanUnit* u = find_unit(*s, c.param("unit"), encoder ? "STEPS" : "");
  if (u == nullptr) {
    c.fail(unknown_unit(*s, c.param("unit"), ""));
    co_return;
  }
  auto op = read(s);
  auto r = co_await std::move(op);
  if (!r) {
    c.fail(error_text(r.error()));
    co_return;
  }
  if (encoder) {
    c.finish(Json{{"DeviceEncoder", {{"Position", u->to_unit(r->steps)}, {"Unit", u->name}}}});
  } else {
    c.finish(Json{{"Position", u->to_unit(r->steps)}});
  }
}

// Awaits a driver's move and keeps only whether it succeeded.
template <class T>
asio::awaitable<core::Status> moved(devices::Async<T> op) {
  auto r = co_await std::move(op);
  if (!r) co_return tl::unexpected(r.error());
  co_return core::ok();
}

// Starts one move of the driver towards `steps` (absolute).
asio::awaitable<core::Status> drive_to(StatePtr s, double steps) {
  const double target = s->units.front().to_unit(steps);
  switch (s->kind) {
    case Kind::kFocuser: {
      auto op = moved(s->focuser->move_absolute_dt(target));
      co_return co_await std::move(op);
    }
    case Kind::kKMirror: {
      auto op = moved(s->kmirror->move_absolute_deg(target));
      co_return co_await std::move(op);
    }
    case Kind::kWheel: {
      auto op = moved(s->wheel->move_absolute_steps(steps));
      co_return co_await std::move(op);
    }
  }
  co_return core::ok();
}

asio::awaitable<core::Status> drive_wheel_by(StatePtr s, double steps) {
  auto op = moved(s->wheel->move_relative_steps(steps));
  co_return co_await std::move(op);
}

std::function<asio::awaitable<void>()> ticker(StatePtr s, CommandContext& c) {
  return [s, &c]() -> asio::awaitable<void> {
    auto op = read(s);
    auto r = co_await std::move(op);
    if (r) c.info(status_json(*s, *r));
  };
}

// Runs `op` as this actor's one move: refuses while moving, streams status, finishes with it.
asio::awaitable<void> run_move(StatePtr s, CommandContext& c, asio::awaitable<core::Status> op) {
  s->busy = true;
  auto streamed =
      with_status_stream(std::move(op), *s->executor, s->options.stream_period_s, ticker(s, c));
  core::Status st = co_await std::move(streamed);
  s->busy = false;
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_status(s, c);
}

// Reads the device for a move: fails `c` when it cannot move now.
asio::awaitable<std::optional<Reading>> ready_to_move(StatePtr s, CommandContext& c) {
  if (s->busy) {
    c.fail("LvmTanMotorIsStillMoving: the device is still moving.");
    co_return std::nullopt;
  }
  auto op = read(s);
  auto r = co_await std::move(op);
  if (!r) {
    c.fail(error_text(r.error()));
    co_return std::nullopt;
  }
  if (r->moving && !(s->kind == Kind::kKMirror && r->extra.value("Slewing", false))) {
    c.fail("LvmTanMotorIsStillMoving: the device is still moving.");
    co_return std::nullopt;
  }
  co_return *r;
}

// The wheel turns without end stops (lvmtan reports its position modulo FULLTURN): absolute
// targets lie within one turn, relative moves are shorter than one.
asio::awaitable<void> move_wheel(StatePtr s, CommandContext& c, const Reading& r, double steps,
                                 bool relative, const TanUnit& u) {
  const double full = r.full_turn_steps;
  if (full > 0.0 && !relative && (steps < -1e-6 || steps >= full - 1e-6)) {
    c.fail("Target " + fmt(u.to_unit(steps)) + " " + u.name + " is outside the wheel's turn [0, " +
           fmt(full) + ") STEPS; the wheel did not move.");
    co_return;
  }
  if (full > 0.0 && relative && std::abs(steps) >= full) {
    c.fail("A relative move of " + fmt(steps) + " STEPS is a full turn (" + fmt(full) +
           " STEPS) or more; the wheel did not move.");
    co_return;
  }
  if (relative) {
    co_await run_move(s, c, drive_wheel_by(s, steps));
  } else {
    co_await run_move(s, c, drive_to(s, std::max(0.0, steps)));
  }
}

asio::awaitable<void> cmd_move(StatePtr s, CommandContext& c, bool relative) {
  const double pos = c.param("position").get<double>();
  const TanUnit* u = find_unit(*s, c.param("unit"));
  if (u == nullptr) {
    c.fail(unknown_unit(*s, c.param("unit"), "; the device did not move"));
    co_return;
  }
  if (!std::isfinite(pos)) {
    c.fail("Position must be a finite number.");
    co_return;
  }
  auto rop = ready_to_move(s, c);
  auto r = co_await std::move(rop);
  if (!r) co_return;
  if (s->kind == Kind::kWheel) {
    co_await move_wheel(s, c, *r, relative ? pos / u->scale : u->to_steps(pos), relative, *u);
    co_return;
  }
  // Relative moves scale without the offset.
  const double target = relative ? r->steps + pos / u->scale : u->to_steps(pos);
  if (target < r->min_steps - 1e-6 || target > r->max_steps + 1e-6) {
    c.fail("Target " + fmt(u->to_unit(target)) + " " + u->name + " is beyond the travel [" +
           fmt(u->to_unit(r->min_steps)) + ", " + fmt(u->to_unit(r->max_steps)) + "] " + u->name +
           "; the device did not move.");
    co_return;
  }
  co_await run_move(s, c, drive_to(s, target));
}

asio::awaitable<core::Status> drive_home(StatePtr s) {
  switch (s->kind) {
    case Kind::kFocuser: {
      auto op = moved(s->focuser->move_to_home());
      co_return co_await std::move(op);
    }
    case Kind::kKMirror: {
      auto op = s->kmirror->move_to_home();
      auto r = co_await std::move(op);
      if (!r) co_return tl::unexpected(r.error());
      s->home_steps = s->units.front().to_steps(r->position_deg);
      break;
    }
    case Kind::kWheel: {
      // The FiberSelector interface has no homing: the driver keeps the wheel referenced, so
      // homing is the current position.
      auto op = s->wheel->status();
      auto r = co_await std::move(op);
      if (!r) co_return tl::unexpected(r.error());
      s->home_steps = r->position_steps;
      break;
    }
  }
  co_return core::ok();
}

asio::awaitable<void> cmd_home(StatePtr s, CommandContext& c) {
  if (find_unit(*s, c.param("unit")) == nullptr) {
    c.fail(unknown_unit(*s, c.param("unit"), "; the device did not move"));
    co_return;
  }
  auto rop = ready_to_move(s, c);
  auto r = co_await std::move(rop);
  if (!r) co_return;
  co_await run_move(s, c, drive_home(s));
}

asio::awaitable<void> cmd_stop(StatePtr s, CommandContext& c) {
  core::Status st = core::ok();
  if (s->kind == Kind::kFocuser) {
    auto op = s->focuser->stop();
    st = co_await std::move(op);
  } else if (s->kind == Kind::kKMirror) {
    auto op = s->kmirror->slew_stop();
    st = co_await std::move(op);
  } else {
    auto op = read(s);
    auto r = co_await std::move(op);
    if (r && r->moving) {
      st = core::fail(core::ErrorCode::kInvalidArgument,
                      "stopping the fiber selector is not supported by this driver.");
    }
  }
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_status(s, c);
}

// A sky-angle offset beyond a turn is no angle a derotation can mean (lvmtan takes any float;
// a fuzzed 1e308 was accepted): refused, the K-mirror untouched.
bool valid_offset_angle(CommandContext& c, double offset) {
  if (std::isfinite(offset) && std::abs(offset) <= 360.0) return true;
  c.fail("--offset_angle " + fmt(offset) + " deg is outside [-360, 360] degrees.");
  return false;
}

asio::awaitable<void> cmd_slew_start(StatePtr s, CommandContext& c) {
  const double ra_h = c.param("ra_h").get<double>();
  const double dec_d = c.param("dec_d").get<double>();
  const double offset = c.param("offset_angle", 0.0).get<double>();
  if (!std::isfinite(ra_h) || ra_h < 0.0 || ra_h >= 24.0) {
    c.fail("RA " + fmt(ra_h) + " h is outside [0, 24) hours.");
    co_return;
  }
  if (!std::isfinite(dec_d) || dec_d < -90.0 || dec_d > 90.0) {
    c.fail("Dec " + fmt(dec_d) + " deg is outside [-90, 90] degrees.");
    co_return;
  }
  if (!valid_offset_angle(c, offset)) co_return;
  if (s->busy) {
    c.fail("LvmTanMotorIsStillMoving: the device is still moving.");
    co_return;
  }
  core::SkyPosition target{core::Angle::from_hours(ra_h), core::Angle::from_deg(dec_d)};
  co_await run_move(s, c, s->kmirror->slew_start(target, offset));
}

asio::awaitable<void> cmd_slew_adjust(StatePtr s, CommandContext& c) {
  const double offset = c.param("offset_angle", 0.0).get<double>();
  if (!valid_offset_angle(c, offset)) co_return;
  auto op = s->kmirror->slew_adjust(offset);
  core::Status st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_status(s, c);
}

asio::awaitable<void> cmd_slew_stop(StatePtr s, CommandContext& c) {
  auto op = s->kmirror->slew_stop();
  core::Status st = co_await std::move(op);
  if (!st) {
    c.fail(error_text(st.error()));
    co_return;
  }
  co_await finish_status(s, c);
}

asio::awaitable<core::Status> drive_named(StatePtr s, std::string name) {
  auto op = moved(s->wheel->move_to(std::move(name)));
  co_return co_await std::move(op);
}

asio::awaitable<void> cmd_move_named(StatePtr s, CommandContext& c) {
  const std::string name = c.param("name").get<std::string>();
  auto pop = s->wheel->positions();
  auto known = co_await std::move(pop);
  if (!known) {
    c.fail(error_text(known.error()));
    co_return;
  }
  if (std::find(known->begin(), known->end(), name) == known->end()) {
    std::string list;
    for (const auto& k : *known) list += (list.empty() ? "" : ", ") + k;
    c.fail("Unknown named position '" + name + "' (known: " + list + "); the wheel did not move.");
    co_return;
  }
  auto rop = ready_to_move(s, c);
  auto r = co_await std::move(rop);
  if (!r) co_return;
  co_await run_move(s, c, drive_named(s, name));
}

asio::awaitable<void> cmd_list_named(StatePtr s, CommandContext& c) {
  auto pop = s->wheel->positions();
  auto known = co_await std::move(pop);
  if (!known) {
    c.fail(error_text(known.error()));
    co_return;
  }
  c.finish(Json{{"NamedPositions", *known}});
}

asio::awaitable<void> cmd_get_named(StatePtr s, CommandContext& c) {
  const std::string name = c.param("name").get<std::string>();
  auto pop = s->wheel->positions();
  auto known = co_await std::move(pop);
  if (!known) {
    c.fail(error_text(known.error()));
    co_return;
  }
  if (std::find(known->begin(), known->end(), name) == known->end()) {
    c.fail("Unknown named position '" + name + "'.");
    co_return;
  }
  // The interface names positions without their steps: report whether the wheel stands there.
  auto op = read(s);
  auto r = co_await std::move(op);
  if (!r) {
    c.fail(error_text(r.error()));
    co_return;
  }
  c.finish(Json{{"NamedPosition", r->extra["NamedPosition"]},
                {"AtNamedPosition", r->extra["NamedPosition"] == name}});
}

Json base_properties() {
  auto num = [] { return Json{{"type", "number"}}; };
  auto boolean = [] { return Json{{"type", "boolean"}}; };
  Json p = Json::object();
  p["Reachable"] = boolean();
  p["AtHome"] = boolean();
  p["Moving"] = boolean();
  p["AtLimit"] = boolean();
  p["Position"] = num();
  p["DeviceEncoder"] = {{"type", "object"},
                        {"properties", {{"Position", num()}, {"Unit", {{"type", "string"}}}}},
                        {"additionalProperties", false}};
  p["Velocity"] = num();
  return p;
}

Json wrap(Json props) {
  return Json{{"$schema", "http://json-schema.org/draft-07/schema#"},
              {"type", "object"},
              {"properties", std::move(props)},
              {"additionalProperties", false}};
}

// lvmtan: click.argument("UNIT", type=str, default="") (BasdaMoccaCluPythonServiceWorker.py:74,
// 131, 153, 174): a plain string, so any case passes the client's checks.
actor::Param unit_arg() {
  return actor::argument("UNIT", {.type = ParamType::string_type(), .default_value = ""});
}

std::vector<actor::CommandDef> common_commands(const StatePtr& s) {
  using actor::make_command;
  std::vector<actor::CommandDef> cmds;
  cmds.push_back(make_command("status", "Returns the device status.", {},
                              [s](CommandContext& c) { return finish_status(s, c); }));
  for (auto [verb, key] :
       std::vector<std::pair<const char*, const char*>>{{"isReachable", "Reachable"},
                                                        {"isAtHome", "AtHome"},
                                                        {"isMoving", "Moving"},
                                                        {"isAtLimit", "AtLimit"},
                                                        {"getVelocity", "Velocity"}}) {
    std::string k = key;
    cmds.push_back(make_command(verb, std::string("Returns ") + key + ".", {},
                                [s, k](CommandContext& c) { return finish_keyword(s, c, k); }));
  }
  cmds.push_back(make_command("getPosition", "Returns the position in UNIT.", {unit_arg()},
                              [s](CommandContext& c) { return cmd_get_position(s, c, false); }));
  cmds.push_back(make_command("getDeviceEncoderPosition", "Returns the encoder position.",
                              {unit_arg()},
                              [s](CommandContext& c) { return cmd_get_position(s, c, true); }));
  cmds.push_back(
      make_command("moveAbsolute", "Moves to POSITION in UNIT.",
                   {actor::argument("POSITION", {.type = ParamType::float_type()}), unit_arg()},
                   [s](CommandContext& c) { return cmd_move(s, c, false); }));
  cmds.push_back(
      make_command("moveRelative", "Moves by POSITION in UNIT.",
                   {actor::argument("POSITION", {.type = ParamType::float_type()}), unit_arg()},
                   [s](CommandContext& c) { return cmd_move(s, c, true); }));
  cmds.push_back(make_command("moveToHome", "Moves to the home position.", {unit_arg()},
                              [s](CommandContext& c) { return cmd_home(s, c); }));
  cmds.push_back(make_command("stop", "Stops the device.", {},
                              [s](CommandContext& c) { return cmd_stop(s, c); }));
  return cmds;
}

StatePtr new_state(const TanActorOptions& options, Kind kind, std::vector<TanUnit> units,
                   actor::Executor& executor) {
  auto s = std::make_shared<TanState>();
  s->options = options;
  s->kind = kind;
  s->units = std::move(units);
  s->executor = &executor;
  return s;
}

core::Result<std::unique_ptr<InstrumentActor>> finish_actor(const TanActorOptions& options,
                                                            StatePtr s, Json schema,
                                                            std::vector<actor::CommandDef> cmds,
                                                            actor::Transport& transport,
                                                            actor::Executor& executor) {
  auto a = make_actor(options.name, kInstrumentsVersion, std::move(schema), std::move(cmds),
                      transport, executor);
  if (!a) return tl::unexpected(a.error());
  return std::make_unique<InstrumentActor>(std::move(*a), std::move(s));
}

}  // namespace

core::Status TanActorOptions::validate() const {
  if (name.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "TanActorOptions.name is empty");
  if (!(stream_period_s > 0.0) || !std::isfinite(stream_period_s)) {
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        "TanActorOptions.stream_period_s = " + fmt(stream_period_s) + " must be finite and > 0");
  }
  return core::ok();
}

std::vector<TanUnit> focuser_units() {
  return {{"DT", 0.002, 40.0}, {"UM", 0.001, 21.0}, {"STEPS", 1.0, 0.0}};
}
std::vector<TanUnit> kmirror_units() {
  return {{"DEG", 1.0 / 18000.0, -135.0}, {"SKY", 1.0 / 9000.0, -270.0}, {"STEPS", 1.0, 0.0}};
}
std::vector<TanUnit> fiber_selector_units() {
  return {{"STEPS", 1.0, 0.0}, {"DEG", 1.0 / 49.8296, 0.0}};
}

Json focuser_schema() {
  Json p = base_properties();
  p["Travel"] = {{"type", "object"},
                 {"properties",
                  {{"Min", {{"type", "number"}}},
                   {"Max", {{"type", "number"}}},
                   {"Unit", {{"type", "string"}}}}},
                 {"additionalProperties", false}};
  p["BenchTemperature"] = {{"type", "number"}};
  return wrap(p);
}

Json kmirror_schema() {
  Json p = base_properties();
  p["OffsetInSkyDeg"] = {{"type", "number"}};
  p["MovingInPosDirection"] = {{"type", "boolean"}};
  p["SkyPA"] = {{"type", "number"}};
  p["Slewing"] = {{"type", "boolean"}};
  return wrap(p);
}

Json fiber_selector_schema() {
  Json p = base_properties();
  p["NamedPosition"] = {{"type", "string"}};
  p["AtNamedPosition"] = {{"type", "boolean"}};
  p["NamedPositions"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  return wrap(p);
}

core::Result<std::unique_ptr<InstrumentActor>> make_focuser_actor(
    const TanActorOptions& options, std::shared_ptr<devices::Focuser> focuser,
    actor::Transport& transport, actor::Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!focuser)
    return core::fail(core::ErrorCode::kInvalidArgument, "make_focuser_actor: no focuser");
  auto s = new_state(options, Kind::kFocuser, focuser_units(), executor);
  s->focuser = std::move(focuser);
  return finish_actor(options, s, focuser_schema(), common_commands(s), transport, executor);
}

core::Result<std::unique_ptr<InstrumentActor>> make_kmirror_actor(
    const TanActorOptions& options, std::shared_ptr<devices::KMirror> kmirror,
    actor::Transport& transport, actor::Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!kmirror)
    return core::fail(core::ErrorCode::kInvalidArgument, "make_kmirror_actor: no K-mirror");
  auto s = new_state(options, Kind::kKMirror, kmirror_units(), executor);
  s->kmirror = std::move(kmirror);
  auto cmds = common_commands(s);
  using actor::make_command;
  using actor::option;
  auto fopt = [](const char* name, double def, const char* help) {
    return option({name}, {.type = ParamType::float_type(), .default_value = def, .help = help});
  };
  cmds.push_back(
      make_command("slewStart", "Starts derotating the field of RA_H DEC_D.",
                   {actor::argument("RA_H", {.type = ParamType::float_type()}),
                    actor::argument("DEC_D", {.type = ParamType::float_type()}),
                    fopt("--offset_angle", 0.0, "sky PA offset, degrees"),
                    fopt("--seg_time", 1.0, "trajectory segment time, s"),
                    option({"--seg_min_num"}, {.type = ParamType::int_type(), .default_value = 3}),
                    fopt("--degNCP", 0.0, "angle of the NCP, degrees")},
                   [s](CommandContext& c) { return cmd_slew_start(s, c); }));
  cmds.push_back(
      make_command("slewAdjust", "Adds a sky-angle offset to the running derotation.",
                   {fopt("--offset_angle", 0.0, "sky PA offset, degrees"),
                    option({"--seg_min_num"}, {.type = ParamType::int_type(), .default_value = 3})},
                   [s](CommandContext& c) { return cmd_slew_adjust(s, c); }));
  cmds.push_back(make_command("slewStop", "Stops the derotation.", {},
                              [s](CommandContext& c) { return cmd_slew_stop(s, c); }));
  return finish_actor(options, s, kmirror_schema(), std::move(cmds), transport, executor);
}

core::Result<std::unique_ptr<InstrumentActor>> make_fiber_selector_actor(
    const TanActorOptions& options, std::shared_ptr<devices::FiberSelector> fiber_selector,
    actor::Transport& transport, actor::Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!fiber_selector) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "make_fiber_selector_actor: no fiber selector");
  }
  auto s = new_state(options, Kind::kWheel, fiber_selector_units(), executor);
  s->wheel = std::move(fiber_selector);
  auto cmds = common_commands(s);
  using actor::make_command;
  cmds.push_back(make_command("moveToNamedPosition", "Moves to the named position NAME.",
                              {actor::argument("NAME")},
                              [s](CommandContext& c) { return cmd_move_named(s, c); }));
  cmds.push_back(make_command("getNamedPosition", "Whether the wheel stands at NAME.",
                              {actor::argument("NAME")},
                              [s](CommandContext& c) { return cmd_get_named(s, c); }));
  cmds.push_back(make_command("listNamedPositions", "Lists the named positions.", {},
                              [s](CommandContext& c) { return cmd_list_named(s, c); }));
  return finish_actor(options, s, fiber_selector_schema(), std::move(cmds), transport, executor);
}

}  // namespace lvmagp::instruments
