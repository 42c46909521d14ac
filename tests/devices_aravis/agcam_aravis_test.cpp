// lvm.sci.agcam (instruments::make_agcam_actor, lvmcam's command set) over an AravisCamera on
// Aravis' fake GigE camera, through the in-process bus in real time: an exposure writes an lvmcam
// FITS file of the camera's frame; a killed camera gives an `e` error naming it and `f`, and
// the next expose after it is back succeeds; two fake cameras (the second on 127.0.0.2, added to
// the loopback interface for the test) expose together, east and west, as on an LVM telescope.
// Skipped without aravis-tools.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "../support/actor_harness.hpp"
#include "devices_aravis/aravis_camera.hpp"
#include "fake_camera.hpp"
#include "image/fits.hpp"
#include "instruments/agcam_actor.hpp"

namespace lvmagp::devices_aravis::testing {
namespace {

class AgcamAravisTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!FakeCamera::installed()) GTEST_SKIP() << kFakeCameraBinary << " is not installed";
    ASSERT_TRUE(fake.start());
    dir = std::filesystem::temp_directory_path() /
          ("lvmagp-agcam-aravis-" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir);
    AravisCameraOptions co;
    co.name = "east";
    co.device_id = kFakeAddress;
    co.readout.roi = {0, 0, 256, 128};
    co.readout_margin_s = 3.0;
    auto cam = AravisCamera::create(co, world.ex);
    ASSERT_TRUE(cam) << cam.error().message;
    camera = std::move(*cam);
    ASSERT_TRUE(harness.start(world, "lvm.sci.agcam", [this](actor::Transport& t) {
      instruments::AgcamActorOptions o;
      o.name = "lvm.sci.agcam";
      o.telescope = "sci";
      o.data_dir = dir.string();
      return instruments::make_agcam_actor(o, {camera}, t, world.ex);
    }));
  }
  void TearDown() override {
    harness.reset();
    world.on_executor([this] { camera.reset(); });
    std::filesystem::remove_all(dir);
  }
  actor::CommandResult send(const std::string& command) { return harness.send(command); }
  // Every `e`/`f` reply's error keyword: the actor's `f` only says that a camera failed.
  static std::string errors(const actor::CommandResult& r) {
    std::string text;
    for (const auto& x : r.replies)
      if (x.keywords.contains("error")) text += x.keywords["error"].dump() + "\n";
    return text;
  }
  static std::string filename(const actor::CommandResult& r) {
    for (const auto& x : r.replies)
      if (x.keywords.contains("filename")) return x.keywords["filename"]["filename"];
    return "";
  }

  FakeCamera fake;
  RealTimeWorld world;
  std::filesystem::path dir;
  std::shared_ptr<AravisCamera> camera;
  actor::testing::ActorHarness harness;
};

TEST_F(AgcamAravisTest, ExposeWritesTheCamerasFrameAsAnLvmcamFile) {
  auto r = send("expose 0.1");
  ASSERT_TRUE(r.ok()) << errors(r) << fake.log_tail();
  const std::string path = filename(r);
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(std::filesystem::path(path).filename().string().rfind("lvm.sci.agcam.east_", 0), 0u)
      << path;
  auto hdus = image::list_hdus(path);
  ASSERT_TRUE(hdus) << hdus.error().message;
  ASSERT_EQ(hdus->size(), 3u);
  EXPECT_EQ((*hdus)[1].name, "RAW");
  EXPECT_EQ((*hdus)[1].axes, (std::vector<long>{256, 128}));
  EXPECT_EQ((*hdus)[2].name, "PROC");
  auto raw = image::read_fits_image(path, "RAW");
  ASSERT_TRUE(raw) << raw.error().message;
  EXPECT_DOUBLE_EQ(raw->header.get_double("EXPTIME").value_or(-1), 0.1);
  EXPECT_EQ(raw->header.get_string("CAMUID").value_or(""), kFakeSerial);
  EXPECT_EQ(raw->header.get_string("CAMNAME").value_or(""), "east");
  EXPECT_EQ(raw->header.get_string("IMAGETYP").value_or(""), "object");
  EXPECT_EQ(raw->header.get_string("TIMESYS").value_or(""), "UTC");
  // The fake has no DeviceTemperature: lvmcam's unknown value, not a NaN FITS cannot hold.
  EXPECT_DOUBLE_EQ(raw->header.get_double("CAMTEMP").value_or(0), -999.0);
  auto t = image::date_obs(raw->header);
  ASSERT_TRUE(t && *t);
  auto tp = (*t)->to_time_point();
  ASSERT_TRUE(tp);
  EXPECT_LT(std::chrono::abs(world.clock.now() - *tp), std::chrono::seconds(5));
  // The fake's ramp survives the file: constant along anti-diagonals, rising along a row.
  const image::ImageF& px = raw->pixels;
  EXPECT_EQ(px.at(5, 3), px.at(4, 4));
  EXPECT_GT(px.at(1, 0), px.at(0, 0));
}

