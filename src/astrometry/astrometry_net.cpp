#include "astrometry/astrometry_net.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <fitsio.h>
#include <fmt/format.h>

#include "image/fits.hpp"

namespace lvmagp::astrometry {

namespace fs = std::filesystem;
using core::Angle;
using core::ErrorCode;

namespace {

struct FitsCloser {
  void operator()(fitsfile* f) const {
    int status = 0;
    fits_close_file(f, &status);
  }
};
using FitsPtr = std::unique_ptr<fitsfile, FitsCloser>;

std::string fits_error_text(int status) {
  char text[FLEN_STATUS] = {0};
  fits_get_errstatus(status, text);
  return text;
}

// The run's private directory, removed on scope exit unless kept.
struct WorkDir {
  std::string path;
  bool keep = false;
  WorkDir(const WorkDir&) = delete;
  WorkDir& operator=(const WorkDir&) = delete;
  WorkDir(std::string p, bool k) : path(std::move(p)), keep(k) {}
  ~WorkDir() {
    if (keep || path.empty()) return;
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

core::Result<std::string> make_work_dir(const std::string& parent_option) {
  std::string parent = parent_option;
  if (parent.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    parent = (tmp && *tmp) ? tmp : "/tmp";
  }
  std::string tmpl = parent + "/lvmagp-solve-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr)
    return core::fail(ErrorCode::kIo, fmt::format("cannot create a solve directory in {}: {}",
                                                  parent, std::strerror(errno)));
  return tmpl;
}

// The xylist: X, Y (FITS pixels, Note 1 of the header), FLUX, in the order of `order`.
core::Status write_xylist(const std::string& path, std::span<const ImageStar> stars,
                          const std::vector<int>& order, int width_px, int height_px) {
  int status = 0;
  fitsfile* raw = nullptr;
  const std::string name = "!" + path;
  fits_create_file(&raw, name.c_str(), &status);
  if (status)
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot create xylist {}: {}", path, fits_error_text(status)));
  FitsPtr f(raw);
  char c_x[] = "X", c_y[] = "Y", c_flux[] = "FLUX";
  char f_d[] = "1D";
  char u_px[] = "pix", u_flux[] = "";
  char* ttype[] = {c_x, c_y, c_flux};
  char* tform[] = {f_d, f_d, f_d};
  char* tunit[] = {u_px, u_px, u_flux};
  const auto n = static_cast<LONGLONG>(order.size());
  fits_create_tbl(raw, BINARY_TBL, n, 3, ttype, tform, tunit, nullptr, &status);
  int w = width_px, h = height_px;
  fits_write_key(raw, TINT, "IMAGEW", &w, "image width, px", &status);
  fits_write_key(raw, TINT, "IMAGEH", &h, "image height, px", &status);
  std::vector<double> x, y, flux;
  for (int i : order) {
    x.push_back(stars[static_cast<std::size_t>(i)].x_px);
    y.push_back(stars[static_cast<std::size_t>(i)].y_px);
    flux.push_back(stars[static_cast<std::size_t>(i)].flux);
  }
  fits_write_col(raw, TDOUBLE, 1, 1, 1, n, x.data(), &status);
  fits_write_col(raw, TDOUBLE, 2, 1, 1, n, y.data(), &status);
  fits_write_col(raw, TDOUBLE, 3, 1, 1, n, flux.data(), &status);
  raw = f.release();
  fits_close_file(raw, &status);
  if (status)
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot write xylist {}: {}", path, fits_error_text(status)));
  return core::ok();
}

// Columns of the first table of a FITS file, by (case-insensitive) name; missing columns empty.
core::Result<std::vector<std::vector<double>>> read_table_columns(
    const std::string& path, const std::vector<std::string>& names) {
  int status = 0;
  fitsfile* raw = nullptr;
  fits_open_table(&raw, path.c_str(), READONLY, &status);
  if (status)
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot open table {}: {}", path, fits_error_text(status)));
  FitsPtr f(raw);
  long nrows = 0;
  fits_get_num_rows(raw, &nrows, &status);
  std::vector<std::vector<double>> out(names.size());
  for (std::size_t c = 0; c < names.size() && status == 0; ++c) {
    int col = 0;
    std::string name = names[c];
    fits_get_colnum(raw, CASEINSEN, name.data(), &col, &status);
    if (status == COL_NOT_FOUND) {
      status = 0;
      continue;
    }
    out[c].resize(static_cast<std::size_t>(nrows));
    int anynul = 0;
    if (nrows > 0)
      fits_read_col(raw, TDOUBLE, col, 1, 1, nrows, nullptr, out[c].data(), &anynul, &status);
  }
  if (status)
    return core::fail(ErrorCode::kIo,
                      fmt::format("cannot read table {}: {}", path, fits_error_text(status)));
  return out;
}

// The matched stars of the .corr file: image star by position, catalog star by the nearest one
// in the frame's cone, residual through the solved WCS.
std::vector<StarMatch> read_matches(const std::string& corr_path, std::span<const ImageStar> stars,
                                    const Wcs& wcs, const Catalog& catalog,
                                    const SolveResult& result, const SolveOptions& options,
                                    double catalog_match_arcsec, double min_clip_arcsec) {
  std::vector<StarMatch> out;
  if (std::error_code ec; !fs::exists(corr_path, ec)) return out;
  auto cols = read_table_columns(corr_path, {"field_x", "field_y", "index_ra", "index_dec"});
  if (!cols || (*cols)[0].empty() || (*cols)[2].empty()) return out;
  const auto& fx = (*cols)[0];
  const auto& fy = (*cols)[1];
  const auto& ira = (*cols)[2];
  const auto& idec = (*cols)[3];
  const double half_diag_deg =
      0.5 * std::hypot(options.width_px, options.height_px) * result.scale_arcsec_per_px / 3600.0;
  auto cone = catalog.cone({result.centre.ra.deg(), result.centre.dec.deg(),
                            std::min(180.0, half_diag_deg * 1.1 + 0.01), 30.0});
  for (std::size_t r = 0; r < fx.size(); ++r) {
    StarMatch m;
    // The image star: solve-field copies the xylist's X, Y into field_x, field_y.
    double best = 1e300;
    for (std::size_t i = 0; i < stars.size(); ++i) {
      const double d = std::hypot(stars[i].x_px - fx[r], stars[i].y_px - fy[r]);
      if (d < best) {
        best = d;
        m.image_index = static_cast<int>(i);
      }
    }
    if (best > 0.01) continue;
    m.x_px = stars[static_cast<std::size_t>(m.image_index)].x_px;
    m.y_px = stars[static_cast<std::size_t>(m.image_index)].y_px;
    m.ra_deg = ira[r];
    m.dec_deg = idec[r];
    if (cone) {
      double best_arcsec = catalog_match_arcsec;
      for (const auto& s : *cone) {
        const double d = core::separation(Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg),
                                          Angle::from_deg(ira[r]), Angle::from_deg(idec[r]))
                             .arcsec();
        if (d <= best_arcsec) {
          best_arcsec = d;
          m.catalog_id = s.id;
          m.ra_deg = s.ra_deg;
          m.dec_deg = s.dec_deg;
        }
      }
    }
    auto sky = wcs.pixel_to_sky(m.x_px, m.y_px);
    if (!sky) continue;
    m.residual_arcsec =
        core::separation(sky->ra, sky->dec, Angle::from_deg(m.ra_deg), Angle::from_deg(m.dec_deg))
            .arcsec();
    out.push_back(m);
  }
  // One pair per image star (the nearest).
  std::sort(out.begin(), out.end(), [](const StarMatch& a, const StarMatch& b) {
    return a.image_index != b.image_index ? a.image_index < b.image_index
                                          : a.residual_arcsec < b.residual_arcsec;
  });
  out.erase(std::unique(out.begin(), out.end(),
                        [](const StarMatch& a, const StarMatch& b) {
                          return a.image_index == b.image_index;
                        }),
            out.end());
  // solve-field's verification pairs bright field objects far from the quad generously (hot
  // pixels ~10" from an index star end up in the .corr): keep pairs within 5 robust sigma
  // (1.4826 x median, Gaussian) of the solved WCS, and at least within min_clip_arcsec.
  if (!out.empty()) {
    std::vector<double> r;
    for (const auto& m : out) r.push_back(m.residual_arcsec);
    std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
    const double clip = std::max(min_clip_arcsec, 5.0 * 1.4826 * r[r.size() / 2]);
    std::erase_if(out, [clip](const StarMatch& m) { return m.residual_arcsec > clip; });
  }
  return out;
}

}  // namespace

core::Status AstrometryNetOptions::validate() const {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (auto v = index.validate(); !v) return bad("index." + v.error().message);
  if (solve_field_program.empty()) return bad("solve_field_program is empty");
  if (!std::isfinite(time_limit_s) || time_limit_s <= 0.0)
    return bad(fmt::format("time_limit_s {} must be > 0", time_limit_s));
  if (tweak_order < 0 || tweak_order > 5)
    return bad(fmt::format("tweak_order {} must be in [0, 5]", tweak_order));
  if (uniformize_boxes < 0 || uniformize_boxes > 100)
    return bad(fmt::format("uniformize_boxes {} must be in [0, 100]", uniformize_boxes));
  if (max_stars < 4) return bad(fmt::format("max_stars {} must be >= 4", max_stars));
  if (!std::isfinite(catalog_match_arcsec) || catalog_match_arcsec <= 0.0)
    return bad(fmt::format("catalog_match_arcsec {} must be > 0", catalog_match_arcsec));
  return core::ok();
}

double needed_index_radius_deg(const SolveOptions& options) {
  const double half_diag_deg = 0.5 * std::hypot(options.width_px, options.height_px) *
                               options.scale_arcsec_per_px * (1.0 + options.scale_tolerance) /
                               3600.0;
  return options.search_radius_deg + half_diag_deg + 0.05;
}

AstrometryNetSolver::AstrometryNetSolver(std::shared_ptr<const Catalog> catalog,
                                         AstrometryNetOptions options)
    : catalog_(std::move(catalog)), options_(std::move(options)) {}

core::Result<std::shared_ptr<AstrometryNetSolver>> AstrometryNetSolver::create(
    std::shared_ptr<const Catalog> catalog, const AstrometryNetOptions& options) {
  if (!catalog)
    return core::fail(ErrorCode::kInvalidArgument, "AstrometryNetSolver: no catalog given");
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  return std::shared_ptr<AstrometryNetSolver>(new AstrometryNetSolver(std::move(catalog), options));
}

core::Result<std::vector<IndexPatch>> AstrometryNetSolver::prepare_index(
    const SolveOptions& options) const {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  if (!options.hint) {
    auto all = find_all_sky_index(*catalog_, options_.index);
    if (!all)
      return core::fail(
          ErrorCode::kNotFound,
          "a solve without a position hint needs the all-sky index: " + all.error().message);
    return *all;
  }
  auto patch =
      patch_index(*catalog_, *options.hint, needed_index_radius_deg(options), options_.index);
  if (!patch) return tl::unexpected(patch.error());
  return std::vector<IndexPatch>{*patch};
}

core::Result<SolveResult> AstrometryNetSolver::solve(std::span<const ImageStar> stars,
                                                     const SolveOptions& options,
                                                     const ElapsedSeconds& elapsed) const {
  auto run = solve_run(stars, options, elapsed);
  if (!run) return tl::unexpected(run.error());
  return std::move(run->result);
}

core::Result<AstrometryNetRun> AstrometryNetSolver::solve_run(std::span<const ImageStar> stars,
                                                              const SolveOptions& options,
                                                              const ElapsedSeconds& elapsed) const {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  if (auto v = validate_stars(stars, options); !v) return tl::unexpected(v.error());
  auto program = find_program(options_.solve_field_program, options_.search_path, "astrometry.net");
  if (!program) return tl::unexpected(program.error());
  AstrometryNetRun run;
  auto indexes = prepare_index(options);
  if (!indexes) return tl::unexpected(indexes.error());
  run.indexes = std::move(*indexes);
  // The solve's time starts after the index is ready (Note 2).
  const double t0 = elapsed ? elapsed() : 0.0;
  auto time_now = [&] { return elapsed ? elapsed() - t0 : 0.0; };

  auto dir = make_work_dir(options_.work_dir);
  if (!dir) return tl::unexpected(dir.error());
  WorkDir work(*dir, options_.keep_work_dir);
  run.work_dir = work.path;

  // Brightest first: solve-field's depth counts from the top of the list.
  std::vector<int> order(stars.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return stars[static_cast<std::size_t>(a)].flux > stars[static_cast<std::size_t>(b)].flux;
  });
  if (static_cast<int>(order.size()) > options_.max_stars)
    order.resize(static_cast<std::size_t>(options_.max_stars));
  const std::string xyls = work.path + "/field.xyls";
  if (auto s = write_xylist(xyls, stars, order, options.width_px, options.height_px); !s)
    return tl::unexpected(s.error());

