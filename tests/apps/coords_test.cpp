// lvmagp coords, driven in-process through lvmagp::app::run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"

namespace lvmagp::app {
namespace {

// The place the command should print, from the core library with the same inputs.
core::ObservedPlace expected_place(double ra_deg, double dec_deg, const char* utc,
                                   const core::Site& site, double pressure_hpa) {
  core::ObservingConditions c = core::ObservingConditions::for_site(site);
  c.pressure_hpa = pressure_hpa;
  core::IcrsStar star;
  star.ra = core::Angle::from_deg(ra_deg);
  star.dec = core::Angle::from_deg(dec_deg);
  const auto p = core::icrs_to_observed(star, *core::Time::from_iso(utc), site, c);
  EXPECT_TRUE(p.has_value());
  return *p;
}

TEST(CoordsCommand, JsonHasExactlyTheDocumentedKeys) {
  const CliRun r = run_cli({"coords", "--ra", "83.8221", "--dec", "-5.3911", "--utc",
                            "2026-12-13T03:04:05.25Z", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  std::sort(keys.begin(), keys.end());
  EXPECT_EQ(keys, (std::vector<std::string>{"airmass", "alt", "az", "dec_app", "ha", "lst",
                                            "parallactic_angle", "ra_app"}));
  // Values: degrees, lst in hours, equal to the library's for LCO's default weather (JSON
  // prints doubles with round-trip precision).
  const auto p = expected_place(83.8221, -5.3911, "2026-12-13T03:04:05.25Z", core::lco(),
                                core::standard_pressure_hpa(core::lco().height_m));
  EXPECT_DOUBLE_EQ(j["alt"].get<double>(), p.alt.deg());
  EXPECT_DOUBLE_EQ(j["az"].get<double>(), p.az.deg());
  EXPECT_DOUBLE_EQ(j["ha"].get<double>(), p.ha.deg());
  EXPECT_DOUBLE_EQ(j["ra_app"].get<double>(), p.ra_app.deg());
  EXPECT_DOUBLE_EQ(j["dec_app"].get<double>(), p.dec_app.deg());
  EXPECT_DOUBLE_EQ(j["parallactic_angle"].get<double>(), p.parallactic_angle.deg());
  EXPECT_DOUBLE_EQ(j["airmass"].get<double>(), p.airmass);
  EXPECT_DOUBLE_EQ(j["lst"].get<double>(), p.lst.hours());
}

TEST(CoordsCommand, SiteAndWeatherReachTheTransform) {
  const CliRun r =
      run_cli({"coords", "--ra", "83.8221", "--dec", "-5.3911", "--utc", "2026-12-13T15:00:00Z",
               "--site", "khao", "--pressure", "0", "--temperature", "-5", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto p = expected_place(83.8221, -5.3911, "2026-12-13T15:00:00Z", core::khao(), 0.0);
  // Pressure 0: no refraction, so the temperature does not matter and the place is geometric.
  EXPECT_DOUBLE_EQ(j["alt"].get<double>(), p.alt.deg());
  EXPECT_DOUBLE_EQ(j["az"].get<double>(), p.az.deg());
  // Independent of the transform: without refraction HA = LST - RA_app, up to diurnal
  // aberration (0.32" cos(lat) / cos(Dec), < 0.5") and polar motion (0 here); allow 1".
  const double ha_from_lst =
      core::Angle::from_deg(j["lst"].get<double>() * 15.0 - j["ra_app"].get<double>())
          .wrap_pm180()
          .deg();
  EXPECT_NEAR(j["ha"].get<double>(), ha_from_lst, 1.0 / 3600.0);
  // KHAO is at 127.08 deg E: its LST differs from LCO's by the longitude difference.
  const CliRun lco = run_cli(
      {"coords", "--ra", "83.8221", "--dec", "-5.3911", "--utc", "2026-12-13T15:00:00Z", "--json"});
  ASSERT_EQ(lco.code, 0);
  const double dlst_deg =
      (j["lst"].get<double>() - nlohmann::json::parse(lco.out)["lst"].get<double>()) * 15.0;
  EXPECT_NEAR(core::Angle::from_deg(dlst_deg - (127.0 + 4.0 / 60 + 56.1 / 3600 + 70.70056))
                  .wrap_pm180()
                  .deg(),
              0.0, 1e-9);
}

TEST(CoordsCommand, TableIsReadable) {
  const CliRun r = run_cli(
      {"coords", "--ra", "83.8221", "--dec", "-5.3911", "--utc", "2026-12-13T03:04:05.25Z"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* word : {"alt", "az", "ha", "ra_app", "dec_app", "parallactic_angle", "airmass",
                           "lst", "2026-12-13T03:04:05.250Z", "lco"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << "missing '" << word << "' in\n" << r.out;
  }
}

TEST(CoordsCommand, DefaultTimeIsNow) {
  const CliRun r = run_cli({"coords", "--ra", "10", "--dec", "-30", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out).contains("lst"));
}

// Bad arguments: exit code 2 and exactly one line on stderr that names the problem.
TEST(CoordsCommand, BadArgumentsExitTwoWithOneLine) {
  struct Case {
    std::vector<std::string> args;
    const char* word;
  };
  const Case cases[] = {
      {{"coords", "--ra", "10", "--dec", "95"}, "--dec 95"},
      {{"coords", "--ra", "-1", "--dec", "5"}, "--ra"},
      {{"coords", "--ra", "10", "--dec", "5", "--site", "mars"}, "mars"},
      {{"coords", "--ra", "10", "--dec", "5", "--utc", "tomorrow"}, "tomorrow"},
      {{"coords", "--ra", "10", "--dec", "5", "--utc", "2026-02-30"}, "day"},
      {{"coords", "--ra", "10", "--dec", "5", "--pressure", "-3"}, "--pressure"},
      {{"coords", "--dec", "5"}, "--ra"},
  };
  for (const auto& c : cases) {
    const CliRun r = run_cli(c.args);
    EXPECT_EQ(r.code, 2) << c.word;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(c.word), std::string::npos) << "want '" << c.word << "' in: " << r.err;
  }
}

}  // namespace
}  // namespace lvmagp::app
