// `lvmagp run` end to end over a private RabbitMQ node: the lvmagp binary supervises two `echo`
// actors from a deployment file; both answer `ping` and `echo` through the broker; one killed
// with SIGKILL is started again and answers again; SIGTERM to the supervisor ends every child,
// exits 0 and leaves one log per actor (skipped when rabbitmq-server is not installed). And,
// with no broker, a child that exits with status 2 is given up after three exits in a row. Every
// wait is a generous time limit, never a timed assertion.
#include <signal.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/broker_suite.hpp"
#include "actor/json.hpp"
#include "cli_test_util.hpp"
#include "lvmagp/child_process.hpp"

namespace lvmagp::app {
namespace {

using namespace std::chrono_literals;
using SteadyClock = std::chrono::steady_clock;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Whether `ready` becomes true within `limit`, asked every 100 ms.
bool eventually(const std::function<bool()>& ready, SteadyClock::duration limit) {
  const auto end = SteadyClock::now() + limit;
  while (SteadyClock::now() < end) {
    if (ready()) return true;
    std::this_thread::sleep_for(100ms);  // test-only polling of a child's output
  }
  return ready();
}

// The pids of every "start NAME pid N" line of the supervisor's output, in order.
std::vector<pid_t> started_pids(const std::string& out, const std::string& name) {
  std::vector<pid_t> pids;
  const std::regex line("start " + std::regex_replace(name, std::regex("\\."), "\\.") +
                        " pid ([0-9]+)");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), line); it != std::sregex_iterator();
       ++it)
    pids.push_back(static_cast<pid_t>(std::stoi((*it)[1])));
  return pids;
}

bool process_gone(pid_t pid) {
  return kill(pid, 0) != 0 && errno == ESRCH;
}

class RunBroker : public lvmagp::testing::BrokerSuite {};

TEST_F(RunBroker, SupervisesTwoEchoActorsRestartsAKilledOneAndStopsThemAll) {
  const auto dir = std::filesystem::path(LVMAGP_BINARY_DIR) / "run_broker_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string url = broker_->url();
  const std::string file = (dir / "deploy.yaml").string();
  std::ofstream(file) << "broker: " << url
                      << "\nprocesses:\n"
                         "  - {kind: echo, name: lvm.runtest.a}\n"
                         "  - {kind: echo, name: lvm.runtest.b}\n";
  const auto logs = dir / "logs";
  const auto out_path = dir / "supervisor.out";
  auto supervisor =
      ChildProcess::spawn({LVMAGP_CLI, "run", file, "--log-dir", logs.string()}, out_path.string());
  ASSERT_TRUE(supervisor) << supervisor.error().message;
  // The supervisor's output and every child's log, for a failure's message.
  auto out = [&] {
    std::string all = slurp(out_path);
    for (const char* name : {"lvm.runtest.a", "lvm.runtest.b"})
      all += "\n--- " + std::string(name) + ".log\n" + slurp(logs / (std::string(name) + ".log"));
    return all;
  };
  auto answers = [&](const std::string& actor, const std::string& command) {
    return run_cli({"send", actor, command, "--amqp", url, "--timeout", "5"}).code == 0;
  };

  ASSERT_TRUE(eventually([&] { return answers("lvm.runtest.a", "ping"); }, 60s)) << out();
  ASSERT_TRUE(eventually([&] { return answers("lvm.runtest.b", "ping"); }, 60s)) << out();
  const CliRun echo = run_cli({"send", "lvm.runtest.b", "echo hello there", "--amqp", url});
  EXPECT_EQ(echo.code, 0) << echo.err;
  EXPECT_NE(echo.out.find("hello there"), std::string::npos) << echo.out;

  // A child that lost its first connection has been restarted already; count from here.
  const std::vector<pid_t> first = started_pids(out(), "lvm.runtest.a");
  ASSERT_FALSE(first.empty()) << out();
  const std::size_t b_starts = started_pids(out(), "lvm.runtest.b").size();
  ASSERT_EQ(kill(first.back(), SIGKILL), 0);
  const std::string exit_line =
      "exit lvm.runtest.a pid " + std::to_string(first.back()) + " status 137 (signal 9";
  ASSERT_TRUE(eventually([&] { return out().find(exit_line) != std::string::npos; }, 30s)) << out();
  // Backoff: 1 s doubled by each earlier failure in a row (none when the first start held).
  const std::size_t n = first.size();
  EXPECT_NE(out().find(fmt::format("restart lvm.runtest.a in {} s (failure {} in a row)",
                                   1 << (n - 1), n)),
            std::string::npos)
      << out();
  ASSERT_TRUE(eventually(
      [&] { return started_pids(out(), "lvm.runtest.a").size() >= first.size() + 1; }, 60s))
      << out();
  EXPECT_TRUE(eventually([&] { return answers("lvm.runtest.a", "ping"); }, 60s)) << out();
  EXPECT_TRUE(answers("lvm.runtest.b", "ping"));  // the other one was left alone
  EXPECT_EQ(started_pids(out(), "lvm.runtest.b").size(), b_starts) << out();

  ASSERT_EQ(kill((*supervisor)->pid(), SIGTERM), 0);
  ASSERT_TRUE(eventually([&] { return (*supervisor)->exit_status().has_value(); }, 60s)) << out();
  EXPECT_EQ((*supervisor)->exit_status(), 0) << out();
  EXPECT_NE(out().find("SIGTERM: stopping 2 children"), std::string::npos) << out();
  EXPECT_NE(out().find("all children stopped"), std::string::npos) << out();
  for (const char* name : {"lvm.runtest.a", "lvm.runtest.b"}) {
    const std::vector<pid_t> pids = started_pids(out(), name);
    // One SIGTERM each: the actor's own handler ends it (status 0), not the signal.
    EXPECT_NE(out().find("stopped " + std::string(name) + " pid " + std::to_string(pids.back()) +
                         " status 0\n"),
              std::string::npos)
        << out();
    for (pid_t pid : pids) EXPECT_TRUE(process_gone(pid)) << name << " " << pid;
    const std::string log = slurp(logs / (std::string(name) + ".log"));
    EXPECT_NE(log.find("actor " + std::string(name) + " is running on"), std::string::npos) << log;
    EXPECT_NE(log.find("lvmagp run: starting " + std::string(name)), std::string::npos) << log;
  }
  EXPECT_FALSE(answers("lvm.runtest.b", "ping"));
  std::filesystem::remove_all(dir);
}

