// The device proxies (devices/proxy_devices.hpp) end to end against our instrument actors
// (sim_devices/observatory_actors.hpp) over the in-process bus, on a VirtualClock: the guider's
// view (proxy -> lvm.<tel>.pwi/.foc/.km/.agcam, lvm.spec.fibsel -> sim drivers -> simulated
// observatory) behaves as the devices do when driven directly, and the truth (read by the test
// only) shows that the whole chain points where the simulated mount really points.
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <asio/detached.hpp>

#include "actor/inprocess_bus.hpp"
#include "devices/proxy_devices.hpp"
#include "sim/truth.hpp"
#include "sim_devices/observatory_actors.hpp"
#include "sim_devices_test_util.hpp"

namespace lvmagp::sim_devices {
namespace {

using core::ErrorCode;
using testutil::icrs_at;
using testutil::night_start;
using testutil::run;
using testutil::seconds_between;
using testutil::secs;
using testutil::sep_arcsec;

struct Chain {
  Chain() {
    dir = std::filesystem::temp_directory_path() /
          fmt::format("lvmagp_proxy_chain_{}", static_cast<long>(::getpid()));
    std::filesystem::create_directories(dir);
    obs = testutil::make_observatory(clock);
    ObservatoryActorsOptions o;
    o.telescopes = {"sci", "spec"};
    o.data_dir = dir.string();
    auto a = ObservatoryActors::create(
        *obs, ex,
        [this](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
          return bus.connect(name);
        },
        o);
    EXPECT_TRUE(a) << (a ? "" : a.error().brief());
    actors = std::move(*a);
    EXPECT_TRUE(*run(ex, clock, actors->start()).value);
    transport = bus.connect("guider");
    actor::ClientOptions co;
    co.name = "lvm.sci.guider";
    co.seed = 3;
    auto c = actor::Client::create(co, *transport, ex);
    EXPECT_TRUE(c);
    client = std::move(*c);
    EXPECT_TRUE(*run(ex, clock, client->start()).value);
    auto sci_devices = devices::make_proxy_devices(*client, ex, obs->config(), "sci");
    auto spec_devices = devices::make_proxy_devices(*client, ex, obs->config(), "spec");
    EXPECT_TRUE(sci_devices && spec_devices);
    sci = std::move(*sci_devices);
    spec = std::move(*spec_devices);
  }
  ~Chain() {
    client.reset();
    actors.reset();
    std::filesystem::remove_all(dir);
  }
  sim::TelescopeSim& tel(const char* name) { return **obs->telescope(name); }

