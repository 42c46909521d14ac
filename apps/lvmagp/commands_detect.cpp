// lvmagp detect: stars of a FITS frame (background, DAOFIND or SEP, PSF fits, the paper's
// selection), and lvmagp darkmap: a bad-pixel mask from dark frames.
//
//   lvmagp detect FILE.fits [--hdu N|NAME] [--detector daofind|sep] [--fwhm PX]
//                 [--threshold SIGMA] [--select N] [--mask MASK.fits]
//                 [--catalog SPEC [--match-radius PX]] [--json]
//   lvmagp darkmap DARK.fits... -o MASK.fits [--hdu N|NAME] [--hot-sigma S] [--cold-sigma S]
//                  [--json]
//
// detect prints every detection, each measured with the Gaussian and Moffat fits (the selection
// candidates by image::find_stars, the others here; the better model reports), as
//   {"stars":[{"x","y","flux","peak","fwhm","fwhm_x","fwhm_y","hfd","snr","selected","on_line"}],
//    "fwhm_frame","n_detected","n_on_lines","time_ms"}
// x, y in FITS pixels (first pixel centre = 1), flux ADU above background, peak the raw ADU,
// FWHMs and HFD in px (null when not measured), fwhm_frame null without a valid star; on_line
// marks a detection on a trail or a defective column (image/linear_features.hpp: never a
// candidate, never given to the solver). With
// --catalog each star also carries "catalog" (its catalog star through the header's WCS within
// --match-radius: {"id","mag","sep_arcsec"}, or null) and the object "catalog" (the name),
// "n_catalog_on_chip", "n_catalog_matched". A frame
// without stars is a valid empty list (exit 0). The mask: any image of the frame's size, non-zero
// marks a bad pixel (what darkmap writes). darkmap median-combines the darks and writes a uint16
// image of 0 (good) and 1 (bad) with cards NHOT, NCOLD, NNONFIN. Bad arguments or an unreadable
// or unusable file: one line on stderr, exit 2; a mask that cannot be written: exit 1. time_ms is
// measured on a RealClock (the library reads no clock).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_spec.hpp"
#include "astrometry/wcs.hpp"
#include "core/clock.hpp"
#include "core/time.hpp"
#include "image/badpixel.hpp"
#include "image/fits.hpp"
#include "image/select.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

struct DetectArgs {
  std::string file;
  std::string hdu;
  std::string detector = "daofind";
  double fwhm_px = image::DaofindOptions{}.fwhm_px;
  double threshold_sigma = image::DaofindOptions{}.threshold_sigma;
  int select = image::SelectOptions{}.n_best;
  std::string mask;
  std::string catalog;  // cross-match with this catalog through the header's WCS
  double match_radius_px = 2.0;
  bool json = false;
};

struct DarkmapArgs {
  std::vector<std::string> files;
  std::string output;
  std::string hdu;
  double hot_sigma = image::BadPixelOptions{}.hot_sigma;
  double cold_sigma = image::BadPixelOptions{}.cold_sigma;
  bool json = false;
};

int fail_with(Context& ctx, const char* command, const std::string& message, int code = 2) {
  ctx.err << "lvmagp " << command << ": " << message << "\n";
  return code;
}

// --hdu: an integer is an HDU index, anything else an EXTNAME; empty = the first image HDU.
image::HduSelector hdu_selector(const std::string& text) {
  if (text.empty()) return {};
  char* end = nullptr;
  const long index = std::strtol(text.c_str(), &end, 10);
  if (end != text.c_str() && *end == '\0') return static_cast<int>(index);
  return text;
}

// A number for JSON: non-finite values (a FWHM that was not measured) are null.
nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

core::Result<image::Mask> read_mask(const std::string& path, int width, int height) {
  auto fits = image::read_fits_image(path);
  if (!fits) return tl::unexpected(fits.error());
  if (fits->pixels.width() != width || fits->pixels.height() != height)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("mask {} is {}x{}, the frame {}x{}", path, fits->pixels.width(),
                                  fits->pixels.height(), width, height));
  image::Mask mask(width, height, 0);
  const auto src = fits->pixels.pixels();
  auto dst = mask.pixels();
  for (std::size_t i = 0; i < src.size(); ++i) dst[i] = (src[i] != 0.0f || std::isnan(src[i]));
  return mask;
}