// `lvmagp run --faults` on the private node: a guider paused by SIGSTOP answers nothing until
// its SIGCONT; a crashed actor is held down for the fault's duration, then restarted, and answers;
// the broker stopped and started by broker_control comes back with every actor answering and
// none of them dead. The report says each, and every actor answers after it.
TEST_F(RunBroker, InjectsAPauseACrashAndABrokerRestartAndReportsTheRecovery) {
  const auto dir = std::filesystem::path(LVMAGP_BINARY_DIR) / "run_faults_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string url = broker_->url();
  const std::string rmq = script();
  const std::string file = (dir / "deploy.yaml").string();
  std::ofstream(file) << "broker: " << url << "\nrestart: {initial_s: 1, max_s: 2}\n"
                      << "broker_control:\n  stop: ['" << rmq << "', stop, '" << broker_->dir()
                      << "']\n  start: ['" << rmq << "', start, '" << broker_->dir() << "', '"
                      << broker_->port() << "', '" << broker_->dist_port() << "', '"
                      << broker_->epmd_port() << "', '" << getpid() << "']\n"
                      << "processes:\n"
                         "  - {kind: echo, name: lvm.faulttest.echo}\n"
                         "  - {kind: guider, telescope: sci}\n";
  const std::string faults = (dir / "faults.yaml").string();
  std::ofstream(faults) << "- {at_s: 8, kind: guider-pause, target: sci, duration_s: 10}\n"
                           "- {at_s: 22, kind: actor-crash, target: lvm.faulttest.echo, "
                           "duration_s: 5}\n"
                           "- {at_s: 35, kind: broker-restart, target: broker, duration_s: 3}\n";
  const auto logs = dir / "logs";
  const auto out_path = dir / "supervisor.out";
  const auto report_path = dir / "report.json";
  auto supervisor = ChildProcess::spawn({LVMAGP_CLI, "run", file, "--log-dir", logs.string(),
                                         "--faults", faults, "--report", report_path.string()},
                                        out_path.string());
  ASSERT_TRUE(supervisor) << supervisor.error().message;
  auto out = [&] { return slurp(out_path) + "\n--- report\n" + slurp(report_path); };
  auto answers = [&](const std::string& actor, const char* timeout = "5") {
    return run_cli({"send", actor, "ping", "--amqp", url, "--timeout", timeout}).code == 0;
  };
  ASSERT_TRUE(eventually([&] { return answers("lvm.sci.guider"); }, 60s)) << out();

  // The pause: a ping sent while the guider is stopped is not answered.
  ASSERT_TRUE(
      eventually([&] { return out().find("SIGSTOP to lvm.sci.guider") != std::string::npos; }, 60s))
      << out();
  EXPECT_FALSE(answers("lvm.sci.guider", "3")) << out();
  EXPECT_TRUE(answers("lvm.faulttest.echo"));  // the others go on

  auto report = [&] {
    const std::string text = slurp(report_path);
    return text.empty() ? actor::Json() : actor::Json::parse(text, nullptr, false);
  };
  auto all_done = [&] {
    const actor::Json r = report();
    if (!r.is_object() || r["faults"].size() != 3) return false;
    for (const auto& f : r["faults"])
      if (!f["done"].get<bool>()) return false;
    return true;
  };
  ASSERT_TRUE(eventually(all_done, 240s)) << out();
  const actor::Json r = report();
  const auto& pause = r["faults"][0];
  const auto& crash = r["faults"][1];
  const auto& broker = r["faults"][2];
  EXPECT_EQ(pause["kind"], "guider-pause");
  EXPECT_TRUE(pause["answered_after_s"].is_number()) << pause.dump();
  EXPECT_EQ(crash["kind"], "actor-crash");
  EXPECT_TRUE(crash["detected_after_s"].is_number()) << crash.dump();
  // Held down for the fault's 5 s: started again only once it was over.
  ASSERT_TRUE(crash["restarted_after_s"].is_number()) << crash.dump();
  EXPECT_GE(crash["restarted_after_s"].get<double>(), 0.0);
  EXPECT_TRUE(crash["answered_after_s"].is_number()) << crash.dump();
  EXPECT_EQ(crash["children_exited"], 0) << crash.dump();  // its own kill is not counted
  EXPECT_EQ(broker["kind"], "broker-restart");
  EXPECT_TRUE(broker["broker_back_after_s"].is_number()) << broker.dump();
  EXPECT_TRUE(broker["answered_after_s"].is_number()) << broker.dump();
  EXPECT_EQ(broker["children_exited"], 0) << out();  // they reconnected, none died
  EXPECT_TRUE(broker["not_answering"].empty()) << broker.dump();
  const std::vector<pid_t> echo = started_pids(out(), "lvm.faulttest.echo");
  EXPECT_EQ(echo.size(), 2u) << out();  // the first start and the one after the crash
  EXPECT_EQ(started_pids(out(), "lvm.sci.guider").size(), 1u) << out();
  EXPECT_TRUE(answers("lvm.sci.guider")) << out();
  EXPECT_TRUE(answers("lvm.faulttest.echo")) << out();

  ASSERT_EQ(kill((*supervisor)->pid(), SIGTERM), 0);
  ASSERT_TRUE(eventually([&] { return (*supervisor)->exit_status().has_value(); }, 60s)) << out();
  EXPECT_EQ((*supervisor)->exit_status(), 0) << out();
  std::filesystem::remove_all(dir);
}