TEST_F(AgcamAravisTest, KilledCameraIsAnErrorReplyAndTheNextExposeReconnects) {
  {
    auto first = send("expose 0.01");
    ASSERT_TRUE(first.ok()) << errors(first) << fake.log_tail();
  }
  fake.kill_hard();
  auto r = send("expose 0.01");
  EXPECT_FALSE(r.ok());
  ASSERT_FALSE(r.replies.empty());
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  bool named = false;
  for (const auto& x : r.replies) {
    if (x.code == actor::MessageCode::kError && x.keywords.contains("error")) {
      EXPECT_EQ(x.keywords["error"]["camera"], "east");
      const std::string text = x.keywords["error"]["error"].dump();
      named = text.find(kFakeAddress) != std::string::npos;
    }
  }
  EXPECT_TRUE(named) << "no `e` error naming the camera's address";
  ASSERT_TRUE(fake.start());
  auto back = send("expose 0.01");
  EXPECT_TRUE(back.ok()) << errors(back);
  EXPECT_FALSE(filename(back).empty());
  auto rc = send("reconnect");
  EXPECT_TRUE(rc.ok()) << rc.error_text();
}

// east on 127.0.0.1 and west on 127.0.0.2: one expose, a frame of each camera, each its own.
TEST(AgcamTwoAravisTest, EastAndWestExposeTogetherEachItsOwnCamera) {
  if (!FakeCamera::installed()) GTEST_SKIP() << kFakeCameraBinary << " is not installed";
  ExtraLoopbackAddress second_address;
  if (!second_address.ok()) GTEST_SKIP() << ExtraLoopbackAddress::why();
  FakeCamera east_fake, west_fake(ExtraLoopbackAddress::kAddress, "LVMFAKE02");
  ASSERT_TRUE(east_fake.start());
  ASSERT_TRUE(west_fake.start());
  RealTimeWorld world;
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-agcam-aravis-two";
  std::filesystem::remove_all(dir);
  std::vector<std::shared_ptr<devices::Camera>> cameras;
  for (const FakeCamera* fake : {&east_fake, &west_fake}) {
    AravisCameraOptions co;
    co.name = fake == &east_fake ? "east" : "west";
    co.device_id = fake->address();
    co.readout.roi = {0, 0, 320, 200};
    co.readout_margin_s = 3.0;
    auto cam = AravisCamera::create(co, world.ex);
    ASSERT_TRUE(cam) << cam.error().message;
    cameras.push_back(std::move(*cam));
  }
  actor::testing::ActorHarness harness;
  ASSERT_TRUE(harness.start(world, "lvm.sci.agcam", [&](actor::Transport& t) {
    instruments::AgcamActorOptions o;
    o.name = "lvm.sci.agcam";
    o.telescope = "sci";
    o.data_dir = dir.string();
    return instruments::make_agcam_actor(o, cameras, t, world.ex);
  }));
  for (int round = 0; round < 3; ++round) {
    auto r = harness.send("expose 0.05");
    ASSERT_TRUE(r.ok()) << r.error_text() << east_fake.log_tail() << west_fake.log_tail();
    std::map<std::string, std::string> serials;  // camera -> CAMUID of its file
    for (const auto& x : r.replies) {
      if (!x.keywords.contains("filename")) continue;
      const std::string path = x.keywords["filename"]["filename"];
      auto raw = image::read_fits_image(path, "RAW");
      ASSERT_TRUE(raw) << raw.error().message;
      EXPECT_EQ(raw->pixels.width(), 320);
      EXPECT_EQ(raw->pixels.height(), 200);
      const std::string camera = raw->header.get_string("CAMNAME").value_or("");
      EXPECT_NE(path.find("lvm.sci.agcam." + camera + "_"), std::string::npos) << path;
      serials[camera] = raw->header.get_string("CAMUID").value_or("");
    }
    EXPECT_EQ(serials,
              (std::map<std::string, std::string>{{"east", kFakeSerial}, {"west", "LVMFAKE02"}}));
  }
  harness.reset();
  world.on_executor([&] { cameras.clear(); });
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::devices_aravis::testing
