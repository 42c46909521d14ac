// The guide loop's and the acquisition's rules, one test each, on the pure steps of
// agp/guide.hpp and agp/acquisition.hpp (no devices, no clock: frames are hand-made matches).
#include "agp/guide.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace {

using namespace lvmagp;
using agp::CameraMatches;
using agp::GuideMeasurement;
using agp::GuideMode;
using agp::GuideRequest;
using agp::GuideState;

const core::TimePoint kT0 = core::TimePoint{} + std::chrono::hours(500000);

core::TimePoint at(double s) {
  return kT0 + std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

core::SkyPosition sky(double ra, double dec) {
  return {core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
}

struct Loop {
  std::vector<optics::CameraPlacement> placements{*optics::lvm_camera_placement("sci", "east"),
                                                  *optics::lvm_camera_placement("sci", "west")};
  GuideRequest request;
  agp::GuideContext context;
  std::optional<GuideState> state;

  explicit Loop(GuideMode mode = GuideMode::kFull) {
    request.target = sky(83.8, -5.4);
    request.mode = mode;
    context.placements = placements;
    context.has_kmirror = true;
    state.emplace(request, context.options, std::array<double, 2>{2501.0, 1001.0},
                  placements.size());
    state->need_acquire = false;
    state->have_reference = true;
    state->full_frame_orientation.scale_arcsec_per_px = 1.0;
  }
  GuideMeasurement measured(double ra, double dec, double pa = 0.0) const {
    GuideMeasurement m;
    m.measured = true;
    m.ra_arcsec = ra;
    m.dec_arcsec = dec;
    m.pa_deg = pa;
    m.rotation_fitted = true;
    return m;
  }
  agp::GuidePlan plan(const GuideMeasurement& m, double frame_start_s, double now_s,
                      bool corrections = true) {
    return agp::guide_plan(*state, context, request, m, at(frame_start_s), at(now_s), corrections);
  }
};

TEST(GuideSteps, AnErrorAboveTheRevertThresholdReacquiresAndSendsNothing) {
  Loop loop;
  const auto over = loop.plan(loop.measured(1.5, 1.5), 0, 5);  // 2.12" > 2"
  EXPECT_TRUE(over.revert);
  EXPECT_FALSE(over.send_offset);
  EXPECT_FALSE(over.send_pa);
  EXPECT_NE(over.note.find("reverting to acquisition"), std::string::npos);
  Loop under;
  const auto ok = under.plan(under.measured(1.4, 1.4), 0, 5);  // 1.98"
  EXPECT_FALSE(ok.revert);
  EXPECT_TRUE(ok.send_offset);
}

TEST(GuideSteps, PaperModeNeverRevertsAndSkipsCorrectionsBelowTheThreshold) {
  Loop loop(GuideMode::kPaper);
  const auto big = loop.plan(loop.measured(10.0, 0.0), 0, 5);
  EXPECT_FALSE(big.revert);
  EXPECT_TRUE(big.send_offset);
  Loop small(GuideMode::kPaper);
  // 0.2" at 1"/px is below min_correction_px 0.3: no offset, and the PID keeps no history.
  const auto s = small.plan(small.measured(0.2, 0.0), 0, 5);
  EXPECT_FALSE(s.send_offset);
  EXPECT_FALSE(small.state->pid_ra.has_previous());
}

TEST(GuideSteps, TheCorrectionIsTheGainTimesTheErrorLedToTheNextFrame) {
  Loop loop;
  agp::AcquisitionResult acq;
  acq.drift_arcsec_per_s = std::array<double, 2>{0.1, -0.05};
  agp::guide_acquired(*loop.state, acq);
  // Frame 0-5 s: mid 2.5 s. No cycle yet: the next frame's middle is now (5 s) + 1 s settling +
  // 2.5 s, 6 s after this one's; Kp 0.99.
  const auto p = loop.plan(loop.measured(1.0, 0.5), 0, 5);
  ASSERT_TRUE(p.send_offset);
  EXPECT_NEAR(p.ra_arcsec, 0.99 * (1.0 + 0.1 * 6.0), 1e-9);
  EXPECT_NEAR(p.dec_arcsec, 0.99 * (0.5 - 0.05 * 6.0), 1e-9);
  agp::GuideIteration gi;
  agp::guide_offset_applied(*loop.state, p, core::ok(), 0, 0, gi);
  EXPECT_TRUE(gi.corrected);
  // Next frame 5.5-10.5 s: a cycle of 5.5 s is known; the drift estimator subtracts the sent
  // correction from its pair: measured (0.2, 0) after sending p leaves a velocity smoothed at 0.3.
  const auto q = loop.plan(loop.measured(0.2, 0.0), 5.5, 10.5);
  ASSERT_TRUE(q.send_offset);
  const double v_pair = (0.2 - (1.0 - p.ra_arcsec)) / 5.5;
  const double v = 0.7 * 0.1 + 0.3 * v_pair;
  EXPECT_NEAR(q.ra_arcsec, 0.99 * (0.2 + v * 5.5), 1e-9);
}

TEST(GuideSteps, TheFirstFrameAfterAnAcquisitionMeasuresItsOwnVelocity) {
  Loop loop;
  agp::AcquisitionResult acq;
  // The acquisition's fit took 0.18"/s across its long first offset; its last exposure (mid
  // -3.5 s, nothing sent after it) and the first guide frame (mid 2.5 s) agree.
  acq.drift_arcsec_per_s = std::array<double, 2>{0.18, 0.0};
  acq.last_measurement = agp::AcquisitionResult::LastMeasurement{at(-3.5), {-0.56, 0.05}, {0, 0}};
  agp::guide_acquired(*loop.state, acq);
  const auto p = loop.plan(loop.measured(-0.5, 0.05), 0, 5);
  ASSERT_TRUE(p.send_offset);
  // The pair's velocity is 0.01"/s; the next frame's middle is still a first cycle (now + 1 s
  // settling + 2.5 s), 6 s on: the acquisition's exposure 6 s before is no guide cycle.
  EXPECT_NEAR(p.ra_arcsec, 0.99 * (-0.5 + 0.01 * 6.0), 1e-9);
  EXPECT_NEAR(p.dec_arcsec, 0.99 * 0.05, 1e-9);
  // With the seed alone the correction would have gone the other way.
  EXPECT_LT(p.ra_arcsec, 0.0);
  EXPECT_GT(-0.5 + 0.18 * 6.0, 0.0);
}

TEST(GuideSteps, AReacquisitionADeviceFailedIsRetriedWithABackOffThenSlews) {
  Loop loop;
  agp::GuideLoopOptions o;
  o.max_device_retries = 4;
  o.retry_backoff_max_exptimes = 4.0;
  loop.state->summary.iterations = 5;  // guiding for a while
  EXPECT_FALSE(agp::guide_reacquire_request(*loop.state, loop.request, o).slew);
  const core::Error gone{core::ErrorCode::kUnavailable, "mount sci is not connected"};
  std::vector<double> waits;
  while (auto w = agp::guide_retry_after(*loop.state, o, gone)) waits.push_back(*w);
  // 5 s exposures: 1, 2, 4, then 4 exposure times (the cap); then the guide ends.
  EXPECT_EQ(waits, (std::vector<double>{5.0, 10.0, 20.0, 20.0}));
  // The next re-acquisition slews to the target again (the mount forgot it).
  EXPECT_TRUE(agp::guide_reacquire_request(*loop.state, loop.request, o).slew);
  agp::guide_acquired(*loop.state, agp::AcquisitionResult{});
  EXPECT_EQ(loop.state->device_failures_in_a_row, 0);
  EXPECT_FALSE(agp::guide_reacquire_request(*loop.state, loop.request, o).slew);
  // Not a device's fault: no retry.
  EXPECT_FALSE(agp::guide_retry_after(*loop.state, o, {core::ErrorCode::kNotConverged, "lost"}));
  EXPECT_TRUE(agp::guide_retry_after(*loop.state, o, {core::ErrorCode::kTimeout, "hung"}));
  o.max_device_retries = -1;
  EXPECT_NE(o.validate().error().message.find("max_device_retries"), std::string::npos);
}

// After a device failed a re-acquisition, a guide with a reference re-points instead (full mode
// only); the re-pointing keeps the reference and the PIDs, ends the failures, and its first frame
// is one after a gap: an error past the revert threshold within ten times it is corrected.
TEST(GuideSteps, AfterADeviceFailureAGuideWithAReferenceRePointsAndCatchesUp) {
  Loop loop;
  agp::GuideLoopOptions o;
  loop.state->summary.iterations = 40;
  EXPECT_FALSE(agp::guide_may_repoint(*loop.state, loop.request));  // no failure yet
  ASSERT_TRUE(agp::guide_retry_after(*loop.state, o, {core::ErrorCode::kUnavailable, "gone"}));
  EXPECT_TRUE(agp::guide_may_repoint(*loop.state, loop.request));
  Loop paper(GuideMode::kPaper);
  paper.state->device_failures_in_a_row = 1;
  EXPECT_FALSE(agp::guide_may_repoint(*paper.state, paper.request));
  Loop unset;
  unset.state->device_failures_in_a_row = 1;
  unset.state->have_reference = false;  // the failure came before any reference
  EXPECT_FALSE(agp::guide_may_repoint(*unset.state, unset.request));

  loop.state->need_acquire = true;
  agp::guide_repointed(*loop.state, {-247.6, 141.4}, 0.426);
  EXPECT_EQ(loop.state->device_failures_in_a_row, 0);
  EXPECT_FALSE(loop.state->need_acquire);
  EXPECT_TRUE(loop.state->have_reference);
  EXPECT_EQ(loop.state->summary.reacquisitions, 1u);
  EXPECT_NE(loop.state->next_note.find("(-247.6\", 141.4\", K-mirror 0.426 deg)"),
            std::string::npos)
      << loop.state->next_note;
  const auto caught = loop.plan(loop.measured(4.4, 0.5), 100, 105.5);
  EXPECT_FALSE(caught.revert) << caught.note;
  EXPECT_TRUE(caught.send_offset);
  EXPECT_TRUE(loop.plan(loop.measured(4.4, 0.5), 106, 111.5).revert);  // the next frame: no gap
  o.device_probe_s = 0.0;
  EXPECT_NE(o.validate().error().message.find("device_probe_s"), std::string::npos);
}

TEST(GuideSteps, ThePaIsCorrectedAboveTheDeadbandOnlyOnceTheLastTurnSettled) {
  Loop loop;
  loop.request.pa_deadband_deg = 0.002;
  EXPECT_FALSE(loop.plan(loop.measured(0.1, 0.1, 0.0015), 0, 5).send_pa);
  const auto p = loop.plan(loop.measured(0.1, 0.1, 0.01), 5.5, 10.5);
  ASSERT_TRUE(p.send_pa);
  EXPECT_NEAR(p.pa_deg, 0.9 * 0.01, 1e-12);  // rotation Kp 0.9, no integral
  agp::GuideIteration gi;
  agp::guide_pa_applied(*loop.state, core::Result<double>(-p.pa_deg), at(10.6), 4.0, gi);
  EXPECT_DOUBLE_EQ(gi.correction_pa_deg, -p.pa_deg);
  // A frame started before 14.6 s still sees the old PA error: no second turn.
  EXPECT_FALSE(loop.plan(loop.measured(0.1, 0.1, 0.01), 11.0, 16.0).send_pa);
  EXPECT_TRUE(loop.plan(loop.measured(0.1, 0.1, 0.01), 16.5, 21.5).send_pa);
  // Without a K-mirror (spec) the PA is never corrected.
  Loop spec;
  spec.context.has_kmirror = false;
  EXPECT_FALSE(spec.plan(spec.measured(0.1, 0.1, 0.05), 0, 5).send_pa);
}

TEST(GuideSteps, CorrectionsOffMeasureButSendNothing) {
  Loop loop;
  const auto p = loop.plan(loop.measured(1.0, 1.0, 0.05), 0, 5, false);
  EXPECT_FALSE(p.send_offset);
  EXPECT_FALSE(p.send_pa);
  EXPECT_FALSE(p.revert);
  loop.request.apply_corrections = false;
  EXPECT_FALSE(loop.plan(loop.measured(1.0, 1.0), 5.5, 10.5).send_offset);
  EXPECT_FALSE(loop.plan(GuideMeasurement{}, 11, 16).send_offset);  // unmeasured: nothing
}

TEST(GuideSteps, AMidGuideOffsetMovesTargetPixelAndPaAndReacquires) {
  Loop loop;
  agp::GuideOffset o;
  o.ra_arcsec = 10.0;
  o.dec_arcsec = -4.0;
  o.pa_arcsec = 36.0;
  o.dx_px = 3.0;
  o.dy_px = -2.0;
  const auto before = loop.state->target;
  agp::guide_take_offset(*loop.state, o);
  const auto moved = agp::sky_error_arcsec(loop.state->target, before);
  EXPECT_NEAR(moved[0], 10.0, 1e-6);
  EXPECT_NEAR(moved[1], -4.0, 1e-6);
  EXPECT_DOUBLE_EQ(loop.state->ref[0], 2504.0);
  EXPECT_DOUBLE_EQ(loop.state->ref[1], 999.0);
  EXPECT_NEAR(loop.state->wanted_pa_deg, 0.01, 1e-12);
  EXPECT_TRUE(loop.state->need_acquire);
  EXPECT_FALSE(loop.state->have_reference);
  Loop pixel;
  agp::guide_take_pixel(*pixel.state, {2400.0, 1100.0});
  EXPECT_TRUE(pixel.state->need_acquire);
  EXPECT_DOUBLE_EQ(pixel.state->ref[0], 2400.0);
}

TEST(GuideSteps, AReacquisitionStartsWhereTheMountPointsWithTheLooseTolerances) {
  Loop loop;
  auto first = agp::guide_reacquire_request(*loop.state, loop.request, loop.context.options);
  EXPECT_TRUE(first.slew);
  EXPECT_DOUBLE_EQ(first.tolerance_arcsec, 0.0);  // the config's
  loop.state->summary.iterations = 12;
  auto again = agp::guide_reacquire_request(*loop.state, loop.request, loop.context.options);
  EXPECT_FALSE(again.slew);
  EXPECT_DOUBLE_EQ(again.tolerance_arcsec, 1.0);  // half the 2" revert threshold
  EXPECT_DOUBLE_EQ(again.pa_tolerance_deg, 0.12);
  EXPECT_EQ(again.max_iterations, 2);
  agp::guide_acquired(*loop.state, agp::AcquisitionResult{});
  EXPECT_EQ(loop.state->summary.reacquisitions, 1u);
  EXPECT_FALSE(loop.state->have_reference);
  EXPECT_FALSE(loop.state->drift.last_measured_at());
}

TEST(GuideSteps, AnUnsolvedReferenceGrowsTheExposureUpToItsLimit) {
  Loop loop;
  loop.state->have_reference = false;
  agp::FieldSolution unsolved;
  unsolved.reason = "clouds";
  std::vector<double> seen;
  for (int i = 0; i < 5; ++i) {
    EXPECT_FALSE(
        agp::guide_set_reference(*loop.state, loop.context, loop.request, unsolved, {}, {}, {}));
    seen.push_back(loop.state->exptime_s);
  }
  EXPECT_EQ(seen, (std::vector<double>{7.5, 11.25, 16.875, 18.0, 18.0}));
  EXPECT_FALSE(loop.state->have_reference);
}

TEST(GuideSteps, TheLoopEndsOnItsIterationOrTimeLimit) {
  GuideRequest r;
  EXPECT_FALSE(agp::guide_end_reason(r, 1000, 1e6));
  r.max_iterations = 3;
  EXPECT_FALSE(agp::guide_end_reason(r, 3, 0));
  EXPECT_EQ(agp::guide_end_reason(r, 4, 0), "max iterations");
  r.max_iterations = 0;
  r.duration_s = 60;
  EXPECT_FALSE(agp::guide_end_reason(r, 10, 59.9));
  EXPECT_EQ(agp::guide_end_reason(r, 10, 60.0), "duration");
}

TEST(GuideSteps, ACameraWithoutATrackingReferenceIsSolvedAfresh) {
  Loop loop;
  loop.state->camera_wcs[0] =
      *astrometry::Wcs::from_pointing(sky(10, 10), 800, 550, 1.0, core::Angle::from_deg(0), 1);
  loop.state->camera_reference[0] = astrometry::TrackingReference{};
  loop.state->camera_wcs[1] = loop.state->camera_wcs[0];
  EXPECT_FALSE(agp::guide_solve_afresh(*loop.state, GuideMode::kFull, 0));
  EXPECT_TRUE(agp::guide_solve_afresh(*loop.state, GuideMode::kFull, 1));
  EXPECT_FALSE(agp::guide_solve_afresh(*loop.state, GuideMode::kPaper, 1));
  loop.state->have_reference = false;
  EXPECT_TRUE(agp::guide_solve_afresh(*loop.state, GuideMode::kFull, 0));
}

// Matches of a camera whose stars are where `truth` (a full-frame WCS) puts the catalog.
CameraMatches camera_seeing(const optics::CameraPlacement& p, int index,
                            const astrometry::Wcs& truth, int n) {
  CameraMatches c;
  c.index = index;
  c.solution.camera = p.camera;
  c.solution.solved = true;
  for (int k = 0; k < n; ++k) {
    const double x = 100.0 + 1400.0 * ((k * 37) % n) / n, y = 80.0 + 900.0 * ((k * 53) % n) / n;
    const auto ff = optics::camera_to_full_frame(p, x, y);
    const auto s = *truth.pixel_to_sky(ff[0], ff[1]);
    astrometry::StarMatch m;
    m.x_px = x;
    m.y_px = y;
    m.ra_deg = s.ra.deg();
    m.dec_deg = s.dec.deg();
    c.matches.push_back(m);
  }
  return c;
}

TEST(GuideSteps, FullModeMeasuresTheHandPlacedPointingAndPa) {
  Loop loop;
  const std::array<double, 2> ref = loop.state->ref;
  loop.state->reference_wcs = *astrometry::Wcs::from_pointing(loop.request.target, ref[0], ref[1],
                                                              1.009, core::Angle::from_deg(0.0), 1);
  // The telescope points 1.2" east and 0.7" south of the target, its field turned by 0.01 deg.
  const auto pointing = agp::shifted(loop.request.target, 1.2, -0.7);
  const auto truth = *astrometry::Wcs::from_pointing(pointing, ref[0], ref[1], 1.009,
                                                     core::Angle::from_deg(0.01), 1);
  std::vector<CameraMatches> cams{camera_seeing(loop.placements[0], 0, truth, 12),
                                  camera_seeing(loop.placements[1], 1, truth, 12)};
  agp::GuideIteration gi;
  const auto m = agp::guide_measure_full(*loop.state, loop.context, cams, {}, gi);
  ASSERT_TRUE(m.measured) << gi.note;
  const auto want = agp::sky_error_arcsec(loop.request.target, pointing);
  EXPECT_NEAR(m.ra_arcsec, want[0], 0.01);
  EXPECT_NEAR(m.dec_arcsec, want[1], 0.01);
  EXPECT_TRUE(m.rotation_fitted);
  EXPECT_NEAR(std::abs(m.pa_deg), 0.01, 1e-4);
  EXPECT_TRUE(loop.state->last_full_fit);
  // One camera of two: translation only, at the held rotation; still the same pointing.
  cams[1].solution.solved = false;
  agp::GuideIteration one;
  const auto m1 = agp::guide_measure_full(*loop.state, loop.context, cams, {}, one);
  ASSERT_TRUE(m1.measured) << one.note;
  EXPECT_FALSE(m1.rotation_fitted);
  EXPECT_EQ(m1.pa_deg, 0.0);
  EXPECT_NEAR(m1.ra_arcsec, want[0], 0.05);
  EXPECT_NEAR(m1.dec_arcsec, want[1], 0.05);
}

TEST(GuideSteps, FullModeWithFewerPairsThanTheMinimumPausesTheCorrections) {
  Loop loop;
  const std::array<double, 2> ref = loop.state->ref;
  loop.state->reference_wcs = *astrometry::Wcs::from_pointing(loop.request.target, ref[0], ref[1],
                                                              1.009, core::Angle::from_deg(0.0), 1);
  std::vector<CameraMatches> cams{
      camera_seeing(loop.placements[0], 0, *loop.state->reference_wcs, 3),
      camera_seeing(loop.placements[1], 1, *loop.state->reference_wcs, 2)};
  agp::GuideIteration gi;
  EXPECT_FALSE(agp::guide_measure_full(*loop.state, loop.context, cams, {}, gi).measured);
  EXPECT_NE(gi.note.find("stars lost (5 matched)"), std::string::npos) << gi.note;
  loop.context.options.min_pairs = 5;
  agp::GuideIteration gi5;
  EXPECT_TRUE(agp::guide_measure_full(*loop.state, loop.context, cams, {}, gi5).measured);
}

TEST(GuideSteps, PaperModeMeasuresTheTriangleShiftAndRejectsAFluxChange) {
  Loop loop(GuideMode::kPaper);
  loop.state->registration_error = {0.3, -0.2};
  loop.state->full_frame_orientation.scale_arcsec_per_px = 1.0;
  loop.state->full_frame_orientation.pa = core::Angle::from_deg(0.0);
  loop.state->full_frame_orientation.parity = 1;
  loop.state->registered = {{0, {{500, 400, 1000}, {700, 600, 800}, {900, 300, 1200}}}};
  const auto& p = loop.placements[0];
  // The stars moved by (2, -1) camera pixels.
  CameraMatches c;
  c.index = 0;
  for (const auto& s : loop.state->registered[0].stars)
    c.stars.push_back({s.x_px + 2.0, s.y_px - 1.0, s.flux_adu * 1.1});
  agp::GuideIteration gi;
  const auto m = agp::guide_measure_paper(*loop.state, loop.context, std::span(&c, 1), gi);
  ASSERT_TRUE(m.measured) << gi.note;
  const auto a = optics::camera_to_full_frame(p, 0, 0), b = optics::camera_to_full_frame(p, 2, -1);
  const auto d =
      *control::pixel_to_sky_offset({b[0] - a[0], b[1] - a[1]}, loop.state->full_frame_orientation);
  EXPECT_NEAR(m.ra_arcsec, 0.3 + d.ra_arcsec, 1e-9);
  EXPECT_NEAR(m.dec_arcsec, -0.2 + d.dec_arcsec, 1e-9);
  EXPECT_NEAR(std::hypot(m.ra_arcsec - 0.3, m.dec_arcsec + 0.2), std::sqrt(5.0), 1e-6);
  c.stars[1].flux = 800 * 1.5;  // 50 % brighter: not the same star
  agp::GuideIteration lost;
  EXPECT_FALSE(
      agp::guide_measure_paper(*loop.state, loop.context, std::span(&c, 1), lost).measured);
  EXPECT_NE(lost.note.find("flux changed"), std::string::npos);
}

TEST(GuideSteps, TheSummaryIsTheRmsOfTheMeasuredErrors) {
  Loop loop;
  agp::GuideIteration gi;
  agp::guide_record(*loop.state, loop.measured(3.0, 0.0, 0.02), GuideMode::kFull, true, gi);
  agp::guide_record(*loop.state, loop.measured(-4.0, 1.0, 0.01), GuideMode::kFull, false, gi);
  agp::guide_record(*loop.state, GuideMeasurement{}, GuideMode::kFull, false, gi);
  const auto s = agp::guide_summary(*loop.state);
  EXPECT_EQ(s.measured, 2u);
  EXPECT_NEAR(s.rms_ra_arcsec, std::sqrt(12.5), 1e-12);
  EXPECT_NEAR(s.rms_dec_arcsec, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(s.rms_pa_deg, 0.01, 1e-12);  // the reference frame measures no PA
}

TEST(GuideSteps, FramesWithoutAMeasurementReacquireAfterTheLimit) {
  Loop loop;
  agp::GuideIteration gi;
  agp::guide_escalate(*loop.state, loop.context.options, false, false, false, true, gi);
  agp::guide_escalate(*loop.state, loop.context.options, false, false, false, true, gi);
  EXPECT_FALSE(loop.state->need_acquire);
  agp::guide_escalate(*loop.state, loop.context.options, true, false, false, true, gi);  // resets
  for (int i = 0; i < 2; ++i)
    agp::guide_escalate(*loop.state, loop.context.options, false, false, false, true, gi);
  EXPECT_FALSE(loop.state->need_acquire);
  agp::guide_escalate(*loop.state, loop.context.options, false, false, false, true, gi);
  EXPECT_TRUE(loop.state->need_acquire);
  EXPECT_NE(gi.note.find("3 frames without a measurement"), std::string::npos) << gi.note;
}

// Frames no camera delivered (hung, paused or unwritable cameras) wait, for max_blind_wait_s
// counted from the first one's exposure start; a delivered frame ends the run.
TEST(GuideSteps, FramesNoCameraDeliveredWaitForAWhile) {
  Loop loop;
  loop.context.options.max_blind_wait_s = 60.0;
  const auto& o = loop.context.options;
  agp::GuideIteration gi;
  gi.time = at(0);
  EXPECT_TRUE(agp::guide_blind_wait(*loop.state, o, true, gi));
  gi.time = at(20);
  EXPECT_TRUE(agp::guide_blind_wait(*loop.state, o, true, gi));
  EXPECT_NE(gi.note.find("no camera delivered a frame (2 in a row, up to 60 s)"), std::string::npos)
      << gi.note;
  EXPECT_FALSE(agp::guide_blind_give_up(*loop.state, o, at(60)));
  const auto why = agp::guide_blind_give_up(*loop.state, o, at(61));
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("for 61 s"), std::string::npos) << *why;
  EXPECT_FALSE(agp::guide_blind_wait(*loop.state, o, false, gi));  // a frame came
  EXPECT_EQ(loop.state->blind_frames_in_a_row, 0);
  EXPECT_FALSE(agp::guide_blind_give_up(*loop.state, o, at(200)));
  gi.time = at(300);
  EXPECT_TRUE(agp::guide_blind_wait(*loop.state, o, true, gi));
  EXPECT_FALSE(agp::guide_blind_give_up(*loop.state, o, at(330)));  // counted afresh
}

TEST(GuideSteps, ReacquisitionsThatHoldNothingEndTheGuide) {
  Loop loop;
  loop.state->summary.iterations = 10;
  agp::GuideIteration gi;
  for (int i = 0; i < 2; ++i) {
    agp::guide_acquired(*loop.state, agp::AcquisitionResult{});
    // The reference frame is measured, the next one reverts: nothing held.
    agp::guide_escalate(*loop.state, loop.context.options, true, true, false, true, gi);
    agp::guide_escalate(*loop.state, loop.context.options, true, false, true, true, gi);
  }
  EXPECT_FALSE(agp::guide_give_up(*loop.state, loop.context.options));
  agp::guide_acquired(*loop.state, agp::AcquisitionResult{});
  const auto why = agp::guide_give_up(*loop.state, loop.context.options);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("guiding lost: 3 re-acquisitions"), std::string::npos) << *why;
  // A frame held inside the threshold clears the run.
  agp::guide_escalate(*loop.state, loop.context.options, true, false, false, true, gi);
  EXPECT_FALSE(agp::guide_give_up(*loop.state, loop.context.options));
}

// Two cameras' frames: n_east and n_west stars detected (matches play no part in the judgement).
std::vector<CameraMatches> detected(int n_east, int n_west) {
  std::vector<CameraMatches> cams(2);
  cams[0].index = 0;
  cams[0].solution.n_stars = n_east;
  cams[1].index = 1;
  cams[1].solution.n_stars = n_west;
  return cams;
}

TEST(GuideSteps, AFrameWithAQuarterOfTheClearSkysStarsIsClouded) {
  Loop loop;
  agp::GuideIteration gi;
  const auto& o = loop.context.options;
  // The clearest measured frames: 200 on east, 80 on west.
  EXPECT_FALSE(agp::guide_clouded(*loop.state, o, detected(150, 80), true, at(0), gi));
  EXPECT_FALSE(agp::guide_clouded(*loop.state, o, detected(200, 60), true, at(6), gi));
  // Unmeasured, one camera still at a third of its stars: not clouds (something else).
  EXPECT_FALSE(agp::guide_clouded(*loop.state, o, detected(10, 27), false, at(12), gi));
  EXPECT_FALSE(loop.state->clouded_since);
  // Both under a quarter: clouds, from this frame on.
  EXPECT_TRUE(agp::guide_clouded(*loop.state, o, detected(49, 19), false, at(18), gi));
  EXPECT_TRUE(agp::guide_clouded(*loop.state, o, detected(0, 0), false, at(24), gi));
  EXPECT_EQ(loop.state->clouded_since, at(18));
  EXPECT_EQ(loop.state->summary.clouded_frames, 2u);
  EXPECT_NE(gi.note.find("clouds: 0 of 280 stars for 6 s"), std::string::npos) << gi.note;
  // A camera that answered nothing is not judged; the other alone is.
  EXPECT_TRUE(agp::guide_clouded(*loop.state, o, {detected(3, 0).data(), 1}, false, at(30), gi));
  // A measured frame ends the clouds.
  EXPECT_FALSE(agp::guide_clouded(*loop.state, o, detected(190, 70), true, at(36), gi));
  EXPECT_FALSE(loop.state->clouded_since);
}

TEST(GuideSteps, WithoutAClearFrameSinceTheReferenceNothingIsClouded) {
  Loop loop;
  agp::GuideIteration gi;
  EXPECT_FALSE(
      agp::guide_clouded(*loop.state, loop.context.options, detected(0, 0), false, at(0), gi));
  EXPECT_EQ(loop.state->summary.clouded_frames, 0u);
}

TEST(GuideSteps, CloudsLongerThanTheWaitEndTheGuide) {
  Loop loop;
  loop.context.options.max_cloud_wait_s = 60;
  agp::GuideIteration gi;
  const auto& o = loop.context.options;
  agp::guide_clouded(*loop.state, o, detected(100, 100), true, at(0), gi);
  for (double t = 6; t <= 66; t += 6)
    agp::guide_clouded(*loop.state, o, detected(0, 0), false, at(t), gi);
  EXPECT_FALSE(agp::guide_cloud_give_up(*loop.state, o, at(66)));  // 60 s since the first
  const auto why = agp::guide_cloud_give_up(*loop.state, o, at(67));
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("clouds: no usable frame for 61 s"), std::string::npos) << *why;
}

