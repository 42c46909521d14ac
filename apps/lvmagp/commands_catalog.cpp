// lvmagp catalog build: a HEALPix-partitioned catalog directory from star tables
// (astrometry/catalog_healpix.hpp), for --catalog DIR and the observatory's catalogs.
//
//   lvmagp catalog build IN... -o DIR [--max-mag 17] [--nside 32] [--ref-epoch 2016]
//                        [--ra-column NAME] [--dec-column NAME] [--mag-column NAME]
//                        [--pmra-column NAME] [--pmdec-column NAME] [--id-column NAME] [--json]
//
// Inputs are FITS binary tables, CSV, ECSV or plain tables as exported from the Gaia archive
// (docs/catalogs.md); a column option replaces the default names looked for (ra, dec,
// phot_g_mean_mag or mag, ...). Prints what was written: stars, cells, rows read, rows skipped
// (null magnitude or position), stars fainter than --max-mag and duplicate ids left out; --json
// as one object. Bad arguments, an unreadable input or an unwritable DIR: one line on stderr,
// exit 2.
//
//   lvmagp catalog simulate --cone RA,DEC,RADIUS [--cone ...] -o FILE [--sky default|synthetic]
//                           [--seed N] [--json]
//
// The simulated sky's own survey (sim/sky_export.hpp: Gaia-like positions, proper motions and
// magnitudes with their errors, 1 % of stars missing) within the cones (deg), written as a FITS
// star table for --catalog FILE or the config's catalogs: a guider run against `lvmagp sim`
// solves with it as it would with a Gaia extract on the real sky. --sky as `lvmagp sim
// --catalog` (default: Tycho-2 + synthetic).
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_healpix.hpp"
#include "astrometry/catalog_spec.hpp"
#include "astrometry/catalog_table.hpp"
#include "core/clock.hpp"
#include "core/time.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/world_cli.hpp"
#include "sim/sky_export.hpp"

