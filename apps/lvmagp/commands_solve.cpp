// lvmagp solve: plate-solve a FITS frame (stars by astrometry::extract_stars: DAOFIND, then the
// built-in hinted solver or Debian's astrometry.net).
//
//   lvmagp solve FILE.fits [--hdu N|NAME] [--ra DEG --dec DEG --radius DEG]
//                [--scale ARCSEC_PER_PX] [--scale-tolerance FRAC]
//                [--backend builtin|astrometry.net] [--fallback] [--index-dir DIR]
//                [--catalog SPEC]... [--json]
//
// --catalog names the star catalog (astrometry/catalog_spec.hpp; default tycho2, the Tycho-2
// stars of Debian's astrometry.net index); given several times, a frame the first does not solve
// is tried with the next. The JSON says which one solved it ("catalog") and how many stars
// matched ("matched").
// --fallback hands a frame the built-in solver does not solve to astrometry.net; --index-dir is
// the cache of astrometry.net's patch indexes (built on demand from the catalog; default
// $XDG_CACHE_HOME/lvmagp/astrometry). A missing solve-field is an unsolved frame whose reason
// names the program and the Debian package.
//
// The position hint defaults to the RA/DEC header cards (degrees, or sexagesimal hours/degrees
// strings). ra/dec printed are those of the image centre ((NAXIS1 + 1) / 2, (NAXIS2 + 1) / 2);
// pa is the PA of the image +y axis east of north. A solved frame exits 0; an unsolvable one
// prints "solved": false with a reason and exits 1; bad arguments or an unreadable file exit 2.
// Time is measured on a RealClock (the library reads no clock itself).
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_spec.hpp"
#include "astrometry/extract.hpp"
#include "astrometry/solver.hpp"
#include "core/clock.hpp"
#include "core/sexagesimal.hpp"
#include "core/time.hpp"
#include "image/fits.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct SolveArgs {
  std::string file;
  std::string hdu;
  std::optional<double> ra_deg, dec_deg;
  double radius_deg = astrometry::SolveOptions{}.search_radius_deg;
  double scale_arcsec_per_px = astrometry::SolveOptions{}.scale_arcsec_per_px;
  double scale_tolerance = astrometry::SolveOptions{}.scale_tolerance;
  std::string backend = "builtin";
  bool fallback = false;
  std::string index_dir;
  std::vector<std::string> catalogs{"tycho2"};
  bool json = false;
};

int bad_argument(Context& ctx, const std::string& message) {
  ctx.err << "lvmagp solve: " << message << "\n";
  return 2;
}

image::HduSelector hdu_of(const std::string& text) {
  if (text.empty()) return {};
  try {
    std::size_t used = 0;
    const int index = std::stoi(text, &used);
    if (used == text.size()) return index;
  } catch (const std::exception&) {
  }
  return text;
}

// A header card as degrees: a number, or a sexagesimal string (hours for RA).
std::optional<double> card_deg(const image::Header& h, const std::string& key, bool hours) {
  if (auto d = h.get_double(key)) return *d;
  if (auto s = h.get_string(key)) {
    auto a = hours ? core::parse_hours(*s) : core::parse_degrees(*s);
    if (a) return a->deg();
  }
  return std::nullopt;
}

nlohmann::json wcs_cards(const astrometry::Wcs& wcs) {
  image::Header h;
  wcs.to_header(h);
  nlohmann::json cards = nlohmann::json::object();
  for (const auto& c : h.cards()) std::visit([&](const auto& v) { cards[c.key] = v; }, c.value);
  return cards;
}