// The first measured frame after unmeasured ones (clouds, a paused guider) corrects an error
// past the revert threshold (the drift of the gap) up to ten times it; the next frame reverts
// again, as does a frame past ten times it.
TEST(GuideSteps, TheFirstFrameAfterAGapCorrectsWhatTheGapLeft) {
  Loop a;
  EXPECT_FALSE(a.plan(GuideMeasurement{}, 0, 5).send_offset);  // unmeasured
  const auto caught = a.plan(a.measured(5.0, 0.0), 6, 11);
  EXPECT_FALSE(caught.revert);
  EXPECT_TRUE(caught.send_offset);
  EXPECT_NE(caught.note.find("after unmeasured frames: correcting"), std::string::npos)
      << caught.note;
  EXPECT_TRUE(a.plan(a.measured(5.0, 0.0), 12, 17).revert);  // only the first frame
  Loop b;
  agp::guide_plan_clouded(*b.state, b.context, b.request, at(5), true);  // a clouded frame
  EXPECT_TRUE(b.plan(b.measured(21.0, 0.0), 6, 11).revert);  // past ten times the 2" threshold
  Loop c;
  EXPECT_TRUE(c.plan(c.measured(5.0, 0.0), 0, 5).revert);  // no gap: reverts
}

TEST(GuideSteps, UnderCloudsTheDriftIsFedForwardAndTheClearFrameHasNoCycle) {
  Loop loop;
  agp::AcquisitionResult acq;
  acq.drift_arcsec_per_s = std::array<double, 2>{0.1, 0.0};
  agp::guide_acquired(*loop.state, acq);
  agp::GuideIteration gi;
  // A measured frame 0-5 s (mid 2.5 s), corrected; then clouds.
  const auto p = loop.plan(loop.measured(0.0, 0.0), 0, 5);
  ASSERT_TRUE(p.send_offset);
  agp::guide_offset_applied(*loop.state, p, core::ok(), 0, 0, gi);
  const double after_p = 0.0 - p.ra_arcsec;  // the error the estimate expects at 2.5 s
  // A clouded frame ending at 11 s: the predicted error at 11 + 1 + 2.5 s is sent.
  const auto c = agp::guide_plan_clouded(*loop.state, loop.context, loop.request, at(11), true);
  ASSERT_TRUE(c.send_offset);
  EXPECT_NEAR(c.ra_arcsec, after_p + 0.1 * (14.5 - 2.5), 1e-9);
  EXPECT_NE(c.note.find("drift fed forward"), std::string::npos);
  agp::guide_offset_applied(*loop.state, c, core::ok(), 0, 0, gi);
  // Corrections off: nothing.
  EXPECT_FALSE(
      agp::guide_plan_clouded(*loop.state, loop.context, loop.request, at(17), false).send_offset);
  // The clear frame 17-22 s (mid 19.5 s): no frame cycle from the one before the clouds, so the
  // next middle is now (22 s) + 1 s + 2.5 s, not 17 s on.
  const auto q = loop.plan(loop.measured(0.3, 0.0), 17, 22);
  ASSERT_TRUE(q.send_offset);
  const double v_pair = (0.3 - (after_p - c.ra_arcsec)) / (19.5 - 2.5);
  const double v = 0.7 * 0.1 + 0.3 * v_pair;
  EXPECT_NEAR(q.ra_arcsec, 0.99 * (0.3 + v * 6.0), 1e-9);
}

