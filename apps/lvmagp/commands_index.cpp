// lvmagp index build: astrometry.net index files from the project's catalog, into the cache that
// the astrometry.net solver backend reads (astrometry/index_builder.hpp).
//
//   lvmagp index build --ra DEG --dec DEG [--radius DEG] [--dir DIR] [--mag-limit MAG]
//                      [--scales 0,1,...] [--catalog SPEC] [--json]
//   lvmagp index build --all-sky [--dir DIR] [--catalog SPEC] [--json]
//
// A patch is a cone (default radius 2 deg) of the catalog (--catalog, a spec of
// astrometry/catalog_spec.hpp; default tycho2) built with build-astrometry-index for the -P presets
// 0..7 (quads of 2'-32'); a patch already in the cache that contains the cone is reused. --all-sky
// builds one patch per HEALPix tile (slow: hours). Prints the directory, files, star count, whether
// it was reused and the wall time (read through core::RealClock). Exit 0 on success, 1 when the
// build fails (astrometry.net missing, a time limit), 2 on bad arguments.
#include <chrono>
#include <cmath>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_spec.hpp"
#include "astrometry/index_builder.hpp"
#include "core/clock.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct IndexBuildArgs {
  double ra_deg = NAN;
  double dec_deg = NAN;
  double radius_deg = astrometry::IndexBuildOptions{}.patch_radius_deg;
  double mag_limit = astrometry::IndexBuildOptions{}.mag_limit;
  std::vector<int> scales = astrometry::IndexBuildOptions{}.scales;
  bool all_sky = false;
  std::string dir;
  std::string catalog = "tycho2";
  bool json = false;
};

nlohmann::json patch_json(const astrometry::IndexPatch& p) {
  nlohmann::json j;
  j["dir"] = p.dir;
  j["ra"] = p.centre.ra.deg();
  j["dec"] = p.centre.dec.deg();
  j["radius"] = p.radius_deg;
  j["mag_limit"] = p.mag_limit;
  j["catalog"] = p.catalog_name;
  j["scales"] = p.scales;
  j["files"] = p.files;
  j["n_stars"] = p.n_stars;
  j["reused"] = p.reused;
  return j;
}

int run_index_build(const IndexBuildArgs& a, Context& ctx) {
  auto bad = [&ctx](const std::string& m) {
    ctx.err << "lvmagp index build: " << m << "\n";
    return 2;
  };
  const bool has_position = std::isfinite(a.ra_deg) || std::isfinite(a.dec_deg);
  if (a.all_sky && has_position) return bad("--all-sky takes no --ra/--dec");
  if (!a.all_sky && !(std::isfinite(a.ra_deg) && std::isfinite(a.dec_deg)))
    return bad("give --ra and --dec of the patch centre, or --all-sky");
  if (!a.all_sky && (a.ra_deg < 0.0 || a.ra_deg > 360.0))
    return bad(fmt::format("--ra {} is outside [0, 360] deg", a.ra_deg));
  if (!a.all_sky && std::abs(a.dec_deg) > 90.0)
    return bad(fmt::format("--dec {} is outside [-90, 90] deg", a.dec_deg));
  astrometry::IndexBuildOptions options;
  options.cache_dir = a.dir;
  options.patch_radius_deg = a.radius_deg;
  options.mag_limit = a.mag_limit;
  options.scales = a.scales;
  if (auto v = options.validate(); !v) return bad(v.error().message);

  auto catalog = astrometry::open_catalog(a.catalog);
  if (!catalog) return bad("--catalog " + a.catalog + ": " + catalog.error().message);

  core::RealClock clock;
  const auto start = clock.now();
  std::vector<astrometry::IndexPatch> patches;
  if (a.all_sky) {
    auto all = astrometry::build_all_sky_index(**catalog, options);
    if (!all) {
      ctx.err << "lvmagp index build: " << all.error().brief() << "\n";
      return 1;
    }
    patches = std::move(*all);
  } else {
    const core::SkyPosition centre{core::Angle::from_deg(a.ra_deg),
                                   core::Angle::from_deg(a.dec_deg)};
    auto patch = astrometry::patch_index(**catalog, centre, a.radius_deg, options);
    if (!patch) {
      ctx.err << "lvmagp index build: " << patch.error().brief() << "\n";
      return 1;
    }
    patches.push_back(std::move(*patch));
  }
  const double seconds = std::chrono::duration<double>(clock.now() - start).count();

  if (a.json) {
    nlohmann::json out;
    out["cache_dir"] =
        options.cache_dir.empty() ? astrometry::default_index_cache_dir() : options.cache_dir;
    out["time_s"] = seconds;
    out["patches"] = nlohmann::json::array();
    for (const auto& p : patches) out["patches"].push_back(patch_json(p));
    ctx.out << out.dump() << "\n";
    return 0;
  }
  for (const auto& p : patches)
    ctx.out << fmt::format(
        "{} {}: {} stars (mag <= {:.1f}) within {:.3f} deg of ({:.4f}, "
        "{:+.4f}), {} index files\n",
        p.reused ? "reused" : "built", p.dir, p.n_stars, p.mag_limit, p.radius_deg,
        p.centre.ra.deg(), p.centre.dec.deg(), p.files.size());
  ctx.out << fmt::format("{:.2f} s\n", seconds);
  return 0;
}

}  // namespace

void add_index_command(CLI::App& app, Context& ctx) {
  CLI::App* index =
      app.add_subcommand("index", "astrometry.net index files from the project's catalog");
  index->require_subcommand(1);
  auto a = std::make_shared<IndexBuildArgs>();
  CLI::App* build = index->add_subcommand(
      "build", "Build (or find in the cache) the index of a sky patch, or the all-sky set");
  build->add_option("--ra", a->ra_deg, "patch centre, ICRS RA, deg");
  build->add_option("--dec", a->dec_deg, "patch centre, ICRS Dec, deg");
  build->add_option("--radius", a->radius_deg, "patch radius, deg")->capture_default_str();
  build->add_option("--catalog", a->catalog, "catalog spec (docs/catalogs.md)")
      ->capture_default_str();
  build->add_option("--mag-limit", a->mag_limit, "faintest catalog star in a patch")
      ->capture_default_str();
  build->add_option("--scales", a->scales, "build-astrometry-index -P presets")
      ->delimiter(',')
      ->capture_default_str();
  build->add_flag("--all-sky", a->all_sky, "build the all-sky set (slow: hours)");
  build->add_option("--dir", a->dir,
                    "cache directory (default $XDG_CACHE_HOME/lvmagp/astrometry or "
                    "~/.cache/lvmagp/astrometry)");
  build->add_flag("--json", a->json, "print one JSON object");
  build->callback([a, &ctx] { ctx.exit_code = run_index_build(*a, ctx); });
}

}  // namespace lvmagp::app
