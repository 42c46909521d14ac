// lvmagp fuzz: random and hostile commands over the bus to every actor of the embedded
// observatory, built from each actor's own command model (actor/command_fuzz.hpp).
//
//   lvmagp fuzz [--seconds S] [--commands N] [--seed N] [--telescopes sci,...] [--world W]
//               [--deadline S] [--log FILE] [--json] [--amqp URL [--speed X]]
//
// The observatory is laid out as deployed, on the in-process bus and a virtual clock: the
// instrument actors (lvm.<tel>.pwi, .foc, .km, .agcam, lvm.spec.fibsel) over the simulators,
// and one guider actor per telescope driving them through proxy devices. With --amqp every one
// of them, and the fuzzer, has its own connection to that RabbitMQ broker instead, on a clock X
// times faster than real time (default 10): the commands and replies cross the broker as bytes,
// as in a deployment, while the simulators stay in this process for the checks. One command at a
// time goes to an actor drawn at random. Checked for each:
//   * it gets a final reply (`:` or `f`) within --deadline virtual seconds; one still running
//     then is sent its actor's stop command and must end within the deadline again (lvmcam has
//     none: its exposure series get twenty deadlines), else it is counted unanswered;
//   * a command refused at once (an `f` with no virtual time gone by, and, over the broker, no
//     other actor's reply meanwhile) leaves every device and guider state as it was (the
//     simulators' commanded status and the positions of those at rest, the units' status bits);
//   * no mount ends below its fixed-position altitude limit;
//   * every actor still answers `ping` (every 50 commands and at the end).
// Runs for --seconds of wall time (default 60) or --commands commands, whichever ends first.
// The report (JSON with --json) counts commands per actor and per mutation and lists every
// defect with its command. Exit status: 0 no defect, 1 a defect, 2 bad arguments.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/command_fuzz.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "agp/guider_actor.hpp"
#include "agp/telescope_unit.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/solver.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/time.hpp"
#include "devices/proxy_devices.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/world_cli.hpp"
#include "sim/observatory.hpp"
#include "sim_devices/observatory_actors.hpp"

