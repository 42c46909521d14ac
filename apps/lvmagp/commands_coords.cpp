// lvmagp coords: the observed place of an ICRS position at a site and instant (core/observed).
//
//   lvmagp coords --ra DEG --dec DEG [--utc ISO8601] [--site lco|khao] [--pressure HPA]
//                 [--temperature C] [--json]
//
// Without --utc the time is now, read once through core::RealClock. The weather defaults are
// core::ObservingConditions::for_site (standard pressure of the site's height, 10 C, 20 %,
// 0.62 um). --json prints one object with the keys alt, az, ha, ra_app, dec_app,
// parallactic_angle, airmass (null below the horizon), lst; angles in degrees, lst in hours.
// Bad arguments print one line on stderr and exit with 2.
#include <cmath>
#include <memory>
#include <ostream>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/clock.hpp"
#include "core/observed.hpp"
#include "core/sexagesimal.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct CoordsOptions {
  double ra_deg = 0.0;
  double dec_deg = 0.0;
  std::string utc;  // empty: now
  std::string site = "lco";
  double pressure_hpa = 0.0;
  double temperature_degc = 0.0;
  bool pressure_given = false;
  bool temperature_given = false;
  bool json = false;
};

int bad_argument(Context& ctx, const std::string& message) {
  ctx.err << "lvmagp coords: " << message << "\n";
  return 2;
}

void print_json(const core::ObservedPlace& p, std::ostream& out) {
  nlohmann::json j;
  j["alt"] = p.alt.deg();
  j["az"] = p.az.deg();
  j["ha"] = p.ha.deg();
  j["ra_app"] = p.ra_app.deg();
  j["dec_app"] = p.dec_app.deg();
  j["parallactic_angle"] = p.parallactic_angle.deg();
  if (std::isfinite(p.airmass)) {
    j["airmass"] = p.airmass;
  } else {
    j["airmass"] = nullptr;  // below the horizon
  }
  j["lst"] = p.lst.hours();
  out << j.dump() << "\n";
}

void print_table(const CoordsOptions& o, const core::Site& site, const std::string& when,
                 const core::ObservingConditions& c, const core::ObservedPlace& p,
                 std::ostream& out) {
  using core::format_degrees;
  using core::format_hours;
  out << fmt::format("ICRS RA {:.6f} deg, Dec {:+.6f} deg (J2000.0) seen from {} at {}\n", o.ra_deg,
                     o.dec_deg, site.name, when);
  out << fmt::format("weather: {:.1f} hPa, {:.1f} C, humidity {:.2f}, wavelength {:.2f} um\n",
                     c.pressure_hpa, c.temperature_degc, c.relative_humidity, c.wavelength_um);
  const auto row = [&out](const char* name, double value, const char* unit,
                          const std::string& sexagesimal) {
    out << fmt::format("  {:<18} {:>12.6f} {:<4} {}\n", name, value, unit, sexagesimal);
  };
  row("alt", p.alt.deg(), "deg", format_degrees(p.alt, 1));
  row("az", p.az.deg(), "deg", format_degrees(p.az, 1));
  row("ha", p.ha.deg(), "deg", format_degrees(p.ha / 15.0, 2) + " h");
  row("ra_app", p.ra_app.deg(), "deg", format_hours(p.ra_app, 3));
  row("dec_app", p.dec_app.deg(), "deg", format_degrees(p.dec_app, 2));
  row("parallactic_angle", p.parallactic_angle.deg(), "deg", "");
  if (std::isfinite(p.airmass)) {
    row("airmass", p.airmass, "", "");
  } else {
    out << fmt::format("  {:<18} {:>12}\n", "airmass", "below horizon");
  }
  row("lst", p.lst.hours(), "h", format_hours(p.lst, 2));
}

int run_coords(const CoordsOptions& o, Context& ctx) {
  if (!std::isfinite(o.ra_deg) || o.ra_deg < 0.0 || o.ra_deg > 360.0)
    return bad_argument(ctx, fmt::format("--ra {} is outside [0, 360] deg", o.ra_deg));
  if (!std::isfinite(o.dec_deg) || std::abs(o.dec_deg) > 90.0)
    return bad_argument(ctx, fmt::format("--dec {} is outside [-90, 90] deg", o.dec_deg));
  const auto site = core::site_by_name(o.site);
  if (!site) return bad_argument(ctx, "--site: " + site.error().message);

  auto time = o.utc.empty() ? core::Time::from_time_point(core::RealClock{}.now())
                            : core::Time::from_iso(o.utc, core::TimeScale::kUtc);
  if (!time) return bad_argument(ctx, "--utc: " + time.error().message);

  core::ObservingConditions conditions = core::ObservingConditions::for_site(*site);
  if (o.pressure_given) conditions.pressure_hpa = o.pressure_hpa;
  if (o.temperature_given) conditions.temperature_degc = o.temperature_degc;
  if (auto s = conditions.validate(); !s) {
    const std::string& m = s.error().message;
    if (m.find("pressure_hpa") != std::string::npos)
      return bad_argument(ctx,
                          fmt::format("--pressure {} is outside [0, 2000] hPa", o.pressure_hpa));
    if (m.find("temperature_degc") != std::string::npos)
      return bad_argument(
          ctx, fmt::format("--temperature {} is outside [-150, 200] C", o.temperature_degc));
    return bad_argument(ctx, m);
  }

  const auto context = core::ObservationContext::make(*time, *site, conditions);
  if (!context) return bad_argument(ctx, context.error().message);
  core::IcrsStar star;
  star.ra = core::Angle::from_deg(o.ra_deg);
  star.dec = core::Angle::from_deg(o.dec_deg);
  const auto place = context->icrs_to_observed(star);
  if (!place) return bad_argument(ctx, place.error().message);

  if (o.json) {
    print_json(*place, ctx.out);
  } else {
    const auto when = time->to_iso(3);
    print_table(o, *site, when ? *when : std::string("?"), conditions, *place, ctx.out);
  }
  return 0;
}

}  // namespace

void add_coords_command(CLI::App& app, Context& ctx) {
  auto options = std::make_shared<CoordsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "coords",
      "Observed place (alt/az, HA, apparent RA/Dec, parallactic angle, airmass, LST) "
      "of an ICRS position");
  cmd->add_option("--ra", options->ra_deg, "ICRS right ascension, J2000.0, degrees")->required();
  cmd->add_option("--dec", options->dec_deg, "ICRS declination, J2000.0, degrees")->required();
  cmd->add_option("--utc", options->utc,
                  "UTC instant, ISO 8601 (2026-12-13T03:04:05.25Z); default: now");
  cmd->add_option("--site", options->site, "observatory: lco or khao")->capture_default_str();
  cmd->add_option("--pressure", options->pressure_hpa,
                  "air pressure, hPa (0 = no refraction); default: standard pressure of the site");
  cmd->add_option("--temperature", options->temperature_degc, "air temperature, C; default: 10");
  cmd->add_flag("--json", options->json, "print one JSON object");
  cmd->callback([cmd, options, &ctx] {
    options->pressure_given = cmd->count("--pressure") > 0;
    options->temperature_given = cmd->count("--temperature") > 0;
    ctx.exit_code = run_coords(*options, ctx);
  });
}

}  // namespace lvmagp::app
