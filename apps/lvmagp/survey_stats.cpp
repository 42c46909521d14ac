#include "lvmagp/survey_stats.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "core/percentile.hpp"

namespace lvmagp::app::survey {
namespace {

// o[a][b]... as a finite number, or nullopt.
std::optional<double> number(const Json& o, std::initializer_list<const char*> path) {
  const Json* j = &o;
  for (const char* key : path) {
    if (!j->is_object() || !j->contains(key)) return std::nullopt;
    j = &(*j)[key];
  }
  if (!j->is_number()) return std::nullopt;
  const double v = j->get<double>();
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

std::string text(const Json& o, const char* key) {
  return o.is_object() && o.contains(key) && o[key].is_string() ? o[key].get<std::string>() : "";
}

bool flag(const Json& o, const char* key) {
  return o.is_object() && o.contains(key) && o[key].is_boolean() && o[key].get<bool>();
}

const Json& member(const Json& o, const char* key) {
  static const Json kNull;
  return o.is_object() && o.contains(key) ? o[key] : kNull;
}

void read_focus(const Json& focus, TelescopeRun& r) {
  r.has_focus = focus.is_object();
  const auto at_final = number(focus, {"fwhm_true_at_final_arcsec"});
  const auto min_true = number(focus, {"fwhm_min_true_arcsec"});
  if (at_final && min_true && *min_true > 0.0) r.focus_ratio = *at_final / *min_true;
  r.focus_ok = r.has_focus && !focus.contains("error") && r.focus_ratio &&
               *r.focus_ratio <= kFocusRatioLimit;
}

void read_guide(const Json& guide, TelescopeRun& r) {
  r.true_rms_ra_arcsec = number(guide, {"true_rms_ra_arcsec"});
  r.true_rms_dec_arcsec = number(guide, {"true_rms_dec_arcsec"});
  r.frames = number(guide, {"frames"});
  r.measured = number(guide, {"measured"});
  r.clouded = number(guide, {"clouded_frames"}).value_or(0.0);
  if (r.frames && r.measured && *r.frames - r.clouded > 0.0)
    r.measured_share = std::min(1.0, *r.measured / (*r.frames - r.clouded));
  r.reacquisitions = static_cast<std::int64_t>(number(guide, {"reacquisitions"}).value_or(0.0));
  r.longest_over_2arcsec_s = number(guide, {"true_longest_over_2arcsec_s"});
}

// Every present value of `field` over `runs`.
template <class Field>
std::vector<double> present(const std::vector<TelescopeRun>& runs, Field field) {
  std::vector<double> values;
  for (const TelescopeRun& r : runs)
    if (const std::optional<double>& v = r.*field) values.push_back(*v);
  return values;
}

// The count of `values` that `pred` holds for, of all of them.
template <class Pred>
Count count_of(const std::vector<double>& values, Pred pred) {
  return Count{static_cast<std::size_t>(std::count_if(values.begin(), values.end(), pred)),
               values.size()};
}

Json null_if_nan(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

Json count_json(const Count& c) {
  return Json{{"count", c.count}, {"of", c.of}, {"rate", null_if_nan(c.rate())}};
}

Json percentiles_json(const Percentiles& p) {
  return Json{{"n", p.n},
              {"median", null_if_nan(p.median)},
              {"p90", null_if_nan(p.p90)},
              {"p99", null_if_nan(p.p99)},
              {"max", null_if_nan(p.max)}};
}

Json optional_json(const std::optional<double>& v) {
  return v ? Json(*v) : Json(nullptr);
}

std::string count_cell(const Count& c) {
  if (c.of == 0) return "0/0";
  return fmt::format("{}/{} ({:.1f} %)", c.count, c.of, 100.0 * c.rate());
}

std::string percentile_row(const char* label, const Percentiles& p) {
  auto cell = [](double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "-"; };
  return fmt::format("  {:<36}{:>5}{:>9}{:>9}{:>9}{:>9}\n", label, p.n, cell(p.median), cell(p.p90),
                     cell(p.p99), cell(p.max));
}

std::string failures_table(const SurveyStats& s) {
  if (s.failed_runs.empty() && s.failed_children.empty()) return "failures     none\n";
  std::string out = fmt::format("failures     {} telescope runs failed, {} children failed\n",
                                s.failed_runs.size(), s.failed_children.size());
  for (const TelescopeRun& r : s.failed_runs)
    out += fmt::format("  seed {} {}: {}\n", r.seed, r.telescope,
                       !r.failure.empty() ? r.failure
                       : !r.error.empty() ? r.error
                                          : std::string("(no failure text)"));
  for (const ChildFailure& c : s.failed_children)
    out += fmt::format("  seed {} (lvmagp demo): {}; stderr: {}\n", c.seed, c.why,
                       c.last_stderr_line.empty() ? "(empty)" : c.last_stderr_line);
  return out;
}

}  // namespace

TelescopeRun read_run(const Json& entry, const std::string& telescope, std::uint64_t seed) {
  TelescopeRun r;
  r.seed = seed;
  r.telescope = telescope;
  r.world = text(entry, "world");
  read_focus(member(entry, "focus"), r);
  const Json& acq = member(entry, "acquisition");
  r.converged = flag(acq, "converged");
  r.true_final_error_arcsec = number(acq, {"true_final_error_arcsec"});
  read_guide(member(entry, "guide"), r);
  r.failed = flag(entry, "failed");
  r.failure = text(entry, "failure");
  r.error = text(entry, "error");
  return r;
}

std::string last_line(const std::string& text) {
  const std::size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "";
  const std::size_t newline = text.rfind('\n', end);
  const std::size_t start = newline == std::string::npos ? 0 : newline + 1;
  return text.substr(start, end + 1 - start);
}

ChildResult read_child(const ChildOutput& child) {
  ChildResult result;
  const Json report = Json::parse(child.out, nullptr, false);
  const bool has_report = !report.is_discarded() && report.is_object() &&
                          report.contains("telescopes") && report["telescopes"].is_object();
  if (has_report)
    for (const auto& [name, entry] : report["telescopes"].items())
      result.runs.push_back(read_run(entry, name, child.seed));
  if (child.exit_code != 0 || !has_report) {
    std::string why = fmt::format("exit {}", child.exit_code);
    if (!has_report)
      why += report.is_discarded() ? ", unparseable JSON" : ", no \"telescopes\" in its report";
    for (const TelescopeRun& r : result.runs)  // the demo's own account of a non-zero exit
      if (!r.error.empty()) why += fmt::format("; {}: {}", r.telescope, r.error);
    result.failure = ChildFailure{child.seed, child.exit_code, why, last_line(child.err)};
  }
  return result;
}

Percentiles percentiles(std::vector<double> values) {
  Percentiles p;
  p.n = values.size();
  if (values.empty()) return p;
  std::sort(values.begin(), values.end());
  p.median = core::percentile_sorted(values, 0.5);
  p.p90 = core::percentile_sorted(values, 0.9);
  p.p99 = core::percentile_sorted(values, 0.99);
  p.max = values.back();
  return p;
}

double Count::rate() const {
  return of == 0 ? std::nan("") : static_cast<double>(count) / static_cast<double>(of);
}

std::string silent_failure(const TelescopeRun& r) {
  if (r.failed) return {};
  std::string why;
  auto add = [&](const std::string& w) { why += (why.empty() ? "" : "; ") + w; };
  if (!r.focus_ok)
    add(r.focus_ratio ? fmt::format("focus {:.3f}x the true minimum FWHM", *r.focus_ratio)
                      : std::string("no focus"));
  if (!r.converged) add("acquisition not converged");
  if (!r.measured_share || *r.measured_share < kMeasuredShareLimit)
    add(r.measured_share ? fmt::format("{:.0f} % of guide frames measured", 100 * *r.measured_share)
                         : std::string("no guide summary"));
  if (r.longest_over_2arcsec_s && *r.longest_over_2arcsec_s > kLostLimitSeconds)
    add(fmt::format("{:.0f} s more than 2\" off", *r.longest_over_2arcsec_s));
  return why;
}

SurveyStats summarize(const std::vector<TelescopeRun>& runs,
                      std::vector<ChildFailure> failed_children) {
  SurveyStats s;
  s.runs = runs.size();
  const std::vector<double> ratios = present(runs, &TelescopeRun::focus_ratio);
  const std::vector<double> errors = present(runs, &TelescopeRun::true_final_error_arcsec);
  const std::vector<double> shares = present(runs, &TelescopeRun::measured_share);
  for (const TelescopeRun& r : runs) {
    s.focus_ok.count += r.focus_ok ? 1 : 0;
    s.converged.count += r.converged ? 1 : 0;
    s.reacquisitions += r.reacquisitions;
    if (r.failed) s.failed_runs.push_back(r);
    if (!silent_failure(r).empty()) s.silent_failures.push_back(r);
  }
  s.longest_over_2arcsec = percentiles(present(runs, &TelescopeRun::longest_over_2arcsec_s));
  s.focus_ok.of = s.converged.of = runs.size();
  s.focus_within = count_of(ratios, [](double v) { return v <= kFocusRatioLimit; });
  s.focus_ratio = percentiles(ratios);
  s.under_0_2 = count_of(errors, [](double v) { return v < 0.2; });
  s.under_0_5 = count_of(errors, [](double v) { return v < 0.5; });
  s.true_final_error = percentiles(errors);
  s.rms_ra = percentiles(present(runs, &TelescopeRun::true_rms_ra_arcsec));
  s.rms_dec = percentiles(present(runs, &TelescopeRun::true_rms_dec_arcsec));
  s.measured_share = percentiles(shares);
  s.measured_enough = count_of(shares, [](double v) { return v >= kMeasuredShareLimit; });
  s.measured_enough.of = runs.size();  // a run without a guide summary is not well measured
  s.failed_children = std::move(failed_children);
  return s;
}

Json survey_json(const SurveyStats& s) {
  Json failed_runs = Json::array(), failed_children = Json::array();
  for (const TelescopeRun& r : s.failed_runs)
    failed_runs.push_back({{"seed", r.seed},
                           {"telescope", r.telescope},
                           {"failure", r.failure.empty() ? r.error : r.failure}});
  for (const ChildFailure& c : s.failed_children)
    failed_children.push_back({{"seed", c.seed},
                               {"exit_code", c.exit_code},
                               {"why", c.why},
                               {"last_stderr_line", c.last_stderr_line}});
  Json silent = Json::array();
  for (const TelescopeRun& r : s.silent_failures)
    silent.push_back({{"seed", r.seed}, {"telescope", r.telescope}, {"why", silent_failure(r)}});
  return Json{{"telescope_runs", s.runs},
              {"focus",
               {{"success", count_json(s.focus_ok)},
                {"within_2_percent", count_json(s.focus_within)},
                {"fwhm_ratio", percentiles_json(s.focus_ratio)}}},
              {"acquisition",
               {{"converged", count_json(s.converged)},
                {"true_final_error_arcsec", percentiles_json(s.true_final_error)},
                {"under_0_2_arcsec", count_json(s.under_0_2)},
                {"under_0_5_arcsec", count_json(s.under_0_5)}}},
              {"guide",
               {{"true_rms_ra_arcsec", percentiles_json(s.rms_ra)},
                {"true_rms_dec_arcsec", percentiles_json(s.rms_dec)},
                {"measured_per_frame", percentiles_json(s.measured_share)},
                {"measured_at_least_0_95", count_json(s.measured_enough)},
                {"reacquisitions", s.reacquisitions},
                {"true_longest_over_2arcsec_s", percentiles_json(s.longest_over_2arcsec)}}},
              {"failures", {{"runs", failed_runs}, {"children", failed_children}}},
              {"silent_failures", silent}};
}

Json run_json(const TelescopeRun& r) {
  Json j{{"seed", r.seed},
         {"telescope", r.telescope},
         {"focus_ok", r.focus_ok},
         {"focus_ratio", optional_json(r.focus_ratio)},
         {"converged", r.converged},
         {"true_final_error_arcsec", optional_json(r.true_final_error_arcsec)},
         {"true_rms_ra_arcsec", optional_json(r.true_rms_ra_arcsec)},
         {"true_rms_dec_arcsec", optional_json(r.true_rms_dec_arcsec)},
         {"frames", optional_json(r.frames)},
         {"measured", optional_json(r.measured)},
         {"clouded", r.clouded},
         {"reacquisitions", r.reacquisitions},
         {"failed", r.failed}};
  if (!r.world.empty()) j["world"] = r.world;
  if (!r.failure.empty()) j["failure"] = r.failure;
  if (!r.error.empty()) j["error"] = r.error;
  return j;
}

std::string survey_table(const SurveyStats& s) {
  std::string out =
      fmt::format("{:<38}{:>5}{:>9}{:>9}{:>9}{:>9}\n", "", "n", "median", "p90", "p99", "max");
  out += fmt::format("focus        success {}, within 2 %: {}\n", count_cell(s.focus_ok),
                     count_cell(s.focus_within));
  out += percentile_row("true FWHM at final / true minimum", s.focus_ratio);
  out += fmt::format("acquisition  converged {}, true error < 0.2\": {}, < 0.5\": {}\n",
                     count_cell(s.converged), count_cell(s.under_0_2), count_cell(s.under_0_5));
  out += percentile_row("true final error, arcsec", s.true_final_error);
  out += fmt::format("guide        measured/clear frames >= {}: {}, reacquisitions {}\n",
                     kMeasuredShareLimit, count_cell(s.measured_enough), s.reacquisitions);
  out += percentile_row("true RMS RA, arcsec", s.rms_ra);
  out += percentile_row("true RMS Dec, arcsec", s.rms_dec);
  out += percentile_row("measured / clear frames", s.measured_share);
  out += percentile_row("longest true > 2\" off, s", s.longest_over_2arcsec);
  out += fmt::format("silent       {} telescope runs went wrong without a reported failure\n",
                     s.silent_failures.size());
  for (const TelescopeRun& r : s.silent_failures)
    out += fmt::format("  seed {} {}: {}\n", r.seed, r.telescope, silent_failure(r));
  return out + failures_table(s);
}

}  // namespace lvmagp::app::survey
