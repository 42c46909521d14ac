// astrometry/astrometry_net.hpp: the astrometry.net backend of Solver (solver.hpp), through
// Debian's `solve-field` run on an x/y list, with index files built from the project's catalog.
//
// A solve writes the star list as an xylist FITS table (X, Y, FLUX; FITS pixels, (1, 1) = centre
// of the first pixel, which is astrometry.net's own xylist convention: Note 1), picks the index
// (a cached or newly built patch around the hint, index_builder.hpp; the all-sky set when there
// is no hint), writes a backend config naming exactly those files, runs solve-field with the
// scale and position hints in a private temporary directory, and reads back the .wcs (TAN-SIP,
// through Wcs::from_header), the .corr (matched stars) and the .match (log-odds). Units and the
// result's meaning are solver.hpp's. Failures: bad input kInvalidArgument (solver.hpp); Debian's
// astrometry.net missing kUnavailable naming the program and package; no all-sky index for a
// hintless solve kNotFound; solve-field failing kInternal with its log. A frame solve-field does
// not solve, or one it is killed on at the time limit, is solved = false with the reason.
// Thread safety: solve() is const and may run on many threads (each run has its own directory;
// patches are built atomically, index_builder.hpp).
//
// Notes
//  1. Pixel convention: solve-field's xylist and its output WCS use FITS pixels (CRPIX 1-based;
//     image2xy adds 1 to its 0-based centroids before writing an xylist). Checked by the tests:
//     stars projected through a known WCS at FITS pixels solve to a centre within 0.03" of
//     truth, where a 0-based slip would show as 1.4" (1 px on both axes).
//  2. Time limit: AstrometryNetOptions::time_limit_s, not SolveOptions::time_limit_s (the built-in
//     solver's 2 s budget; solve-field takes ~0.1 s per frame with the Python steps off, ~1.1 s
//     with them, bench/astrometry_bench.cpp). Index building is not counted in it
//     (IndexBuildOptions::time_limit_s guards that).
//  3. Proper motion is not applied: index positions are the catalog's J2000 epoch positions.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/index_builder.hpp"
#include "astrometry/solver.hpp"

namespace lvmagp::astrometry {

struct AstrometryNetOptions {
  // Where and how patch indexes are built and cached (index_builder.hpp).
  IndexBuildOptions index;
  // The solve-field program (a name searched on search_path/$PATH, or a path).
  std::string solve_field_program = "solve-field";
  // PATH-style list for finding solve-field and for its child astrometry-engine; unset = $PATH.
  std::optional<std::string> search_path;
  // Wall-time limit of one solve-field run, s: past it the run is killed with its process group
  // and the frame is unsolved (Note 2). Also passed as --cpulimit (rounded up). > 0.
  double time_limit_s = 30.0;
  // Parent of the per-solve temporary directories; empty = $TMPDIR, else /tmp.
  std::string work_dir;
  // Keep the per-solve directory (xylist, config, solve-field's log and outputs) for debugging.
  bool keep_work_dir = false;
  // SIP order solve-field tweaks the solution to (its -t); 0 = pure TAN (--no-tweak). In [0, 5].
  int tweak_order = 2;
  // solve-field's two Python pre-processing steps, off by default: each starts /usr/bin/python3
  // with numpy (~0.9 s, 80 % of a solve-field run measured here). removelines drops rows and
  // columns of spurious detections (bleed trails: the detector's job here); uniformize re-orders
  // the list so bright stars are spread over N x M boxes (solve-field's default --uniformize 10).
  bool remove_lines = false;
  int uniformize_boxes = 0;  // 0 = off; else solve-field's --uniformize N. In [0, 100].
  // Depth: image stars (brightest first) given to solve-field; the rest are left out. >= 4.
  int max_stars = 300;
  // A .corr star is named after the nearest catalog star within this distance, arcsec; pairs
  // farther than max(this, 5 robust sigma) from the solved WCS are dropped (solve-field's .corr
  // also pairs hot pixels ~10" from an index star). > 0.
  double catalog_match_arcsec = 1.0;

  // Checks every field; the message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// A solve with what it used: for logs, tests and benchmarks.
struct AstrometryNetRun {
  SolveResult result;
  std::vector<IndexPatch> indexes;  // the patch (or all-sky tiles) given to solve-field
  std::string work_dir;             // the run's directory (removed unless keep_work_dir)
  std::string log_tail;             // the last lines solve-field printed
};

class AstrometryNetSolver final : public Solver {
 public:
  // catalog: shared, immutable; the solver keeps it alive. Does not look for the programs yet
  // (a missing program is reported by the first solve), so it succeeds without astrometry.net.
  static core::Result<std::shared_ptr<AstrometryNetSolver>> create(
      std::shared_ptr<const Catalog> catalog, const AstrometryNetOptions& options = {});

  core::Result<SolveResult> solve(std::span<const ImageStar> stars, const SolveOptions& options,
                                  const ElapsedSeconds& elapsed = {}) const override;
  SolverBackend backend() const override { return SolverBackend::kAstrometryNet; }

  // solve() with the index used, the run directory and solve-field's log.
  core::Result<AstrometryNetRun> solve_run(std::span<const ImageStar> stars,
                                           const SolveOptions& options,
                                           const ElapsedSeconds& elapsed = {}) const;

  // The index files a solve with these options would use, built now when missing (so that a
  // benchmark or an acquisition can build before the clock runs).
  core::Result<std::vector<IndexPatch>> prepare_index(const SolveOptions& options) const;

  const AstrometryNetOptions& options() const { return options_; }

 private:
  AstrometryNetSolver(std::shared_ptr<const Catalog> catalog, AstrometryNetOptions options);
  std::shared_ptr<const Catalog> catalog_;
  AstrometryNetOptions options_;
};

// The cone radius a hinted solve needs from the index: search radius + the frame's
// half-diagonal at the upper end of the scale range + 0.05 deg, deg.
double needed_index_radius_deg(const SolveOptions& options);

}  // namespace lvmagp::astrometry