// No broker needed: the child fails on its arguments before it connects.
TEST(RunSupervisor, GivesUpOnAChildThatExitsWithStatus2ThreeTimesInARow) {
  const auto dir = std::filesystem::path(LVMAGP_BINARY_DIR) / "run_give_up_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "deploy.yaml").string();
  std::ofstream(file) << "broker: amqp://guest:guest@127.0.0.1:1/\n"
                         "restart: {initial_s: 0.1}\n"
                         "processes:\n"
                         "  - {kind: echo, name: lvm.test.bad, args: [--no-such-option]}\n";
  const auto out_path = dir / "supervisor.out";
  auto supervisor = ChildProcess::spawn(
      {LVMAGP_CLI, "run", file, "--log-dir", (dir / "logs").string()}, out_path.string());
  ASSERT_TRUE(supervisor) << supervisor.error().message;
  ASSERT_TRUE(eventually([&] { return (*supervisor)->exit_status().has_value(); }, 60s))
      << slurp(out_path);
  const std::string out = slurp(out_path);
  EXPECT_EQ((*supervisor)->exit_status(), 1) << out;
  std::size_t exits = 0;
  for (auto at = out.find("status 2 (bad arguments"); at != std::string::npos;
       at = out.find("status 2 (bad arguments", at + 1))
    ++exits;
  EXPECT_EQ(exits, 3u) << out;
  EXPECT_NE(out.find("restart lvm.test.bad in 0.1 s (failure 1 in a row)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("restart lvm.test.bad in 0.2 s (failure 2 in a row)"), std::string::npos)
      << out;
  EXPECT_NE(
      out.find("give up lvm.test.bad: 3 exits in a row with status 1 (actor name taken) or 2"),
      std::string::npos)
      << out;
  EXPECT_NE(out.find("every child has been given up"), std::string::npos) << out;
  EXPECT_NE(slurp(dir / "logs" / "lvm.test.bad.log").find("--no-such-option"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::app
