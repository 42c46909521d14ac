// `lvmagp actor agcam --driver aravis` end to end over a private RabbitMQ node: the lvmagp binary
// (a child process, as a deployment runs it) serves lvm.sci.agcam over Aravis' fake GigE camera
// and a client in this process drives it: an exposure written as an lvmcam file of the fake's
// full 2048x2048 frame, status, a killed camera failing the expose with an `e` naming it while
// the actor keeps running, and the next expose after the camera is back. Skipped without
// rabbitmq-server or aravis-tools.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include "../support/broker_suite.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "fake_camera.hpp"
#include "image/fits.hpp"

namespace lvmagp::devices_aravis::testing {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class AgcamBrokerTest : public lvmagp::testing::BrokerSuite {
 protected:
  void SetUp() override {
    BrokerSuite::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    if (!FakeCamera::installed()) GTEST_SKIP() << kFakeCameraBinary << " is not installed";
    ASSERT_TRUE(fake.start());
    dir = std::filesystem::temp_directory_path() / "lvmagp-agcam-broker";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    log = dir / "agcam.log";
    auto p =
        app::ChildProcess::spawn({LVMAGP_CLI, "actor", "agcam", "--driver", "aravis", "--telescope",
                                  "sci", "--camera", std::string("east=") + kFakeAddress, "--amqp",
                                  broker_->url(), "--data-dir", (dir / "frames").string()},
                                 log.string());
    ASSERT_TRUE(p) << p.error().message;
    agcam = std::move(*p);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (slurp(log).find("running on amqp") == std::string::npos) {
      ASSERT_FALSE(agcam->exit_status()) << "lvmagp actor agcam exited:\n" << slurp(log);
      ASSERT_LT(std::chrono::steady_clock::now(), end) << "not running after 30 s:\n" << slurp(log);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    connect_client();
  }
  void connect_client() {
    actor::AmqpOptions o;
    o.clock = &world.clock;
    o.url = broker_->url();
    o.connection_name = "tester";
    auto connected = std::make_shared<std::promise<void>>();
    auto once = std::make_shared<std::once_flag>();
    o.on_state = [connected, once](actor::ConnectionState s, const std::string&) {
      if (s == actor::ConnectionState::kConnected)
        std::call_once(*once, [&] { connected->set_value(); });
    };
    auto fut = connected->get_future();
    auto t = actor::AmqpTransport::create(o);
    ASSERT_TRUE(t) << t.error().message;
    transport = std::move(*t);
    ASSERT_EQ(fut.wait_for(std::chrono::seconds(30)), std::future_status::ready);
    world.on_executor([this] {
      actor::ClientOptions cl;
      cl.name = "tester";
      auto c = actor::Client::create(cl, *transport, world.ex);
      ASSERT_TRUE(c) << c.error().message;
      client = std::move(*c);
    });
    ASSERT_TRUE(client);
    ASSERT_TRUE(world.run(client->start()));
  }
  void TearDown() override {
    world.on_executor([this] { client.reset(); });
    world.stop();
    if (transport) transport->close();
    agcam.reset();
    std::filesystem::remove_all(dir);
  }
  actor::CommandResult send(const std::string& command) {
    actor::SendOptions o;
    o.time_limit_s = 60.0;
    return world.run(client->send_command("lvm.sci.agcam", command, o));
  }

  FakeCamera fake;
  RealTimeWorld world;
  std::filesystem::path dir, log;
  std::unique_ptr<app::ChildProcess> agcam;
  std::unique_ptr<actor::AmqpTransport> transport;
  std::unique_ptr<actor::Client> client;
};

TEST_F(AgcamBrokerTest, ExposesOverRabbitMqAndSurvivesAKilledCamera) {
  auto r = send("expose 0.1");
  ASSERT_TRUE(r.ok()) << r.error_text() << "\n" << slurp(log);
  const actor::Json* f = r.keyword("filename");
  ASSERT_NE(f, nullptr);
  auto hdus = image::list_hdus((*f)["filename"].get<std::string>());
  ASSERT_TRUE(hdus) << hdus.error().message;
  ASSERT_EQ(hdus->size(), 3u);
  // The driver's default readout: the whole sensor, unbinned.
  EXPECT_EQ((*hdus)[1].axes, (std::vector<long>{2048, 2048}));

  auto st = send("status");
  ASSERT_TRUE(st.ok()) << st.error_text();
  const actor::Json* s = st.keyword("status");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ((*s)["camera"], "east");
  EXPECT_EQ((*s)["camera_state"], "idle");

  fake.kill_hard();
  auto gone = send("expose 0.01");
  EXPECT_FALSE(gone.ok());
  const actor::Json* e = gone.keyword("error");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ((*e)["camera"], "east");
  EXPECT_FALSE(agcam->exit_status()) << "the actor died with its camera";

  ASSERT_TRUE(fake.start());
  auto back = send("expose 0.01");
  EXPECT_TRUE(back.ok()) << back.error_text();
}

}  // namespace
}  // namespace lvmagp::devices_aravis::testing
