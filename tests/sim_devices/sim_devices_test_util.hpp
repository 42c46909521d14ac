// Helpers shared by the device tests: a fixed night at LCO, targets placed by alt/az, a
// simulated observatory and a way to run one device coroutine to its end in virtual time.
#pragma once

#include <chrono>
#include <exception>
#include <memory>
#include <optional>

#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "../sim/sim_test_util.hpp"
#include "actor/executor.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "core/angle.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim_devices::testutil {

// The night at LCO and the alt/az targets of the simulator tests.
using sim::simtest::icrs_at;
using sim::simtest::night_start;
using sim::simtest::secs;

inline double seconds_between(core::TimePoint a, core::TimePoint b) {
  return std::chrono::duration<double>(b - a).count();
}

inline double sep_arcsec(const core::SkyPosition& a, const core::SkyPosition& b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

inline std::unique_ptr<sim::SimulatedObservatory> make_observatory(
    core::Clock& clock, const sim::SimulatedObservatoryOptions& options = {}) {
  auto catalog = astrometry::SyntheticCatalog::create({});
  EXPECT_TRUE(catalog);
  auto obs = sim::SimulatedObservatory::create(core::default_observatory_config(), options, clock,
                                               *catalog);
  EXPECT_TRUE(obs) << (obs ? "" : obs.error().brief());
  return std::move(*obs);
}

// The outcome of one coroutine run in virtual time: its value and when it ended.
template <typename T>
struct Ran {
  std::optional<T> value;
  core::TimePoint ended{};
  std::size_t events = 0;  // handlers and clock timers run_virtual ran meanwhile
};

// Spawns `op` on `ex` and advances `clock` until it has ended (at most `limit_s` of virtual
// time, in steps of `step_s`, so that endless device timers such as a K-mirror trajectory do not
// keep run_virtual going).
template <typename T>
Ran<T> run(actor::Executor& ex, core::VirtualClock& clock, asio::awaitable<T> op,
           double limit_s = 600.0, double step_s = 1.0) {
  Ran<T> ran;
  bool done = false;
  asio::co_spawn(ex.io(), std::move(op), [&](std::exception_ptr e, T v) {
    EXPECT_FALSE(e);
    ran.value = std::move(v);
    ran.ended = clock.now();
    done = true;
  });
  const core::TimePoint limit = clock.now() + secs(limit_s);
  ran.events += ex.poll();
  while (!done && clock.now() < limit) {
    const core::TimePoint before = clock.now();
    const std::size_t n = ex.run_virtual(clock, before + secs(step_s));
    ran.events += n;
    if (n == 0 && clock.now() == before) break;  // nothing pending: it can never end
  }
  EXPECT_TRUE(done) << "the device call did not end within " << limit_s << " s of virtual time";
  return ran;
}

}  // namespace lvmagp::sim_devices::testutil
