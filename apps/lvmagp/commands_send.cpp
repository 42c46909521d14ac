// lvmagp send: one command to one actor over RabbitMQ, CLU style.
//
//   lvmagp send ACTOR "COMMAND STRING" [--amqp URL] [--timeout S] [--json]
//
// Prints every reply as it arrives (sender, code, keywords; coloured on a terminal; one JSON
// object per line with --json). Exit status: 0 on `:`, 1 on `f`, 2 on `!`, 3 when --timeout
// (default 30 s) passes first, 4 when there is no broker URL (--amqp or LVMAGP_AMQP_URL) or the
// broker cannot be reached.
#include <memory>
#include <ostream>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct SendCliOptions {
  std::string actor;
  std::string command;
  std::string amqp;
  double timeout_s = 30.0;
  bool json = false;
};

int run_send(const SendCliOptions& o, Context& ctx) {
  if (!(o.timeout_s > 0)) {
    ctx.err << "lvmagp send: --timeout " << o.timeout_s << " must be > 0\n";
    return 3;
  }
  core::RealClock clock;
  // One name per process: a second `send` running at once (another shell, a script's poll) must
  // not collide with this one's replies queue.
  const std::string name = "lvmagp.send." + std::to_string(::getpid());
  auto transport =
      actor_cli::open_transport(clock, o.amqp, "send", name, std::min(o.timeout_s, 10.0), ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  auto client = actor_cli::make_client(*transport, ex, name, "send", ctx.err);
  if (!client) return actor_cli::kExitCannotConnect;
  const bool colour = !o.json && actor_cli::is_terminal_stream(ctx.out);
  int exit_code = 3;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        auto start = client->start(o.timeout_s);
        core::Status started = co_await std::move(start);
        if (!started) {
          ctx.err << "lvmagp send: " << started.error().message << "\n";
          exit_code = actor_cli::kExitCannotConnect;
          ex.stop();
          co_return;
        }
        auto op = client->send_command(
            o.actor, o.command,
            actor_cli::printing_send_options(o.timeout_s, ctx.out, o.json, colour));
        actor::CommandResult r = co_await std::move(op);
        if (r.timed_out) {
          ctx.err << "lvmagp send: no final reply from " << o.actor << " within " << o.timeout_s
                  << " s\n";
          exit_code = 3;
        } else if (r.last_code() == actor::MessageCode::kDone) {
          exit_code = 0;
        } else if (r.last_code() == actor::MessageCode::kCritical) {
          exit_code = 2;
        } else {
          exit_code = 1;
        }
        ex.stop();
      },
      [](std::exception_ptr) {});
  ex.run();
  client.reset();
  transport->close();
  return exit_code;
}

}  // namespace

void add_send_command(CLI::App& app, Context& ctx) {
  auto options = std::make_shared<SendCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "send", "Send one command to an actor over RabbitMQ and print its replies (CLU protocol)");
  cmd->add_option("actor", options->actor, "actor name, e.g. lvm.sci.pwi")->required();
  cmd->add_option("command", options->command, "command string, e.g. \"status\"")->required();
  cmd->add_option("--amqp", options->amqp,
                  "broker URL amqp://user:password@host:port/vhost; default: LVMAGP_AMQP_URL");
  cmd->add_option("--timeout", options->timeout_s, "seconds to wait for the final reply")
      ->capture_default_str();
  cmd->add_flag("--json", options->json, "print each reply as one JSON object per line");
  cmd->callback([options, &ctx] { ctx.exit_code = run_send(*options, ctx); });
}

}  // namespace lvmagp::app
