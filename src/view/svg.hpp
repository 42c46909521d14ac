// view/svg.hpp: a telescope's guide graph and focus curve as standalone SVG 1.1 documents, for
// reports, the night log and anything that shows an image; the live page draws its own plots.
//
// Pure functions of a TelescopeView: no clock, no file, no error. Non-finite values are skipped;
// with nothing to plot the document says "no data". Text from the view (telescope names, fit
// methods) is XML-escaped, control characters and invalid UTF-8 become '?'. Thread-safe.
// Units: arcsec for RA/Dec errors and corrections (RA on the sky, E and N positive, target -
// measured as lvmguider reports), degrees for PA, focuser DT on the focus curve's x, arcsec FWHM.
//
// Axis transform (every plot): the panel's `<rect class="plot-box" x y width height>` spans its
// axes from the first to the last tick, so for a value v
//   x_px = x + width  * (v - x_first) / (x_last - x_first)
//   y_px = y + height - height * (v - y_first) / (y_last - y_first)   (SVG's y grows downwards)
// Each tick is a `<text class="tick-x" x=...>` (or "tick-y", `y=...`) whose text is its value and
// whose x (or y) attribute is the tick's exact pixel (a `dy` only moves the glyphs). Coordinates
// are written with 2 decimals (0.005 px).
#pragma once

#include <string>
#include <string_view>

#include "view/observatory_view.hpp"

namespace lvmagp::view {

struct GuideGraphOptions {
  int width_px = 800;   // at least 320 (smaller values are raised)
  int height_px = 520;  // at least 240
  // Plot mode "acquisition" frames too; their errors (arcmin before the first solve) usually
  // swamp the guiding's sub-arcsec scale, hence off.
  bool include_acquisition = false;
  // Only the points at most this many seconds older than the newest; <= 0 or NaN: all.
  double window_s = 0.0;
};

// Two panels over a shared time axis (seconds, or minutes beyond 30 min, since the first plotted
// point, whose UTC date the axis label gives):
//   <g id="radec">: RA and Dec error, arcsec: `<polyline id="ra">` and `<polyline id="dec">`, one
//     vertex per measured point (in the view's order); corrections as vertical bars from 0 to the
//     applied offset, `<line class="corr-ra">`/`corr-dec`.
//   <g id="pa">: PA error, degrees: `<polyline id="pa">`, corrections `<line class="corr-pa">`.
// The title gives the telescope and the RMS of the plotted mode "guide" errors (RA, Dec, total).
std::string guide_graph_svg(const TelescopeView& telescope, const GuideGraphOptions& options = {});

struct FocusCurveOptions {
  int width_px = 640;   // at least 320
  int height_px = 440;  // at least 240
};

// FWHM (arcsec) against focuser position (DT), in <g id="focus">: each measured point a
// `<circle class="point sweep-N">` with its FWHM error bar (`<line class="error-bar">`), the fit's
// sampled curve `<polyline id="fit">`, and the fitted minimum `<circle id="best">` with its focus
// error as a horizontal bar; the title gives the best focus, FWHM, method and R^2.
std::string focus_curve_svg(const TelescopeView& telescope, const FocusCurveOptions& options = {});

// Text made safe for XML character data and attribute values: & < > " ' as entities; control
// characters (but tab, LF, CR), U+FFFE, U+FFFF and bytes that are not valid UTF-8 as '?'.
std::string xml_escape(std::string_view text);

}  // namespace lvmagp::view
