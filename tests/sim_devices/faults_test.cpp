// Fault injection (sim_devices/faults.hpp): the faults file's errors name the file, line and
// key; the wrapped devices misbehave only inside their fault's window, as its kind says, and book
// what happened (detected when the caller gave up or a call failed, frames lost, recovered at the
// telescope's next guide offset after the end), all on the VirtualClock.
#include "sim_devices/faults.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "actor/deadline.hpp"
#include "sim_devices/sim_drivers.hpp"
#include "sim_devices_test_util.hpp"

namespace lvmagp::sim_devices {
namespace {

using core::ErrorCode;
using testutil::night_start;
using testutil::run;
using testutil::secs;

const FaultTargets kTargets{{"sci", "spec"}, {"sci.east", "sci.west", "spec.east"}, {"sci"}};

core::Result<std::vector<Fault>> parse(const std::string& yaml, double run_s = 1000.0) {
  auto root = core::ConfigNode::parse(yaml, "faults.yaml");
  if (!root) return tl::unexpected(root.error());
  return parse_faults(*root, kTargets, run_s);
}

TEST(Faults, AFaultsFileIsReadSortedByTime) {
  auto f = parse(
      "- {at_s: 300, kind: clouds, target: site, duration_s: 60}\n"
      "- {at_s: 100, kind: camera-hang, target: sci.east, duration_s: 20}\n"
      "- {at_s: 200, kind: kmirror-hang, target: sci, duration_s: 5}\n");
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_EQ(f->size(), 3u);
  EXPECT_EQ((*f)[0].kind, FaultKind::kCameraHang);
  EXPECT_EQ((*f)[0].target, "sci.east");
  EXPECT_DOUBLE_EQ((*f)[0].duration_s, 20.0);
  EXPECT_EQ(to_string((*f)[1].kind), "kmirror-hang");
  EXPECT_EQ((*f)[2].kind, FaultKind::kClouds);
  EXPECT_TRUE(parse("")->empty());
}

TEST(Faults, BadFaultsAreRefusedNamingTheProblem) {
  auto message = [](const std::string& yaml) {
    auto f = parse(yaml);
    EXPECT_FALSE(f) << yaml;
    return f ? std::string() : f.error().message;
  };
  EXPECT_NE(message("- {at_s: 1, kind: camera-melt, target: sci.east, duration_s: 2}")
                .find("camera-melt"),
            std::string::npos);
  const std::string unknown =
      message("- {at_s: 1, kind: camera-hang, target: sci.north, duration_s: 2}");
  EXPECT_NE(unknown.find("faults.yaml:1"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("unknown target 'sci.north'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("sci.east, sci.west, spec.east"), std::string::npos) << unknown;
  // spec has no K-mirror.
  EXPECT_NE(message("- {at_s: 1, kind: kmirror-hang, target: spec, duration_s: 2}")
                .find("unknown target 'spec'"),
            std::string::npos);
  EXPECT_NE(message("- {at_s: 1000, kind: clouds, target: site, duration_s: 2}").find("at_s 1000"),
            std::string::npos);
  EXPECT_NE(message("- {at_s: 1, kind: clouds, target: site, duration_s: 0}").find("duration_s"),
            std::string::npos);
  EXPECT_NE(message("- {at_s: 1, kind: clouds, target: sci, duration_s: 3}").find("'site'"),
            std::string::npos);
  EXPECT_NE(message("- {at_s: 1, kind: clouds, duration_s: 3}").find("target"), std::string::npos);
  EXPECT_NE(
      message("- {at_s: 1, kind: clouds, target: site, duration_s: 3, when: now}").find("when"),
      std::string::npos);
  EXPECT_NE(message("kind: clouds").find("a list"), std::string::npos);
}

struct Rig {
  explicit Rig(std::vector<Fault> faults)
      : clock(night_start()),
        ex(clock),
        obs(testutil::make_observatory(clock, {})),
        schedule(std::make_shared<FaultSchedule>(std::move(faults), clock.now())) {
    auto d = make_sim_devices(*obs, ex, "sci");
    EXPECT_TRUE(d) << (d ? "" : d.error().brief());
    devices = with_faults(std::move(*d), schedule, ex);
    EXPECT_TRUE(arm_faults(*obs, *schedule, ex));
  }
  double since_start(core::TimePoint t) const { return testutil::seconds_between(t0, t); }
  core::VirtualClock clock;
  actor::Executor ex;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::shared_ptr<FaultSchedule> schedule;
  devices::TelescopeDevices devices;
  core::TimePoint t0 = night_start();
};

TEST(Faults, AHungCameraAnswersNothingUntilTheCallerGivesUp) {
  Rig r({{10.0, FaultKind::kCameraHang, "sci.east", 60.0}});
  devices::Camera& east = *r.devices.cameras[0];
  ASSERT_EQ(east.name(), "east");
  // Before the fault: a frame.
  auto before = run(r.ex, r.clock, east.expose({2.0}));
  ASSERT_TRUE(before.value && *before.value) << before.value->error().message;
  // Inside it: the exposure never answers; a 15 s deadline gives up on it, which is when the
  // fault was detected.
  run(r.ex, r.clock, actor::sleep_until(r.ex, r.t0 + secs(20.0)));
  auto hung = run(r.ex, r.clock,
                  actor::with_deadline(r.ex, east.expose({2.0}), r.clock.now() + secs(15.0),
                                       "camera sci.east"));
  ASSERT_TRUE(hung.value);
  ASSERT_FALSE(*hung.value);
  EXPECT_EQ(hung.value->error().code, ErrorCode::kTimeout);
  EXPECT_DOUBLE_EQ(r.since_start(hung.ended), 35.0);
  const FaultRecord& rec = r.schedule->records()[0];
  ASSERT_TRUE(rec.detected_after_s);
  EXPECT_DOUBLE_EQ(*rec.detected_after_s, 25.0);
  EXPECT_EQ(rec.frames_lost, 1);
  // The other camera is not affected.
  auto west = run(r.ex, r.clock, r.devices.cameras[1]->expose({2.0}));
  EXPECT_TRUE(west.value && *west.value);
  // After the end, frames again; the first guide offset after it is the recovery.
  run(r.ex, r.clock, actor::sleep_until(r.ex, r.t0 + secs(75.0)));
  auto after = run(r.ex, r.clock, east.expose({2.0}));
  EXPECT_TRUE(after.value && *after.value);
  EXPECT_FALSE(rec.recovered_after_s);
  auto slew =
      run(r.ex, r.clock,
          r.devices.mount->goto_ra_dec_j2000(testutil::icrs_at(180.0, 60.0, r.clock.now())));
  ASSERT_TRUE(slew.value && *slew.value) << slew.value->error().message;
  devices::MountOffset o;
  o.ra_arcsec = 1.0;
  auto off = run(r.ex, r.clock, r.devices.mount->offset(o));
  ASSERT_TRUE(off.value && *off.value);
  EXPECT_FALSE(rec.recovered_after_s);  // a goto or an offset is no guide correction
  // The guider's next guide correction is (the demo books its correction_applied keyword).
  r.schedule->guide_offset("spec", r.clock.now());
  EXPECT_FALSE(rec.recovered_after_s);
  r.schedule->guide_offset("sci", r.clock.now());
  ASSERT_TRUE(rec.recovered_after_s);
  EXPECT_DOUBLE_EQ(*rec.recovered_after_s, r.since_start(r.clock.now()) - 70.0);
}

TEST(Faults, ADisconnectedCameraFailsAtOnceAndACorruptOneReadsOutGarbage) {
  Rig r({{0.0, FaultKind::kCameraDisconnect, "sci.east", 30.0},
         {0.0, FaultKind::kCameraCorrupt, "sci.west", 30.0}});
  auto east = run(r.ex, r.clock, r.devices.cameras[0]->expose({2.0}));
  ASSERT_TRUE(east.value);
  ASSERT_FALSE(*east.value);
  EXPECT_EQ(east.value->error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(east.value->error().message, "camera sci.east is not connected");
  EXPECT_DOUBLE_EQ(r.since_start(east.ended), 0.0);
  EXPECT_DOUBLE_EQ(*r.schedule->records()[0].detected_after_s, 0.0);
  // The corrupt camera's frames: uniform noise (no star stands out) on the first, half the rows
  // on the second.
  std::vector<devices::Frame> frames;
  for (int k = 0; k < 2; ++k) {
    auto w = run(r.ex, r.clock, r.devices.cameras[1]->expose({2.0}));
    ASSERT_TRUE(w.value && *w.value);
    frames.push_back(**w.value);
  }
  const int full = frames[0].frame_number % 2 == 0 ? 0 : 1;
  const auto& g = frames[full].image;
  EXPECT_EQ(frames[1 - full].image.height(), g.height() / 2);
  double sum = 0.0;
  for (auto p : g.pixels()) sum += p;
  EXPECT_NEAR(sum / static_cast<double>(g.size()), 32768.0, 300.0);
  // The telescope's frames lost meanwhile: east's refused one and west's two.
  EXPECT_EQ(r.schedule->records()[1].frames_lost, 3);
  EXPECT_FALSE(r.schedule->records()[1].detected_after_s);  // it answered
}

TEST(Faults, AStalledMountTakesNoOffsetAndADisconnectedOneStops) {
  Rig r({{0.0, FaultKind::kMountOffsetStall, "sci", 30.0},
         {60.0, FaultKind::kMountDisconnect, "sci", 30.0}});
  auto before = run(r.ex, r.clock, r.devices.mount->status());
  ASSERT_TRUE(before.value && *before.value);
  devices::MountOffset o;
  o.ra_arcsec = 20.0;
  o.timeout_s = 5.0;
  auto stalled = run(r.ex, r.clock, r.devices.mount->offset(o));
  ASSERT_TRUE(stalled.value);
  EXPECT_TRUE(*stalled.value);  // lvmpwi answers a timed-out offset with ok and a warning
  EXPECT_DOUBLE_EQ(r.since_start(stalled.ended), 5.0);
  auto after = run(r.ex, r.clock, r.devices.mount->status());
  EXPECT_DOUBLE_EQ((*after.value)->offset_ra_arcsec, (*before.value)->offset_ra_arcsec);
  EXPECT_FALSE(r.schedule->records()[0].recovered_after_s);  // a stalled offset is no recovery
  // The disconnect: every call fails, and the simulated mount stops tracking meanwhile.
  run(r.ex, r.clock, actor::sleep_until(r.ex, r.t0 + secs(61.0)));
  auto down = run(r.ex, r.clock, r.devices.mount->status());
  ASSERT_FALSE(*down.value);
  EXPECT_EQ(down.value->error().code, ErrorCode::kUnavailable);
  EXPECT_FALSE(r.obs->telescope("sci").value()->mount->status().is_connected);
  run(r.ex, r.clock, actor::sleep_until(r.ex, r.t0 + secs(91.0)));
  EXPECT_TRUE(r.obs->telescope("sci").value()->mount->status().is_connected);
  EXPECT_TRUE(*run(r.ex, r.clock, r.devices.mount->status()).value);
  // Outside its faults the wrapped mount is the mount, its pointing model included.
  auto model = run(r.ex, r.clock, r.devices.mount->model_clear());
  EXPECT_TRUE(*model.value) << model.value->error().message;
}

TEST(Faults, CloudsTakeTheLightOnlyWhileTheyLast) {
  Rig r({{10.0, FaultKind::kClouds, "site", 20.0}});
  const double clear = r.obs->atmosphere_at(r.t0 + secs(5.0)).transparency;
  EXPECT_GT(clear, 0.1);
  EXPECT_EQ(r.obs->atmosphere_at(r.t0 + secs(15.0)).transparency, 0.0);
  EXPECT_GT(r.obs->atmosphere_at(r.t0 + secs(31.0)).transparency, 0.1);
  EXPECT_FALSE(r.obs->add_cloud(r.t0, r.t0 + secs(1.0), 1.5));
  EXPECT_FALSE(r.obs->add_cloud(r.t0, r.t0, 0.5));
}

TEST(Faults, AHungKMirrorAndFocuserAnswerNothingUntilTheCallerGivesUp) {
  Rig r({{0.0, FaultKind::kKMirrorHang, "sci", 30.0}, {0.0, FaultKind::kFocuserHang, "sci", 30.0}});
  auto km = run(r.ex, r.clock,
                actor::with_deadline(r.ex, r.devices.kmirror->slew_adjust(0.1),
                                     r.clock.now() + secs(8.0), "K-mirror sci"));
  EXPECT_EQ(km.value->error().code, ErrorCode::kTimeout);
  EXPECT_DOUBLE_EQ(r.since_start(km.ended), 8.0);
  EXPECT_DOUBLE_EQ(*r.schedule->records()[0].detected_after_s, 8.0);
  // Waited out, a hung call fails when the fault ends, undetected.
  auto foc = run(r.ex, r.clock, r.devices.focuser->move_relative_dt(1.0));
  EXPECT_EQ(foc.value->error().code, ErrorCode::kTimeout);
  EXPECT_DOUBLE_EQ(r.since_start(foc.ended), 30.0);
  EXPECT_FALSE(r.schedule->records()[1].detected_after_s);
}

// A paused guider: a call it makes during the pause is sent when the pause ends; an exposure it
// started before the pause is read only after it, the frame still whole; the mount's status,
// asked just after the pause, answers at once.
TEST(Faults, APausedGuiderSendsAndReadsNothingUntilThePauseEnds) {
  Rig r({{3.0, FaultKind::kGuiderPause, "sci", 20.0}});
  auto frame = run(r.ex, r.clock, r.devices.cameras[0]->expose({5.0, devices::ImageType::kObject}));
  ASSERT_TRUE(frame.value && *frame.value) << frame.value->error().message;
  EXPECT_DOUBLE_EQ(r.since_start(frame.ended), 23.0);  // exposed 0-5 s, read at the pause's end
  EXPECT_EQ((*frame.value)->image.height(), 1100);
  run(r.ex, r.clock, actor::sleep_until(r.ex, r.t0 + secs(3.0 + 20.0 + 1.0)));
  auto st = run(r.ex, r.clock, r.devices.mount->status());
  EXPECT_TRUE(*st.value);
  EXPECT_DOUBLE_EQ(r.since_start(st.ended), 24.0);
  Rig p({{0.0, FaultKind::kGuiderPause, "sci", 10.0}});
  auto moved = run(p.ex, p.clock, p.devices.focuser->move_relative_dt(0.5));
  ASSERT_TRUE(moved.value && *moved.value) << moved.value->error().message;
  EXPECT_GE(p.since_start(moved.ended), 10.0);  // sent at 10 s, then the stage's own time
  EXPECT_LT(p.since_start(moved.ended), 12.0);
  // A caller that gives up during the pause is not kept waiting.
  Rig q({{0.0, FaultKind::kGuiderPause, "sci", 30.0}});
  auto km = run(q.ex, q.clock,
                actor::with_deadline(q.ex, q.devices.kmirror->status(), q.clock.now() + secs(8.0),
                                     "K-mirror sci"));
  EXPECT_EQ(km.value->error().code, ErrorCode::kTimeout);
  EXPECT_DOUBLE_EQ(q.since_start(km.ended), 8.0);
}

}  // namespace
}  // namespace lvmagp::sim_devices
