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

#include "../support/cli_actor_suite.hpp"
#include "fake_camera.hpp"
#include "image/fits.hpp"

namespace lvmagp::devices_aravis::testing {
namespace {

using lvmagp::testing::slurp;

class AgcamBrokerTest : public lvmagp::testing::CliActorSuite {
 protected:
  void SetUp() override {
    CliActorSuite::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    if (!FakeCamera::installed()) GTEST_SKIP() << kFakeCameraBinary << " is not installed";
    ASSERT_TRUE(fake.start());
    dir = std::filesystem::temp_directory_path() / "lvmagp-agcam-broker";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    start_actor({"actor", "agcam", "--driver", "aravis", "--telescope", "sci", "--camera",
                 std::string("east=") + kFakeAddress, "--data-dir", (dir / "frames").string()},
                dir / "agcam.log");
  }
  void TearDown() override {
    CliActorSuite::TearDown();
    std::filesystem::remove_all(dir);
  }
  actor::CommandResult send(const std::string& command) {
    return CliActorSuite::send("lvm.sci.agcam", command);
  }

  FakeCamera fake;
  std::filesystem::path dir;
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
  EXPECT_FALSE(child->exit_status()) << "the actor died with its camera";

  ASSERT_TRUE(fake.start());
  auto back = send("expose 0.01");
  std::string errors;  // the `e` replies' errors: the `f` says only that a camera failed
  for (const auto& x : back.replies)
    if (x.keywords.contains("error")) errors += x.keywords["error"].dump() + "\n";
  EXPECT_TRUE(back.ok()) << back.error_text() << "\n" << errors << fake.log_tail();
}

}  // namespace
}  // namespace lvmagp::devices_aravis::testing