// An offset that answered only at its time-out stalled: the drift estimate takes no velocity
// across it, and while offsets stall an error past the revert threshold is corrected instead of
// re-acquired; one that settles ends the run.
TEST(GuideSteps, AStalledOffsetIsCorrectedAgainNotReacquired) {
  Loop loop;
  agp::GuideIteration gi;
  const auto p = loop.plan(loop.measured(1.0, 0.0), 0, 5);
  ASSERT_TRUE(p.send_offset);
  agp::guide_offset_applied(*loop.state, p, core::ok(), 0, 0, gi);
  agp::guide_offset_timing(*loop.state, core::ok(), 1.2, 5.0, gi);  // settled in 1.2 s
  EXPECT_EQ(loop.state->stalled_offsets_in_a_row, 0);
  EXPECT_TRUE(loop.state->drift.last_measured_at());
  agp::guide_offset_timing(*loop.state, core::ok(), 5.0, 5.0, gi);
  EXPECT_EQ(loop.state->stalled_offsets_in_a_row, 1);
  EXPECT_FALSE(loop.state->drift.last_measured_at());
  EXPECT_NE(gi.note.find("mount offset not settled within its 5 s"), std::string::npos) << gi.note;
  const auto q = loop.plan(loop.measured(2.5, 0.0), 11, 16);  // past the 2" threshold
  EXPECT_FALSE(q.revert);
  EXPECT_TRUE(q.send_offset);
  EXPECT_NE(q.note.find("offset(s) stalled: correcting"), std::string::npos) << q.note;
  // A failed offset is no stall; the next settled one ends the run and the threshold is back.
  agp::guide_offset_timing(*loop.state, core::fail(core::ErrorCode::kTimeout, "x"), 15.0, 5.0, gi);
  EXPECT_EQ(loop.state->stalled_offsets_in_a_row, 0);
  EXPECT_TRUE(loop.plan(loop.measured(2.5, 0.0), 22, 27).revert);
}