namespace lvmagp::app {
namespace {

using actor::Json;

struct FuzzOptions {
  double seconds = 60.0;
  long commands = 0;  // 0: no limit
  std::uint64_t seed = 1;
  std::vector<std::string> telescopes{"sci", "skye", "skyw", "spec"};
  std::string world;
  double deadline_s = 900.0;
  std::string start = "2026-12-13T04:00:00Z";
  bool json = false;
  std::string log;      // each command, written before it is sent, then its final reply's code
  std::string amqp;     // broker URL: every actor and the fuzzer on RabbitMQ
  double speed = 10.0;  // --amqp: simulated seconds per real second
};

struct Target {
  std::string name;
  actor::CommandFuzzer fuzzer;
};

struct Counts {
  long sent = 0, done = 0, failed = 0, stopped = 0, unanswered = 0;
  Json to_json() const {
    return {{"sent", sent},
            {"done", done},
            {"failed", failed},
            {"stopped", stopped},
            {"unanswered", unanswered}};
  }
};

struct Report {
  std::map<std::string, Counts> by_actor;
  std::map<std::string, Counts> by_mutation;
  Json defects = Json::array();
  long commands = 0;
  double virtual_s = 0.0;
  std::string setup_error;
  std::ofstream log;
  // Replies seen on the bus, in all and per sender: a command during which another actor
  // replied made its actor command a device, so it was not refused at once.
  long replies = 0;
  std::map<std::string, long> replies_from;
  long others(const std::string& actor_name) { return replies - replies_from[actor_name]; }
  // The commands that took the most wall time, slowest first (a hang shows here first).
  struct Slow {
    double wall_s, virtual_s;
    std::string actor, command;
  };
  std::vector<Slow> slowest;
  void timed(Slow s) {
    slowest.push_back(std::move(s));
    std::sort(slowest.begin(), slowest.end(),
              [](const Slow& a, const Slow& b) { return a.wall_s > b.wall_s; });
    if (slowest.size() > 5) slowest.pop_back();
  }
};

// The embedded observatory of the fuzz run; members in construction order.
struct FuzzWorld {
  std::unique_ptr<core::Clock> clock;
  core::VirtualClock* virtual_clock;  // in process; nullptr over the broker
  actor::Executor ex{*clock};
  actor::InProcessBus bus;
  std::string amqp_url;  // empty: the in-process bus
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<sim_devices::ObservatoryActors> actors;
  std::unique_ptr<actor::Transport> proxy_transport, fuzz_transport;
  std::unique_ptr<actor::Client> proxy_client, fuzz_client;
  std::vector<std::unique_ptr<agp::TelescopeUnit>> units;
  std::vector<std::unique_ptr<actor::Transport>> guider_transports;
  std::vector<std::unique_ptr<agp::GuiderActor>> guiders;
  std::filesystem::path data_dir;
  explicit FuzzWorld(std::unique_ptr<core::Clock> c)
      : clock(std::move(c)), virtual_clock(dynamic_cast<core::VirtualClock*>(clock.get())) {}
  core::Result<std::unique_ptr<actor::Transport>> connect(const std::string& name) {
    if (amqp_url.empty()) return bus.connect(name);
    std::string why;
    auto t = actor_cli::connect(*clock, amqp_url, name, 10.0, &why);
    if (!t) return core::fail(core::ErrorCode::kUnavailable, why);
    return std::unique_ptr<actor::Transport>(std::move(t));
  }
  ~FuzzWorld() {
    guiders.clear();
    units.clear();
    actors.reset();
    std::error_code ec;
    if (!data_dir.empty()) std::filesystem::remove_all(data_dir, ec);
  }
};

core::Result<std::unique_ptr<actor::Client>> make_client(FuzzWorld& w, const std::string& name,
                                                         std::unique_ptr<actor::Transport>& t,
                                                         std::uint64_t seed) {
  auto c = w.connect(name);
  if (!c) return tl::unexpected(c.error());
  t = std::move(*c);
  actor::ClientOptions co;
  co.name = name;
  co.seed = seed;
  return actor::Client::create(co, *t, w.ex);
}

core::Status build(FuzzWorld& w, const FuzzOptions& o) {
  auto so = world_options("", o.world);
  if (!so) return tl::unexpected(so.error());
  so->seed = o.seed;
  auto cat = astrometry::SyntheticCatalog::create({});
  if (!cat) return tl::unexpected(cat.error());
  const std::shared_ptr<const astrometry::Catalog> catalog = *cat;
  auto obs =
      sim::SimulatedObservatory::create(core::default_observatory_config(), *so, *w.clock, catalog);
  if (!obs) return tl::unexpected(obs.error());
  w.obs = std::move(*obs);
  w.data_dir = std::filesystem::temp_directory_path() / fmt::format("lvmagp-fuzz-{}", ::getpid());
  sim_devices::ObservatoryActorsOptions ao;
  ao.telescopes = o.telescopes;
  ao.data_dir = w.data_dir.string();
  ao.status_period_s = 0.0;  // no broadcast timers: virtual time jumps straight to the next event
  auto actors = sim_devices::ObservatoryActors::create(
      *w.obs, w.ex, [&w](const std::string& n) { return w.connect(n); }, ao);
  if (!actors) return tl::unexpected(actors.error());
  w.actors = std::move(*actors);
  auto pc = make_client(w, "lvmagp.fuzz.proxy", w.proxy_transport, o.seed);
  if (!pc) return tl::unexpected(pc.error());
  w.proxy_client = std::move(*pc);
  auto fc = make_client(w, "lvmagp.fuzz", w.fuzz_transport, o.seed + 1);
  if (!fc) return tl::unexpected(fc.error());
  w.fuzz_client = std::move(*fc);
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
  if (!solver) return tl::unexpected(solver.error());
  const core::ObservatoryConfig& config = w.obs->config();
  for (const std::string& tel : o.telescopes) {
    auto devs = devices::make_proxy_devices(*w.proxy_client, w.ex, config, tel);
    if (!devs) return tl::unexpected(devs.error());
    auto unit = agp::TelescopeUnit::create(std::move(*devs), config, w.ex, *solver, catalog);
    if (!unit) return tl::unexpected(unit.error());
    auto gt = w.connect("lvm." + tel + ".guider");
    if (!gt) return tl::unexpected(gt.error());
    auto g = agp::GuiderActor::create(**unit, **gt, {});
    if (!g) return tl::unexpected(g.error());
    w.units.push_back(std::move(*unit));
    w.guider_transports.push_back(std::move(*gt));
    w.guiders.push_back(std::move(*g));
  }
  return core::ok();
}

// What a refused command must leave alone: every simulator's commanded state, the positions of
// the devices at rest (a tracking mount or a moving stage moves on while the clock runs: over the
// broker it runs during any command; there the mount's is left out, as it rings down for a while
// after a slew ends), and every unit's status bits, at one instant.
std::string snapshot(FuzzWorld& w) {
  std::string s;
  for (const std::string& name : w.obs->telescope_names()) {
    auto t = w.obs->telescope(name);
    if (!t) continue;
    const sim::MountStatus m = (*t)->mount->status();
    const bool mount_rests = !m.is_slewing && !m.is_tracking && w.virtual_clock;
    s += fmt::format("{} mount c{} s{} t{} {} off {:.3f} {:.3f} model {} {}\n", name,
                     m.is_connected, m.is_slewing, m.is_tracking,
                     mount_rests ? fmt::format("{:.6f} {:.6f}", m.altitude.deg(), m.azimuth.deg())
                                 : std::string("-"),
                     m.offset_ra_arcsec, m.offset_dec_arcsec, m.model_points_total,
                     m.model_points_enabled);
    if (m.target_j2000)
      s += fmt::format(" target {:.7f} {:.7f}\n", m.target_j2000->ra.deg(),
                       m.target_j2000->dec.deg());
    const sim::FocuserStatus f = (*t)->focuser->status();
    s += fmt::format(" foc {} m{}\n",
                     f.moving ? std::string("-") : fmt::format("{:.4f}", f.position_dt), f.moving);
    if ((*t)->kmirror) {
      const sim::KMirrorStatus k = (*t)->kmirror->status();
      const bool km_rests = !k.moving && !k.slewing;
      s += fmt::format(
          " km {} m{} s{} pa {} {:.4f}\n",
          km_rests ? fmt::format("{:.5f}", k.position_deg) : std::string("-"), k.moving, k.slewing,
          km_rests ? fmt::format("{:.4f}", k.sky_pa_deg) : std::string("-"), k.offset_in_sky_deg);
    }
    if ((*t)->fiber_selector) {
      const sim::FiberSelectorStatus fs = (*t)->fiber_selector->status();
      s += fmt::format(" fibsel {} m{}\n", fs.moving ? -1 : fs.position_steps, fs.moving);
    }
    for (const auto& [cam, sim] : (*t)->cameras) {
      const sim::CameraStatus c = sim->status();
      s += fmt::format(" cam {} {} {}\n", cam, static_cast<int>(c.state), c.frames_taken);
    }
  }
  for (const auto& u : w.units) s += fmt::format("unit {}\n", u->status());
  return s;
}

// The first line that differs, as "before -> after".
std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream ia(a), ib(b);
  std::string la, lb;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(ia, la));
    const bool gb = static_cast<bool>(std::getline(ib, lb));
    if (!ga && !gb) return {};
    if (la != lb || ga != gb) return la + " -> " + lb;
  }
}

