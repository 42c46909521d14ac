// lvmagp pointing: a pointing run (Req. 11, agp/pointing_run.hpp) on one telescope.
//
//   lvmagp pointing --telescope T [--stars N] [--validate M] [--exposure-time S] [--json]
//                   [--out MODEL.yaml] [--config FILE] [--world ideal|lco] [--seed N]
//                   [--start ISO] [--amqp URL [--timeout S]]
//
// In-process (the default): the simulated observatory on a virtual clock, one TelescopeUnit for
// T; the run clears the mount's model, adds N solved points to it (the mount fits and applies
// them), then measures the blind pointing on M fresh targets; then an acquisition of another
// field shows what the model leaves to the guider (its corrections). The guider solves with the
// simulated sky as a survey lists it around the run's targets (apps/lvmagp/sky_catalog.hpp).
// With --amqp: `pointing-model` is sent to lvm.<T>.guider on the broker (a running `lvmagp actor
// guider` or `lvmagp run` deployment) and its reply reported the same way.
// Prints a summary, or with --json one object (pointing_run_json's keys plus "world",
// "acquisition" in-process, "wall_seconds"); --out writes the model as YAML (the terms with
// their uncertainties, the points). Exit status: 0 when the model was fitted, 1 when the run
// failed, 2 bad arguments, 4 no broker reachable.
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <ostream>
#include <string>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "actor/json.hpp"
#include "agp/pointing_run.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/solver.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/sky_catalog.hpp"
#include "lvmagp/world_cli.hpp"
#include "sim/observatory.hpp"
#include "sim_devices/sim_drivers.hpp"

namespace lvmagp::app {
namespace {

using actor::Json;

struct PointingCliOptions {
  std::string telescope;
  int stars = 30;
  int validate = 20;
  double exptime_s = 5.0;
  bool json = false;
  std::string out;
  std::string config;
  std::string world;
  std::uint64_t seed = 1;
  std::string start = "2026-12-13T04:00:00Z";
  std::string amqp;
  double timeout_s = 7200.0;
};

// The model as YAML: what an observer keeps of a night's pointing run.
core::Status write_model_yaml(const std::string& path, const Json& m) {
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "telescope" << YAML::Value
    << m.value("telescope", std::string());
  y << YAML::Key << "terms_arcsec" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, v] : m["terms"].items()) {
    y << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "value"
      << YAML::Value << v.get<double>() << YAML::Key << "sigma" << YAML::Value
      << m["sigmas"].value(name, std::nan("")) << YAML::EndMap;
  }
  y << YAML::EndMap << YAML::Key << "dropped" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& d : m["dropped"]) y << d.get<std::string>();
  y << YAML::EndSeq;
  for (const char* k : {"rms_before_arcsec", "rms_after_arcsec", "sigma_arcsec"})
    y << YAML::Key << k << YAML::Value << m.value(k, 0.0);
  const Json& t0 = m["reference_temperature_degc"];
  y << YAML::Key << "reference_temperature_degc" << YAML::Value
    << (t0.is_number() ? t0.get<double>() : std::nan(""));
  y << YAML::Key << "points" << YAML::Value
    << YAML::Comment(
           "time, target ra dec, solved ra dec (deg), "
           "axis0 axis1 (deg), error, residual (arcsec), temperature (deg C)")
    << YAML::BeginSeq;
  for (const auto& p : m["points"]) {
    y << YAML::Flow << YAML::BeginSeq << p[0].get<std::string>();
    for (std::size_t i = 1; i < p.size(); ++i)
      y << (p[i].is_number() ? p[i].get<double>() : std::nan(""));
    y << YAML::EndSeq;
  }
  y << YAML::EndSeq << YAML::EndMap;
  std::ofstream f(path);
  f << y.c_str() << "\n";
  if (!f) return core::fail(core::ErrorCode::kIo, "cannot write " + path);
  return core::ok();
}