  const int cpulimit = static_cast<int>(std::ceil(options_.time_limit_s));
  const std::string config = work.path + "/backend.cfg";
  {
    std::ofstream cfg(config);
    cfg << "# generated by lvmagp: exactly the index files of this solve\n";
    cfg << "cpulimit " << cpulimit << "\n";
    for (const auto& patch : run.indexes)
      for (const auto& f : patch.files) cfg << "index " << f << "\n";
    cfg.close();
    if (!cfg)
      return core::fail(ErrorCode::kIo, fmt::format("cannot write backend config {}", config));
  }

  const double s = options.scale_arcsec_per_px;
  std::vector<std::string> argv = {*program,
                                   xyls,
                                   "--backend-config",
                                   config,
                                   "--dir",
                                   work.path,
                                   "--out",
                                   "field",
                                   "--no-plots",
                                   "--overwrite",
                                   "--cpulimit",
                                   std::to_string(cpulimit),
                                   "--width",
                                   std::to_string(options.width_px),
                                   "--height",
                                   std::to_string(options.height_px),
                                   "--x-column",
                                   "X",
                                   "--y-column",
                                   "Y",
                                   "--sort-column",
                                   "FLUX",
                                   "--scale-units",
                                   "arcsecperpix",
                                   "--scale-low",
                                   fmt::format("{:.6f}", s * (1.0 - options.scale_tolerance)),
                                   "--scale-high",
                                   fmt::format("{:.6f}", s * (1.0 + options.scale_tolerance)),
                                   "--depth",
                                   std::to_string(options_.max_stars),
                                   "--crpix-center",
                                   "--new-fits",
                                   "none",
                                   "--index-xyls",
                                   "none",
                                   "--rdls",
                                   "none",
                                   "--temp-axy"};
  if (!options_.remove_lines) argv.push_back("--no-remove-lines");
  argv.push_back("--uniformize");
  argv.push_back(std::to_string(options_.uniformize_boxes));
  if (options_.tweak_order == 0) {
    argv.push_back("--no-tweak");
  } else {
    argv.push_back("--tweak-order");
    argv.push_back(std::to_string(options_.tweak_order));
  }
  if (options.hint) {
    argv.insert(argv.end(), {"--ra", fmt::format("{:.8f}", options.hint->ra.wrap_0_360().deg()),
                             "--dec", fmt::format("{:.8f}", options.hint->dec.deg()), "--radius",
                             fmt::format("{:.6f}", options.search_radius_deg)});
  }
  ProgramOptions po;
  po.time_limit_s = options_.time_limit_s;
  po.search_path = options_.search_path;
  po.log_path = work.path + "/solve-field.log";
  po.working_dir = work.path;
  auto proc = run_program(argv, po);
  if (!proc) return tl::unexpected(proc.error());
  run.log_tail = last_lines(proc->output, 10);
  SolveResult& result = run.result;

