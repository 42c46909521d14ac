// devices_indi::IndiCamera against INDI's CCD simulator (indi_simulator_ccd) under a real
// indiserver: an exposure arrives as the simulator's FITS BLOB with its size, exposure and header
// (INSTRUME is the simulator's own card), a bias at the shortest exposure, a second expose while
// one runs, a device that is no camera; and lvm.sci.agcam (lvmcam's command set) writes the frame
// as an lvmcam file. Skipped without indi-bin.
#include "devices_indi/indi_camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <utility>

#include <asio/experimental/awaitable_operators.hpp>

#include "../support/actor_harness.hpp"
#include "image/fits.hpp"
#include "indi_server.hpp"
#include "instruments/agcam_actor.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using actor::testing::RealTimeWorld;
using core::ErrorCode;

// An expose `delay_s` from now (a coroutine with parameters, not captures: they live in its frame).
devices::Async<devices::Frame> expose_later(actor::Executor& ex, IndiCamera& camera,
                                            double delay_s) {
  auto wait = actor::sleep_for(ex, actor::seconds(delay_s));
  co_await std::move(wait);
  auto op = camera.expose({0.1, devices::ImageType::kObject});
  co_return co_await std::move(op);
}

class IndiCameraTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_ccd", "indi_simulator_focus"}));
    camera = make("CCD Simulator");
    ASSERT_TRUE(camera);
  }
  void TearDown() override {
    harness.reset();
    world.on_executor([this] { camera.reset(); });
  }
  std::shared_ptr<IndiCamera> make(const std::string& device) {
    IndiCameraOptions o;
    o.link = server.link(device, 5.0);
    auto c = IndiCamera::create(o, world.ex);
    EXPECT_TRUE(c) << c.error().message;
    return c ? std::shared_ptr<IndiCamera>(std::move(*c)) : nullptr;
  }
  core::Result<devices::Frame> expose(double exptime_s,
                                      devices::ImageType type = devices::ImageType::kObject) {
    return world.run(camera->expose({exptime_s, type}));
  }

  IndiServer server;
  RealTimeWorld world;
  std::shared_ptr<IndiCamera> camera;
  actor::testing::ActorHarness harness;
};

TEST_F(IndiCameraTest, AnExposureIsTheSimulatorsFitsFrame) {
  auto f = expose(0.5);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->image.width(), 1280);  // CCD_INFO of the simulator
  EXPECT_EQ(f->image.height(), 1024);
  EXPECT_EQ(f->camera, "east");
  EXPECT_DOUBLE_EQ(f->exptime_s, 0.5);
  EXPECT_DOUBLE_EQ(f->header.get_double("EXPTIME").value_or(-1), 0.5);
  EXPECT_EQ(f->header.get_string("INSTRUME").value_or(""), "CCD Simulator");
  EXPECT_EQ(f->header.get_string("CAMNAME").value_or(""), "east");
  EXPECT_GT(*std::max_element(f->image.pixels().begin(), f->image.pixels().end()), 0);
  auto bias = expose(3.0, devices::ImageType::kBias);
  ASSERT_TRUE(bias) << bias.error().message;
  EXPECT_LE(bias->exptime_s, 0.01);  // the shortest exposure the device takes, not 3 s
  EXPECT_EQ(bias->header.get_string("FRAME").value_or(""), "Bias");
  auto st = world.run(camera->status());
  ASSERT_TRUE(st);
  EXPECT_TRUE(st->fault.empty()) << st->fault;
  EXPECT_FALSE(std::isnan(st->temperature_degc));
}

TEST_F(IndiCameraTest, ASecondExposeWhileOneRunsIsBusyAndANonCameraIsNamed) {
  auto both = [this]() -> asio::awaitable<std::pair<bool, core::Result<devices::Frame>>> {
    using namespace asio::experimental::awaitable_operators;
    auto first = camera->expose({1.0, devices::ImageType::kObject});
    auto second = expose_later(world.ex, *camera, 0.3);
    auto [a, b] = co_await (std::move(first) && std::move(second));
    co_return std::pair{a.has_value(), std::move(b)};
  };
  auto [first_ok, second] = world.run(both());
  EXPECT_TRUE(first_ok);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, ErrorCode::kBusy);
  auto focuser = make("Focuser Simulator");
  auto f = world.run(focuser->expose({0.1, devices::ImageType::kObject}));
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::kNotFound);
  EXPECT_NE(f.error().message.find("not a camera"), std::string::npos) << f.error().message;
  world.on_executor([&] { focuser.reset(); });
}

TEST_F(IndiCameraTest, LvmSciAgcamWritesTheFrameAsAnLvmcamFile) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("lvmagp-agcam-indi-" + std::to_string(server.port()));
  ASSERT_TRUE(harness.start(world, "lvm.sci.agcam", [&](actor::Transport& t) {
    instruments::AgcamActorOptions o;
    o.name = "lvm.sci.agcam";
    o.telescope = "sci";
    o.data_dir = dir.string();
    return instruments::make_agcam_actor(o, {camera}, t, world.ex);
  }));
  auto r = harness.send("expose 0.2");
  ASSERT_TRUE(r.ok()) << r.error_text();
  const actor::Json* f = r.keyword("filename");
  ASSERT_NE(f, nullptr);
  auto hdus = image::list_hdus((*f)["filename"].get<std::string>());
  ASSERT_TRUE(hdus) << hdus.error().message;
  ASSERT_EQ(hdus->size(), 3u);
  EXPECT_EQ((*hdus)[1].name, "RAW");
  EXPECT_EQ((*hdus)[1].axes, (std::vector<long>{1280, 1024}));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