std::string number(const Json& v, const char* fmt_spec) {
  return v.is_number() ? fmt::format(fmt::runtime(fmt_spec), v.get<double>()) : "-";
}

void print_summary(std::ostream& out, const Json& m) {
  out << fmt::format("pointing model of {}: {} points ({} unsolved, {} refused)\n",
                     m.value("telescope", std::string()), m.value("stars", 0),
                     m.value("unsolved", 0), m.value("skipped", 0));
  out << fmt::format(
      "  blind rms {}\"  model rms {}\"  validation rms {}\" p95 {}\" ({} targets)\n",
      number(m["rms_before_arcsec"], "{:.1f}"), number(m["rms_after_arcsec"], "{:.2f}"),
      number(m["validation_rms_arcsec"], "{:.2f}"), number(m["validation_p95_arcsec"], "{:.2f}"),
      m.value("validated", 0));
  for (const auto& [name, v] : m["terms"].items())
    out << fmt::format("  {:<18} {:+9.2f}\" +- {:.2f}\"\n", name, v.get<double>(),
                       m["sigmas"].value(name, std::nan("")));
  if (!m["dropped"].empty()) out << "  dropped: " << actor::dump_json(m["dropped"]) << "\n";
  if (m.contains("acquisition"))
    out << "  then an acquisition: " << actor::dump_json(m["acquisition"]) << "\n";
}

int report(const PointingCliOptions& o, Context& ctx, Json m,
           std::chrono::steady_clock::time_point wall0) {
  m["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (!o.out.empty()) {
    if (auto w = write_model_yaml(o.out, m); !w) {
      ctx.err << "lvmagp pointing: " << w.error().message << "\n";
      return 1;
    }
  }
  if (o.json)
    ctx.out << m.dump() << "\n";
  else
    print_summary(ctx.out, m);
  return 0;
}

// The simulated observatory and T's unit, on `clock`; the guider's catalog exported around the
// run's targets and `field`.
struct Embedded {
  explicit Embedded(core::TimePoint t0) : clock(t0), ex(clock) {}
  core::VirtualClock clock;
  actor::Executor ex;
  std::shared_ptr<const astrometry::Catalog> sky;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::shared_ptr<const astrometry::Solver> solver;
  std::unique_ptr<agp::TelescopeUnit> unit;
};

core::Status build(Embedded& e, const PointingCliOptions& o, const core::ObservatoryConfig& config,
                   const sim::SimulatedObservatoryOptions& so,
                   const std::vector<astrometry::ConeQuery>& cones) {
  auto cat = astrometry::SyntheticCatalog::create({});
  if (!cat) return tl::unexpected(cat.error());
  e.sky = *cat;
  auto obs = sim::SimulatedObservatory::create(config, so, e.clock, e.sky);
  if (!obs) return tl::unexpected(obs.error());
  e.obs = std::move(*obs);
  auto catalogs = guider_catalogs(*e.sky, cones, o.seed, "", e.obs->config());
  if (!catalogs) return tl::unexpected(catalogs.error());
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, *catalogs);
  if (!solver) return tl::unexpected(solver.error());
  e.solver = *solver;
  auto devs = sim_devices::make_sim_devices(*e.obs, e.ex, o.telescope);
  if (!devs) return tl::unexpected(devs.error());
  auto unit = agp::TelescopeUnit::create(std::move(*devs), e.obs->config(), e.ex, e.solver,
                                         catalogs->front());
  if (!unit) return tl::unexpected(unit.error());
  e.unit = std::move(*unit);
  return core::ok();
}

