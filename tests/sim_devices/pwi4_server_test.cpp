// The PWI4 HTTP API end to end: devices::Pwi4Mount (the real mount driver) against
// sim_devices::Pwi4Server (a sim::MountSim behind cpp-httplib on an ephemeral loopback port), on a
// ScaledClock running 40 times faster than real time. The server posts every request into the
// same Executor the client's coroutines run on, so these tests also show that the client never
// blocks the Executor thread with its HTTP calls (if it did, every request would wait for itself
// and end as 503 after the server's reply time-out).
#include "sim_devices/pwi4_server.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <thread>

#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "../support/run_on_thread.hpp"
#include "devices/pwi4_mount.hpp"
#include "sim/truth.hpp"
#include "sim_devices_test_util.hpp"

namespace lvmagp::sim_devices {
namespace {

using core::ErrorCode;
using testutil::icrs_at;
using testutil::night_start;
using testutil::secs;
using testutil::sep_arcsec;

class Pwi4World {
 public:
  Pwi4World() {
    auto m = sim::MountSim::create(sim::MountOptions{}, core::lco(), clock, 7);
    EXPECT_TRUE(m);
    mount.emplace(std::move(*m));
    runner = std::thread([this] { ex.run(); });
    auto s = Pwi4Server::start({}, *mount, ex);
    EXPECT_TRUE(s) << (s ? "" : s.error().brief());
    server = std::move(*s);
    devices::Pwi4Options o;
    o.host = "127.0.0.1";
    o.port = server->port();
    auto c = devices::Pwi4Mount::create(o, ex);
    EXPECT_TRUE(c);
    client = std::move(*c);
  }
  ~Pwi4World() {
    server->stop();
    on_executor([this] {
      client.reset();  // the driver belongs to the executor thread
      return 0;
    });
    ex.stop();
    runner.join();
  }

  // Runs `op` on the executor thread and waits (real time, at most 60 s) for its result.
  template <typename T>
  T run(asio::awaitable<T> op) {
    return actor::testing::run_on_thread(ex, std::move(op), std::chrono::seconds(60));
  }
  // Runs `fn` on the executor thread (where the MountSim may be read) and returns its value.
  template <typename F>
  auto on_executor(F fn) -> decltype(fn()) {
    auto promise = std::make_shared<std::promise<decltype(fn())>>();
    auto future = promise->get_future();
    ex.post([fn, promise] { promise->set_value(fn()); });
    return future.get();
  }

  core::ScaledClock clock{night_start(), 40.0};
  actor::Executor ex{clock};
  std::optional<sim::MountSim> mount;
  std::thread runner;
  std::unique_ptr<Pwi4Server> server;
  std::unique_ptr<devices::Pwi4Mount> client;
};

TEST(Pwi4Reply, ParsesKeyValueLines) {
  auto r = devices::parse_pwi4_reply("mount.is_slewing=false\r\nsite.name=a=b\n\nx=\n");
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_EQ(r->size(), 3u);
  EXPECT_EQ(r->at("mount.is_slewing"), "false");
  EXPECT_EQ(r->at("site.name"), "a=b");  // split at the first '='
  EXPECT_EQ(r->at("x"), "");
  auto bad = devices::parse_pwi4_reply("a=1\nno value here\n");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kParse);
  EXPECT_NE(bad.error().message.find("line 2"), std::string::npos);
  auto st = devices::pwi4_mount_state({{"mount.ra_j2000_hours", "twelve"}});
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("mount.ra_j2000_hours=twelve"), std::string::npos);
  devices::Pwi4Options o;
  o.port = 0;
  EXPECT_FALSE(o.validate());
}

TEST(Pwi4Server, StatusOverHttpIsTheSimulatorsStatus) {
  Pwi4World w;
  auto st = w.run(w.client->status());
  ASSERT_TRUE(st) << st.error().brief();
  // Idle and not tracking: the axes stand still, so alt/az and axis angles are exact
  // (shortest round-trip numbers in the reply).
  const sim::MountStatus truth = w.on_executor([&] { return w.mount->status(); });
  EXPECT_TRUE(st->connected);
  EXPECT_FALSE(st->slewing);
  EXPECT_FALSE(st->tracking);
  EXPECT_NEAR(st->altitude.deg(), truth.altitude.deg(), 1e-9);
  EXPECT_NEAR(st->azimuth.deg(), truth.azimuth.wrap_0_360().deg(), 1e-9);
  EXPECT_DOUBLE_EQ(st->axis0.position_deg, truth.axis0.position.deg());
  EXPECT_DOUBLE_EQ(st->axis1.position_deg, truth.axis1.position.deg());
  EXPECT_TRUE(st->axis0.enabled && st->axis1.enabled);
}