// A mount below its fixed-position limit, as "tel alt", or "".
std::string below_limit(FuzzWorld& w) {
  for (const std::string& name : w.obs->telescope_names()) {
    auto t = w.obs->telescope(name);
    if (!t) continue;
    const double alt = (*t)->mount->status().altitude.deg();
    if (alt < (*t)->mount->options().min_fixed_altitude_deg - 0.01)
      return fmt::format("{} at altitude {:.3f} deg", name, alt);
  }
  return {};
}

std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char c : text.substr(0, 160))
    out +=
        c >= 0x20 && c < 0x7f ? std::string(1, static_cast<char>(c)) : fmt::format("\\x{:02x}", c);
  if (text.size() > 160) out += fmt::format("... ({} bytes)", text.size());
  return out;
}

std::string stop_command(const std::string& actor_name) {
  if (actor_name.ends_with(".guider")) return "stop --now";
  if (actor_name.ends_with(".km")) return "slewStop";
  if (actor_name.ends_with(".agcam")) return "";  // lvmcam has no abort
  return "stop";
}

struct Outcome {
  std::optional<actor::CommandResult> result;
  actor::Event done;
};

// Sends `text` and waits for its final reply until `deadline`; the outcome keeps filling after.
// By value: a coroutine outlives the caller's temporaries.
asio::awaitable<std::shared_ptr<Outcome>> send_until(FuzzWorld& w, std::string to, std::string text,
                                                     core::TimePoint deadline) {
  auto out = std::make_shared<Outcome>();
  asio::co_spawn(w.ex.io(), w.fuzz_client->send_command(to, text, {}),
                 [out](std::exception_ptr e, actor::CommandResult r) {
                   if (!e) out->result = std::move(r);
                   out->done.set();
                 });
  auto wait = out->done.wait(w.ex, deadline);
  co_await std::move(wait);
  co_return out;
}

