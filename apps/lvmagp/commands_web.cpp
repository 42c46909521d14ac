// lvmagp web [--listen HOST:PORT] [--amqp URL] [--out DIR]: the operator's page for actors on
// RabbitMQ (a distributed observatory, `lvmagp run`, or the real LVM actors): it binds a replies
// queue of its own (lvmagp.web.<pid>, on reply.# as every CLU client's) and never commands
// anything. Until SIGINT/SIGTERM; then, with --out, the PHD2 guide logs and the SVG plots of what
// it saw. Exit 2 for bad options or an address it cannot listen on, 4 when the broker is out of
// reach.
#include <signal.h>
#include <unistd.h>

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "core/clock.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/blocked_signals.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/web_host.hpp"

namespace lvmagp::app {
namespace {

struct WebCliOptions {
  std::string listen = "127.0.0.1:8080";
  std::string amqp;
  std::string out;
};

int run_web(const WebCliOptions& o, Context& ctx) {
  // SIGINT/SIGTERM are waited for below: blocked before any thread starts.
  const BlockedSignals signals({SIGINT, SIGTERM});
  web::WebOptions wo;
  wo.listen = o.listen;
  if (auto st = wo.validate(); !st) {
    ctx.err << "lvmagp web: --listen: " << st.error().message << "\n";
    return 2;
  }
  core::RealClock clock;
  const std::string queue = "lvmagp.web." + std::to_string(::getpid());
  auto transport = actor_cli::open_transport(clock, o.amqp, "web", queue, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  auto host = start_web_host(o.listen, std::move(transport), queue);
  if (!host) {
    ctx.err << "lvmagp web: " << host.error().message << "\n";
    return 2;
  }
  ctx.out << "lvmagp web: the page is http://" << host->server->address()
          << "/ (observing every reply; Ctrl-C ends)" << std::endl;
  while (signals.wait() == 0) {
  }
  host->server->stop();
  if (!o.out.empty()) write_view_products(host->server->snapshot(), o.out, {}, ctx.err);
  return 0;
}

}  // namespace

void add_web_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<WebCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "web", "The operator's live page of the actors on RabbitMQ (read-only; docs/web.md)");
  cmd->add_option("--listen", o->listen, "HOST:PORT to serve on (port 0: any free one)")
      ->capture_default_str();
  cmd->add_option("--amqp", o->amqp,
                  "broker URL amqp://user:password@host:port/vhost (default: LVMAGP_AMQP_URL)");
  cmd->add_option(
      "--out", o->out,
      "on exit, write PHD2 guide logs and SVG plots per telescope under this directory");
  cmd->callback([o, &ctx] { ctx.exit_code = run_web(*o, ctx); });
}

}  // namespace lvmagp::app