TEST(GuideSteps, WithCorrectionsOffNothingMovesTheMount) {
  Loop loop;
  const auto far = loop.plan(loop.measured(5.0, 0.0), 0, 5, false);  // above the 2" threshold
  EXPECT_FALSE(far.revert);
  EXPECT_FALSE(far.send_offset);
  agp::GuideIteration gi;
  for (int i = 0; i < 5; ++i)
    agp::guide_escalate(*loop.state, loop.context.options, false, false, false, false, gi);
  EXPECT_FALSE(loop.state->need_acquire);
}

TEST(GuideSteps, RequestedMovesDoNotCountAsALostGuide) {
  Loop loop;
  loop.state->summary.iterations = 10;
  for (int i = 0; i < 5; ++i) {
    agp::guide_take_offset(*loop.state, agp::GuideOffset{1.0, 0.0, 0.0, 0.0, 0.0});
    agp::guide_acquired(*loop.state, agp::AcquisitionResult{});
  }
  EXPECT_FALSE(agp::guide_give_up(*loop.state, loop.context.options));
}

TEST(GuideSteps, TheTrackingGateFollowsTheCamerasOwnSolveRms) {
  Loop loop;
  EXPECT_DOUBLE_EQ(agp::guide_tracking_options(*loop.state, loop.context.options, 0).max_rms_arcsec,
                   1.0);
  CameraMatches sharp, blurred;
  sharp.index = 0;
  sharp.solution.solved = true;
  sharp.solution.rms_arcsec = 0.1;
  blurred.index = 1;
  blurred.solution.solved = true;
  blurred.solution.rms_arcsec = 0.7;
  agp::guide_solved_afresh(*loop.state, sharp);
  agp::guide_solved_afresh(*loop.state, blurred);
  EXPECT_DOUBLE_EQ(agp::guide_tracking_options(*loop.state, loop.context.options, 0).max_rms_arcsec,
                   1.0);
  EXPECT_NEAR(agp::guide_tracking_options(*loop.state, loop.context.options, 1).max_rms_arcsec, 2.1,
              1e-12);
}

