// The survey's numbers (apps/lvmagp/survey_stats.hpp) on hand-made `lvmagp demo --json`
// reports: percentiles against values worked out by hand, the 2 % focus rule, failed runs and
// children, a missing "failed" as false.
#include "lvmagp/survey_stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace lvmagp::app::survey {
namespace {

// One telescope entry of a demo report, as commands_demo.cpp writes it.
struct Entry {
  double fwhm_at_final = 2.0, fwhm_min = 2.0;
  bool converged = true;
  double true_error = 0.1;
  double rms_ra = 0.2, rms_dec = 0.3;
  int frames = 20, measured = 20, reacquisitions = 0;
};

Json entry_json(const Entry& e) {
  return Json{
      {"role", "science field"},
      {"focus",
       {{"best_dt", 40.1},
        {"true_dt", 40.0},
        {"fwhm_min_true_arcsec", e.fwhm_min},
        {"fwhm_true_at_final_arcsec", e.fwhm_at_final}}},
      {"acquisition", {{"converged", e.converged}, {"true_final_error_arcsec", e.true_error}}},
      {"guide",
       {{"frames", e.frames},
        {"measured", e.measured},
        {"reacquisitions", e.reacquisitions},
        {"true_rms_ra_arcsec", e.rms_ra},
        {"true_rms_dec_arcsec", e.rms_dec}}}};
}

ChildOutput child(std::uint64_t seed, const Json& telescopes, int exit_code = 0) {
  return ChildOutput{seed, exit_code, Json{{"seed", seed}, {"telescopes", telescopes}}.dump(),
                     "log line\n"};
}

TEST(SurveyPercentiles, InterpolateBetweenTheSortedValues) {
  // Five values: ranks 0.5 * 4 = 2, 0.9 * 4 = 3.6, 0.99 * 4 = 3.96.
  Percentiles p = percentiles({5.0, 1.0, 4.0, 2.0, 3.0});
  EXPECT_EQ(p.n, 5u);
  EXPECT_DOUBLE_EQ(p.median, 3.0);
  EXPECT_DOUBLE_EQ(p.p90, 4.6);
  EXPECT_DOUBLE_EQ(p.p99, 4.96);
  EXPECT_DOUBLE_EQ(p.max, 5.0);
  // 1..10: ranks 4.5, 8.1, 8.91.
  p = percentiles({10, 9, 8, 7, 6, 5, 4, 3, 2, 1});
  EXPECT_DOUBLE_EQ(p.median, 5.5);
  EXPECT_DOUBLE_EQ(p.p90, 9.1);
  EXPECT_DOUBLE_EQ(p.p99, 9.91);
  EXPECT_DOUBLE_EQ(p.max, 10.0);
  p = percentiles({0.7});
  EXPECT_DOUBLE_EQ(p.median, 0.7);
  EXPECT_DOUBLE_EQ(p.p99, 0.7);
  p = percentiles({});
  EXPECT_EQ(p.n, 0u);
  EXPECT_TRUE(std::isnan(p.median) && std::isnan(p.max));
}

TEST(SurveyRun, FocusSucceedsWithinTwoPercentOfTheTrueMinimum) {
  Entry e;
  e.fwhm_at_final = 2.038;  // ratio 1.019
  TelescopeRun r = read_run(entry_json(e), "sci", 1);
  ASSERT_TRUE(r.focus_ratio);
  EXPECT_NEAR(*r.focus_ratio, 1.019, 1e-12);
  EXPECT_TRUE(r.focus_ok);
  e.fwhm_at_final = 2.042;  // ratio 1.021
  EXPECT_FALSE(read_run(entry_json(e), "sci", 1).focus_ok);
  // An error in the focus block fails it whatever the ratio.
  Json j = entry_json(Entry{});
  j["focus"]["error"] = "no stars";
  EXPECT_FALSE(read_run(j, "sci", 1).focus_ok);
  // No focus block, or no true FWHM at the final position: no ratio, no success.
  j = entry_json(Entry{});
  j.erase("focus");
  r = read_run(j, "sci", 1);
  EXPECT_FALSE(r.has_focus);
  EXPECT_FALSE(r.focus_ok);
  j = entry_json(Entry{});
  j["focus"].erase("fwhm_true_at_final_arcsec");
  r = read_run(j, "sci", 1);
  EXPECT_FALSE(r.focus_ratio);
  EXPECT_FALSE(r.focus_ok);
}

TEST(SurveyRun, AMissingFailedFieldIsFalse) {
  TelescopeRun r = read_run(entry_json(Entry{}), "skye", 4);
  EXPECT_FALSE(r.failed);
  EXPECT_EQ(r.failure, "");
  EXPECT_EQ(r.seed, 4u);
  EXPECT_EQ(r.telescope, "skye");
  ASSERT_TRUE(r.measured_share);
  EXPECT_DOUBLE_EQ(*r.measured_share, 1.0);
}

// Frames the guider judged clouded are not counted against its measured share: 40 of 55 frames
// measured with 12 under a cloud is 40 of 43; without the key, of 55.
TEST(SurveyRun, CloudedFramesAreLeftOutOfTheMeasuredShare) {
  Json j = entry_json(Entry{});
  j["guide"]["frames"] = 55;
  j["guide"]["measured"] = 40;
  TelescopeRun r = read_run(j, "spec", 9);
  ASSERT_TRUE(r.measured_share);
  EXPECT_NEAR(*r.measured_share, 40.0 / 55.0, 1e-12);
  EXPECT_NE(silent_failure(r).find("73 % of guide frames measured"), std::string::npos);
  j["guide"]["clouded_frames"] = 12;
  r = read_run(j, "spec", 9);
  ASSERT_TRUE(r.measured_share);
  EXPECT_NEAR(*r.measured_share, 40.0 / 43.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.clouded, 12.0);
  // Every frame clouded: no share to judge, which the survey reports as it does a missing one.
  j["guide"]["clouded_frames"] = 55;
  EXPECT_FALSE(read_run(j, "spec", 9).measured_share);
}

TEST(SurveyChild, ReadsEveryTelescopeAndListsAFailingChild) {
  Json tels{{"sci", entry_json(Entry{})}, {"spec", entry_json(Entry{})}};
  ChildResult ok = read_child(child(1, tels));
  ASSERT_EQ(ok.runs.size(), 2u);
  EXPECT_EQ(ok.runs[0].telescope, "sci");
  EXPECT_EQ(ok.runs[1].telescope, "spec");
  EXPECT_FALSE(ok.failure);
  // Exit 1 with a report: its runs count, and the child is listed with the report's errors.
  tels["spec"]["error"] = "acquire: did not converge";
  ChildResult one = read_child(child(2, tels, 1));
  EXPECT_EQ(one.runs.size(), 2u);
  ASSERT_TRUE(one.failure);
  EXPECT_EQ(one.failure->exit_code, 1);
  EXPECT_EQ(one.failure->why, "exit 1; spec: acquire: did not converge");
  EXPECT_EQ(one.failure->last_stderr_line, "log line");
  // Unparseable stdout: no runs, listed with the last stderr line.
  ChildResult bad = read_child(ChildOutput{3, 0, "{\"telescopes\": {", "first\nlast words\n\n"});
  EXPECT_TRUE(bad.runs.empty());
  ASSERT_TRUE(bad.failure);
  EXPECT_EQ(bad.failure->seed, 3u);
  EXPECT_NE(bad.failure->why.find("unparseable"), std::string::npos) << bad.failure->why;
  EXPECT_EQ(bad.failure->last_stderr_line, "last words");
  EXPECT_EQ(last_line("one line"), "one line");
  EXPECT_EQ(last_line(" \n"), "");
}

// Four runs worked out by hand: focus ratios 1.0, 1.01, 1.03 (fails) and an erroring focus;
// true errors 0.1, 0.3, 0.6 and none; one run "failed".
std::vector<TelescopeRun> four_runs() {
  Entry a, b, c, d;
  b.fwhm_at_final = 2.02;
  b.true_error = 0.3;
  b.rms_ra = 0.4;
  b.measured = 18;  // 0.9 of 20
  b.reacquisitions = 1;
  c.fwhm_at_final = 2.06;
  c.converged = false;
  c.true_error = 0.6;
  c.rms_ra = 0.6;
  c.reacquisitions = 2;
  Json jd = entry_json(d);
  jd["focus"] = Json{{"error", "focus: no stars"}};
  jd["acquisition"].erase("true_final_error_arcsec");
  jd["guide"] = Json{{"error", "guide: aborted"}};
  jd["failed"] = true;
  jd["failure"] = "guide: aborted";
  std::vector<TelescopeRun> runs;
  for (const ChildOutput& o : {child(1, Json{{"sci", entry_json(a)}, {"skye", entry_json(b)}}),
                               child(2, Json{{"sci", entry_json(c)}, {"skye", jd}})})
    for (const TelescopeRun& r : read_child(o).runs) runs.push_back(r);
  return runs;
}

TEST(SurveySummary, RatesAndPercentilesOverEveryTelescopeRun) {
  const SurveyStats s = summarize(four_runs(), {});
  EXPECT_EQ(s.runs, 4u);
  EXPECT_EQ(s.focus_ok.count, 2u);
  EXPECT_EQ(s.focus_ok.of, 4u);
  EXPECT_EQ(s.focus_within.count, 2u);
  EXPECT_EQ(s.focus_within.of, 3u);  // the erroring focus has no ratio
  EXPECT_EQ(s.focus_ratio.n, 3u);
  EXPECT_NEAR(s.focus_ratio.median, 1.01, 1e-12);
  EXPECT_NEAR(s.focus_ratio.p90, 1.026, 1e-12);  // rank 1.8: 1.01 + 0.8 * 0.02
  EXPECT_NEAR(s.focus_ratio.max, 1.03, 1e-12);
  EXPECT_EQ(s.converged.count, 3u);
  EXPECT_DOUBLE_EQ(s.converged.rate(), 0.75);
  EXPECT_EQ(s.true_final_error.n, 3u);
  EXPECT_DOUBLE_EQ(s.true_final_error.median, 0.3);
  EXPECT_EQ(s.under_0_2.count, 1u);
  EXPECT_EQ(s.under_0_2.of, 3u);
  EXPECT_EQ(s.under_0_5.count, 2u);
  EXPECT_EQ(s.rms_ra.n, 3u);
  EXPECT_DOUBLE_EQ(s.rms_ra.median, 0.4);
  EXPECT_NEAR(s.rms_ra.p99, 0.596, 1e-12);  // rank 1.98: 0.4 + 0.98 * 0.2
  EXPECT_DOUBLE_EQ(s.rms_dec.max, 0.3);
  EXPECT_EQ(s.measured_share.n, 3u);
  EXPECT_DOUBLE_EQ(s.measured_share.median, 1.0);
  EXPECT_DOUBLE_EQ(s.measured_share.p90, 1.0);  // 0.9, 1.0, 1.0: rank 1.8
  EXPECT_EQ(s.measured_enough.count, 2u);       // 0.9 is short; the failed run has no summary
  EXPECT_EQ(s.measured_enough.of, 4u);
  EXPECT_EQ(s.reacquisitions, 3);
  ASSERT_EQ(s.failed_runs.size(), 1u);
  EXPECT_EQ(s.failed_runs[0].seed, 2u);
  EXPECT_EQ(s.failed_runs[0].telescope, "skye");
  EXPECT_EQ(s.failed_runs[0].failure, "guide: aborted");
}

// A run that reports no failure but went wrong is a silent failure, with each reason; a run that
// reported its failure, or went right, is not.
TEST(SurveySummary, RunsThatWentWrongWithoutSayingSoAreSilentFailures) {
  Json good = entry_json(Entry{});
  good["guide"]["true_longest_over_2arcsec_s"] = 10.0;  // within two frame cycles
  Json lost = entry_json(Entry{});
  lost["guide"]["true_longest_over_2arcsec_s"] = 60.0;
  Entry paused;
  paused.measured = 1;  // 1 of 20 frames: the pause nobody reported
  Entry blurred;
  blurred.fwhm_at_final = 2.1;  // 1.05x
  Json reported = entry_json(blurred);
  reported["failed"] = true;
  std::vector<TelescopeRun> runs{
      read_run(good, "sci", 1), read_run(lost, "skye", 1), read_run(entry_json(paused), "skyw", 1),
      read_run(entry_json(blurred), "spec", 1), read_run(reported, "sci", 2)};
  EXPECT_EQ(silent_failure(runs[0]), "");
  EXPECT_NE(silent_failure(runs[1]).find("60 s more than 2\" off"), std::string::npos);
  EXPECT_NE(silent_failure(runs[2]).find("5 % of guide frames measured"), std::string::npos)
      << silent_failure(runs[2]);
  EXPECT_NE(silent_failure(runs[3]).find("focus 1.050x"), std::string::npos);
  EXPECT_EQ(silent_failure(runs[4]), "");
  const SurveyStats s = summarize(runs, {});
  ASSERT_EQ(s.silent_failures.size(), 3u);
  EXPECT_EQ(s.longest_over_2arcsec.n, 2u);
  EXPECT_DOUBLE_EQ(s.longest_over_2arcsec.max, 60.0);
  EXPECT_EQ(survey_json(s)["silent_failures"].size(), 3u);
  EXPECT_NE(survey_table(s).find("3 telescope runs went wrong"), std::string::npos);
}

TEST(SurveySummary, JsonAndTableCarryTheNumbersAndTheFailures) {
  const SurveyStats s =
      summarize(four_runs(), {ChildFailure{7, 1, "exit 1, unparseable JSON", "boom"}});
  const Json j = survey_json(s);
  EXPECT_EQ(j["telescope_runs"], 4);
  EXPECT_DOUBLE_EQ(j["focus"]["success"]["rate"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["acquisition"]["converged"]["rate"].get<double>(), 0.75);
  EXPECT_EQ(j["guide"]["measured_at_least_0_95"]["count"], 2);
  EXPECT_EQ(j["guide"]["reacquisitions"], 3);
  EXPECT_EQ(j["failures"]["runs"][0]["telescope"], "skye");
  EXPECT_EQ(j["failures"]["children"][0]["seed"], 7);
  EXPECT_EQ(j["failures"]["children"][0]["last_stderr_line"], "boom");
  const Json r = run_json(s.failed_runs[0]);
  EXPECT_EQ(r["failed"], true);
  EXPECT_TRUE(r["focus_ratio"].is_null());
  // Percentiles with no values are null, not NaN.
  EXPECT_TRUE(survey_json(summarize({}, {}))["focus"]["fwhm_ratio"]["median"].is_null());
  const std::string table = survey_table(s);
  EXPECT_NE(table.find("success 2/4 (50.0 %)"), std::string::npos) << table;
  EXPECT_NE(table.find("converged 3/4 (75.0 %)"), std::string::npos) << table;
  EXPECT_NE(table.find("seed 2 skye: guide: aborted"), std::string::npos) << table;
  EXPECT_NE(table.find("seed 7 (lvmagp demo): exit 1, unparseable JSON; stderr: boom"),
            std::string::npos)
      << table;
}

}  // namespace
}  // namespace lvmagp::app::survey
