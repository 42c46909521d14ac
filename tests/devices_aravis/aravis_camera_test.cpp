// devices_aravis::AravisCamera against Aravis' fake GigE camera on 127.0.0.1 (fake_camera.hpp):
// frames of the requested size, ROI and binning whose pixels follow the fake's ramp for the
// requested exposure, header and time stamps; bad requests; a busy camera; a killed camera
// reported as unavailable and opened again once it is back; a camera held by another controller,
// waited out when that one died and named when it lives; control dropped by a stalled link
// asked for again. Skipped without aravis-tools.
#include "devices_aravis/aravis_camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "fake_camera.hpp"
#include "image/fits.hpp"

namespace lvmagp::devices_aravis::testing {
namespace {

using core::ErrorCode;

TEST(DeviceToHostTime, MapsDeviceNanosecondsOntoTheClock) {
  const DeviceClockSync sync{5'000'000'000ull, kNight};
  EXPECT_EQ(device_to_host_time(sync, 5'000'000'000ull), kNight);
  EXPECT_EQ(device_to_host_time(sync, 6'500'000'000ull), kNight + std::chrono::milliseconds(1500));
  // A frame stamped before the latch lies before it.
  EXPECT_EQ(device_to_host_time(sync, 4'999'999'000ull), kNight - std::chrono::microseconds(1));
}

TEST(AravisOptions, ValidateNamesTheField) {
  AravisCameraOptions o;
  o.name = "east";
  o.device_id = kFakeAddress;
  EXPECT_TRUE(o.validate());
  auto expect_bad = [](const AravisCameraOptions& bad, const char* field) {
    auto s = bad.validate();
    ASSERT_FALSE(s) << field;
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(s.error().message.find(field), std::string::npos) << s.error().message;
  };
  auto b = o;
  b.device_id.clear();
  expect_bad(b, "device_id");
  b = o;
  b.readout.binning = 0;
  expect_bad(b, "binning");
  b = o;
  b.readout.roi.x = -1;
  expect_bad(b, "roi.x");
  b = o;
  b.readout.pixel_format = "RGB8";
  expect_bad(b, "pixel_format");
  b = o;
  b.readout_margin_s = 0.0;
  expect_bad(b, "readout_margin_s");
}

class AravisCameraTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!FakeCamera::installed()) GTEST_SKIP() << kFakeCameraBinary << " is not installed";
    ASSERT_TRUE(fake.start());
    AravisCameraOptions o;
    o.name = "east";
    o.device_id = kFakeAddress;
    o.readout.roi = {16, 8, 64, 32};
    o.readout_margin_s = 3.0;
    auto c = AravisCamera::create(o, world.ex);
    ASSERT_TRUE(c) << c.error().message;
    camera = std::move(*c);
  }
  void TearDown() override {
    world.on_executor([this] { camera.reset(); });
  }
  core::Result<devices::Frame> expose(double exptime_s, std::optional<AravisReadout> r = {}) {
    devices::ExposeRequest req;
    req.exptime_s = exptime_s;
    return world.run(r ? camera->expose(req, *r) : camera->expose(req));
  }
  double seconds_from_now(const devices::Frame& f) {
    auto t = image::date_obs(f.header);
    EXPECT_TRUE(t && *t) << "no DATE-OBS";
    if (!t || !*t) return 1e9;
    auto tp = (*t)->to_time_point();
    EXPECT_TRUE(tp);
    return std::chrono::duration<double>(world.clock.now() - *tp).count();
  }

  FakeCamera fake;
  RealTimeWorld world;
  std::unique_ptr<AravisCamera> camera;
};

// Every pixel is the fake's ramp for the frame's id, gain and exposure; counts the others.
int off_ramp(const devices::Frame& f, double gain_raw, double exposure_us) {
  const bool mono16 = f.header.get_string("PIXFMT").value_or("") == "Mono16";
  const std::int64_t id = f.header.get_int("FRAMEID").value_or(-1);
  int wrong = 0;
  for (int y = 0; y < f.image.height(); ++y)
    for (int x = 0; x < f.image.width(); ++x)
      if (f.image.at(x, y) != fake_ramp(mono16, x, y, id, gain_raw, exposure_us)) ++wrong;
  return wrong;
}

TEST_F(AravisCameraTest, FrameHasTheRoiHeaderAndTheFakesRampForTheExposure) {
  auto f = expose(0.1);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->camera, "east");
  ASSERT_EQ(f->image.width(), 64);
  ASSERT_EQ(f->image.height(), 32);
  EXPECT_DOUBLE_EQ(f->exptime_s, 0.1);
  EXPECT_DOUBLE_EQ(f->header.get_double("EXPTIME").value_or(-1), 0.1);
  EXPECT_EQ(f->header.get_string("CAMUID").value_or(""), kFakeSerial);
  EXPECT_EQ(f->header.get_int("OFFSETX").value_or(-1), 16);
  EXPECT_EQ(f->header.get_int("OFFSETY").value_or(-1), 8);
  EXPECT_EQ(f->header.get_int("BINX").value_or(-1), 1);
  EXPECT_EQ(f->header.get_string("PIXFMT").value_or(""), "Mono16");
  // The clock runs in 2026, far from the system clock: DATE-OBS comes from the injected clock.
  const double age_s = seconds_from_now(*f);
  EXPECT_GE(age_s, 0.0);
  EXPECT_LT(age_s, 5.0);
  // Gain 0 at 0.1 s: scale 1 + 0 + log10(100000 / 10000) = 2; 0.01 s would give 1.
  EXPECT_EQ(off_ramp(*f, 0.0, 1e5), 0);
  EXPECT_NE(off_ramp(*f, 0.0, 1e4), 0);
  EXPECT_GT(*std::max_element(f->image.pixels().begin(), f->image.pixels().end()), 0);
}

TEST_F(AravisCameraTest, GainAndExposureReachTheCameraAndTimesFollowTheDeviceClock) {
  auto first = expose(0.1);
  ASSERT_TRUE(first) << first.error().message;
  AravisReadout r = camera->options().readout;
  r.gain_db = 3.0;  // the fake has GainRaw only: scale 1 + 3 + log10(10000 / 10000) = 4 at 0.01 s
  auto second = expose(0.01, r);
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_DOUBLE_EQ(second->header.get_double("EXPTIME").value_or(-1), 0.01);
  EXPECT_EQ(off_ramp(*second, 3.0, 1e4), 0);
  EXPECT_NE(off_ramp(*second, 0.0, 1e4), 0);
  EXPECT_EQ(second->frame_number, first->frame_number + 1);
  EXPECT_GT(second->start, first->start);
  EXPECT_LT(seconds_from_now(*second), 5.0);
}

// The fake has no timestamp latch, so it runs on the first-frame anchor everywhere else. Here it
// gets GevTimestampControlLatch/GevTimestampValue on its GigE bootstrap registers 0x944 and
// 0x948 (GigE Vision's Timestamp Control and Value, which the fake stores but never latches)
// and a value written there beforehand that runs 1000 s behind its frame clock (the system
// clock, in ns): DATE-OBS must then lie 1000 s after the injected clock's time, which only the
// latched pair can give.
std::string with_timestamp_latch(std::string xml) {
  const std::string nodes = R"(
	<Command Name="GevTimestampControlLatch" NameSpace="Standard">
		<pValue>GevTimestampControlRegister</pValue>
		<CommandValue>2</CommandValue>
	</Command>
	<IntReg Name="GevTimestampControlRegister" NameSpace="Custom">
		<Address>0x944</Address><Length>4</Length><AccessMode>RW</AccessMode>
		<pPort>Device</pPort><Sign>Unsigned</Sign><Endianess>BigEndian</Endianess>
	</IntReg>
	<IntReg Name="GevTimestampValue" NameSpace="Standard">
		<Address>0x948</Address><Length>8</Length><AccessMode>RO</AccessMode>
		<pPort>Device</pPort><Sign>Unsigned</Sign><Endianess>BigEndian</Endianess>
	</IntReg>
)";
  const std::size_t end = xml.rfind("</RegisterDescription>");
  if (end == std::string::npos) return "";
  return xml.insert(end, nodes);
}

TEST_F(AravisCameraTest, ALatchedCameraClockGivesDateObs) {
  GError* error = nullptr;
  ArvCamera* probe = arv_camera_new(kFakeAddress, &error);
  ASSERT_NE(probe, nullptr) << (error ? error->message : "");
  std::size_t size = 0;
  const char* own = arv_device_get_genicam_xml(arv_camera_get_device(probe), &size);
  const std::string xml = with_timestamp_latch(std::string(own, size));
  g_object_unref(probe);
  ASSERT_FALSE(xml.empty());
  const auto path = std::filesystem::temp_directory_path() / "lvmagp-arv-fake-latch.xml";
  std::ofstream(path) << xml;
  fake.kill_hard();
  ASSERT_TRUE(fake.start(path.string()));
  // The test may read the system clock: it stands for the fake's frame clock here.
  const auto behind =
      std::chrono::system_clock::now().time_since_epoch() - std::chrono::seconds(1000);
  const auto ticks = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(behind).count());
  ArvCamera* writer = arv_camera_new(kFakeAddress, &error);
  ASSERT_NE(writer, nullptr);
  ArvDevice* device = arv_camera_get_device(writer);
  EXPECT_TRUE(arv_device_write_register(device, 0x948, static_cast<guint32>(ticks >> 32), nullptr));
  EXPECT_TRUE(arv_device_write_register(device, 0x94c, static_cast<guint32>(ticks), nullptr));
  g_object_unref(writer);
  auto f = expose(0.01);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_NE(f->header.get_string("TIMESRC").value_or("").find("latched"), std::string::npos);
  const double ahead_s = -seconds_from_now(*f);
  EXPECT_GT(ahead_s, 995.0);
  EXPECT_LT(ahead_s, 1005.0);
  std::filesystem::remove(path);
}

TEST_F(AravisCameraTest, BinningAndMono8) {
  AravisReadout r;
  r.binning = 2;
  r.pixel_format = "Mono8";
  auto f = expose(0.01, r);
  ASSERT_TRUE(f) << f.error().message;
  // The fake's 2048x2048 sensor binned 2x2, the whole of it (no ROI).
  EXPECT_EQ(f->image.width(), 1024);
  EXPECT_EQ(f->image.height(), 1024);
  EXPECT_EQ(f->header.get_int("BINX").value_or(-1), 2);
  EXPECT_EQ(f->header.get_int("BINY").value_or(-1), 2);
  EXPECT_EQ(off_ramp(*f, 0.0, 1e4), 0);
}

TEST_F(AravisCameraTest, BadRequestsNameTheField) {
  auto f = expose(-1.0);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(f.error().message.find("exptime_s"), std::string::npos) << f.error().message;
  AravisReadout r;
  r.roi = {2000, 0, 100, 10};
  f = expose(0.01, r);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(f.error().message.find("roi"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("2048x2048"), std::string::npos) << f.error().message;
  // A format the fake lacks (it has Mono8 and Mono16): the camera refuses the value.
  r = AravisReadout{};
  r.pixel_format = "Mono12";
  f = expose(0.01, r);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(f.error().message.find("PixelFormat Mono12"), std::string::npos) << f.error().message;
  // The camera still works.
  EXPECT_TRUE(expose(0.01));
}

TEST_F(AravisCameraTest, SecondExposeWhileExposingIsBusy) {
  devices::ExposeRequest req;
  req.exptime_s = 0.5;
  auto both = [&]() -> asio::awaitable<std::pair<bool, core::Result<devices::Frame>>> {
    auto first = std::make_shared<std::optional<core::Result<devices::Frame>>>();
    auto done = std::make_shared<actor::Event>();
    asio::co_spawn(
        world.ex.io(),
        [&, first, done]() -> asio::awaitable<void> {
          *first = co_await camera->expose(req);
          done->set();
        },
        [](std::exception_ptr) {});
    auto second = co_await camera->expose(req);
    auto status = co_await camera->status();
    const bool exposing = status && status->exposing;
    co_await done->wait(world.ex, world.ex.now() + std::chrono::seconds(60));
    EXPECT_TRUE(first->has_value() && first->value()) << "the first expose failed";
    co_return std::pair{exposing, std::move(second)};
  };
  auto [exposing, second] = world.run(both());
  EXPECT_TRUE(exposing);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, ErrorCode::kBusy);
  EXPECT_NE(second.error().message.find("east"), std::string::npos);
}

TEST_F(AravisCameraTest, KilledCameraIsUnavailableAndReopenedWhenBack) {
  ASSERT_TRUE(expose(0.01));
  fake.kill_hard();
  auto gone = expose(0.01);
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(gone.error().message.find("east"), std::string::npos) << gone.error().message;
  EXPECT_NE(gone.error().message.find(kFakeAddress), std::string::npos) << gone.error().message;
  auto st = world.run(camera->status());
  ASSERT_TRUE(st);
  EXPECT_FALSE(st->fault.empty());
  ASSERT_TRUE(fake.start());
  auto back = expose(0.01);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->image.width(), 64);
  st = world.run(camera->status());
  ASSERT_TRUE(st);
  EXPECT_TRUE(st->fault.empty()) << st->fault;
  EXPECT_TRUE(world.run(camera->reconnect()));
}

// Without asking for control again, every register write would go unanswered until the dead
// controller's heartbeat timed out and this expose would fail.
TEST_F(AravisCameraTest, AControllerThatDiedWithoutLettingGoIsWaitedOut) {
  ASSERT_TRUE(take_control_and_vanish());
  auto f = expose(0.01);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->image.width(), 64);
}

// Past GevHeartbeatTimeout (3 s) without a heartbeat the fake drops its controller: it then takes
// every register write and streams nothing, so only asking for control again brings frames.
TEST_F(AravisCameraTest, ControlDroppedByAStalledLinkIsAskedForAgain) {
  auto before = expose(0.01);
  ASSERT_TRUE(before) << before.error().message;
  fake.stall(std::chrono::milliseconds(4000));
  auto after = expose(0.01);
  ASSERT_TRUE(after) << after.error().message << "\n" << fake.log_tail();
  EXPECT_EQ(after->image.width(), 64);
}

TEST_F(AravisCameraTest, ACameraALiveApplicationControlsFailsNamingThePrivilege) {
  GError* error = nullptr;
  ArvCamera* other = arv_camera_new(kFakeAddress, &error);  // keeps its heartbeat going
  if (error != nullptr) g_error_free(error);
  ASSERT_NE(other, nullptr);
  auto held = expose(0.01);
  g_object_unref(other);
  ASSERT_FALSE(held);
  EXPECT_EQ(held.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(held.error().message.find("another application controls it"), std::string::npos)
      << held.error().message;
  EXPECT_NE(held.error().message.find(kFakeAddress), std::string::npos) << held.error().message;
  auto back = expose(0.01);
  ASSERT_TRUE(back) << back.error().message;
}

}  // namespace
}  // namespace lvmagp::devices_aravis::testing