  if (proc->timed_out) {
    result.reason = fmt::format(
        "solve-field killed at the time limit of {} s "
        "(AstrometryNetOptions::time_limit_s)",
        options_.time_limit_s);
    result.time_s = time_now();
    return run;
  }
  if (proc->exit_code != 0)
    return core::fail(ErrorCode::kInternal,
                      fmt::format("solve-field failed (exit {}, signal {}): {}", proc->exit_code,
                                  proc->signal, last_lines(proc->output, 4)));
  const std::string wcs_path = work.path + "/field.wcs";
  std::error_code exists_ec;
  if (!fs::exists(work.path + "/field.solved", exists_ec) || !fs::exists(wcs_path, exists_ec)) {
    std::size_t n_files = 0;
    for (const auto& p : run.indexes) n_files += p.files.size();
    result.reason = fmt::format(
        "solve-field found no solution in {} index files ({} image stars, scale {:.4f} +- "
        "{:.0f}%{})",
        n_files, order.size(), s, 100.0 * options.scale_tolerance,
        options.hint
            ? fmt::format(", {:.2f} deg around ({:.5f}, {:+.5f})", options.search_radius_deg,
                          options.hint->ra.deg(), options.hint->dec.deg())
            : std::string(", blind"));
    result.time_s = time_now();
    return run;
  }

