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
#include "astrometry/catalog_table.hpp"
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
}

}  // namespace lvmagp::app
