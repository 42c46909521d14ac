// lvmagp actor guider: one telescope's guider, lvm.<tel>.guider, as its own process on RabbitMQ.
//
//   lvmagp actor guider --telescope T [--amqp URL] [--config FILE] [--catalog SPEC ...]
//                       [--name NAME] [--products-dir DIR]
//
// The guider commands the telescope's instrument actors (lvm.<tel>.pwi, .foc, .km, .agcam and
// lvm.spec.fibsel) through the device proxies (devices/proxy_devices.hpp), whoever serves them:
// `lvmagp sim --amqp URL`, `lvmagp actor KIND`, or LVM's own lvmpwi, lvmtan and lvmcam. It
// reads the agcam frames from the files the agcam actor names, so both must see one file system.
// Time is the real clock: a simulator it guides must run in real time (`lvmagp sim` without
// --speed or --start). Its catalogs are --catalog (repeatable, tried in order; the grammar of
// docs/catalogs.md), else the config's `catalogs:`. Runs until SIGINT or SIGTERM.
// Exit status: 0 after a signal; 1 another lvm.<tel>.guider runs on the broker; 2 bad arguments,
// configuration or catalog; 4 no broker URL (--amqp or LVMAGP_AMQP_URL) or no broker.
#include <csignal>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>
#include <asio/signal_set.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "agp/guider_actor.hpp"
#include "agp/telescope_unit.hpp"
#include "astrometry/catalog_spec.hpp"
#include "astrometry/solver.hpp"
#include "core/config.hpp"
#include "devices/proxy_devices.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

// GCC 12 at -O2 inlines asio's awaitable frame deallocation into callers and then warns that the
// class-specific operator delete does not match the global new (a false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace lvmagp::app {
namespace {

struct GuiderProcessOptions {
  std::string telescope;
  std::string amqp;
  std::string config;
  std::vector<std::string> catalogs;
  std::string name;
  std::string products_dir;
};

// Everything one guider process holds, in construction order (destroyed in reverse).
struct GuiderProcess {
  core::RealClock clock;
  actor::Executor ex{clock};
  std::unique_ptr<actor::AmqpTransport> client_transport;
  std::unique_ptr<actor::Client> client;
  std::vector<std::shared_ptr<const astrometry::Catalog>> catalogs;
  std::shared_ptr<const astrometry::Solver> solver;
  std::unique_ptr<agp::TelescopeUnit> unit;
  std::unique_ptr<actor::AmqpTransport> guider_transport;
  std::unique_ptr<agp::GuiderActor> guider;
};

constexpr const char* kCommand = "actor guider";

int fail(Context& ctx, const std::string& what, int code) {
  ctx.err << "lvmagp " << kCommand << ": " << what << "\n";
  return code;
}

// The process up to a started executor: config, catalogs, connections, unit, actor. 0 or the
// exit status.
int build(const GuiderProcessOptions& o, const std::string& url, GuiderProcess& p, Context& ctx) {
  auto loaded = core::load_observatory_config_or_default(o.config);
  if (!loaded) return fail(ctx, loaded.error().message, 2);
  const core::ObservatoryConfig& config = *loaded;
  if (config.telescopes.find(o.telescope) == config.telescopes.end()) {
    std::string known;
    for (const auto& [name, tc] : config.telescopes) known += " " + name;
    return fail(ctx, "unknown telescope '" + o.telescope + "' (known:" + known + ")", 2);
  }
  const std::vector<std::string>& specs = o.catalogs.empty() ? config.catalogs : o.catalogs;
  auto cats = astrometry::open_catalogs(specs);
  if (!cats) return fail(ctx, "catalog: " + cats.error().message, 2);
  if (cats->empty()) return fail(ctx, "no catalog: give --catalog or the config's catalogs:", 2);
  p.catalogs = std::move(*cats);
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, p.catalogs);
  if (!solver) return fail(ctx, "solver: " + solver.error().message, 2);
  p.solver = std::move(*solver);
  const std::string name = o.name.empty() ? "lvm." + o.telescope + ".guider" : o.name;
  std::string why;
  p.client_transport = actor_cli::connect(p.clock, url, name + ".client", 10.0, &why);
  if (!p.client_transport) return fail(ctx, why, actor_cli::kExitCannotConnect);
  actor::ClientOptions co;
  co.name = name + ".client";
  co.track_models = false;
  co.own_replies_only = true;  // the proxies read their own commands' replies only
  auto client = actor::Client::create(co, *p.client_transport, p.ex);
  if (!client) return fail(ctx, client.error().message, 2);
  p.client = std::move(*client);
  auto devs = devices::make_proxy_devices(*p.client, p.ex, config, o.telescope);
  if (!devs) return fail(ctx, devs.error().message, 2);
  auto unit =
      agp::TelescopeUnit::create(std::move(*devs), config, p.ex, p.solver, p.catalogs.front());
  if (!unit) return fail(ctx, unit.error().message, 2);
  p.unit = std::move(*unit);
  p.guider_transport = actor_cli::connect(p.clock, url, name, 10.0, &why);
  if (!p.guider_transport) return fail(ctx, why, actor_cli::kExitCannotConnect);
  agp::GuiderActorOptions go;
  go.name = name;
  go.products_dir = o.products_dir;
  auto g = agp::GuiderActor::create(*p.unit, *p.guider_transport, go);
  if (!g) return fail(ctx, g.error().message, 2);
  p.guider = std::move(*g);
  return 0;
}

