// apps/lvmagp/survey_stats.hpp: the numbers of `lvmagp survey` (commands_survey.cpp), from the
// `lvmagp demo --json` reports of its children.
//
// read_child() turns one child's exit status and output into its telescope runs (one per entry
// of the report's "telescopes" object) and, when it exited non-zero or printed no report, a
// ChildFailure. summarize() aggregates the runs of every child: per sequence a success rate and
// the percentiles (median, p90, p99, max) of the simulator's true errors. survey_json() and
// survey_table() present a summary. Angles are on-sky arcsec, as in the demo's report. Pure
// functions: no I/O, no clock; nothing throws (a malformed report is a ChildFailure, a missing
// or non-numeric field a missing value).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "actor/json.hpp"

namespace lvmagp::app::survey {

using actor::Json;

// Focus succeeds within 2 % of the true curve's minimum FWHM (issue 7): the true FWHM at the
// final position over the true minimum at most this.
inline constexpr double kFocusRatioLimit = 1.02;
// A guided exposure is well measured when at least this share of its frames that were not under
// a cloud (the guider's clouded_frames) gave a solution.
inline constexpr double kMeasuredShareLimit = 0.95;
// A telescope more than 2" off for longer than two frame cycles (5.5 s each) without a
// re-acquisition putting it back or a reported failure is lost silently.
inline constexpr double kLostLimitSeconds = 11.0;

// One telescope's entry of one demo report; a value the entry lacks is nullopt (or false, 0, "").
struct TelescopeRun;
// Why a run that did not report a failure went wrong ("focus 1.07x", ...); "" when it did not.
std::string silent_failure(const TelescopeRun& run);

struct TelescopeRun {
  std::uint64_t seed = 0;
  std::string telescope;
  std::string world;                  // the entry's "world" (the simulated world's preset)
  bool has_focus = false;             // the entry has a "focus" object
  std::optional<double> focus_ratio;  // fwhm_true_at_final_arcsec / fwhm_min_true_arcsec
  bool focus_ok = false;              // a focus block, no "error" in it, ratio <= the limit
  bool converged = false;             // acquisition.converged
  std::optional<double> true_final_error_arcsec;  // acquisition, mean over its last exposure
  std::optional<double> true_rms_ra_arcsec;       // guide, RMS of 5 s means of the truth
  std::optional<double> true_rms_dec_arcsec;
  std::optional<double> frames, measured;  // guide: frames taken, frames with a solution
  double clouded = 0.0;                    // guide: frames the guider judged clouded
  // measured / (frames - clouded), when that is > 0: a frame under a cloud shows no stars to
  // measure (the true-pointing check, longest_over_2arcsec_s, still holds the guide to account
  // while it waits the cloud out).
  std::optional<double> measured_share;
  std::int64_t reacquisitions = 0;
  std::optional<double> longest_over_2arcsec_s;  // guide: true_longest_over_2arcsec_s
  bool failed = false;                           // the entry's "failed" (missing: false)
  std::string failure;                           // the entry's "failure", if any
  std::string error;  // the entry's "error" (the sequence that did not finish), if any
};

// The entry `entry` of telescope `telescope` in the report of seed `seed`.
TelescopeRun read_run(const Json& entry, const std::string& telescope, std::uint64_t seed);

// What one child printed and how it ended.
struct ChildOutput {
  std::uint64_t seed = 0;
  int exit_code = 0;  // 128 + signal when a signal ended it
  std::string out, err;
};

// A child that exited non-zero or printed no report.
struct ChildFailure {
  std::uint64_t seed = 0;
  int exit_code = 0;
  std::string why;  // "exit 1; sci: acquire: ..." (the report's errors), "exit 0, unparseable JSON"
  std::string last_stderr_line;  // the last non-blank line it printed on stderr
};

struct ChildResult {
  std::vector<TelescopeRun> runs;  // the report's telescopes, in its order (none without one)
  std::optional<ChildFailure> failure;
};

// A child's runs and failure. A report printed by a child that exited non-zero still counts.
ChildResult read_child(const ChildOutput& child);

// The last non-blank line of `text`, without its line end; "" when there is none.
std::string last_line(const std::string& text);

// Percentiles with linear interpolation between the sorted values (numpy's default): the value
// at rank p (n - 1). NaN with no values.
struct Percentiles {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t n = 0;
  double median = kNaN, p90 = kNaN, p99 = kNaN, max = kNaN;
};
Percentiles percentiles(std::vector<double> values);

// `count` of `of`; rate() is count / of, NaN when of is 0.
struct Count {
  std::size_t count = 0, of = 0;
  double rate() const;
};

struct SurveyStats {
  std::size_t runs = 0;  // telescope runs, over every child with a report
  // Focus: success of every run; within 2 % of the runs with a ratio.
  Count focus_ok, focus_within;
  Percentiles focus_ratio;
  // Acquisition: converged of every run; under 0.2" and 0.5" of the runs with a true error.
  Count converged, under_0_2, under_0_5;
  Percentiles true_final_error;
  // Guide: measured / clear frames >= kMeasuredShareLimit of every run.
  Percentiles rms_ra, rms_dec, measured_share;
  Count measured_enough;
  std::int64_t reacquisitions = 0;
  Percentiles longest_over_2arcsec;
  std::vector<TelescopeRun> failed_runs;  // "failed": true
  // Not failed, yet focus beyond 2 %, not converged, under 95 % measured or lost more than
  // kLostLimitSeconds: a failure nobody reported.
  std::vector<TelescopeRun> silent_failures;
  std::vector<ChildFailure> failed_children;
};

SurveyStats summarize(const std::vector<TelescopeRun>& runs,
                      std::vector<ChildFailure> failed_children);

// The summary as JSON: "telescope_runs", "focus", "acquisition", "guide", "failures" (a count
// is {"count", "of", "rate"}, percentiles {"n", "median", "p90", "p99", "max"}, NaN as null).
Json survey_json(const SurveyStats& stats);
// One run's key numbers (seed, telescope, focus_ratio, ...; missing values null).
Json run_json(const TelescopeRun& run);
// The summary as a table, one block per sequence and the failures, each line ending in '\n'.
std::string survey_table(const SurveyStats& stats);

}  // namespace lvmagp::app::survey