nlohmann::json star_json(const image::Star& s, bool selected) {
  return {{"x", s.x_px},
          {"y", s.y_px},
          {"flux", number(s.flux_adu)},
          {"peak", s.peak_adu},
          {"fwhm", number(s.measured() ? s.fwhm_px : NAN)},
          {"fwhm_x", number(s.measured() ? s.fwhm_x_px : NAN)},
          {"fwhm_y", number(s.measured() ? s.fwhm_y_px : NAN)},
          {"hfd", number(s.hfd_px)},
          {"snr", number(s.snr)},
          {"selected", selected},
          {"on_line", (s.detection.flags & image::kDetectionOnLine) != 0}};
}

// Each detection's nearest catalog star within radius_px through the header's WCS (proper
// motions to DATE-OBS): "catalog" per star ({"id", "mag", "sep_arcsec"} or null), and the counts
// of catalog stars on the chip and matched. Errors: no WCS, an unreadable catalog or DATE-OBS.
core::Status cross_match(nlohmann::json& out, const image::FitsImage& fits, const DetectArgs& a) {
  auto wcs = astrometry::Wcs::from_header(fits.header);
  if (!wcs)
    return core::fail(wcs.error().code,
                      "--catalog needs a WCS in " + a.file + ": " + wcs.error().message);
  auto catalog = astrometry::open_catalog(a.catalog);
  if (!catalog)
    return core::fail(catalog.error().code,
                      "--catalog " + a.catalog + ": " + catalog.error().message);
  auto date = image::date_obs(fits.header);
  if (!date) return tl::unexpected(date.error());
  const double years = *date ? (*date)->julian_epoch() - 2000.0 : 0.0;
  const int w = fits.pixels.width(), h = fits.pixels.height();
  auto centre = wcs->pixel_to_sky(0.5 * (w + 1), 0.5 * (h + 1));
  if (!centre) return core::fail(centre.error().code, centre.error().message);
  const double radius_deg = 0.5 * std::hypot(w, h) * wcs->scale_arcsec_per_px() / 3600.0 * 1.05;
  auto stars = (*catalog)->cone({centre->ra.deg(), centre->dec.deg(), radius_deg, 30.0});
  if (!stars) return core::fail(stars.error().code, stars.error().message);
  struct OnChip {
    double x, y;
    const astrometry::CatalogStar* star;
  };
  std::vector<OnChip> on_chip;
  for (const auto& c : *stars) {
    auto p = wcs->sky_to_pixel(astrometry::apply_proper_motion(c, years));
    if (p && (*p)[0] >= 0.5 && (*p)[1] >= 0.5 && (*p)[0] <= w + 0.5 && (*p)[1] <= h + 0.5)
      on_chip.push_back({(*p)[0], (*p)[1], &c});
  }
  // One catalog star per detection and one detection per catalog star: the brightest detections
  // choose first (a split star's fragment then finds its star taken).
  std::vector<std::size_t> order(out["stars"].size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto flux = [&](std::size_t i) {
    const auto& f = out["stars"][i]["flux"];
    return f.is_null() ? -1.0 : f.get<double>();
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return flux(a) > flux(b); });
  std::vector<char> taken(on_chip.size(), 0);
  int matched = 0;
  for (std::size_t i : order) {
    auto& s = out["stars"][i];
    const double x = s["x"].get<double>(), y = s["y"].get<double>();
    int best = -1;
    double best_r = a.match_radius_px;
    for (std::size_t k = 0; k < on_chip.size(); ++k) {
      const double r = std::hypot(on_chip[k].x - x, on_chip[k].y - y);
      if (!taken[k] && r <= best_r) {
        best_r = r;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) {
      s["catalog"] = nullptr;
      continue;
    }
    taken[static_cast<std::size_t>(best)] = 1;
    ++matched;
    const auto* star = on_chip[static_cast<std::size_t>(best)].star;
    s["catalog"] = {{"id", star->id & ((std::uint64_t{1} << 56) - 1)},
                    {"mag", star->mag},
                    {"sep_arcsec", best_r * wcs->scale_arcsec_per_px()}};
  }
  out["catalog"] = (*catalog)->name();
  out["n_catalog_on_chip"] = on_chip.size();
  out["n_catalog_matched"] = matched;
  return core::ok();
}

int run_detect(const DetectArgs& a, Context& ctx) {
  auto kind = image::parse_detector_kind(a.detector);
  if (!kind) return fail_with(ctx, "detect", "--detector: " + kind.error().message);
  image::FindStarsOptions o;
  o.detector = *kind;
  o.daofind.fwhm_px = a.fwhm_px;
  o.daofind.threshold_sigma = a.threshold_sigma;
  o.sep.threshold_sigma = a.threshold_sigma;
  o.sep.shape.fwhm_px = a.fwhm_px;
  o.measure.fwhm_guess_px = a.fwhm_px;
  o.select.n_best = a.select;
  // A CLI run is not the guide loop's 10 ms budget: every measured star gets the Moffat fit, so
  // each printed FWHM comes from the model that fits (a Gaussian reads a beta-3 Moffat 20-30 %
  // wide).
  o.max_moffat = o.max_measured;
  if (auto v = o.validate(); !v) return fail_with(ctx, "detect", v.error().message);

  auto fits = image::read_fits_image(a.file, hdu_selector(a.hdu));
  if (!fits) return fail_with(ctx, "detect", fits.error().brief());
  const image::ImageF& im = fits->pixels;
  std::unique_ptr<image::Mask> mask;
  if (!a.mask.empty()) {
    auto m = read_mask(a.mask, im.width(), im.height());
    if (!m) return fail_with(ctx, "detect", "--mask: " + m.error().brief());
    mask = std::make_unique<image::Mask>(std::move(*m));
  }

  core::RealClock clock;
  const auto t0 = clock.now();
  auto list = image::find_stars(im, o, mask.get());
  if (!list) return fail_with(ctx, "detect", a.file + ": " + list.error().brief());
  // Every detection gets a measurement: the candidates' from find_stars, the rest (edge,
  // saturated, crowded or beyond max_measured) the same Gaussian + Moffat fit here.
  std::vector<int> star_of(list->detections.stars.size(), -1);
  for (std::size_t k = 0; k < list->stars.size(); ++k)
    for (std::size_t d = 0; d < list->detections.stars.size(); ++d)
      if (list->detections.stars[d].peak_ix == list->stars[k].detection.peak_ix &&
          list->detections.stars[d].peak_iy == list->stars[k].detection.peak_iy)
        star_of[d] = static_cast<int>(k);
  std::vector<bool> selected(list->stars.size(), false);
  for (int k : list->selection.selected) selected[k] = true;
  const image::MeasureOptions& both_models = o.measure;
  auto background = image::estimate_background(im, o.background, mask.get());
  nlohmann::json stars = nlohmann::json::array();
  for (std::size_t d = 0; d < list->detections.stars.size(); ++d) {
    if (star_of[d] >= 0) {
      stars.push_back(star_json(list->stars[star_of[d]], selected[star_of[d]]));
    } else if (background) {
      stars.push_back(star_json(
          image::measure_star(im, *background, mask.get(), list->detections.stars[d], both_models),
          false));
    }
  }
  const double time_ms = std::chrono::duration<double, std::milli>(clock.now() - t0).count();

  nlohmann::json out;
  out["stars"] = std::move(stars);
  if (!a.catalog.empty()) {
    if (auto m = cross_match(out, *fits, a); !m) return fail_with(ctx, "detect", m.error().message);
  }
  if (a.json) {
    out["fwhm_frame"] = number(list->selection.frame_fwhm_px);
    out["n_detected"] = list->n_detected;
    out["n_on_lines"] = list->detections.n_on_lines;
    out["time_ms"] = time_ms;
    ctx.out << out.dump() << "\n";
    return 0;
  }
  ctx.out << a.file << ": " << list->brief() << fmt::format(" ({:.1f} ms)\n", time_ms);
  if (!a.catalog.empty())
    ctx.out << fmt::format("{}: {} of {} catalog stars on the chip detected\n",
                           out["catalog"].get<std::string>(), out["n_catalog_matched"].get<int>(),
                           out["n_catalog_on_chip"].get<int>());
  const auto& stars_out = out["stars"];
  for (const auto& s : stars_out)
    ctx.out << fmt::format("{:9.2f} {:9.2f}  flux {:10.1f}  fwhm {:5.2f}  snr {:7.1f}{}\n",
                           s["x"].get<double>(), s["y"].get<double>(),
                           s["flux"].is_null() ? NAN : s["flux"].get<double>(),
                           s["fwhm"].is_null() ? NAN : s["fwhm"].get<double>(),
                           s["snr"].is_null() ? NAN : s["snr"].get<double>(),
                           s["selected"].get<bool>() ? "  selected" : "");
  return 0;
}

int run_darkmap(const DarkmapArgs& a, Context& ctx) {
  image::BadPixelOptions o;
  o.hot_sigma = a.hot_sigma;
  o.cold_sigma = a.cold_sigma;
  if (auto v = o.validate(); !v) return fail_with(ctx, "darkmap", v.error().message);
  std::vector<image::ImageF> darks;
  for (const auto& f : a.files) {
    auto fits = image::read_fits_image(f, hdu_selector(a.hdu));
    if (!fits) return fail_with(ctx, "darkmap", fits.error().brief());
    darks.push_back(std::move(fits->pixels));
  }
  auto map = image::build_bad_pixel_mask(darks, o);
  if (!map) return fail_with(ctx, "darkmap", map.error().brief());
  image::ImageU16 out(map->mask.width(), map->mask.height(), 0);
  for (std::size_t i = 0; i < out.size(); ++i) out.pixels()[i] = map->mask.pixels()[i] ? 1 : 0;
  image::Header h;
  h.set("NHOT", map->n_hot, "hot pixels");
  h.set("NCOLD", map->n_cold, "cold pixels");
  h.set("NNONFIN", map->n_nonfinite, "non-finite pixels");
  h.set("NDARKS", static_cast<int>(darks.size()), "dark frames combined");
  h.add_comment("lvmagp darkmap: 1 = bad pixel");
  image::FitsWriteOptions wo;
  wo.overwrite = true;
  if (auto s = image::write_fits(a.output, out, h, wo); !s)
    return fail_with(ctx, "darkmap", s.error().brief(), 1);
  if (a.json)
    ctx.out << nlohmann::json{{"n_hot", map->n_hot},
                              {"n_cold", map->n_cold},
                              {"n_nonfinite", map->n_nonfinite},
                              {"median", map->median_adu},
                              {"sigma", map->sigma_adu},
                              {"output", a.output}}
                   .dump()
            << "\n";
  else
    ctx.out << a.output << ": " << map->brief() << "\n";
  return 0;
}

}  // namespace

