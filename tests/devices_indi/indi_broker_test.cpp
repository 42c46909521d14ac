// `lvmagp actor pwi --driver indi` end to end over a private RabbitMQ node: the lvmagp binary (a
// child process, as a deployment runs it) serves lvm.sci.pwi over INDI's telescope simulator and
// a client here drives it with lvmpwi's commands: a J2000 goto reaches the device as JNow (read
// back with indi_getprop), status reports it, and with the INDI server gone a goto fails naming it
// while the actor keeps running and serves again once the server is back. The observatory config
// puts the site at KHAO so the simulator's start at the pole is in reach. Skipped without
// rabbitmq-server or indi-bin.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "../support/cli_actor_suite.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"
#include "indi_server.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using core::Angle;
using lvmagp::testing::slurp;

class PwiIndiBrokerTest : public lvmagp::testing::CliActorSuite {
 protected:
  void SetUp() override {
    CliActorSuite::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_telescope"}));
    dir = std::filesystem::temp_directory_path() /
          ("lvmagp-pwi-indi-broker-" + std::to_string(server.port()));
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "khao.yaml") << "site: khao\n";
    start_actor({"actor", "pwi", "--driver", "indi", "--telescope", "sci", "--indi",
                 "127.0.0.1:" + std::to_string(server.port()), "--device", "Telescope Simulator",
                 "--config", (dir / "khao.yaml").string()},
                dir / "pwi.log");
  }
  void TearDown() override {
    CliActorSuite::TearDown();
    std::filesystem::remove_all(dir);
  }

  IndiServer server;
  std::filesystem::path dir;
};

TEST_F(PwiIndiBrokerTest, LvmpwiCommandsDriveTheIndiMountOverRabbitMq) {
  // Dec 80 below the pole: 27 deg up at KHAO. The actor's clock is the system's (RealClock).
  auto t = core::Time::from_time_point(
      std::chrono::time_point_cast<core::TimePoint::duration>(std::chrono::system_clock::now()));
  ASSERT_TRUE(t);
  auto lst = core::local_mean_sidereal_time(*t, core::khao());
  const core::SkyPosition target{(*lst + Angle::from_deg(180.0)).wrap_0_360(),
                                 Angle::from_deg(80.0)};
  auto r = send("lvm.sci.pwi",
                fmt::format("gotoRaDecJ2000 {:.8f} {:.8f}", target.ra.hours(), target.dec.deg()));
  ASSERT_TRUE(r.ok()) << r.error_text() << "\n" << slurp(log);
  auto place = core::icrs_to_observed(core::IcrsStar{target.ra, target.dec}, *t, core::khao());
  ASSERT_TRUE(place);
  EXPECT_NEAR(std::stod(server.getprop("Telescope Simulator.TARGET_EOD_COORD.RA")),
              place->ra_app.hours(), 5e-4);  // within the seconds between t and the goto
  EXPECT_NEAR(std::stod(server.getprop("Telescope Simulator.TARGET_EOD_COORD.DEC")),
              place->dec_app.deg(), 1e-3);
  auto st = send("lvm.sci.pwi", "status");
  ASSERT_TRUE(st.ok()) << st.error_text();
  ASSERT_NE(st.keyword("dec_j2000_degs"), nullptr);
  ASSERT_TRUE(st.keyword("dec_j2000_degs")->is_number()) << st.replies.back().keywords.dump();
  EXPECT_NEAR(st.keyword("dec_j2000_degs")->get<double>(), 80.0, 0.05);
  auto site_reply = send("lvm.sci.pwi", "site");
  const actor::Json* site = site_reply.keyword("latitude_degs");
  ASSERT_NE(site, nullptr);
  ASSERT_TRUE(site->is_number()) << site_reply.replies.back().keywords.dump();
  EXPECT_NEAR(site->get<double>(), core::khao().latitude.deg(), 1e-9);

  server.kill_hard();
  auto gone = send("lvm.sci.pwi", "gotoRaDecJ2000 1 80");
  EXPECT_FALSE(gone.ok());
  EXPECT_NE(gone.error_text().find("127.0.0.1:" + std::to_string(server.port())), std::string::npos)
      << gone.error_text();
  EXPECT_FALSE(child->exit_status()) << "the actor died with its INDI server";
  ASSERT_TRUE(server.start({"indi_simulator_telescope"}));
  auto back = send("lvm.sci.pwi", "status");
  EXPECT_TRUE(back.ok()) << back.error_text() << "\n" << slurp(log);
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
