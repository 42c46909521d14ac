// lvmagp sim: the simulated observatory's instrument actors; lvmagp actor pwi|foc|km|fibsel|agcam:
// one of them, as a deployment container runs it.
//
//   lvmagp sim [--config FILE] [--world ideal|lco] [--telescopes sci,skye,skyw,spec] [--amqp URL]
//              [--speed X] [--start ISO] [--catalog default|synthetic] [--data-dir DIR]
//              [--seed N] [--truth-actor] [--faults FILE]
//   lvmagp actor KIND --telescope T [--amqp URL] [--config FILE] [--world ideal|lco] [--speed X]
//                [--data-dir DIR]
//
// `sim` starts lvm.<tel>.pwi, .foc, .km, .agcam and lvm.spec.fibsel for the chosen telescopes of
// a SimulatedObservatory (sim_devices/observatory_actors.hpp), on the in-process bus (the
// default: an embedded observatory nobody outside the process reaches) or on RabbitMQ with
// --amqp (or LVMAGP_AMQP_URL for `actor`), in real time or --speed X times faster (ScaledClock).
// --start sets the simulated time at start-up (default: now); --catalog synthetic renders the
// synthetic sky only (what the in-process demo uses), default Tycho-2 + synthetic.
// --world NAME and the `sim:` section of --config choose the instrument as built
// (apps/lvmagp/world_cli.hpp, docs/simulation.md; default ideal).
// --truth-actor (sim only) also serves lvm.sim, the simulator's truth for the report of
// `lvmagp demo --amqp` (apps/lvmagp/demo_truth.hpp; no guider asks it), started after the
// instrument actors, so an answer from lvm.sim means every actor is consuming.
// --faults FILE (sim only) injects the faults of docs/faults.md into the drivers the actors serve,
// at_s counted from the actors' start, and says on stderr when each starts and clears.
// Both run until SIGINT or SIGTERM. Exit status: 0 after a signal, 1 when an actor of that name
// already runs on the broker, 2 bad arguments or configuration, 4 no broker reachable.
#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "astrometry/catalog.hpp"
#include "core/config.hpp"
#include "core/time.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/demo_truth.hpp"
#include "lvmagp/world_cli.hpp"
#include "sim/observatory.hpp"
#include "sim_devices/faults.hpp"
#include "sim_devices/observatory_actors.hpp"

