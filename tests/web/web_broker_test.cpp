// `lvmagp web` over a private RabbitMQ node, observing the simulator's lvm.sci.foc (`lvmagp actor
// foc`) that `lvmagp send` moves: the page's /api/state holds the focuser's position from the
// actor's replies to a client that is not the page; SIGTERM ends it with exit 0 and the plots of
// what it saw under --out. Skipped without rabbitmq-server.
#include <httplib.h>
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include "../support/broker_suite.hpp"
#include "../support/child_helpers.hpp"
#include "actor/json.hpp"

namespace lvmagp::web::testing {
namespace {

using SteadyClock = std::chrono::steady_clock;
using lvmagp::testing::slurp;

// Runs the lvmagp CLI to its end (at most 60 s); its exit status, -1 on a time-out.
int run_cli(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> argv = {LVMAGP_CLI};
  argv.insert(argv.end(), args.begin(), args.end());
  auto p = app::ChildProcess::spawn(argv, log);
  if (!p) return -1;
  const auto end = SteadyClock::now() + std::chrono::seconds(60);
  while (!(*p)->exit_status() && SteadyClock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return (*p)->exit_status().value_or(-1);
}

class WebBrokerTest : public lvmagp::testing::BrokerSuite {};

TEST_F(WebBrokerTest, ThePageShowsWhatTheFocuserActorToldAnotherClient) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("lvmagp-web-broker-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string url = broker_->url();
  std::unique_ptr<app::ChildProcess> web, foc;
  std::string page;
  const std::string web_log = (dir / "web.log").string();
  ASSERT_TRUE(lvmagp::testing::spawn_until_ready(
      web,
      {LVMAGP_CLI, "web", "--listen", "127.0.0.1:0", "--amqp", url, "--out",
       (dir / "out").string()},
      web_log,
      [&] {
        std::smatch m;
        const std::string text = slurp(web_log);
        if (!std::regex_search(text, m, std::regex(R"(http://127\.0\.0\.1:([0-9]+)/)")))
          return false;
        page = m[1];
        return true;
      },
      std::chrono::milliseconds(100)));
  const std::string foc_log = (dir / "foc.log").string();
  ASSERT_TRUE(lvmagp::testing::spawn_until_ready(
      foc, {LVMAGP_CLI, "actor", "foc", "--telescope", "sci", "--amqp", url}, foc_log,
      [&] { return slurp(foc_log).find("actors running") != std::string::npos; },
      std::chrono::milliseconds(100)));
  ASSERT_EQ(run_cli({"send", "lvm.sci.foc", "moveAbsolute 37.25 DT", "--amqp", url},
                    (dir / "send.log").string()),
            0)
      << slurp(dir / "send.log");
  httplib::Client http("127.0.0.1", std::stoi(page));
  double position = 0.0;
  const auto end = SteadyClock::now() + std::chrono::seconds(20);
  while (SteadyClock::now() < end) {
    auto res = http.Get("/api/state");
    ASSERT_TRUE(res);
    const auto j = actor::Json::parse(res->body);
    const auto p = actor::Json::json_pointer("/telescopes/sci/devices/focuser/values/position_dt");
    if (j.contains(p) && j.at(p).is_number()) position = j.at(p).get<double>();
    if (std::abs(position - 37.25) < 1e-6) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_NEAR(position, 37.25, 1e-6) << slurp(web_log);
  ::kill(web->pid(), SIGTERM);
  const auto stop_end = SteadyClock::now() + std::chrono::seconds(20);
  while (!web->exit_status() && SteadyClock::now() < stop_end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(web->exit_status());
  EXPECT_EQ(*web->exit_status(), 0) << slurp(web_log);
  // The plots of what it saw: a focuser that moved, no focus sweep, no guiding.
  EXPECT_NE(slurp(dir / "out" / "sci" / "focus_curve.svg").find("no data"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "sci" / "PHD2_GuideLog.txt"));  // no guiding
  foc.reset();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::web::testing