TEST(GuideSteps, LoopOptionsValidateNamesTheField) {
  agp::GuideLoopOptions o;
  EXPECT_TRUE(o.validate());
  o.min_pairs = 2;
  EXPECT_NE(o.validate().error().message.find("min_pairs"), std::string::npos);
  o = {};
  o.exptime_growth = 0.5;
  EXPECT_NE(o.validate().error().message.find("exptime_growth"), std::string::npos);
  o = {};
  o.reacquire_max_iterations = 0;
  EXPECT_NE(o.validate().error().message.find("reacquire_max_iterations"), std::string::npos);
}

// --- acquisition ---

struct Acq {
  agp::AcquireRequest request;
  agp::AcquisitionOptions options;
  agp::AcquisitionState state{options.drift};
  Acq() { request.target = sky(120.0, -30.0); }
  agp::AcquisitionStep step_at(double t_s, double east, double north, double pa = 0.0) const {
    agp::AcquisitionStep s;
    s.field.solved = true;
    s.field.time = at(t_s);
    s.field.pointing = agp::shifted(request.target, -east, -north);
    s.field.pa_deg = core::Angle::from_deg(request.pa_deg + pa).wrap_0_360().deg();
    return s;
  }
};

TEST(AcquisitionSteps, CorrectsAfterTheDriftExposuresAndEndsWithinTolerance) {
  Acq a;
  auto s1 = a.step_at(0, 30.0, -20.0);
  auto v1 = agp::acquisition_judge(a.state, s1, a.request, a.options, 1.0, true);
  // (The step is shifted on the target's tangent plane, the error read on the pointing's.)
  EXPECT_NEAR(s1.error_ra_arcsec, 30.0, 0.01);
  EXPECT_NEAR(s1.error_dec_arcsec, -20.0, 0.01);
  EXPECT_FALSE(v1.last);
  EXPECT_FALSE(v1.correct);  // one of drift_exposures = 2
  auto s2 = a.step_at(6, 30.6, -20.0);
  auto v2 = agp::acquisition_judge(a.state, s2, a.request, a.options, 1.0, true);
  EXPECT_TRUE(v2.correct);
  EXPECT_FALSE(v2.correct_pa);
  // The lead: the fit's error at the next exposure's middle, 1 s settling + 2.5 s after now;
  // between the two exposures the error grew by 0.1"/s east.
  const auto off = agp::acquisition_plan_offset(a.state, a.request, a.options, at(11), 0);
  ASSERT_TRUE(off);
  EXPECT_GT((*off)[0], 30.6);
  EXPECT_LT((*off)[0], 30.6 + 0.1 * (14.5 - 8.5) + 0.05);
  agp::acquisition_offset_sent(a.state, *off);
  agp::acquisition_corrected(a.state, s2, *off);
  EXPECT_EQ(a.state.result.corrections, 1);
  EXPECT_EQ(a.state.solved_here, 0);
  // The last solved exposure (mid 8.5 s) carries the offset sent after it, for the guide.
  ASSERT_TRUE(a.state.result.last_measurement);
  EXPECT_EQ(a.state.result.last_measurement->mid, at(8.5));
  EXPECT_NEAR(a.state.result.last_measurement->error[0], 30.6, 0.01);
  EXPECT_DOUBLE_EQ(a.state.result.last_measurement->sent_after[0], (*off)[0]);
  // After the offset the fit expects the error it left: a top-up below 0.02" is not sent.
  EXPECT_FALSE(agp::acquisition_plan_offset(a.state, a.request, a.options, at(11), 1));
  auto s3 = a.step_at(12, 0.3, 0.2);
  auto v3 = agp::acquisition_judge(a.state, s3, a.request, a.options, 1.0, true);
  EXPECT_TRUE(v3.last);
  EXPECT_TRUE(a.state.result.converged);
  EXPECT_NEAR(a.state.result.final_error_arcsec, std::hypot(0.3, 0.2), 1e-4);
  EXPECT_EQ(a.state.result.last_measurement->mid, at(14.5));
  EXPECT_NEAR(a.state.result.last_measurement->error[1], 0.2, 0.01);
  EXPECT_EQ(a.state.result.last_measurement->sent_after[0], 0.0);
}