int run_guider(const GuiderProcessOptions& o, Context& ctx) {
  const std::string url = actor_cli::broker_url(o.amqp);
  if (url.empty()) return fail(ctx, actor_cli::no_broker_message(kCommand), 4);
  GuiderProcess p;
  if (int code = build(o, url, p, ctx); code != 0) return code;
  int exit_code = 0;
  asio::signal_set signals(p.ex.io(), SIGINT, SIGTERM);
  signals.async_wait([&](const std::error_code& e, int) {
    if (!e) p.ex.stop();
  });
  asio::co_spawn(
      p.ex.io(),
      [&]() -> asio::awaitable<void> {
        auto cop = p.client->start(10.0);
        core::Status st = co_await std::move(cop);
        if (st) {
          auto gop = p.guider->start(10.0);
          st = co_await std::move(gop);
        }
        if (!st) {
          ctx.err << "lvmagp " << kCommand << ": " << st.error().message << "\n";
          exit_code = st.error().code == core::ErrorCode::kBusy ? 1 : actor_cli::kExitCannotConnect;
          p.ex.stop();
          co_return;
        }
        ctx.out << "actor " << p.guider->actor().name() << " is running on "
                << p.guider_transport->url().redacted() << " (catalog "
                << p.catalogs.front()->name() << ")\n"
                << std::flush;
      },
      [](std::exception_ptr) {});
  p.ex.run();
  signals.cancel();
  return exit_code;
}

}  // namespace

void add_guider_actor_command(CLI::App& actor_group, Context& ctx) {
  auto o = std::make_shared<GuiderProcessOptions>();
  CLI::App* c = actor_group.add_subcommand(
      "guider", "Run lvm.<telescope>.guider, commanding that telescope's instrument actors");
  c->add_option("--telescope", o->telescope, "sci, skye, skyw or spec")->required();
  c->add_option("--amqp", o->amqp,
                "broker URL amqp://user:password@host:port/vhost; default: LVMAGP_AMQP_URL");
  c->add_option("--config", o->config, "observatory YAML (default: LVM at LCO)");
  c->add_option("--catalog", o->catalogs,
                "plate-solving catalog spec, repeatable, tried in order (default: the config's "
                "catalogs:, docs/catalogs.md)");
  c->add_option("--name", o->name, "actor name (default: lvm.<telescope>.guider)");
  c->add_option("--products-dir", o->products_dir,
                "where the guide log and the lvm.<tel>.guider_<seqno>.fits frames go; the agcam "
                "frames' PROC HDUs are updated only when it is set (default: none)");
  c->callback([o, &ctx] { ctx.exit_code = run_guider(*o, ctx); });
}

}  // namespace lvmagp::app