void defect(Report& r, const std::string& kind, const std::string& to, const std::string& text,
            actor::Mutation m, const std::string& detail) {
  if (r.defects.size() >= 200) return;
  r.defects.push_back({{"kind", kind},
                       {"actor", to},
                       {"command", printable(text)},
                       {"mutation", std::string(actor::to_string(m))},
                       {"detail", detail}});
}

asio::awaitable<void> fuzz_one(FuzzWorld& w, const FuzzOptions& o, Report& r, const Target& t,
                               const actor::FuzzCommand& cmd) {
  Counts& a = r.by_actor[t.name];
  Counts& m = r.by_mutation[std::string(actor::to_string(cmd.mutation))];
  ++a.sent, ++m.sent;
  if (r.log.is_open())
    r.log << t.name << " [" << actor::to_string(cmd.mutation) << "] " << printable(cmd.text)
          << std::endl;
  const std::string before = snapshot(w);
  const auto wall0 = std::chrono::steady_clock::now();
  const core::TimePoint t0 = w.ex.now();
  const long others0 = r.others(t.name);
  auto send = send_until(w, t.name, cmd.text, t0 + actor::seconds(o.deadline_s));
  std::shared_ptr<Outcome> out = co_await std::move(send);
  if (!out->done.is_set()) {
    ++a.stopped, ++m.stopped;
    const std::string stop = stop_command(t.name);
    if (!stop.empty()) {
      auto s = send_until(w, t.name, stop, w.ex.now() + actor::seconds(60.0));
      co_await std::move(s);
    }
    // lvmcam has no abort: an exposure series (`expose 8 -c 980`, ~3 h) is waited out, up to
    // twenty deadlines.
    const double more_s = stop.empty() ? 20.0 * o.deadline_s : o.deadline_s;
    auto wait = out->done.wait(w.ex, w.ex.now() + actor::seconds(more_s));
    co_await std::move(wait);
  }
  r.timed({std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(),
           std::chrono::duration<double>(w.ex.now() - t0).count(), t.name, printable(cmd.text)});
  if (!out->done.is_set() || !out->result || !out->result->last_code() ||
      !actor::is_terminal(*out->result->last_code())) {
    ++a.unanswered, ++m.unanswered;
    defect(r, "unanswered", t.name, cmd.text, cmd.mutation, "no final reply");
    co_return;
  }
  if (r.log.is_open())
    r.log << "  -> " << actor::to_char(*out->result->last_code()) << " "
          << printable(out->result->error_text()) << std::endl;
  if (out->result->ok()) {
    ++a.done, ++m.done;
  } else {
    ++a.failed, ++m.failed;
    // In process, at once is with no virtual time gone by; over the broker the clock runs, and
    // a command that moved a device is told by the device actor's replies meanwhile.
    const bool refused = (!w.virtual_clock || w.ex.now() == t0) && r.others(t.name) == others0;
    if (refused)
      if (const std::string after = snapshot(w); after != before)
        defect(r, "state-changed-by-refusal", t.name, cmd.text, cmd.mutation,
               out->result->error_text().substr(0, 200) + "; " + first_difference(before, after));
  }
  if (const std::string low = below_limit(w); !low.empty())
    defect(r, "mount-limit", t.name, cmd.text, cmd.mutation, low);
}

asio::awaitable<void> ping_all(FuzzWorld& w, Report& r, const std::vector<Target>& targets) {
  for (const Target& t : targets) {
    auto send = send_until(w, t.name, "ping", w.ex.now() + actor::seconds(30.0));
    std::shared_ptr<Outcome> out = co_await std::move(send);
    if (!out->done.is_set() || !out->result || !out->result->ok())
      defect(r, "actor-lost", t.name, "ping", actor::Mutation::kValid, "no answer to ping");
  }
}

core::Result<actor::CommandFuzzer> fuzzer_of(const actor::CommandResult& model) {
  const Json* m = model.keyword("command_model");
  if (!model.ok() || !m) return core::fail(core::ErrorCode::kUnavailable, "no command model");
  actor::CommandFuzzerOptions fo;
  // lvmpwi's modelSave/modelLoad take any path (as PWI4 does): never fuzzed with one.
  fo.skip = {"modelSave", "modelLoad"};
  fo.file_params = {"filename"};
  return actor::CommandFuzzer::create(*m, fo);
}