TEST(AcquisitionSteps, APaErrorIsCorrectedOnlyWithAKMirrorAndNotConvergedWithout) {
  Acq a;
  a.request.drift_exposures = 1;
  auto s = a.step_at(0, 0.1, 0.1, 0.05);
  auto v = agp::acquisition_judge(a.state, s, a.request, a.options, 1.0, true);
  EXPECT_FALSE(a.state.result.converged);  // position fine, PA 0.05 > 0.012
  EXPECT_TRUE(v.correct_pa);
  Acq b;
  b.request.drift_exposures = 1;
  auto t = b.step_at(0, 0.1, 0.1, 0.05);
  auto w = agp::acquisition_judge(b.state, t, b.request, b.options, 1.0, false);
  EXPECT_TRUE(b.state.result.converged);
  EXPECT_TRUE(w.last);
  EXPECT_FALSE(w.correct_pa);
}

TEST(AcquisitionSteps, APositionWithinToleranceWithThePaOutsideTurnsTheKMirrorAlone) {
  Acq a;  // drift_exposures 2: no translation on the first exposure at a pointing
  auto s = a.step_at(0, 0.2, 0.1, 0.0135);
  auto v = agp::acquisition_judge(a.state, s, a.request, a.options, 0.3, true);
  EXPECT_FALSE(v.last);
  EXPECT_FALSE(v.correct);
  EXPECT_TRUE(v.correct_pa);
  agp::acquisition_pa_corrected(a.state);
  EXPECT_EQ(a.state.result.corrections, 1);
  EXPECT_EQ(a.state.solved_here, 1);  // the pair at this pointing goes on
  // Out of tolerance in position too: no PA turn before the pair is complete.
  Acq b;
  auto t = b.step_at(0, 3.0, 0.0, 0.0135);
  EXPECT_FALSE(agp::acquisition_judge(b.state, t, b.request, b.options, 0.3, true).correct_pa);
}