// The run, then an acquisition of `field` with the model in use.
asio::awaitable<void> run_embedded(Embedded& e, agp::PointingRunRequest req,
                                   core::SkyPosition field, core::Result<Json>& out) {
  auto op = agp::pointing_run(*e.unit, req);
  auto r = co_await std::move(op);
  if (!r) {
    out = tl::unexpected(r.error());
    co_return;
  }
  Json m = agp::pointing_run_json(e.unit->name(), *r);
  agp::AcquireRequest a;
  a.target = field;
  a.exptime_s = req.exptime_s;
  auto acq_op = e.unit->acquire(a);
  auto acq = co_await std::move(acq_op);
  m["acquisition"] =
      acq ? Json{{"converged", acq->converged},
                 {"corrections", acq->corrections},
                 {"first_error_arcsec",
                  acq->steps.empty() ? Json() : Json(acq->steps.front().error_arcsec)},
                 {"final_error_arcsec", acq->final_error_arcsec}}
          : Json{{"error", acq.error().message}};
  out = std::move(m);
}

int run_in_process(const PointingCliOptions& o, agp::PointingRunRequest req, Context& ctx,
                   core::TimePoint t0, std::chrono::steady_clock::time_point wall0) {
  auto loaded = core::load_observatory_config_or_default(o.config);
  if (!loaded) {
    ctx.err << "lvmagp pointing: --config: " << loaded.error().message << "\n";
    return 2;
  }
  const core::ObservatoryConfig& config = *loaded;
  if (config.telescopes.find(o.telescope) == config.telescopes.end()) {
    ctx.err << "lvmagp pointing: --telescope " << o.telescope << " is not in the configuration\n";
    return 2;
  }
  auto so = world_options(o.config, o.world);
  if (!so) {
    ctx.err << "lvmagp pointing: " << so.error().message << "\n";
    return 2;
  }
  so->seed = o.seed;
  auto targets = agp::pointing_targets(req, config.site, t0);
  if (!targets) {
    ctx.err << "lvmagp pointing: " << targets.error().message << "\n";
    return 2;
  }
  req.model_targets = targets->model;
  req.validation_targets = targets->validation;
  // The field acquired afterwards: high in the south-east once the run has ended.
  const core::TimePoint after =
      t0 + actor::seconds((o.stars + o.validate + 5) * req.seconds_per_target);
  auto at = core::Time::from_time_point(after);
  auto field = at ? core::observed_to_icrs(
                        core::AzAlt{core::Angle::from_deg(130.0), core::Angle::from_deg(62.0)}, *at,
                        config.site, core::ObservingConditions::for_site(config.site))
                  : core::Result<core::SkyPosition>(tl::unexpected(at.error()));
  if (!field) {
    ctx.err << "lvmagp pointing: " << field.error().message << "\n";
    return 1;
  }
  std::vector<astrometry::ConeQuery> cones;
  for (const auto* list : {&targets->model, &targets->validation})
    for (const core::SkyPosition& t : *list)
      cones.push_back({t.ra.deg(), t.dec.deg(), kSkyExportRadiusDeg, 17.0});
  cones.push_back({field->ra.deg(), field->dec.deg(), kSkyExportRadiusDeg, 17.0});
  Embedded e(t0);
  if (auto b = build(e, o, config, *so, cones); !b) {
    ctx.err << "lvmagp pointing: " << b.error().message << "\n";
    return 1;
  }
  core::Result<Json> out = core::fail(core::ErrorCode::kTimeout, "the run did not end");
  bool done = false;
  asio::co_spawn(
      e.ex.io(),
      [&]() -> asio::awaitable<void> {
        auto op = run_embedded(e, req, *field, out);
        co_await std::move(op);
        done = true;
      },
      [](std::exception_ptr) {});
  const core::TimePoint limit = t0 + actor::seconds((o.stars + o.validate) * 600.0 + 3600.0);
  while (!done && e.clock.now() < limit)
    e.ex.run_virtual(e.clock, e.clock.now() + actor::seconds(1.0));
  if (!out) {
    ctx.err << "lvmagp pointing: " << out.error().message << "\n";
    return 1;
  }
  (*out)["world"] = e.obs->options().world;
  return report(o, ctx, std::move(*out), wall0);
}

