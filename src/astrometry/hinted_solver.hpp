// astrometry/hinted_solver.hpp: the built-in plate solver for a frame with a scale and position
// hint (PA and parity unknown).
//
// Method (after astrometry.net, Lang et al. 2010, AJ 139, 1782): quads of the brightest image
// stars (quad_hash.hpp) are looked up, in both parities, in the SkyIndex of the hinted region
// (pattern_match.hpp); a hit whose scale agrees with the hint and whose centre lies in the search
// radius becomes a similarity hypothesis, verified by the log-odds of the image stars under "true
// alignment" (Gaussian about a catalog star, or a distractor) against "random" (uniform over the
// frame), counting only the stars other than the hypothesis' own quad, both ways (image stars
// against the catalog's, the catalog's brightest against the image's); a hypothesis above
// SolveOptions::min_hypothesis_log_odds is refined by TAN (and SIP) least squares with outlier
// clipping (fit_tan.hpp) and re-verified: SolveOptions::min_log_odds, then again with its quad left
// out, min_matched stars and max_rms_px. The first hypothesis that passes wins.
// A sparse catalog's frame may hold five or six catalog stars no four of which form a quad the
// index holds; when the quads find nothing and the catalog is sparse around the hint, triangles
// of the brightest image stars are matched by shape and the hinted scale against the index's
// (HintedSolverOptions::triangle_*) and verified in the same way, but with at least two stars
// besides the triangle's own three found both ways, before and after the refinement.
// A valid frame that does not solve (no match, or SolveOptions::time_limit_s reached) goes to
// HintedSolverOptions::fallback when one is set (astrometry.net), whose errors, e.g. kUnavailable
// for a missing solve-field, are then this solve's.
// Thread safety: solve() is const and may run on many threads; the region cache is guarded by a
// mutex (an index is built once per region and shared, read-only). Units as in solver.hpp.
#pragma once

#include <memory>
#include <mutex>
#include <vector>

#include "astrometry/pattern_match.hpp"
#include "astrometry/solver.hpp"

namespace lvmagp::astrometry {

struct HintedSolverOptions {
  // SkyIndex regions kept (least recently used dropped). A solve reuses a region that contains
  // its search cone, so repeated solves around one target build the index once. >= 1.
  int cache_regions = 4;
  // A new region's radius exceeds what the search needs by this much, deg, so hints that wander
  // a little reuse it. >= 0.
  double region_margin_deg = 0.25;
  // Uniformisation cell size as a fraction of the frame height at the hinted scale.
  double cell_fraction_of_height = 0.33;
  // Quads' widest pair, as fractions of the frame height.
  double min_quad_fraction = 0.15;
  double max_quad_fraction = 0.9;
  // Wide quads (widest pair up to this fraction of the height, of the brightest
  // wide_pattern_stars image stars) for sparse catalogs, whose few stars on the chip are often
  // further apart than max_quad_fraction. <= max_quad_fraction: none.
  double wide_quad_fraction = 1.7;
  int wide_pattern_stars = 20;
  // Triangles, for a frame too sparse for a quad the index holds (five or six catalog stars on
  // the chip, no four of which form one): when no quad solves it and the index holds at most
  // triangle_max_catalog_stars catalog stars per frame area around the hint, the triangles of the
  // brightest triangle_stars image stars (longest side from min_quad_fraction to
  // triangle_fraction of the height, shortest at least triangle_min_side_fraction of it) are
  // matched by shape and scale, both parities, against the index's (SkyIndex::find_triangles),
  // sides within triangle_tolerance_px. A triangle's shape is weaker evidence than a quad's code,
  // so its hypothesis, like its refined fit, needs at least triangle_min_extra_matches stars other
  // than its own three, both ways, besides the quads' odds. triangle_fraction <=
  // min_quad_fraction: no triangles.
  double triangle_fraction = 1.4;
  double triangle_min_side_fraction = 0.05;
  int triangle_stars = 30;
  double triangle_max_catalog_stars = 25.0;
  int triangle_min_extra_matches = 2;
  // Image stars (the brightest) a triangle's verification tests at least (a quad's: 10), besides
  // three per catalog star it tests against: a sparse catalog's few stars on the chip lie among
  // many detections it lacks, so its fifth may be the image's fortieth. The odds are those of
  // the best prefix, so a deeper list costs a true match only a little of each distractor's
  // weight. >= 1.
  int triangle_verify_stars = 60;
  double triangle_tolerance_px = 1.0;
  // Code-space match tolerance (4-D Euclidean). Centroid noise of 0.2 px on a 165 px quad moves
  // a code by ~0.002.
  double code_tolerance = 0.01;
  // Fraction of image stars with no catalog counterpart in the verification model.
  double distractor_fraction = 0.25;
  // Initial verification sigma of a hypothesis, px, growing by sigma_growth_px per quad size of
  // distance from the quad's centre (a 4-star similarity extrapolates its errors).
  double hypothesis_sigma_px = 0.7;
  double sigma_growth_px = 0.4;
  // Solver tried, with the same stars, options and clock, when this one does not solve a valid
  // frame (typically an AstrometryNetSolver; make_solver's astrometry_net_fallback). Shared and
  // immutable; null (default) = no fallback. Its result says used_fallback = true; when it does
  // not solve either, the reason names both attempts; its errors are returned, prefixed with
  // this solver's reason. Its time limit is its own (astrometry_net.hpp Note 2).
  std::shared_ptr<const Solver> fallback;

