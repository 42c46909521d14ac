// image/linear_features.hpp: detections that lie on a line across the frame (satellite and
// aircraft trails, warm or bad columns and rows), which a star finder must not take for stars.
//
// A trail or a warm column breaks into a chain of detections on one straight line. Stars are never
// so: in a crowded Galactic-plane frame (2000 detections on a 1600x1100 chip) a 4 px wide band
// holds a detection every ~200 px, so eight each within 30 px of the next along one line happen
// by chance less than once in 10^6 starting points. flag_linear_features() flags
// (kDetectionOnLine):
//  - columns and rows of defects: at least min_pixel_line_members detections whose x (or y) agree
//    within 0.4 px, however far apart (a defect is one pixel wide; a bright one is a smooth ridge
//    with few peaks on it);
//  - chains at any angle: pairs of detections 8 px to max_gap_px apart vote for their line's
//    (angle, offset) in coarse bins; from each well-voted bin its longest pair's line is grown,
//    refitting (total least squares) the detections within width_px of it as the reach doubles
//    from 100 px to the whole frame; along the final line, runs of at least min_members
//    detections whose neighbours are at most max_gap_px apart are flagged, with the detections
//    the run reaches along the line in gaps of up to 5 max_gap_px (the ridge breaks at stars).
// Elongated stars alone (wind, trailing) are not touched; stars on a trail's or a column's path
// are flagged with it. Pure function of the detections (FITS pixels), thread-safe; no errors.
#pragma once

#include <vector>

#include "core/result.hpp"
#include "image/detect.hpp"

namespace lvmagp::image {

struct LinearFeatureOptions {
  // Detections a chain needs to be a line, >= 3; 0 disables the whole search. Default 8.
  int min_members = 8;
  // Detections a column or row of defects needs, >= 3; 0 disables that part. Default 5: in a
  // 2000-detection frame a 0.4 px wide column holds five by chance about once per frame, which
  // costs five stars of the 2000; in a sparse frame never.
  int min_pixel_line_members = 5;
  // Largest distance between neighbours along a chain, px, in [16, 200]. Default 20.
  double max_gap_px = 20.0;
  // Half-width of the band about the line that holds a chain's members, px. Default 2.
  double width_px = 2.0;

  core::Status validate() const;
};

// Sets kDetectionOnLine on the detections of every chain; returns how many it flagged.
int flag_linear_features(std::vector<Detection>& detections, const LinearFeatureOptions& options);

}  // namespace lvmagp::image