  auto header = image::read_fits_header(wcs_path, 0);
  if (!header) return tl::unexpected(header.error());
  auto wcs = Wcs::from_header(header->header);
  if (!wcs)
    return core::fail(ErrorCode::kInternal, fmt::format("solve-field wrote a WCS lvmagp cannot "
                                                        "read ({}): {}",
                                                        wcs_path, wcs.error().message));
  const double cx = (options.width_px + 1) / 2.0, cy = (options.height_px + 1) / 2.0;
  auto centre = wcs->pixel_to_sky(cx, cy);
  if (!centre) return tl::unexpected(centre.error());
  result.solved = true;
  result.wcs = *wcs;
  result.centre = {centre->ra.wrap_0_360(), centre->dec};
  result.scale_arcsec_per_px = wcs->scale_arcsec_per_px();
  result.parity = wcs->parity();
  result.sip_order = wcs->sip() ? wcs->sip()->order : 0;
  // PA at the reference pixel, which --crpix-center puts at the image centre (wcs.hpp Note 3),
  // as the built-in solver reports it.
  result.pa = wcs->position_angle();
  result.matches = read_matches(work.path + "/field.corr", stars, *wcs, *catalog_, result, options,
                                options_.catalog_match_arcsec, options_.catalog_match_arcsec);
  if (!result.matches.empty()) {
    double ss = 0.0;
    for (const auto& m : result.matches) ss += m.residual_arcsec * m.residual_arcsec;
    result.rms_arcsec = std::sqrt(ss / static_cast<double>(result.matches.size()));
  }
  if (auto match = read_table_columns(work.path + "/field.match", {"LOGODDS"});
      match && !(*match)[0].empty())
    result.log_odds = (*match)[0].front();
  result.time_s = time_now();
  return run;
}

}  // namespace lvmagp::astrometry