asio::awaitable<void> fuzz_loop(FuzzWorld& w, const FuzzOptions& o, Report& r, bool& finished) {
  auto start = w.actors->start(10.0);
  if (core::Status st = co_await std::move(start); !st) r.setup_error = st.error().message;
  for (auto& c : {w.proxy_client.get(), w.fuzz_client.get()}) {
    auto cs = c->start();
    if (core::Status st = co_await std::move(cs); !st) r.setup_error = st.error().message;
  }
  for (auto& g : w.guiders) {
    auto gs = g->start();
    if (core::Status st = co_await std::move(gs); !st) r.setup_error = st.error().message;
  }
  w.fuzz_client->set_reply_listener([&r](const actor::Reply& x) {
    ++r.replies;
    ++r.replies_from[x.sender];
  });
  std::vector<Target> targets;
  std::vector<std::string> names = w.actors->actor_names();
  for (const std::string& tel : o.telescopes) names.push_back("lvm." + tel + ".guider");
  std::sort(names.begin(), names.end());
  for (const std::string& n : names) {
    if (!r.setup_error.empty()) break;
    auto send = w.fuzz_client->send_command(n, "get-command-model", {});
    actor::CommandResult model = co_await std::move(send);
    auto f = fuzzer_of(model);
    if (!f)
      r.setup_error = n + ": " + f.error().message;
    else
      targets.push_back({n, std::move(*f)});
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const core::TimePoint v0 = w.ex.now();
  std::mt19937_64 rng(o.seed);
  while (r.setup_error.empty() && (o.commands <= 0 || r.commands < o.commands) &&
         std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() <
             o.seconds) {
    const Target& t =
        targets[std::uniform_int_distribution<std::size_t>(0, targets.size() - 1)(rng)];
    const actor::FuzzCommand cmd = t.fuzzer.next(rng);
    auto one = fuzz_one(w, o, r, t, cmd);
    co_await std::move(one);
    if (++r.commands % 50 == 0) {
      auto p = ping_all(w, r, targets);
      co_await std::move(p);
    }
  }
  auto p = ping_all(w, r, targets);
  co_await std::move(p);
  r.virtual_s = std::chrono::duration<double>(w.ex.now() - v0).count();
  finished = true;
  if (!w.virtual_clock) w.ex.stop();
}

Json to_json(const Report& r, const FuzzOptions& o, double wall_s) {
  Json by_actor = Json::object(), by_mutation = Json::object();
  for (const auto& [k, c] : r.by_actor) by_actor[k] = c.to_json();
  for (const auto& [k, c] : r.by_mutation) by_mutation[k] = c.to_json();
  Json slowest = Json::array();
  for (const auto& x : r.slowest)
    slowest.push_back({{"actor", x.actor},
                       {"command", x.command},
                       {"wall_seconds", x.wall_s},
                       {"virtual_seconds", x.virtual_s}});
  return {{"seed", o.seed},
          {"world", o.world.empty() ? "ideal" : o.world},
          {"transport", o.amqp.empty() ? "in-process" : "amqp"},
          {"commands", r.commands},
          {"wall_seconds", wall_s},
          {"virtual_seconds", r.virtual_s},
          {"by_actor", by_actor},
          {"by_mutation", by_mutation},
          {"slowest", slowest},
          {"defects", r.defects}};
}

int run_fuzz(const FuzzOptions& o, Context& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (!(o.seconds > 0.0) || o.commands < 0 || !(o.deadline_s > 0.0)) {
    ctx.err << "lvmagp fuzz: --seconds and --deadline must be > 0 and --commands >= 0\n";
    return 2;
  }
  if (!(o.speed > 0.0) || !std::isfinite(o.speed)) {
    ctx.err << "lvmagp fuzz: --speed must be finite and > 0\n";
    return 2;
  }
  const core::ObservatoryConfig config = core::default_observatory_config();
  for (const std::string& tel : o.telescopes)
    if (!config.telescopes.contains(tel)) {
      ctx.err << "lvmagp fuzz: --telescopes: unknown telescope '" << tel << "'\n";
      return 2;
    }
  if (o.telescopes.empty()) {
    ctx.err << "lvmagp fuzz: --telescopes: none\n";
    return 2;
  }
  auto t0 =
      core::Time::from_iso(o.start).and_then([](const core::Time& t) { return t.to_time_point(); });
  if (!t0) {
    ctx.err << "lvmagp fuzz: --start: " << t0.error().message << "\n";
    return 2;
  }
  std::unique_ptr<core::Clock> clock;
  if (o.amqp.empty()) {
    clock = std::make_unique<core::VirtualClock>(*t0);
  } else {
    // The broker first: exit 4 without one, before anything is built.
    core::RealClock real;
    std::string why;
    if (!actor_cli::connect(real, o.amqp, "lvmagp.fuzz.probe", 10.0, &why)) {
      ctx.err << "lvmagp fuzz: " << why << "\n";
      return actor_cli::kExitCannotConnect;
    }
    clock = std::make_unique<core::ScaledClock>(*t0, o.speed);
  }
  FuzzWorld w(std::move(clock));
  w.amqp_url = o.amqp;
  if (auto st = build(w, o); !st) {
    ctx.err << "lvmagp fuzz: " << st.error().message << "\n";
    return st.error().code == core::ErrorCode::kInvalidArgument ? 2 : 1;
  }
  Report r;
  if (!o.log.empty()) {
    r.log.open(o.log);
    if (!r.log) {
      ctx.err << "lvmagp fuzz: --log: cannot write " << o.log << "\n";
      return 2;
    }
  }
  bool finished = false;
  asio::co_spawn(w.ex.io(), fuzz_loop(w, o, r, finished), [](std::exception_ptr) {});
  if (w.virtual_clock) {
    while (!finished && w.ex.run_virtual(*w.virtual_clock,
                                         w.virtual_clock->now() + actor::seconds(3600.0)) > 0) {
    }
  } else {
    w.ex.run();
  }
  if (!r.setup_error.empty() || !finished) {
    ctx.err << "lvmagp fuzz: " << (r.setup_error.empty() ? "the run stalled" : r.setup_error)
            << "\n";
    return 1;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const Json report = to_json(r, o, wall_s);
  if (o.json) {
    ctx.out << report.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
  } else {
    ctx.out << fmt::format("{} commands in {:.0f} s ({:.0f} virtual s), {} defect(s)\n", r.commands,
                           wall_s, r.virtual_s, r.defects.size());
    for (const auto& [k, c] : r.by_actor)
      ctx.out << fmt::format(
          "  {:<18} sent {:>5}  done {:>5}  failed {:>5}  stopped {:>3}  "
          "unanswered {}\n",
          k, c.sent, c.done, c.failed, c.stopped, c.unanswered);
    for (const auto& x : r.slowest)
      ctx.out << fmt::format("  slow: {:.1f} s ({:.0f} virtual s) {} {}\n", x.wall_s, x.virtual_s,
                             x.actor, x.command);
    for (const Json& d : r.defects)
      ctx.out << "  DEFECT " << d["kind"].get<std::string>() << " " << d["actor"].get<std::string>()
              << ": " << d["command"].get<std::string>() << " (" << d["detail"].get<std::string>()
              << ")\n";
  }
  return r.defects.empty() ? 0 : 1;
}

}  // namespace

void add_fuzz_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<FuzzOptions>();
  CLI::App* cmd = app.add_subcommand("fuzz",
                                     "Random and hostile commands over the bus (in-process, or "
                                     "RabbitMQ with --amqp) to every actor "
                                     "of the embedded observatory");
  cmd->add_option("--seconds", o->seconds, "wall time to fuzz for, s")->capture_default_str();
  cmd->add_option("--commands", o->commands, "stop after this many commands (0: no limit)")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of the commands and the simulation")
      ->capture_default_str();
  cmd->add_option("--telescopes", o->telescopes, "comma-separated telescopes")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--world", o->world, world_option_help());
  cmd->add_option("--deadline", o->deadline_s,
                  "virtual seconds a command may run before its actor is told to stop")
      ->capture_default_str();
  cmd->add_option("--start", o->start, "UTC start of the simulated night (ISO)")
      ->capture_default_str();
  cmd->add_option("--log", o->log,
                  "write each command to FILE before it is sent, then its final reply's code");
  cmd->add_flag("--json", o->json, "print the report as JSON");
  cmd->add_option("--amqp", o->amqp,
                  "broker URL amqp://user:password@host:port/vhost: every actor and the fuzzer "
                  "connect to it");
  cmd->add_option("--speed", o->speed, "--amqp: simulated seconds per real second")
      ->capture_default_str();
  cmd->callback([o, &ctx] { ctx.exit_code = run_fuzz(*o, ctx); });
}

}  // namespace lvmagp::app