namespace lvmagp::app {
namespace {

struct CatalogBuildArgs {
  std::vector<std::string> inputs;
  std::string dir;
  astrometry::HealpixBuildOptions options;
  std::string ra_column, dec_column, mag_column, pmra_column, pmdec_column, id_column;
  bool json = false;
};

// A column option given on the command line replaces the default names.
void set_column(const std::string& name, std::vector<std::string>& names) {
  if (!name.empty()) names = {name};
}

int run_catalog_build(CatalogBuildArgs a, Context& ctx) {
  auto& columns = a.options.read.columns;
  set_column(a.ra_column, columns.ra);
  set_column(a.dec_column, columns.dec);
  set_column(a.mag_column, columns.mag);
  set_column(a.pmra_column, columns.pmra);
  set_column(a.pmdec_column, columns.pmdec);
  set_column(a.id_column, columns.id);
  auto summary = astrometry::build_healpix_catalog(a.inputs, a.dir, a.options);
  if (!summary) {
    ctx.err << "lvmagp catalog build: " << summary.error().brief() << "\n";
    return 2;
  }
  const auto& s = *summary;
  if (a.json) {
    nlohmann::json out = {{"dir", s.dir},
                          {"nside", s.nside},
                          {"stars", s.stars},
                          {"cells", s.cells},
                          {"rows", s.rows},
                          {"skipped", s.skipped},
                          {"fainter", s.fainter},
                          {"duplicates", s.duplicates},
                          {"max_mag", a.options.max_mag}};
    ctx.out << out.dump() << "\n";
    return 0;
  }
  ctx.out << fmt::format(
      "wrote {}: {} stars in {} cells (nside {}, mag <= {}); {} rows read, {} skipped (null "
      "magnitude or position), {} fainter, {} duplicates\n",
      s.dir, s.stars, s.cells, s.nside, a.options.max_mag, s.rows, s.skipped, s.fainter,
      s.duplicates);
  return 0;
}

struct CatalogSimulateArgs {
  std::vector<std::vector<double>> cones;
  std::string path;
  std::string sky = "default";
  sim::SkyExportOptions options;
  bool json = false;
};

int run_catalog_simulate(const CatalogSimulateArgs& a, Context& ctx) {
  auto fail = [&ctx](const std::string& why) {
    ctx.err << "lvmagp catalog simulate: " << why << "\n";
    return 2;
  };
  std::vector<astrometry::ConeQuery> cones;
  for (const auto& c : a.cones) {
    if (c.size() != 3) return fail("--cone takes RA,DEC,RADIUS (deg)");
    astrometry::ConeQuery q{c[0], c[1], c[2], a.options.faint_mag};
    if (auto st = astrometry::validate(q); !st) return fail("--cone: " + st.error().message);
    cones.push_back(q);
  }
  std::string warning;
  auto sky = simulated_sky_named(a.sky, &warning);
  if (!sky)
    return fail(sky.error().code == core::ErrorCode::kInvalidArgument
                    ? "--sky " + sky.error().message
                    : sky.error().message);
  if (!warning.empty()) ctx.err << "lvmagp catalog simulate: " << warning << "\n";
  auto stars = sim::export_sky(**sky, cones, a.options);
  if (!stars) return fail(stars.error().message);
  if (auto st = astrometry::write_catalog_table(a.path, *stars); !st)
    return fail(st.error().message);
  if (a.json) {
    ctx.out << nlohmann::json{{"file", a.path}, {"stars", stars->size()}, {"cones", cones.size()}}
                   .dump()
            << "\n";
  } else {
    ctx.out << fmt::format("wrote {}: {} stars of the simulated sky in {} cone(s), mag <= {}\n",
                           a.path, stars->size(), cones.size(), a.options.faint_mag);
  }
  return 0;
}

struct CatalogConeArgs {
  double ra_deg = std::nan("");
  double dec_deg = std::nan("");
  double radius_arcmin = std::nan("");
  double max_mag = 17.0;
  int max_stars = 3000;
  std::string sky = "default";
  std::string catalog;  // a spec; empty: the simulated sky
  double epoch_jyear = std::nan("");
  std::string format = "csv";
};

// One GSC 1.x line as INDI's CCD simulator scans it ("%10s %f %f %f %f %f %d %d %4s %2s %f %d":
// id, RA and Dec in degrees, position error, magnitude and its error, band, class, plate, origin,
// distance from the centre in arcmin, direction).
std::string gsc_line(const astrometry::CatalogStar& star, core::SkyPosition at,
                     double dist_arcmin) {
  return fmt::format("{:010d} {:.7f} {:+.7f} 0.2 {:.2f} 0.20 0 0 LVMA LV {:.3f} 0\n",
                     star.id % 10000000000ULL, at.ra.wrap_0_360().deg(), at.dec.deg(), star.mag,
                     dist_arcmin);
}

int run_catalog_cone(const CatalogConeArgs& a, Context& ctx) {
  auto fail = [&ctx](const std::string& why) {
    ctx.err << "lvmagp catalog cone: " << why << "\n";
    return 2;
  };
  if (!(a.radius_arcmin > 0.0) || !std::isfinite(a.radius_arcmin))
    return fail(fmt::format("--radius-arcmin {} must be finite and > 0", a.radius_arcmin));
  if (a.max_stars < 1) return fail(fmt::format("--max-stars {} must be >= 1", a.max_stars));
  astrometry::ConeQuery q{a.ra_deg, a.dec_deg, a.radius_arcmin / 60.0, a.max_mag};
  if (!std::isfinite(a.ra_deg) || !std::isfinite(a.dec_deg))
    return fail("--ra and --dec are required (degrees)");
  if (auto st = astrometry::validate(q); !st) return fail(st.error().message);
  std::string warning;
  auto cat = a.catalog.empty() ? simulated_sky_named(a.sky, &warning)
                               : astrometry::open_catalog(a.catalog);
  if (!cat) return fail(cat.error().message);
  if (!warning.empty()) ctx.err << "lvmagp catalog cone: " << warning << "\n";
  auto stars = (*cat)->cone(q);
  if (!stars) return fail(stars.error().message);
  std::stable_sort(stars->begin(), stars->end(),
                   [](const auto& x, const auto& y) { return x.mag < y.mag; });
  if (stars->size() > static_cast<std::size_t>(a.max_stars))
    stars->resize(static_cast<std::size_t>(a.max_stars));
  core::RealClock clock;
  const double epoch =
      std::isfinite(a.epoch_jyear) ? a.epoch_jyear : core::julian_epoch(clock.now());
  const core::SkyPosition centre{core::Angle::from_deg(a.ra_deg), core::Angle::from_deg(a.dec_deg)};
  if (a.format == "csv") ctx.out << "id,ra_deg,dec_deg,mag\n";
  for (const auto& star : *stars) {
    const core::SkyPosition at =
        astrometry::apply_proper_motion(star, epoch - astrometry::kCatalogEpochYr);
    if (a.format == "gsc") {
      ctx.out << gsc_line(star, at,
                          core::separation(centre.ra, centre.dec, at.ra, at.dec).deg() * 60.0);
    } else {
      ctx.out << fmt::format("{},{:.8f},{:.8f},{:.3f}\n", star.id, at.ra.wrap_0_360().deg(),
                             at.dec.deg(), star.mag);
    }
  }
  return 0;
}

void add_catalog_cone(CLI::App& catalog, Context& ctx) {
  auto a = std::make_shared<CatalogConeArgs>();
  CLI::App* c = catalog.add_subcommand(
      "cone", "Print a catalog's stars in a cone, brightest first (CSV, or GSC lines for INDI)");
  c->add_option("--ra", a->ra_deg, "centre RA, deg")->required();
  c->add_option("--dec", a->dec_deg, "centre Dec, deg (--dec=-30 for a negative one)")->required();
  c->add_option("--radius-arcmin", a->radius_arcmin, "radius, arcmin")->required();
  c->add_option("--max-mag", a->max_mag, "faintest star listed")->capture_default_str();
  c->add_option("--max-stars", a->max_stars, "at most this many (the brightest)")
      ->capture_default_str();
  auto* sky = c->add_option("--sky", a->sky,
                            "the simulated sky: default (Tycho-2 + synthetic) "
                            "or synthetic")
                  ->capture_default_str();
  c->add_option("--catalog", a->catalog, "a catalog spec (docs/catalogs.md) instead of the sky")
      ->excludes(sky);
  c->add_option("--epoch", a->epoch_jyear, "Julian year of the positions (default: now)");
  c->add_option("--format", a->format, "csv or gsc (INDI's CCD simulator's GSC lines)")
      ->check(CLI::IsMember({"csv", "gsc"}))
      ->capture_default_str();
  c->callback([a, &ctx] { ctx.exit_code = run_catalog_cone(*a, ctx); });
}

void add_catalog_simulate(CLI::App& catalog, Context& ctx) {
  auto a = std::make_shared<CatalogSimulateArgs>();
  CLI::App* c = catalog.add_subcommand(
      "simulate", "Write the simulated sky's survey (a Gaia-like extract) within cones");
  c->add_option("--cone", a->cones, "RA,DEC,RADIUS in deg, repeatable")
      ->required()
      ->delimiter(',')
      ->expected(1, 1000);
  c->add_option("-o,--output", a->path, "FITS table to write")->required();
  c->add_option("--sky", a->sky, "default (Tycho-2 + synthetic) or synthetic")
      ->capture_default_str();
  c->add_option("--max-mag", a->options.faint_mag, "faintest star listed")->capture_default_str();
  c->add_option("--seed", a->options.seed, "seed of the survey's errors")->capture_default_str();
  c->add_flag("--json", a->json, "print one JSON object");
  c->callback([a, &ctx] { ctx.exit_code = run_catalog_simulate(*a, ctx); });
}

}  // namespace

void add_catalog_command(CLI::App& app, Context& ctx) {
  CLI::App* catalog = app.add_subcommand("catalog", "star catalogs for the plate solver");
  catalog->require_subcommand(1);
  auto a = std::make_shared<CatalogBuildArgs>();
  CLI::App* build = catalog->add_subcommand(
      "build", "Write a HEALPix-partitioned catalog directory from star tables (Gaia exports)");
  build->add_option("inputs", a->inputs, "FITS, CSV, ECSV or plain star tables")->required();
  build->add_option("-o,--output", a->dir, "directory to write (created; index.json replaced)")
      ->required();
  build->add_option("--max-mag", a->options.max_mag, "faintest star kept")->capture_default_str();
  build->add_option("--nside", a->options.nside, "HEALPix NESTED nside of the cells")
      ->capture_default_str();
  build
      ->add_option("--ref-epoch", a->options.read.ref_epoch_yr,
                   "Julian year of the positions when a table has no ref_epoch column")
      ->capture_default_str();
  build->add_option("--ra-column", a->ra_column, "RA column (default: ra)");
  build->add_option("--dec-column", a->dec_column, "Dec column (default: dec)");
  build->add_option("--mag-column", a->mag_column,
                    "magnitude column (default: phot_g_mean_mag, mag)");
  build->add_option("--pmra-column", a->pmra_column, "pm RA*cos(Dec) column (default: pmra)");
  build->add_option("--pmdec-column", a->pmdec_column, "pm Dec column (default: pmdec)");
  build->add_option("--id-column", a->id_column, "id column (default: source_id)");
  build->add_flag("--json", a->json, "print one JSON object");
  build->callback([a, &ctx] { ctx.exit_code = run_catalog_build(*a, ctx); });
  add_catalog_simulate(*catalog, ctx);
  add_catalog_cone(*catalog, ctx);
}

}  // namespace lvmagp::app