int run_solve(const SolveArgs& a, Context& ctx) {
  auto backend = astrometry::parse_solver_backend(a.backend);
  if (!backend) return bad_argument(ctx, "--backend: " + backend.error().message);
  if (a.ra_deg.has_value() != a.dec_deg.has_value())
    return bad_argument(ctx, "--ra and --dec go together");
  auto fits = image::read_fits_image(a.file, hdu_of(a.hdu));
  if (!fits) return bad_argument(ctx, fits.error().brief());

  astrometry::SolveOptions options;
  options.width_px = fits->pixels.width();
  options.height_px = fits->pixels.height();
  options.search_radius_deg = a.radius_deg;
  options.scale_arcsec_per_px = a.scale_arcsec_per_px;
  options.scale_tolerance = a.scale_tolerance;
  std::optional<double> ra = a.ra_deg, dec = a.dec_deg;
  if (!ra) {
    ra = card_deg(fits->header, "RA", true);
    dec = card_deg(fits->header, "DEC", false);
    if (!ra || !dec)
      return bad_argument(ctx, "no --ra/--dec given and no RA/DEC cards in " + a.file);
  }
  options.hint = core::SkyPosition{core::Angle::from_deg(*ra), core::Angle::from_deg(*dec)};
  // Proper motions to the frame's epoch (DATE-OBS); without the card, the catalog's J2000.
  auto date = image::date_obs(fits->header);
  if (!date) return bad_argument(ctx, a.file + ": " + date.error().message);
  if (*date) options.epoch_jyear = (*date)->julian_epoch();
  if (auto v = options.validate(); !v) return bad_argument(ctx, v.error().message);

  auto catalogs = astrometry::open_catalogs(a.catalogs);
  if (!catalogs) return bad_argument(ctx, "--catalog " + catalogs.error().message);
  core::RealClock clock;
  const auto elapsed = astrometry::elapsed_seconds(clock);
  // Star extraction: background mesh + DAOFIND (astrometry/extract.hpp), FITS pixels out.
  auto extracted = astrometry::extract_stars(fits->pixels);
  if (!extracted) return bad_argument(ctx, "star extraction: " + extracted.error().brief());
  const std::vector<astrometry::ImageStar> stars = std::move(*extracted);
  const double extract_s = elapsed();

  nlohmann::json out;
  auto unsolved = [&](const std::string& reason) {
    out["solved"] = false;
    out["reason"] = reason;
    out["n_stars"] = stars.size();
    if (a.json)
      ctx.out << out.dump() << "\n";
    else
      ctx.out << a.file << ": not solved: " << reason << "\n";
    return 1;
  };
  if (stars.size() < 4)
    return unsolved(fmt::format("{} stars detected; a solve needs at least 4", stars.size()));

  astrometry::MakeSolverOptions mo;
  mo.astrometry_net_fallback = a.fallback;
  mo.astrometry_net_index_dir = a.index_dir;
  auto solver = astrometry::make_solver(*backend, *catalogs, mo);
  if (!solver) return unsolved(solver.error().brief());
  const double start_s = elapsed();
  auto result = (*solver)->solve(stars, options, [&] { return elapsed() - start_s; });
  if (!result) {
    if (result.error().code == core::ErrorCode::kInvalidArgument)
      return unsolved(result.error().message);
    return unsolved(result.error().brief());
  }
  if (!result->solved) return unsolved(result->reason);

  out["solved"] = true;
  out["ra"] = result->centre.ra.deg();
  out["dec"] = result->centre.dec.deg();
  out["pa"] = result->pa.deg();
  out["scale"] = result->scale_arcsec_per_px;
  out["parity"] = result->parity;
  out["rms_arcsec"] = result->rms_arcsec;
  out["n_matched"] = result->n_matched();
  out["matched"] = result->n_matched();
  out["catalog"] = result->catalog.empty() ? catalogs->front()->name() : result->catalog;
  out["n_stars"] = stars.size();
  out["log_odds"] = result->log_odds;
  out["time_ms"] = result->time_s * 1e3;
  out["extract_ms"] = extract_s * 1e3;
  out["backend"] = std::string(astrometry::to_string(
      result->used_fallback && result->catalog.empty() ? astrometry::SolverBackend::kAstrometryNet
                                                       : *backend));
  out["wcs"] = wcs_cards(result->wcs);
  if (a.json)
    ctx.out << out.dump() << "\n";
  else
    ctx.out << a.file << ": " << result->brief() << "\n";
  return 0;
}

}  // namespace

void add_solve_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<SolveArgs>();
  CLI::App* cmd =
      app.add_subcommand("solve", "Plate-solve a FITS frame (built-in or astrometry.net)");
  cmd->add_option("file", a->file, "FITS file")->required();
  cmd->add_option("--hdu", a->hdu, "HDU index (0 = primary) or EXTNAME; default: first image");
  cmd->add_option("--ra", a->ra_deg, "hint: ICRS RA of the frame centre, deg (default: RA card)");
  cmd->add_option("--dec", a->dec_deg, "hint: ICRS Dec, deg (default: DEC card)");
  cmd->add_option("--radius", a->radius_deg, "search radius around the hint, deg")
      ->capture_default_str();
  cmd->add_option("--scale", a->scale_arcsec_per_px, "pixel-scale hint, arcsec/px")
      ->capture_default_str();
  cmd->add_option("--scale-tolerance", a->scale_tolerance, "fractional scale tolerance")
      ->capture_default_str();
  cmd->add_option("--backend", a->backend, "builtin | astrometry.net")->capture_default_str();
  cmd->add_flag("--fallback", a->fallback,
                "builtin: try astrometry.net on a frame it does not solve");
  cmd->add_option("--index-dir", a->index_dir,
                  "astrometry.net index cache (default $XDG_CACHE_HOME/lvmagp/astrometry)");
  cmd->add_option("--catalog", a->catalogs,
                  "catalog spec, repeatable: tried in order (tycho2, tycho2:PATH, index:PATH, a "
                  "Gaia export .fits/.csv/.ecsv, a plain RA/Dec/mag table, a HEALPix directory; "
                  "docs/catalogs.md)")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->callback([a, &ctx] { ctx.exit_code = run_solve(*a, ctx); });
}

}  // namespace lvmagp::app