TEST(Pwi4Server, GotoTracksTheTargetAndOffsetsAccumulate) {
  Pwi4World w;
  const core::SkyPosition target = icrs_at(150.0, 60.0, w.clock.now() + secs(30));
  core::Status s = w.run(w.client->goto_ra_dec_j2000(target));
  ASSERT_TRUE(s) << s.error().brief();
  EXPECT_FALSE(w.on_executor([&] { return w.mount->is_slewing(); }));
  ASSERT_TRUE(w.run(w.client->wait_settled(0.4, 60.0)));
  auto st = w.run(w.client->status());
  ASSERT_TRUE(st);
  EXPECT_TRUE(st->tracking);
  // Reported position on the target (1": settled servo error, refraction round trip).
  EXPECT_LT(sep_arcsec(st->j2000, target), 1.0);
  EXPECT_LT(st->axis0.rms_error_arcsec, 0.4);

  devices::MountOffset off;
  off.ra_arcsec = 20.0;
  off.dec_arcsec = -10.0;
  off.timeout_s = 60.0;
  ASSERT_TRUE(w.run(w.client->offset(off)));
  ASSERT_TRUE(w.run(w.client->offset(off)));
  st = w.run(w.client->status());
  ASSERT_TRUE(st);
  EXPECT_DOUBLE_EQ(st->offset_ra_arcsec, 40.0);  // mount.offsets.ra_arcsec.total
  EXPECT_DOUBLE_EQ(st->offset_dec_arcsec, -20.0);
  EXPECT_LT(st->axis1.rms_error_arcsec, 0.4);  // the offset waited for the settle
  const sim::MountStatus truth = w.on_executor([&] { return w.mount->status(); });
  EXPECT_DOUBLE_EQ(truth.offset_ra_arcsec, 40.0);

  ASSERT_TRUE(w.run(w.client->set_tracking(false)));
  EXPECT_FALSE(w.on_executor([&] { return w.mount->status().is_tracking; }));
  ASSERT_TRUE(w.run(w.client->park()));
  st = w.run(w.client->status());
  ASSERT_TRUE(st);
  EXPECT_FALSE(st->slewing);
  // PWI4 park at LVM: alt 30, az 180 (0.1 deg: refraction raises the reported altitude ~0.03).
  EXPECT_NEAR(st->altitude.deg(), 30.0, 0.1);
  EXPECT_NEAR(st->azimuth.deg(), 180.0, 0.1);
}

