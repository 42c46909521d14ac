// lvmagp shell: an interactive prompt like CLU's `clu` shell.
//
//   lvmagp shell [--amqp URL] [--timeout S] [--json]
//
// Each line is "ACTOR COMMAND..." ("lvm.sci.pwi status"); the replies are printed as they arrive
// and the next line is read when the command ends (or after --timeout, default 60 s). "history"
// lists the lines entered, "quit", "exit" or end of input leave. On a terminal a prompt is shown
// and lines are appended to ~/.lvmagp_history; with stdin not a terminal (a pipe, a file) lines
// are simply read and run in order. Exit status: 0, or 4 when there is no broker or it cannot be
// reached.
#include <unistd.h>

#include <fstream>
#include <future>
#include <iostream>
#include <memory>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct ShellOptions {
  std::string amqp;
  double timeout_s = 60.0;
  bool json = false;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

int run_shell(const ShellOptions& o, Context& ctx) {
  core::RealClock clock;
  const std::string name = "lvmagp.shell." + std::to_string(getpid());
  auto transport = actor_cli::open_transport(clock, o.amqp, "shell", name, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  auto client = actor_cli::make_client(*transport, ex, name, "shell", ctx.err);
  if (!client) return actor_cli::kExitCannotConnect;
  std::thread io([&ex] { ex.run(); });
  auto on_io = [&](auto make) {
    using R = decltype(make());
    std::promise<typename R::value_type> p;
    auto f = p.get_future();
    asio::co_spawn(ex.io(), make(),
                   [&p](std::exception_ptr, auto v) { p.set_value(std::move(v)); });
    return f.get();
  };
  core::Status started = on_io([&] { return client->start(10.0); });
  if (!started) {
    ctx.err << "lvmagp shell: " << started.error().message << "\n";
    ex.stop();
    io.join();
    return actor_cli::kExitCannotConnect;
  }
  const bool interactive = isatty(STDIN_FILENO) == 1;
  const bool colour = !o.json && actor_cli::is_terminal_stream(ctx.out);
  std::vector<std::string> history;
  std::ofstream history_file;
  if (interactive && std::getenv("HOME") != nullptr) {
    history_file.open(std::string(std::getenv("HOME")) + "/.lvmagp_history", std::ios::app);
  }
  std::string line;
  for (;;) {
    if (interactive) ctx.out << "lvmagp> " << std::flush;
    if (!std::getline(std::cin, line)) break;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    if (line == "quit" || line == "exit") break;
    if (line == "history") {
      for (std::size_t i = 0; i < history.size(); ++i)
        ctx.out << i + 1 << "  " << history[i] << "\n";
      continue;
    }
    history.push_back(line);
    if (history_file) history_file << line << "\n" << std::flush;
    const auto space = line.find_first_of(" \t");
    const std::string target = line.substr(0, space);
    const std::string command = space == std::string::npos ? "" : trim(line.substr(space));
    const actor::SendOptions so =
        actor_cli::printing_send_options(o.timeout_s, ctx.out, o.json, colour);
    actor::CommandResult r = on_io([&] { return client->send_command(target, command, so); });
    if (r.timed_out) ctx.err << "lvmagp shell: no final reply within " << o.timeout_s << " s\n";
  }
  ex.stop();
  io.join();
  client.reset();  // the executor no longer runs: safe on this thread
  transport->close();
  return 0;
}

}  // namespace

void add_shell_command(CLI::App& app, Context& ctx) {
  auto options = std::make_shared<ShellOptions>();
  CLI::App* cmd =
      app.add_subcommand("shell", "Interactive CLU prompt: type \"ACTOR COMMAND\" lines");
  cmd->add_option("--amqp", options->amqp,
                  "broker URL amqp://user:password@host:port/vhost; default: LVMAGP_AMQP_URL");
  cmd->add_option("--timeout", options->timeout_s, "seconds to wait for each command's end")
      ->capture_default_str();
  cmd->add_flag("--json", options->json, "print each reply as one JSON object per line");
  cmd->callback([options, &ctx] { ctx.exit_code = run_shell(*options, ctx); });
}

}  // namespace lvmagp::app