TEST(AcquisitionSteps, UnsolvedFramesInARowEndItWithoutCostingACorrection) {
  Acq a;
  agp::AcquisitionStep unsolved;
  EXPECT_FALSE(agp::acquisition_judge(a.state, unsolved, a.request, a.options, 1, true).last);
  EXPECT_FALSE(agp::acquisition_judge(a.state, unsolved, a.request, a.options, 1, true).last);
  auto v = agp::acquisition_judge(a.state, unsolved, a.request, a.options, 1, true);
  EXPECT_TRUE(v.last);
  EXPECT_FALSE(v.correct);
  EXPECT_EQ(a.state.result.corrections, 0);
  // A solved frame between resets the count.
  Acq b;
  agp::acquisition_judge(b.state, unsolved, b.request, b.options, 1, true);
  agp::acquisition_judge(b.state, unsolved, b.request, b.options, 1, true);
  auto solved = b.step_at(10, 20, 0);
  agp::acquisition_judge(b.state, solved, b.request, b.options, 1, true);
  EXPECT_FALSE(agp::acquisition_judge(b.state, unsolved, b.request, b.options, 1, true).last);
}

// An unsolved exposure under a quarter of the stars of the field's clear frame is clouded: not an
// unsolved frame; the acquisition waits for the sky up to max_cloud_wait_s, then gives up naming
// the clouds. Without a clear frame to judge by (nothing solved, none given), it is unsolved.
TEST(AcquisitionSteps, CloudedFramesWaitForTheSkyNotCountedAsUnsolved) {
  auto with_stars = [](agp::AcquisitionStep s, int east, int west) {
    s.field.cameras.resize(2);
    s.field.cameras[0].n_stars = east;
    s.field.cameras[1].n_stars = west;
    return s;
  };
  Acq a;
  a.options.max_cloud_wait_s = 60.0;
  auto solved = with_stars(a.step_at(0, 20, 0), 700, 800);
  agp::acquisition_judge(a.state, solved, a.request, a.options, 1, true);
  EXPECT_EQ(a.state.clear_stars, 1500);
  for (int i = 1; i <= 10; ++i) {
    auto cloud = with_stars(agp::AcquisitionStep{}, 30, 20);
    cloud.time = at(5.0 * i);
    const auto v = agp::acquisition_judge(a.state, cloud, a.request, a.options, 1, true);
    EXPECT_TRUE(cloud.clouded);
    EXPECT_FALSE(v.last) << i;
    EXPECT_FALSE(v.correct);
    EXPECT_EQ(a.state.unsolved_in_a_row, 0);
    EXPECT_FALSE(agp::acquisition_cloud_give_up(a.state, cloud, a.options, at(5.0 * i)));
    EXPECT_EQ(cloud.field.reason.rfind("clouds: 50 of 1500 stars", 0), 0u) << cloud.field.reason;
  }
  auto late = with_stars(agp::AcquisitionStep{}, 30, 20);
  late.time = at(70.0);
  agp::acquisition_judge(a.state, late, a.request, a.options, 1, true);
  const auto why = agp::acquisition_cloud_give_up(a.state, late, a.options, at(70.0));
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("for 65 s (AcquisitionOptions.max_cloud_wait_s 60)"), std::string::npos)
      << *why;
  // A clear frame ends the clouds; a thinner unsolved one (over a quarter) is unsolved.
  auto clear = with_stars(a.step_at(75, 2, 0), 600, 700);
  agp::acquisition_judge(a.state, clear, a.request, a.options, 1, true);
  EXPECT_FALSE(a.state.clouded_since);
  auto thin = with_stars(agp::AcquisitionStep{}, 300, 200);
  agp::acquisition_judge(a.state, thin, a.request, a.options, 1, true);
  EXPECT_FALSE(thin.clouded);
  EXPECT_EQ(a.state.unsolved_in_a_row, 1);
  // Nothing to judge by: unsolved, as any.
  Acq b;
  auto dim = with_stars(agp::AcquisitionStep{}, 3, 2);
  agp::acquisition_judge(b.state, dim, b.request, b.options, 1, true);
  EXPECT_FALSE(dim.clouded);
  EXPECT_EQ(b.state.unsolved_in_a_row, 1);
  // A guide's re-acquisition brings the clear count of its frames.
  Loop loop;
  loop.state->camera_clear_stars = {640, 710};
  EXPECT_EQ(agp::guide_reacquire_request(*loop.state, loop.request, {}).clear_sky_stars, 1350);
  a.options.cloud_star_fraction = 1.0;
  EXPECT_NE(a.options.validate().error().message.find("cloud_star_fraction"), std::string::npos);
}

TEST(AcquisitionSteps, OutOfCorrectionsIsTheLastStep) {
  Acq a;
  a.request.max_iterations = 1;
  a.request.drift_exposures = 1;
  auto s = a.step_at(0, 10, 0);
  auto v = agp::acquisition_judge(a.state, s, a.request, a.options, 1, true);
  ASSERT_TRUE(v.correct);
  agp::acquisition_corrected(a.state, s, {10, 0});
  auto s2 = a.step_at(7, 5, 0);
  auto v2 = agp::acquisition_judge(a.state, s2, a.request, a.options, 1, true);
  EXPECT_TRUE(v2.last);
  EXPECT_FALSE(v2.correct);
  EXPECT_FALSE(a.state.result.converged);
  EXPECT_EQ(s2.iteration, 1);
}

}  // namespace
