// astrometry/solver.hpp: plate solving behind one interface (built-in hinted, astrometry.net).
//
// A Solver turns a star list (FITS pixels, (1, 1) = centre of the first pixel; flux in any unit,
// only its order matters) and hints (scale, position) into a SolveResult: a TAN (or TAN-SIP) Wcs,
// the centre RA/Dec of pixel ((W + 1) / 2, (H + 1) / 2), PA of the image +y axis east of north in
// [0, 360), scale, parity (wcs.hpp Notes 2-3), the matched stars and a confidence. Bad input
// (fewer than 4 stars, a Dec hint outside [-90, 90], a scale <= 0, non-finite values) is a
// core::Error (kInvalidArgument) naming the field; a valid frame that does not solve is a
// SolveResult with solved = false and a reason. Time is measured only through the injected
// ElapsedSeconds function (no system clock here). Solvers are thread-safe (const solve()).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/wcs.hpp"
#include "core/angle.hpp"
#include "core/clock.hpp"
#include "core/result.hpp"

namespace lvmagp::astrometry {

// One detected star: FITS pixel position and a flux (brighter = larger; ADU, e-, any unit).
struct ImageStar {
  double x_px = 0.0;
  double y_px = 0.0;
  double flux = 0.0;
};

// Seconds elapsed since the solve started; the caller's clock (elapsed_seconds(core::Clock&)
// below, or a fake in tests). An empty function disables the time limit and time_s is 0.
using ElapsedSeconds = std::function<double()>;

// An ElapsedSeconds reading `clock` (not owned; must outlive the function), zero at this call.
ElapsedSeconds elapsed_seconds(const core::Clock& clock);

enum class SolverBackend {
  kBuiltin,        // HintedSolver (hinted_solver.hpp): quads + Bayesian verification + TAN fit
  kAstrometryNet,  // Debian's astrometry.net: solve-field on an x/y list (astrometry_net.hpp)
};
std::string_view to_string(SolverBackend backend);  // "builtin" | "astrometry.net"
core::Result<SolverBackend> parse_solver_backend(std::string_view name);

struct SolveOptions {
  // Image size in pixels (NAXIS1, NAXIS2); LVM guide cameras are 1600 x 1100. Both >= 16.
  int width_px = 1600;
  int height_px = 1100;
  // Pixel-scale hint and its fractional tolerance: solutions with a scale outside
  // scale_arcsec_per_px * (1 -+ scale_tolerance) are not considered. Default 1.009"/px (9 um
  // pixels at f = 1839.8 mm) +- 10 %. scale > 0; tolerance in [0, 0.5].
  double scale_arcsec_per_px = 1.009;
  double scale_tolerance = 0.10;
  // Position hint (ICRS, the image centre) and the radius around it that is searched, deg.
  // Without a hint the built-in solver fails (it is not a blind solver). radius in (0, 10].
  std::optional<core::SkyPosition> hint;
  double search_radius_deg = 1.0;
  // Brightest image stars used to build patterns (quads); more is slower but more robust.
  // >= 4.
  int max_pattern_stars = 30;
  // Brightest image stars used in verification and the fit (the rest are ignored). >= 4.
  int max_verify_stars = 150;
  // Accept a match when its log-odds against a random alignment exceeds this (Lang et al. 2010,
  // AJ 139, 1782, Sec. 2.3: astrometry.net accepts at odds 1e9, ln = 20.7).
  double min_log_odds = 20.7;
  // A quad's hypothesis is refined when the stars other than the quad's own give at least these
  // log-odds (the quad matches by construction). With a hint the hypotheses are few (those whose
  // scale and centre agree with it), so one more star at the hypothesis' position is enough:
  // a field with five catalog stars on the chip solves. The refined solution must still reach
  // min_log_odds.
  double min_hypothesis_log_odds = 6.0;
  // A solution needs at least this many matched stars after the final fit. >= 4.
  int min_matched = 5;
  // A solution whose fit residuals (RMS) exceed this many pixels is refused: centroids are good
  // to a small fraction of a pixel, so a match at several pixels is a chance alignment.
  double max_rms_px = 1.0;
  // Highest SIP order fitted (0 = pure TAN, else 2 or 3); a SIP order is used only with at least
  // 10 matched stars per fitted coefficient and when it lowers the residual by more than the
  // Bayesian information criterion asks.
  int max_sip_order = 3;
  // Epoch of the frame (Julian years, e.g. 2026.98 from DATE-OBS): catalog positions are moved
  // by their proper motions from J2000.0 to it. Unset: the catalog's J2000.0 positions.
  std::optional<double> epoch_jyear;
  // Give up after this many seconds as measured by ElapsedSeconds (default 2 s). > 0.
  double time_limit_s = 2.0;

