// tests/support/demo_json_checks.hpp: the checks of one telescope's entry in `lvmagp demo --json`
// (issue 7's shape), shared by the in-process demo test (tests/apps/demo_test.cpp) and the
// RabbitMQ one (tests/actor/broker/demo_broker_test.cpp). Every number must be present and
// finite; the bounds differ per run (length of guiding, transport, sanitizers) and come in
// DemoBounds. Templates over the JSON type: nlohmann::json in the apps tests, actor::Json
// (nlohmann::ordered_json) in the broker tests. Test-only.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

namespace lvmagp::testing {

// `o[key]` as a finite number; a missing key, another type or a non-finite value fails the test
// (and gives NaN).
template <class Json>
double demo_number(const Json& o, const char* key) {
  if (!o.is_object() || !o.contains(key) || !o[key].is_number()) {
    ADD_FAILURE() << key << " is missing or not a number in " << o.dump();
    return std::nan("");
  }
  const double v = o[key].template get<double>();
  EXPECT_TRUE(std::isfinite(v)) << key;
  return v;
}

struct DemoBounds {
  // Focus: true FWHM at the final position over the true curve's minimum (issue 7: within 2 %).
  double max_fwhm_ratio = 1.02;
  // Acquisition: corrections (the demo's limit is 5; issue 7 asks <= 2).
  double max_iterations = 5.0;
  // Acquisition: the measured final error; the guider's own tolerance is 1".
  double max_final_error_arcsec = 1.0;
  // Acquisition: the blind pointing's error is at least this (unset: not checked).
  std::optional<double> min_initial_error_arcsec;
  // Acquisition: "converged" must be true.
  bool require_converged = false;
  // Acquisition: the true final error (from the simulator) stays below this. Unset: not checked.
  std::optional<double> max_true_final_error_arcsec;
  // The truth entries (true_final_error_arcsec) must be present; otherwise checked when present.
  bool require_truth = false;
  // Guiding: at least this many frames.
  double min_frames = 1.0;
  // Guiding: at least one frame was measured ("measured" >= 1).
  bool require_measured = false;
  // Guiding: measured RMS per axis (RA, Dec) below this (unset: only finite).
  std::optional<double> max_rms_arcsec;
  // Guiding: true RMS per axis below this, when the entries are present (unset: not checked).
  std::optional<double> max_true_rms_arcsec;
};

// One telescope's entry `t` ("focus", "acquisition", "guide"), against `b`.
template <class Json>
void check_demo_telescope(const Json& t, const DemoBounds& b) {
  EXPECT_FALSE(t.contains("error")) << t.dump();
  const Json& f = t["focus"];
  demo_number(f, "best_dt");
  demo_number(f, "true_dt");
  demo_number(f, "fwhm_at_best_arcsec");
  const double fmin = demo_number(f, "fwhm_min_true_arcsec");
  EXPECT_LT(demo_number(f, "fwhm_true_at_final_arcsec") / fmin, b.max_fwhm_ratio) << f.dump();

  const Json& a = t["acquisition"];
  if (b.require_converged) {
    EXPECT_TRUE(a.value("converged", false)) << a.dump();
  }
  EXPECT_LE(demo_number(a, "iterations"), b.max_iterations);
  EXPECT_GT(demo_number(a, "seconds"), 0.0);
  if (b.min_initial_error_arcsec) {
    EXPECT_GT(demo_number(a, "initial_error_arcsec"), *b.min_initial_error_arcsec);
  }
  EXPECT_LT(demo_number(a, "final_error_arcsec"), b.max_final_error_arcsec);
  if (b.max_true_final_error_arcsec && (b.require_truth || a.contains("true_final_error_arcsec"))) {
    EXPECT_LT(demo_number(a, "true_final_error_arcsec"), *b.max_true_final_error_arcsec);
  }

  const Json& g = t["guide"];
  EXPECT_GE(demo_number(g, "frames"), b.min_frames);
  if (b.require_measured) {
    EXPECT_GE(g.value("measured", 0), 1) << g.dump();
  }
  const double rms_ra = demo_number(g, "rms_ra_arcsec");
  const double rms_dec = demo_number(g, "rms_dec_arcsec");
  if (b.max_rms_arcsec) {
    EXPECT_LT(rms_ra, *b.max_rms_arcsec);
    EXPECT_LT(rms_dec, *b.max_rms_arcsec);
  }
  if (b.max_true_rms_arcsec && g.contains("true_rms_ra_arcsec")) {
    EXPECT_LT(demo_number(g, "true_rms_ra_arcsec"), *b.max_true_rms_arcsec);
    EXPECT_LT(demo_number(g, "true_rms_dec_arcsec"), *b.max_true_rms_arcsec);
  }
  demo_number(g, "rms_pa_deg");
}

}  // namespace lvmagp::testing