void add_detect_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand("detect", "Detect, measure and select the stars of a frame");
  cmd->add_option("file", a->file, "FITS file")->required();
  cmd->add_option("--hdu", a->hdu, "HDU index (0 = primary) or EXTNAME; default: first image");
  cmd->add_option("--detector", a->detector, "daofind | sep")->capture_default_str();
  cmd->add_option("--fwhm", a->fwhm_px, "expected FWHM, px (kernel and fit start)")
      ->capture_default_str();
  cmd->add_option("--threshold", a->threshold_sigma, "detection threshold, background sigma")
      ->capture_default_str();
  cmd->add_option("--select", a->select, "number of guide stars selected")->capture_default_str();
  cmd->add_option("--mask", a->mask, "bad-pixel mask FITS (non-zero = bad), e.g. from darkmap");
  cmd->add_option("--catalog", a->catalog,
                  "cross-match with a catalog spec (docs/catalogs.md) through the header's WCS");
  cmd->add_option("--match-radius", a->match_radius_px, "cross-match radius, px")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->callback([a, &ctx] { ctx.exit_code = run_detect(*a, ctx); });
}

void add_darkmap_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<DarkmapArgs>();
  CLI::App* cmd = app.add_subcommand("darkmap", "Build a bad-pixel mask from dark frames");
  cmd->add_option("darks", a->files, "dark FITS files (same size and exposure)")->required();
  cmd->add_option("-o,--output", a->output, "mask FITS file to write (replaced)")->required();
  cmd->add_option("--hdu", a->hdu, "HDU index or EXTNAME of every dark; default: first image");
  cmd->add_option("--hot-sigma", a->hot_sigma, "hot: above median + S robust sigma")
      ->capture_default_str();
  cmd->add_option("--cold-sigma", a->cold_sigma, "cold: below median - S sigma (0: off)")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object");
  cmd->callback([a, &ctx] { ctx.exit_code = run_darkmap(*a, ctx); });
}

}  // namespace lvmagp::app