  core::Status validate() const;
};

class HintedSolver final : public Solver {
 public:
  // catalog: shared, immutable; the solver keeps it alive.
  static core::Result<std::shared_ptr<HintedSolver>> create(
      std::shared_ptr<const Catalog> catalog, const HintedSolverOptions& options = {});

  core::Result<SolveResult> solve(std::span<const ImageStar> stars, const SolveOptions& options,
                                  const ElapsedSeconds& elapsed = {}) const override;
  SolverBackend backend() const override { return SolverBackend::kBuiltin; }

  // The index of the region a solve with these options uses (built or from the cache). For
  // benchmarks (to warm the cache) and for tracking's reference stars.
  core::Result<std::shared_ptr<const SkyIndex>> index_for(const SolveOptions& options) const;

  const Catalog& catalog() const { return *catalog_; }
  std::shared_ptr<const Catalog> shared_catalog() const { return catalog_; }
  const HintedSolverOptions& options() const { return options_; }

 private:
  HintedSolver(std::shared_ptr<const Catalog> catalog, const HintedSolverOptions& options)
      : catalog_(std::move(catalog)), options_(options) {}
  // The fallback's solve after this solver's unsolved `builtin` result.
  core::Result<SolveResult> solve_with_fallback(std::span<const ImageStar> stars,
                                                const SolveOptions& options,
                                                const ElapsedSeconds& elapsed,
                                                const SolveResult& builtin) const;
  std::shared_ptr<const Catalog> catalog_;
  HintedSolverOptions options_;
  mutable std::mutex cache_mutex_;
  mutable std::vector<std::shared_ptr<const SkyIndex>> cache_;  // most recently used first
};

// Built-in solvers over catalogs tried in order (a deep catalog, then the shallow one it falls
// back to): a frame the first does not solve goes to the next (HintedSolverOptions::fallback,
// whose result names the catalog that solved it), each with SolveOptions::time_limit_s of its
// own. `options.fallback`, when set, is the last
// resort after every catalog. Errors: no catalogs, a null catalog, invalid options.
core::Result<std::shared_ptr<const Solver>> make_chained_solver(
    std::span<const std::shared_ptr<const Catalog>> catalogs,
    const HintedSolverOptions& options = {});

}  // namespace lvmagp::astrometry