int run_over_broker(const PointingCliOptions& o, Context& ctx,
                    std::chrono::steady_clock::time_point wall0) {
  core::RealClock clock;
  const std::string name = "lvmagp.pointing";
  auto transport = actor_cli::open_transport(clock, o.amqp, "pointing", name, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  auto client = actor_cli::make_client(*transport, ex, name, "pointing", ctx.err);
  if (!client) return actor_cli::kExitCannotConnect;
  int code = 1;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        auto start = client->start(10.0);
        if (core::Status s = co_await std::move(start); !s) {
          ctx.err << "lvmagp pointing: " << s.error().message << "\n";
          code = actor_cli::kExitCannotConnect;
          ex.stop();
          co_return;
        }
        actor::SendOptions so;
        so.time_limit_s = o.timeout_s;
        auto op = client->send_command("lvm." + o.telescope + ".guider",
                                       fmt::format("pointing-model --stars {} --validate {} -t {}",
                                                   o.stars, o.validate, o.exptime_s),
                                       so);
        actor::CommandResult r = co_await std::move(op);
        if (!r.ok() || r.keyword("pointing_model") == nullptr)
          ctx.err << "lvmagp pointing: "
                  << (r.timed_out ? "no final reply in time" : r.error_text()) << "\n";
        else
          code = report(o, ctx, *r.keyword("pointing_model"), wall0);
        ex.stop();
      },
      [](std::exception_ptr) {});
  ex.run();
  client.reset();
  transport->close();
  return code;
}

int run_pointing(const PointingCliOptions& o, Context& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();  // the report's wall time (app layer)
  agp::PointingRunRequest req;
  req.stars = o.stars;
  req.validation = o.validate;
  req.exptime_s = o.exptime_s;
  if (auto v = req.validate(); !v) {
    ctx.err << "lvmagp pointing: " << v.error().message << "\n";
    return 2;
  }
  if (!o.amqp.empty()) return run_over_broker(o, ctx, wall0);
  auto start = core::Time::from_iso(o.start);
  auto t0 =
      start ? start->to_time_point() : core::Result<core::TimePoint>(tl::unexpected(start.error()));
  if (!t0) {
    ctx.err << "lvmagp pointing: --start: " << t0.error().message << "\n";
    return 2;
  }
  return run_in_process(o, std::move(req), ctx, *t0, wall0);
}

}  // namespace

void add_pointing_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<PointingCliOptions>();
  CLI::App* c = app.add_subcommand(
      "pointing",
      "Pointing run: fit the mount's pointing model from solved fields, then measure it");
  c->add_option("--telescope", o->telescope, "sci, skye, skyw or spec")->required();
  c->add_option("--stars", o->stars, "model points (solved fields)")->capture_default_str();
  c->add_option("--validate", o->validate, "fresh targets measured with the model")
      ->capture_default_str();
  c->add_option("--exposure-time", o->exptime_s, "seconds per exposure")->capture_default_str();
  c->add_flag("--json", o->json, "print the result as one JSON object");
  c->add_option("--out", o->out,
                "write the model (terms, uncertainties, points) to this YAML file");
  c->add_option("--config", o->config, "observatory YAML (default: LVM at LCO)");
  c->add_option("--world", o->world, world_option_help());
  c->add_option("--seed", o->seed, "simulator seed")->capture_default_str();
  c->add_option("--start", o->start, "simulated start time, ISO UTC")->capture_default_str();
  c->add_option("--amqp", o->amqp,
                "run on lvm.<telescope>.guider over this broker instead of in-process");
  c->add_option("--timeout", o->timeout_s, "with --amqp: seconds to wait for the run")
      ->capture_default_str();
  c->callback([o, &ctx] { ctx.exit_code = run_pointing(*o, ctx); });
}

}  // namespace lvmagp::app