  // Checks every field; the message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// A matched pair: image star (index into the input list) and catalog star.
struct StarMatch {
  int image_index = 0;
  std::uint64_t catalog_id = 0;
  double x_px = 0.0;  // image position (FITS)
  double y_px = 0.0;
  double ra_deg = 0.0;  // catalog position
  double dec_deg = 0.0;
  double residual_arcsec = 0.0;  // |fitted position - catalog position|
};

struct SolveResult {
  bool solved = false;
  // Why not solved ("no pattern match in 1.0 deg around ...", "time limit 2 s reached"); empty
  // when solved.
  std::string reason;
  Wcs wcs;                   // valid only when solved
  core::SkyPosition centre;  // ICRS of pixel ((W + 1) / 2, (H + 1) / 2)
  core::Angle pa;            // of the image +y axis, east of north, [0, 360)
  double scale_arcsec_per_px = 0.0;
  int parity = 0;     // +1 or -1 (wcs.hpp Note 2); 0 when not solved
  int sip_order = 0;  // 0 = pure TAN
  std::vector<StarMatch> matches;
  // The catalog that solved it (Catalog::name()); empty when not solved or when the backend
  // solved against its own index files.
  std::string catalog;
  double rms_arcsec = 0.0;  // RMS of the matches' residuals
  double log_odds = 0.0;    // confidence: ln(odds of a true match vs. a random alignment)
  double time_s = 0.0;      // as measured by ElapsedSeconds
  int hypotheses_tested = 0;
  // True when the built-in solver did not solve the frame and its fallback (astrometry.net,
  // HintedSolverOptions::fallback) produced this result.
  bool used_fallback = false;

  int n_matched() const { return static_cast<int>(matches.size()); }
  // "solved: RA 123.456789 Dec -45.678901 PA 12.3456 scale 1.0091 parity +1, 42 stars,
  // rms 0.08", log-odds 310, 4.1 ms" or "not solved: <reason>".
  std::string brief() const;
};

class Solver {
 public:
  virtual ~Solver() = default;
  // Solves one frame. elapsed (may be empty) enforces options.time_limit_s.
  virtual core::Result<SolveResult> solve(std::span<const ImageStar> stars,
                                          const SolveOptions& options,
                                          const ElapsedSeconds& elapsed = {}) const = 0;
  virtual SolverBackend backend() const = 0;
};

// Checks a star list against the options: at least 4 stars, finite values, not all on a line.
core::Status validate_stars(std::span<const ImageStar> stars, const SolveOptions& options);

// How make_solver builds a backend.
struct MakeSolverOptions {
  // kBuiltin only: a frame the built-in solver does not solve is handed, with the same stars and
  // hints, to astrometry.net (AstrometryNetSolver with default options but the cache below;
  // its own 30 s limit). Default off. A missing solve-field then shows
  // as a kUnavailable error of that solve (not of make_solver).
  bool astrometry_net_fallback = false;
  // Cache directory of the astrometry.net patch indexes (IndexBuildOptions::cache_dir); empty =
  // default_index_cache_dir() ($XDG_CACHE_HOME/lvmagp/astrometry, ...).
  std::string astrometry_net_index_dir;
};

// The solver of a backend over a catalog (shared, must be immutable). Neither backend looks for
// external programs here: a missing Debian astrometry.net is the kUnavailable error of the first
// solve that needs it (naming solve-field and the package). Errors: no catalog
// (kInvalidArgument).
core::Result<std::shared_ptr<const Solver>> make_solver(SolverBackend backend,
                                                        std::shared_ptr<const Catalog> catalog,
                                                        const MakeSolverOptions& options = {});

// The same over catalogs tried in order (a deep catalog, then the shallow one it falls back to;
// hinted_solver.hpp's make_chained_solver, each with its own time limit); astrometry.net, as the
// backend or the built-in solver's last fallback, uses the first. Errors: no catalogs, a null
// first one (kInvalidArgument); a null later one is make_chained_solver's error.
core::Result<std::shared_ptr<const Solver>> make_solver(
    SolverBackend backend, std::span<const std::shared_ptr<const Catalog>> catalogs,
    const MakeSolverOptions& options = {});

}  // namespace lvmagp::astrometry