namespace lvmagp::app {
namespace {

struct SimOptions {
  std::string config;
  std::string world;  // empty: the config's sim.world, else ideal
  std::string telescopes = "sci,skye,skyw,spec";
  std::string amqp;
  double speed = 1.0;
  std::string data_dir;
  std::uint64_t seed = 1;
  std::string start;                // ISO UTC; empty: now
  std::string catalog = "default";  // "default" or "synthetic"
  bool truth_actor = false;         // `sim` only
  std::string faults;               // `sim` only: the faults YAML (docs/faults.md)
  // `actor` only:
  std::string kind;
  std::string telescope;
  // "sim"; "aravis" (agcam: the GigE cameras of `cameras`, NAME=ID); "indi" (foc: `indi`'s
  // INDI server, device `device`).
  std::string driver = "sim";
  std::vector<std::string> cameras;
  std::string indi = "localhost:7624";
  std::string device;
  double steps_per_dt = 500.0;
  double rotator_zero_deg = 0.0;
  int rotator_sense = 1;
};

std::vector<std::string> split_csv(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// Runs the chosen actors; `only_kind` empty: all of them (`sim`), else the one actor of that
// kind (`actor KIND`).
// Says on `err` when an injected fault starts and ends (the operator's record of the run).
asio::awaitable<void> announce_fault(actor::Executor& ex, const sim_devices::FaultSchedule& s,
                                     int i, std::ostream& err) {
  const sim_devices::Fault f = s.records().at(static_cast<std::size_t>(i)).fault;
  auto begin = actor::sleep_until(ex, s.starts(i));
  if (!co_await std::move(begin)) co_return;
  err << "lvmagp sim: fault " << sim_devices::to_string(f.kind) << " on " << f.target << " for "
      << f.duration_s << " s\n"
      << std::flush;
  auto end = actor::sleep_until(ex, s.ends(i));
  if (!co_await std::move(end)) co_return;
  err << "lvmagp sim: fault " << sim_devices::to_string(f.kind) << " on " << f.target
      << " cleared\n"
      << std::flush;
}

int run_sim(const SimOptions& o, Context& ctx, const std::string& command, bool require_broker,
            const std::string& only_kind) {
  const std::string url = require_broker ? actor_cli::broker_url(o.amqp) : o.amqp;
  if (require_broker && url.empty()) {
    ctx.err << actor_cli::no_broker_message(command) << "\n";
    return actor_cli::kExitCannotConnect;
  }
  if (!(o.speed > 0.0)) {
    ctx.err << "lvmagp " << command << ": --speed " << o.speed << " must be > 0\n";
    return 2;
  }
  auto loaded = core::load_observatory_config_or_default(o.config);
  if (!loaded) {
    ctx.err << "lvmagp " << command << ": " << loaded.error().message << "\n";
    return 2;
  }
  core::ObservatoryConfig config = std::move(*loaded);  // pruned to the chosen telescopes below
  auto so = world_options(o.config, o.world);
  if (!so) {
    ctx.err << "lvmagp " << command << ": " << so.error().message << "\n";
    return 2;
  }
  so->seed = o.seed;
  std::vector<std::string> tels =
      only_kind.empty() ? split_csv(o.telescopes) : std::vector<std::string>{o.telescope};
  for (const auto& t : tels) {
    if (config.telescopes.find(t) == config.telescopes.end()) {
      ctx.err << "lvmagp " << command << ": unknown telescope '" << t << "' (known:";
      for (const auto& [name, tc] : config.telescopes) ctx.err << " " << name;
      ctx.err << ")\n";
      return 2;
    }
  }
  // Only the chosen telescopes are simulated.
  for (auto it = config.telescopes.begin(); it != config.telescopes.end();) {
    it = std::find(tels.begin(), tels.end(), it->first) == tels.end() ? config.telescopes.erase(it)
                                                                      : std::next(it);
  }
  std::vector<sim_devices::Fault> fault_list;
  if (!o.faults.empty()) {
    // Times from the actors' start; a sim has no end, so any start time is in the run.
    auto list = sim_devices::load_faults(o.faults, sim_devices::fault_targets(config, tels),
                                         std::numeric_limits<double>::infinity());
    if (!list) {
      ctx.err << "lvmagp " << command << ": --faults " << o.faults << ": " << list.error().message
              << "\n";
      return 2;
    }
    fault_list = std::move(*list);
    for (const sim_devices::Fault& f : fault_list)
      if (f.kind == sim_devices::FaultKind::kGuiderPause) {
        ctx.err << "lvmagp " << command << ": --faults " << o.faults
                << ": guider-pause stops a guider, and the sim serves no guider (lvmagp demo "
                   "--faults)\n";
        return 2;
      }
  }
  if (o.catalog != "default" && o.catalog != "synthetic") {
    ctx.err << "lvmagp " << command << ": --catalog " << o.catalog
            << " must be default or synthetic\n";
    return 2;
  }
  std::optional<core::TimePoint> start;
  if (!o.start.empty()) {
    auto t = core::Time::from_iso(o.start);
    auto tp = t ? t->to_time_point() : core::Result<core::TimePoint>(tl::unexpected(t.error()));
    if (!tp) {
      ctx.err << "lvmagp " << command << ": --start: " << tp.error().message << "\n";
      return 2;
    }
    start = *tp;
  }
  std::string warning;
  auto sky = simulated_sky_named(o.catalog, &warning);
  if (!sky) {
    ctx.err << "lvmagp " << command << ": " << sky.error().message << "\n";
    return 2;
  }
  if (!warning.empty()) ctx.err << "lvmagp " << command << ": " << warning << "\n";
  const std::shared_ptr<const astrometry::Catalog> catalog = *sky;
  // The clock starts after the catalog is loaded, so --start is the time the actors come up.
  core::RealClock real;
  std::unique_ptr<core::Clock> scaled;
  core::Clock* clock = &real;
  if (o.speed != 1.0 || start) {
    scaled = std::make_unique<core::ScaledClock>(start.value_or(real.now()), o.speed);
    clock = scaled.get();
  }
  auto obs = sim::SimulatedObservatory::create(config, *so, *clock, catalog);
  if (!obs) {
    ctx.err << "lvmagp " << command << ": " << obs.error().message << "\n";
    return 2;
  }
  actor::InProcessBus bus;
  std::string connect_error;
  sim_devices::TransportFactory connect =
      [&](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
    if (url.empty()) return bus.connect(name);
    auto t = actor_cli::connect(*clock, url, name, 10.0, &connect_error);
    if (!t) return core::fail(core::ErrorCode::kUnavailable, connect_error);
    return std::unique_ptr<actor::Transport>(std::move(t));
  };
  if (!only_kind.empty()) {
    // One actor: wrap the factory so only the chosen kind's connection is made.
    const std::string wanted = "lvm." + o.telescope + "." + only_kind;
    connect = [inner = connect,
               wanted](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
      if (name != wanted) return std::unique_ptr<actor::Transport>();
      return inner(name);
    };
  }
  actor::Executor ex(*clock);
  sim_devices::ObservatoryActorsOptions ao;
  ao.telescopes = tels;
  ao.data_dir = o.data_dir;
  ao.skip_missing_transports = !only_kind.empty();
  std::shared_ptr<sim_devices::FaultSchedule> faults;
  if (!o.faults.empty()) {
    faults = std::make_shared<sim_devices::FaultSchedule>(std::move(fault_list), clock->now());
    if (auto st = sim_devices::arm_faults(**obs, *faults, ex); !st) {
      ctx.err << "lvmagp " << command << ": --faults: " << st.error().message << "\n";
      return 2;
    }
    ao.wrap_devices = [faults, &ex](devices::TelescopeDevices d) {
      return sim_devices::with_faults(std::move(d), faults, ex);
    };
    for (std::size_t i = 0; i < faults->records().size(); ++i)
      asio::co_spawn(ex.io(), announce_fault(ex, *faults, static_cast<int>(i), ctx.err),
                     [](std::exception_ptr) {});
  }
  auto actors = sim_devices::ObservatoryActors::create(**obs, ex, connect, ao);
  if (!actors) {
    ctx.err << "lvmagp " << command << ": " << actors.error().message << "\n";
    return actors.error().code == core::ErrorCode::kUnavailable ? actor_cli::kExitCannotConnect : 2;
  }
  std::unique_ptr<actor::Transport> truth_transport;
  std::unique_ptr<instruments::InstrumentActor> truth;
  if (o.truth_actor) {
    auto t = connect(demo_truth::kTruthActor);
    if (!t) {
      ctx.err << "lvmagp " << command << ": " << t.error().message << "\n";
      return actor_cli::kExitCannotConnect;
    }
    truth_transport = std::move(*t);
    auto a = demo_truth::make_truth_actor(**obs, o.speed, o.catalog, *truth_transport, ex);
    if (!a) {
      ctx.err << "lvmagp " << command << ": " << a.error().message << "\n";
      return 2;
    }
    truth = std::move(*a);
  }
  if ((*actors)->size() == 0) {
    ctx.err << "lvmagp " << command << ": telescope " << o.telescope << " has no " << only_kind
            << "\n";
    return 2;
  }
  auto start_actors = [&]() -> asio::awaitable<core::Status> {
    core::Status st = co_await (*actors)->start(10.0);
    if (!st) co_return st;
    ctx.out << "lvmagp " << command << ": " << (*actors)->size() << " actors running on "
            << (url.empty() ? std::string("the in-process bus") : "amqp") << " at speed " << o.speed
            << ":";
    for (const auto& n : (*actors)->actor_names()) ctx.out << " " << n;
    ctx.out << "\n" << std::flush;
    if (!truth) co_return core::ok();
    core::Status tst = co_await truth->start(10.0);
    if (!tst) co_return core::fail(tst.error().code, truth->name() + ": " + tst.error().message);
    ctx.out << "lvmagp " << command << ": truth actor " << truth->name()
            << " running (for the demo's report only)\n"
            << std::flush;
    co_return core::ok();
  };
  const int exit_code = actor_cli::serve_until_signal(
      ex, command, start_actors, [] {}, ctx.err);
  truth.reset();
  actors->reset();
  return exit_code;
}

void add_common(CLI::App* c, SimOptions& o) {
  c->add_option("--config", o.config, "observatory YAML (default: LVM at LCO)");
  c->add_option("--world", o.world, world_option_help());
  c->add_option("--amqp", o.amqp,
                "broker URL amqp://user:password@host:port/vhost (default: LVMAGP_AMQP_URL)");
  c->add_option("--speed", o.speed, "simulated seconds per real second")->capture_default_str();
  c->add_option("--data-dir", o.data_dir,
                "where lvm.<tel>.agcam writes frames (default: the config's agcam_data_dir, "
                "/data/agcam, or a user directory when that is not writable)");
  c->add_option("--seed", o.seed, "simulation seed")->capture_default_str();
  c->add_option("--start", o.start, "simulated UTC at start-up, ISO (default: now)");
  c->add_option("--catalog", o.catalog,
                "sky the cameras render: default (Tycho-2 + synthetic) "
                "or synthetic")
      ->capture_default_str();
}

// `lvmagp actor KIND`: the simulator's, or for agcam --driver aravis the hardware's.
int run_instrument_actor(const SimOptions& o, Context& ctx) {
  const std::string command = "actor " + o.kind;
  if (o.driver == "aravis")
    return run_aravis_agcam({o.telescope, o.amqp, o.data_dir, o.cameras}, ctx);
  if (o.driver == "indi")
    return run_indi_actor({o.kind, o.telescope, o.amqp, o.indi, o.device, o.steps_per_dt,
                           o.rotator_zero_deg, o.rotator_sense, o.config, o.cameras, o.data_dir},
                          ctx);
  if (!o.cameras.empty()) {
    ctx.err << "lvmagp " << command << ": --camera needs --driver aravis or indi\n";
    return 2;
  }
  return run_sim(o, ctx, command, true, o.kind);
}

}  // namespace

void add_sim_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<SimOptions>();
  CLI::App* c = app.add_subcommand(
      "sim",
      "Run the simulated observatory's instrument actors (in-process, or RabbitMQ with --amqp)");
  add_common(c, *o);
  c->add_option("--telescopes", o->telescopes, "comma-separated telescopes")->capture_default_str();
  c->add_flag("--truth-actor", o->truth_actor,
              "also serve lvm.sim, the simulator's truth (for `lvmagp demo --amqp`'s report)");
  c->add_option("--faults", o->faults,
                "YAML list of faults to inject, {at_s, kind, target, duration_s}, at_s from the "
                "actors' start (docs/faults.md)");
  c->callback([o, &ctx] { ctx.exit_code = run_sim(*o, ctx, "sim", false, ""); });
}

void add_instrument_actor_commands(CLI::App& actor_group, Context& ctx) {
  for (const char* kind : {"pwi", "foc", "km", "fibsel", "agcam"}) {
    auto o = std::make_shared<SimOptions>();
    o->kind = kind;
    CLI::App* c = actor_group.add_subcommand(
        kind, std::string("Run lvm.<telescope>.") + kind + " over the simulator on RabbitMQ");
    add_common(c, *o);
    c->add_option("--telescope", o->telescope, "sci, skye, skyw or spec")->required();
    if (o->kind == "foc" || o->kind == "pwi" || o->kind == "km") {
      const std::string what = o->kind == "foc"   ? "focuser"
                               : o->kind == "pwi" ? "mount"
                                                  : "rotator";
      c->add_option("--driver", o->driver,
                    std::string("sim (the simulator's ") + (o->kind == "km" ? "K-mirror" : what) +
                        ") or indi (an INDI " + what + ": --indi, --device)")
          ->check(CLI::IsMember({"sim", "indi"}))
          ->capture_default_str();
      c->add_option("--indi", o->indi, "INDI server HOST[:PORT]; --driver indi only")
          ->capture_default_str();
      c->add_option("--device", o->device,
                    "INDI device name, e.g. \"Focuser Simulator\"; --driver indi only");
    }
    if (o->kind == "foc")
      c->add_option("--steps-per-dt", o->steps_per_dt,
                    "the INDI focuser's steps per lvmtan DT; --driver indi only")
          ->capture_default_str();
    if (o->kind == "km") {
      c->add_option("--rotator-zero-deg", o->rotator_zero_deg,
                    "the INDI rotator's angle at which the image's sky PA is 0; --driver indi only")
          ->capture_default_str();
      c->add_option("--rotator-sense", o->rotator_sense,
                    "+1 or -1: how the image's sky PA grows with the rotator's angle; --driver "
                    "indi only")
          ->check(CLI::IsMember({1, -1}))
          ->capture_default_str();
    }
    if (o->kind == "agcam") {
      c->add_option("--driver", o->driver,
                    "sim (the simulator's cameras), aravis (GigE Vision cameras) or indi (INDI "
                    "cameras on --indi), each --camera")
          ->check(CLI::IsMember({"sim", "aravis", "indi"}))
          ->capture_default_str();
      c->add_option("--camera", o->cameras,
                    "NAME=ID, repeated: a camera and its Aravis id (address, serial or "
                    "vendor-model-serial) or INDI device name");
      c->add_option("--indi", o->indi, "INDI server HOST[:PORT]; --driver indi only")
          ->capture_default_str();
    }
    c->callback([o, &ctx] { ctx.exit_code = run_instrument_actor(*o, ctx); });
  }
}

}  // namespace lvmagp::app