// PWI4's own pointing model through /mount/model/...: points at 14 places over the sky, each
// with the place the mount's truth says it saw, give a model (its rms in mount.model), which then
// takes the mount's blind error from arcminutes to arcseconds; a bad index is a 500 naming it and
// changes nothing; clearing takes the model away.
TEST(Pwi4Server, PointsGoToPwi4sOwnModelWhichCorrectsTheNextSlew) {
  Pwi4World w;
  auto point_at = [&](double az, double alt) -> double {
    const core::SkyPosition target = icrs_at(az, alt, w.clock.now() + secs(30));
    EXPECT_TRUE(w.run(w.client->goto_ra_dec_j2000(target)));
    EXPECT_TRUE(w.run(w.client->wait_settled(0.4, 60.0)));
    const auto truth =
        w.on_executor([&] { return sim::TruthAccess::mount(*w.mount, w.clock.now()); });
    EXPECT_TRUE(truth);
    return truth ? sep_arcsec(truth->true_j2000, target) : 1e9;
  };
  std::vector<std::pair<double, double>> places;  // a golden-angle spiral, altitudes 30-80 deg
  for (int i = 0; i < 14; ++i)
    places.emplace_back(std::fmod(137.508 * i, 360.0), 30.0 + 50.0 * std::fmod(0.618 * i, 1.0));
  double blind = 0.0;
  for (auto [az, alt] : places) {
    blind = std::max(blind, point_at(az, alt));
    const auto truth =
        w.on_executor([&] { return sim::TruthAccess::mount(*w.mount, w.clock.now()); });
    ASSERT_TRUE(truth);
    auto m = w.run(w.client->model_add_point(truth->true_j2000));
    ASSERT_TRUE(m) << m.error().brief();
  }
  EXPECT_GT(blind, 60.0);
  auto st = w.run(w.client->status());
  ASSERT_TRUE(st);
  EXPECT_EQ(st->model.num_points_total, 14);
  EXPECT_EQ(st->model.num_points_enabled, 14);
  EXPECT_GT(st->model.rms_error_arcsec, 0.0);
  EXPECT_LT(point_at(140, 50), 20.0);  // the model in use

  auto bad = w.run(w.client->model_set_enabled({1, 99}, false));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("point 99 does not exist"), std::string::npos)
      << bad.error().message;
  auto dis = w.run(w.client->model_set_enabled({0, 1}, false));
  ASSERT_TRUE(dis);
  EXPECT_EQ(dis->num_points_enabled, 12);
  auto del = w.run(w.client->model_delete_points({13}));
  ASSERT_TRUE(del);
  EXPECT_EQ(del->num_points_total, 13);
  // /mount/model/save and /load ?filename=: the file is on the PWI4 machine (here, this one).
  const std::string file =
      (std::filesystem::temp_directory_path() / "lvmagp-pwi4-server-test.model").string();
  auto saved = w.run(w.client->model_save(file));
  ASSERT_TRUE(saved) << saved.error().brief();
  EXPECT_EQ(saved->filename, file);
  auto clear = w.run(w.client->model_clear());
  ASSERT_TRUE(clear);
  EXPECT_EQ(clear->num_points_total, 0);
  EXPECT_EQ(clear->rms_error_arcsec, 0.0);
  EXPECT_GT(point_at(140, 50), 60.0);  // blind again
  auto missing = w.run(w.client->model_load(file + ".missing"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find(".missing"), std::string::npos) << missing.error().message;
  auto loaded = w.run(w.client->model_load(file));
  ASSERT_TRUE(loaded) << loaded.error().brief();
  EXPECT_EQ(loaded->num_points_total, 13);
  EXPECT_EQ(loaded->num_points_enabled, 11);
  EXPECT_EQ(loaded->filename, file);
  EXPECT_LT(point_at(140, 50), 20.0);  // the loaded model in use
  std::filesystem::remove(file);
}

TEST(Pwi4Server, ErrorsBecomeClearCoreErrors) {
  Pwi4World w;
  const std::size_t before = w.server->requests();
  core::Status dec = w.run(
      w.client->goto_ra_dec_j2000({core::Angle::from_hours(2.0), core::Angle::from_deg(95.0)}));
  ASSERT_FALSE(dec);
  EXPECT_EQ(dec.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(w.server->requests(), before);  // refused before sending

  // Below the altitude limit: the simulator refuses, the server answers 500 with its message.
  const core::SkyPosition low = icrs_at(90.0, 10.0, w.clock.now());
  core::Status below = w.run(w.client->goto_ra_dec_j2000(low));
  ASSERT_FALSE(below);
  EXPECT_EQ(below.error().code, ErrorCode::kOutOfRange) << below.error().message;
  EXPECT_NE(below.error().message.find("HTTP 500"), std::string::npos) << below.error().message;
  EXPECT_FALSE(w.on_executor([&] { return w.mount->is_slewing(); }));  // nothing moved

  auto missing = w.run(w.client->get("/mount/warp_drive", {}));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("Command not found"), std::string::npos);

  auto bad =
      w.run(w.client->get("/mount/goto_ra_dec_j2000", {{"ra_hours", "abc"}, {"dec_degs", "-30"}}));
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("HTTP 400"), std::string::npos);

  // Nobody listening any more: a connection failure naming host:port.
  w.server->stop();
  auto gone = w.run(w.client->status());
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(gone.error().message.find("127.0.0.1:" + std::to_string(w.server->port())),
            std::string::npos)
      << gone.error().message;
}

}  // namespace
}  // namespace lvmagp::sim_devices
