// The pointing run against the lco world's mount: a hidden misalignment of a few arcminutes
// (polar axis, collimation, mirror tilts, flexure from the gravity vector in each mirror cell)
// and 2" of non-repeatable pointing per slew. The truth is where the beam really goes.
#include "agp/pointing_run.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sim/truth.hpp"
#include "sim_unit_fixture.hpp"

namespace lvmagp::agp {
namespace {

using sim::simtest::icrs_at;
using sim::simtest::secs;
using sim_devices::testutil::run;

sim::SimulatedObservatoryOptions lco(std::uint64_t seed) {
  auto o = sim::world_preset("lco");
  EXPECT_TRUE(o);
  o->seed = seed;
  return *o;
}

double true_error_arcsec(testutil::SimUnit& f, core::SkyPosition target) {
  auto t = sim::TruthAccess::mount(*f.sim->mount, f.clock.now());
  EXPECT_TRUE(t);
  return t ? core::separation(t->true_j2000.ra, t->true_j2000.dec, target.ra, target.dec).arcsec()
           : 1e9;
}

TEST(PointingRun, FifteenStarsTakeTheBlindPointingFromArcminutesToArcseconds) {
  testutil::SimUnit f(lco(5));
  PointingRunRequest r;
  r.stars = 15;
  r.validation = 6;
  auto out = run(f.ex, f.clock, pointing_run(*f.unit, r), 4 * 3600.0);
  ASSERT_TRUE(out.value && *out.value) << (out.value ? out.value->error().brief() : "");
  const PointingRunResult& p = **out.value;
  int solved = 0;
  for (const PointingVisit& v : p.points) solved += v.solved;
  EXPECT_EQ(solved, 15);
  EXPECT_EQ(p.mount_model.num_points_total, 15);
  EXPECT_GT(p.rms_before_arcsec, 60.0);  // blind: arcminutes
  EXPECT_LT(p.rms_after_arcsec, 10.0);
  ASSERT_EQ(p.fit.report.size(), static_cast<std::size_t>(control::PointingTerms::kCount));
  EXPECT_GT(p.mount_model.rms_error_arcsec, 0.0);
  // Measured by the guider with the model in use, and the truth after a fresh slew.
  EXPECT_LT(p.validation_rms_arcsec, 15.0);
  EXPECT_GE(p.validation.size(), 6u);
  const core::SkyPosition target = icrs_at(250, 55, f.clock.now() + secs(20));
  auto go = run(f.ex, f.clock, f.unit->devices().mount->goto_ra_dec_j2000(target), 300.0);
  ASSERT_TRUE(go.value && *go.value);
  f.clock.advance_by(secs(15));
  EXPECT_LT(true_error_arcsec(f, target), 20.0);
}

// Learning on the night: each acquisition's first solve after its slew is a model point, so
// with no pointing run the blind error of later fields falls from arcminutes to arcseconds.
TEST(PointingRun, AcquisitionsAloneTeachTheMountItsPointing) {
  testutil::SimUnit f(lco(6));
  PointingRunRequest spiral;
  std::vector<double> first_errors;
  for (int i = 0; i < 20; ++i) {
    const auto [az, alt] = pointing_target_altaz(spiral, i);
    AcquireRequest a;
    a.target = icrs_at(az, alt, f.clock.now() + secs(20));
    a.tolerance_arcsec = 3600.0;  // the first solve is all this needs
    a.drift_exposures = 1;
    auto acq = run(f.ex, f.clock, f.unit->acquire(a), 600.0);
    if (!acq.value || !*acq.value) continue;  // beyond an axis limit
    ASSERT_FALSE((*acq.value)->steps.empty());
    first_errors.push_back((*acq.value)->steps.front().error_arcsec);
  }
  ASSERT_GE(first_errors.size(), 18u);
  auto st = run(f.ex, f.clock, f.unit->devices().mount->status(), 60.0);
  ASSERT_TRUE(st.value && *st.value);
  EXPECT_EQ((*st.value)->model.num_points_total, static_cast<int>(first_errors.size()));
  for (std::size_t i = 0; i < 3; ++i) EXPECT_GT(first_errors[i], 60.0) << i;  // blind
  for (std::size_t i = first_errors.size() - 4; i < first_errors.size(); ++i)
    EXPECT_LT(first_errors[i], 20.0) << i;
}

// The rule by hand: a solved first step is learnt; an unsolved one, a later one, one with few
// stars, or an outlier against a model of enough points (here 6 x 3" = 18" < the 30" floor) is not.
TEST(PointingRun, TheLearningRuleRefusesOutliersOnceThereIsAModel) {
  LearnPointingOptions o;
  AcquisitionStep s;
  s.field.solved = true;
  s.field.n_matched = 50;
  s.error_arcsec = 200.0;
  EXPECT_TRUE(acquisition_learns_pointing(s, 0, 0.0, o));    // blind: 200" is normal
  EXPECT_FALSE(acquisition_learns_pointing(s, 12, 3.0, o));  // with a model: an outlier
  s.error_arcsec = 25.0;
  EXPECT_TRUE(acquisition_learns_pointing(s, 12, 3.0, o));
  EXPECT_TRUE(acquisition_learns_pointing(s, 11, 3.0, o));  // too few points to judge by
  s.error_arcsec = 1000.0;
  EXPECT_FALSE(acquisition_learns_pointing(s, 0, 0.0, o));  // past any blind error: a false solve
  s.error_arcsec = 25.0;
  AcquisitionStep later = s;
  later.iteration = 1;
  EXPECT_FALSE(acquisition_learns_pointing(later, 0, 0.0, o));  // after an offset
  AcquisitionStep few = s;
  few.field.n_matched = 5;
  EXPECT_FALSE(acquisition_learns_pointing(few, 0, 0.0, o));
  AcquisitionStep unsolved = s;
  unsolved.field.solved = false;
  EXPECT_FALSE(acquisition_learns_pointing(unsolved, 0, 0.0, o));
  o.enabled = false;
  EXPECT_FALSE(acquisition_learns_pointing(s, 0, 0.0, o));
  o = {};
  o.min_model_points = 3;
  EXPECT_FALSE(o.validate());
}

TEST(PointingRun, BadRequestsAreRefusedBeforeAnythingMoves) {
  testutil::SimUnit f(lco(5));
  using Change = void (*)(PointingRunRequest&);
  for (Change bad :
       std::initializer_list<Change>{[](PointingRunRequest& r) { r.stars = 3; },
                                     [](PointingRunRequest& r) { r.validation = -1; },
                                     [](PointingRunRequest& r) { r.exptime_s = 0.0; },
                                     [](PointingRunRequest& r) { r.min_altitude_deg = 10.0; },
                                     [](PointingRunRequest& r) { r.max_altitude_deg = 89.0; }}) {
    PointingRunRequest r;
    bad(r);
    auto out = run(f.ex, f.clock, pointing_run(*f.unit, r), 60.0);
    ASSERT_TRUE(out.value);
    ASSERT_FALSE(*out.value);
    EXPECT_EQ(out.value->error().code, core::ErrorCode::kInvalidArgument);
  }
  auto st = run(f.ex, f.clock, f.unit->devices().mount->status(), 60.0);
  ASSERT_TRUE(st.value && *st.value);
  EXPECT_FALSE((*st.value)->slewing);
  EXPECT_EQ((*st.value)->model.num_points_total, 0);
}

TEST(PointingRun, TheSpiralSpreadsTargetsOverTheRequestedAltitudes) {
  PointingRunRequest r;
  double lo = 90, hi = 0;
  int north = 0, south = 0;
  for (int i = 0; i < 30; ++i) {
    const auto [az, alt] = pointing_target_altaz(r, i);
    EXPECT_GE(az, 0.0);
    EXPECT_LT(az, 360.0);
    lo = std::min(lo, alt);
    hi = std::max(hi, alt);
    (std::cos(az * M_PI / 180.0) > 0 ? north : south)++;
  }
  EXPECT_GE(lo, r.min_altitude_deg);
  EXPECT_LE(hi, r.max_altitude_deg);
  EXPECT_LT(lo, 35.0);
  EXPECT_GT(hi, 75.0);
  EXPECT_GE(std::min(north, south), 12);
}

}  // namespace
}  // namespace lvmagp::agp
