// lvmagp actor: run an actor on RabbitMQ.
//
//   lvmagp actor echo --name NAME [--amqp URL] [--version V]
//
// A minimal CLU actor with every built-in (ping, version, help, get_schema, get-command-model,
// keyword, __commands) plus `echo WORDS...`, which finishes with {"text": "WORDS..."}: a broker
// and deployment health check. Runs until SIGINT or SIGTERM. Exit status: 0 after a signal,
// 1 when another instance of NAME runs, 4 when there is no broker URL (--amqp or
// LVMAGP_AMQP_URL) or the broker cannot be reached.
#include <memory>
#include <ostream>
#include <string>

#include <CLI/CLI.hpp>

#include "actor/actor.hpp"
#include "actor/executor.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct EchoOptions {
  std::string name;
  std::string amqp;
  std::string version = "?";
};

actor::CommandDef echo_command() {
  return actor::make_sync_command("echo", "Replies with the words it was given.",
                                  {actor::argument("WORDS", {.nargs = -1})},
                                  [](actor::CommandContext& c) {
                                    std::string text;
                                    for (const auto& w : c.param("words", actor::Json::array())) {
                                      if (!text.empty()) text += ' ';
                                      text += w.get<std::string>();
                                    }
                                    c.finish(actor::Json{{"text", text}});
                                  });
}

int run_echo(const EchoOptions& o, Context& ctx) {
  core::RealClock clock;
  auto transport = actor_cli::open_transport(clock, o.amqp, "actor echo", o.name, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  actor::ActorOptions ao;
  ao.name = o.name;
  ao.version = o.version;
  ao.schema = actor::Json::parse(R"({"type": "object", "properties": {}})");
  auto a = actor::Actor::create(ao, *transport, ex);
  if (!a) {
    ctx.err << "lvmagp actor echo: " << a.error().message << "\n";
    return 2;
  }
  if (auto st = (*a)->add_command(echo_command()); !st) {
    ctx.err << "lvmagp actor echo: " << st.error().message << "\n";
    return 2;
  }
  const int exit_code = actor_cli::serve_until_signal(
      ex, "actor echo", [&] { return (*a)->start(10.0); },
      [&] {
        ctx.out << "actor " << o.name << " is running on " << transport->url().redacted() << "\n"
                << std::flush;
      },
      ctx.err);
  a->reset();
  transport->close();
  return exit_code;
}

}  // namespace

void add_actor_command(CLI::App& app, Context& ctx) {
  CLI::App* group = app.add_subcommand("actor", "Run an actor on RabbitMQ");
  group->require_subcommand(1);
  auto options = std::make_shared<EchoOptions>();
  CLI::App* echo = group->add_subcommand(
      "echo", "A minimal actor with the CLU built-ins and `echo WORDS...` (health check)");
  echo->add_option("--name", options->name, "actor name, e.g. lvm.test.echo")->required();
  echo->add_option("--amqp", options->amqp,
                   "broker URL amqp://user:password@host:port/vhost; default: LVMAGP_AMQP_URL");
  echo->add_option("--version", options->version, "version the actor reports")
      ->capture_default_str();
  echo->callback([options, &ctx] { ctx.exit_code = run_echo(*options, ctx); });
  add_instrument_actor_commands(*group, ctx);
  add_guider_actor_command(*group, ctx);
}

}  // namespace lvmagp::app
