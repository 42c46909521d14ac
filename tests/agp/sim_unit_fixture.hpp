// A TelescopeUnit over the simulated observatory on a virtual clock, for the autofocus and guider
// actor tests: the unit sees frames and device status only; the tests may read the truth.
#pragma once

#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "../sim_devices/sim_devices_test_util.hpp"
#include "agp/telescope_unit.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/solver.hpp"
#include "sim_devices/sim_drivers.hpp"

namespace lvmagp::agp::testutil {

struct SimUnit {
  explicit SimUnit(sim::SimulatedObservatoryOptions o = {}, std::string tel = "sci")
      : clock(sim_devices::testutil::night_start()), ex(clock), name(std::move(tel)) {
    auto cat = astrometry::SyntheticCatalog::create({});
    EXPECT_TRUE(cat);
    catalog = *cat;
    auto ob =
        sim::SimulatedObservatory::create(core::default_observatory_config(), o, clock, catalog);
    EXPECT_TRUE(ob) << (ob ? "" : ob.error().brief());
    obs = std::move(*ob);
    auto d = sim_devices::make_sim_devices(*obs, ex, name);
    EXPECT_TRUE(d);
    auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
    EXPECT_TRUE(solver);
    auto u = TelescopeUnit::create(std::move(*d), obs->config(), ex, *solver, catalog);
    EXPECT_TRUE(u) << (u ? "" : u.error().brief());
    unit = std::move(*u);
    sim = *obs->telescope(name);
  }
  // Points at `target` and derotates it (no acquisition: focus needs stars, not an exact
  // pointing; without derotation stars 30' off axis would trail by ~1" in 10 s).
  void point(core::SkyPosition target) {
    using sim_devices::testutil::run;
    auto g = run(ex, clock, unit->devices().mount->goto_ra_dec_j2000(target), 300.0);
    ASSERT_TRUE(g.value && *g.value) << g.value->error().brief();
    if (!unit->devices().kmirror) return;
    auto k = run(ex, clock, unit->devices().kmirror->slew_start(target, 0.0), 300.0);
    ASSERT_TRUE(k.value && *k.value) << k.value->error().brief();
  }
  double focuser_dt() {
    auto r = sim_devices::testutil::run(ex, clock, unit->devices().focuser->status());
    EXPECT_TRUE(r.value && *r.value);
    return (*r.value)->position_dt;
  }

  core::VirtualClock clock;
  actor::Executor ex;
  std::string name;
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<TelescopeUnit> unit;
  sim::TelescopeSim* sim = nullptr;
};

}  // namespace lvmagp::agp::testutil