  std::filesystem::path dir;
  core::VirtualClock clock{night_start()};
  actor::Executor ex{clock};
  actor::InProcessBus bus;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<ObservatoryActors> actors;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<actor::Client> client;
  devices::TelescopeDevices sci, spec;
};

TEST(ProxyChain, MountThroughLvmPwiLandsWithinTheBlindPointingError) {
  Chain c;
  devices::Mount& mount = *c.sci.mount;
  const core::SkyPosition target = icrs_at(140.0, 58.0, c.clock.now() + secs(20));
  auto slew = run(c.ex, c.clock, mount.goto_ra_dec_j2000(target));
  ASSERT_TRUE(*slew.value) << slew.value->error().brief();
  EXPECT_FALSE(c.tel("sci").mount->is_slewing());
  ASSERT_TRUE(*run(c.ex, c.clock, mount.wait_settled(0.4, 60.0)).value);
  auto st = run(c.ex, c.clock, mount.status());
  ASSERT_TRUE(*st.value) << st.value->error().brief();
  const devices::MountState& m = **st.value;
  EXPECT_TRUE(m.tracking);
  EXPECT_LT(sep_arcsec(m.j2000, target), 1.0);  // reported: on target (servo, round trip)
  EXPECT_LT(m.axis0.rms_error_arcsec, 0.4);
  auto truth = sim::TruthAccess::mount(*c.tel("sci").mount, c.clock.now());
  ASSERT_TRUE(truth);
  const double err = sep_arcsec(truth->true_j2000, target);
  EXPECT_GT(err, 10.0);         // the hidden misalignment: not on the target ...
  EXPECT_LT(err, 11.0 * 60.0);  // ... but within the 10' maximum (+1' drift while settling)

  devices::MountOffset off;
  off.ra_arcsec = 15.0;
  ASSERT_TRUE(*run(c.ex, c.clock, mount.offset(off)).value);
  EXPECT_NEAR(c.tel("sci").mount->status().offset_ra_arcsec, 15.0, 1e-9);

  auto dec = run(c.ex, c.clock,
                 mount.goto_ra_dec_j2000({core::Angle::from_hours(1), core::Angle::from_deg(95)}));
  EXPECT_EQ(dec.value->error().code, ErrorCode::kInvalidArgument);
  auto low = run(c.ex, c.clock, mount.goto_ra_dec_j2000(icrs_at(90.0, 10.0, c.clock.now())));
  ASSERT_FALSE(*low.value);
  EXPECT_EQ(low.value->error().code, ErrorCode::kOutOfRange) << low.value->error().message;
  EXPECT_TRUE(c.tel("sci").mount->status().is_tracking);  // still on the old target
}

TEST(ProxyChain, FocuserKMirrorAndFiberSelectorThroughLvmtan) {
  Chain c;
  auto foc = run(c.ex, c.clock, c.sci.focuser->move_absolute_dt(42.5));
  ASSERT_TRUE(*foc.value) << foc.value->error().brief();
  EXPECT_NEAR((*foc.value)->position_dt, 42.5, 1e-6);
  EXPECT_NEAR(c.tel("sci").focuser->position_dt(), 42.5, 1e-6);
  auto beyond = run(c.ex, c.clock, c.sci.focuser->move_absolute_dt(100.0));
  EXPECT_EQ(beyond.value->error().code, ErrorCode::kOutOfRange);
  EXPECT_NEAR(c.tel("sci").focuser->position_dt(), 42.5, 1e-6);

  const core::SkyPosition target = icrs_at(200.0, 65.0, c.clock.now() + secs(20));
  ASSERT_TRUE(*run(c.ex, c.clock, c.sci.mount->goto_ra_dec_j2000(target)).value);
  // From home (-135 deg) the derotation angle may lie more than 90 deg away; start near 0.
  auto km = run(c.ex, c.clock, c.sci.kmirror->move_absolute_deg(0.0));
  ASSERT_TRUE(*km.value) << km.value->error().brief();
  EXPECT_NEAR(c.tel("sci").kmirror->position_deg(), 0.0, 1e-4);
  auto slew = run(c.ex, c.clock, c.sci.kmirror->slew_start(target, 10.0));
  ASSERT_TRUE(slew.value && *slew.value) << (slew.value ? slew.value->error().brief() : "none");
  EXPECT_TRUE(c.tel("sci").kmirror->status().slewing);
  ASSERT_TRUE(*run(c.ex, c.clock, c.sci.kmirror->slew_stop()).value);
  EXPECT_FALSE(c.tel("sci").kmirror->status().slewing);

  auto fib = run(c.ex, c.clock, c.spec.fiber_selector->move_to("P2-3"));
  ASSERT_TRUE(*fib.value) << fib.value->error().brief();
  EXPECT_EQ((*fib.value)->named_position, "P2-3");
  EXPECT_EQ(c.tel("spec").fiber_selector->status().named_position, "P2-3");
  auto unknown = run(c.ex, c.clock, c.spec.fiber_selector->move_to("P7-7"));
  EXPECT_EQ(unknown.value->error().code, ErrorCode::kNotFound);
}

TEST(ProxyChain, BothCamerasThroughLvmcamAsOneExpose) {
  Chain c;
  std::optional<core::Result<devices::Frame>> east, west;
  core::TimePoint east_end{};
  const core::TimePoint t0 = c.clock.now();
  for (auto [cam, out] : {std::pair{c.sci.cameras[0], &east}, {c.sci.cameras[1], &west}})
    asio::co_spawn(
        c.ex.io(),
        [&, cam = cam, out = out]() -> asio::awaitable<void> {
          auto op = cam->expose({3.0, devices::ImageType::kObject});
          *out = co_await std::move(op);
          if (out == &east) east_end = c.clock.now();
        },
        asio::detached);
  for (int i = 0; i < 30 && !(east && west); ++i)
    c.ex.run_virtual(c.clock, c.clock.now() + secs(1));
  ASSERT_TRUE(east && *east) << (east ? east->error().brief() : "none");
  ASSERT_TRUE(west && *west) << (west ? west->error().brief() : "none");
  // 3 s exposure + 0.5 s read-out (+ the file write, no virtual time).
  EXPECT_NEAR(seconds_between(t0, east_end), 3.5, 1e-3);
  const devices::Frame& f = **east;
  EXPECT_EQ(f.image.width(), 1600);
  EXPECT_EQ(f.image.height(), 1100);
  EXPECT_DOUBLE_EQ(f.exptime_s, 3.0);
  EXPECT_FALSE(f.filename.empty());
  EXPECT_EQ((*west)->camera, "west");
}

}  // namespace
}  // namespace lvmagp::sim_devices
