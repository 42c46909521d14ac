// astrometry/tracking.hpp: tracking mode: refit a frame's WCS from the previous WCS of the camera.
//
// Between guide frames the sky moves by at most a few arcsec, so no pattern search is needed:
// the catalog stars of the field (a TrackingReference, built once per field) are projected
// through the previous WCS, each is paired with its nearest new star (k-d tree over the frame's
// stars, nanoflann) within match_radius_px, mutual nearest pairs only, and a TAN fit with outlier
// clipping (fit_tan.hpp) gives the new WCS; one more match-and-fit pass at a tighter radius
// follows (TAN only: no SIP in tracking). With fewer than min_matched pairs, track_or_solve falls
// back to the full hinted solve around the previous centre. Pixels are FITS pixels; results as in
// solver.hpp. Pure functions of their inputs (the reference is a value); thread-safe.
#pragma once

#include <span>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/solver.hpp"
#include "astrometry/wcs.hpp"

namespace lvmagp::astrometry {

struct TrackingOptions {
  // Largest expected motion of a star between the previous WCS and this frame, px (> 0).
  double match_radius_px = 8.0;
  // Fewer matched stars than this is "lost": track() reports not solved, track_or_solve falls
  // back to the full solve. >= 4 (issue 4: 5).
  int min_matched = 5;
  // Brightest frame stars used. >= 4.
  int max_stars = 150;
  // Catalog stars used: the brightest reference_per_star times the frame stars used (and at
  // least 30), so the catalog's depth roughly matches the frame's. >= 1.
  double reference_per_star = 3.0;
  // A refit whose RMS residual exceeds this is a chance alignment, not the field: rejected.
  // Guide-star centroids give 0.05-0.3". > 0.
  double max_rms_arcsec = 1.0;

  core::Status validate() const;
};

// The catalog stars of one field, for many tracking refits.
struct TrackingReference {
  core::SkyPosition centre;
  double radius_deg = 0.0;
  std::vector<CatalogStar> stars;  // brightest first
};

// Catalog stars within radius_deg of centre to mag_limit. Errors: the catalog's.
core::Result<TrackingReference> make_tracking_reference(const Catalog& catalog,
                                                        core::SkyPosition centre, double radius_deg,
                                                        double mag_limit = 17.0);

// The reference a frame of `options` size around the previous WCS needs (field half-diagonal
// plus a 20% margin), its stars moved to options.epoch_jyear when set.
core::Result<TrackingReference> make_tracking_reference(const Catalog& catalog, const Wcs& previous,
                                                        const SolveOptions& options,
                                                        double mag_limit = 17.0);

// One refit. options supplies the frame size, scale tolerance and min_log_odds;
// the hint and search radius are not used. Not solved (with a reason) when too few stars match.
// Errors: bad options or star list.
core::Result<SolveResult> track(const TrackingReference& reference, const Wcs& previous,
                                std::span<const ImageStar> stars, const SolveOptions& options,
                                const TrackingOptions& tracking = {},
                                const ElapsedSeconds& elapsed = {});

// track(), and when it does not solve, solver.solve() with the hint at the previous WCS's centre
// (options.hint is replaced). *fell_back (if given) tells which ran.
core::Result<SolveResult> track_or_solve(const Solver& solver, const TrackingReference& reference,
                                         const Wcs& previous, std::span<const ImageStar> stars,
                                         const SolveOptions& options,
                                         const TrackingOptions& tracking = {},
                                         const ElapsedSeconds& elapsed = {},
                                         bool* fell_back = nullptr);

}  // namespace lvmagp::astrometry
