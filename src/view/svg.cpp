#include "view/svg.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>  // fmt::join (there since fmt 11)

#include "view/guide_log.hpp"

namespace lvmagp::view {

namespace {

constexpr const char* kRaColour = "#1f77b4";
constexpr const char* kDecColour = "#d62728";
constexpr const char* kPaColour = "#2ca02c";
constexpr const char* kFitColour = "#444444";
constexpr const char* kBestColour = "#2ca02c";
constexpr const char* kSweepColours[] = {"#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#17becf"};

bool known(const std::optional<double>& v) {
  return v && std::isfinite(*v);
}

// Pixel coordinates as written: 2 decimals.
std::string px(double v) {
  return fmt::format("{:.2f}", v);
}

// The length of the valid UTF-8 sequence starting at s[i], 0 when it is not one.
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto c = static_cast<unsigned char>(s[i]);
  const std::size_t n = c < 0x80           ? 1
                        : (c >> 5) == 0x6  ? 2
                        : (c >> 4) == 0xE  ? 3
                        : (c >> 3) == 0x1E ? 4
                                           : 0;
  if (n == 0 || i + n > s.size() || (n == 2 && c < 0xC2)) return 0;
  for (std::size_t k = 1; k < n; ++k)
    if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return 0;
  const auto c1 = static_cast<unsigned char>(s[i + 1 < s.size() ? i + 1 : i]);
  const auto c2 = static_cast<unsigned char>(s[i + 2 < s.size() ? i + 2 : i]);
  // Overlong 3- and 4-byte forms, UTF-16 surrogates, U+FFFE and U+FFFF (not XML characters) and
  // code points above U+10FFFF.
  if ((n == 3 && c == 0xE0 && c1 < 0xA0) || (n == 3 && c == 0xED && c1 >= 0xA0) ||
      (n == 3 && c == 0xEF && c1 == 0xBF && c2 >= 0xBE) || (n == 4 && c == 0xF0 && c1 < 0x90) ||
      (n == 4 && (c > 0xF4 || (c == 0xF4 && c1 >= 0x90))))
    return 0;
  return n;
}

// An axis from its first to its last tick, `step` apart.
struct Axis {
  double first = 0.0, last = 1.0, step = 1.0;
  int decimals = 0;
};

// Ticks at 1, 2 or 5 x 10^k covering [lo, hi] in about `ticks` steps; an empty range is widened.
Axis nice_axis(double lo, double hi, int ticks = 5) {
  if (!(hi > lo)) {
    const double pad = std::max(0.05 * std::abs(lo), 0.5);
    lo -= pad;
    hi += pad;
  }
  const double raw = (hi - lo) / ticks;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  const double step = (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * magnitude;
  Axis a;
  a.step = step;
  a.first = std::floor(lo / step + 1e-9) * step;
  a.last = std::ceil(hi / step - 1e-9) * step;
  a.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return a;
}

std::vector<double> tick_values(const Axis& a) {
  std::vector<double> v;
  const long n = std::lround((a.last - a.first) / a.step);
  for (long i = 0; i <= n; ++i) {
    const double t = a.first + static_cast<double>(i) * a.step;
    v.push_back(std::abs(t) < 1e-9 * a.step ? 0.0 : t);  // no "-0"
  }
  return v;
}

// A value range grown by the values seen; empty until one is finite.
struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  Axis axis() const { return lo <= hi ? nice_axis(lo, hi) : nice_axis(-1.0, 1.0); }
};

struct Box {
  double x = 0.0, y = 0.0, w = 1.0, h = 1.0;
};

// A plot box and its axes: the transform documented in svg.hpp.
struct Panel {
  Box box;
  Axis x, y;
  double px_x(double v) const { return box.x + box.w * (v - x.first) / (x.last - x.first); }
  double px_y(double v) const { return box.y + box.h - box.h * (v - y.first) / (y.last - y.first); }
  std::string at(double xv, double yv) const { return px(px_x(xv)) + "," + px(px_y(yv)); }
};

// An SVG 1.1 document under construction. Attribute strings come from this file only; all text
// from outside goes through text(), which escapes it.
class Svg {
 public:
  Svg(int width, int height, std::string_view title) : width_(width), height_(height) {
    out_ = fmt::format(
        "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n"
        "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" baseProfile=\"full\" "
        "width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" "
        "font-size=\"12\">\n<title>{2}</title>\n"
        "<rect width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n",
        width, height, xml_escape(title));
    text(width / 2.0, 24.0, title, "class=\"title\" text-anchor=\"middle\" font-size=\"15\"");
  }
  int width() const { return width_; }
  int height() const { return height_; }
  void raw(std::string_view element) { (out_ += element) += "\n"; }
  void open(std::string_view attrs) { raw(fmt::format("<g {}>", attrs)); }
  void close() { raw("</g>"); }
  void text(double x, double y, std::string_view s, std::string_view attrs) {
    raw(fmt::format("<text x=\"{}\" y=\"{}\" {}>{}</text>", px(x), px(y), attrs, xml_escape(s)));
  }
  void line(double x1, double y1, double x2, double y2, std::string_view attrs) {
    raw(fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" {}/>", px(x1), px(y1), px(x2),
                    px(y2), attrs));
  }
  void circle(double x, double y, double r, std::string_view attrs) {
    raw(fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"{}\" {}/>", px(x), px(y), px(r), attrs));
  }
  void polyline(const std::vector<std::string>& points, std::string_view attrs) {
    raw(fmt::format("<polyline points=\"{}\" fill=\"none\" {}/>", fmt::join(points, " "), attrs));
  }
  std::string finish() && { return std::move(out_) + "</svg>\n"; }

 private:
  int width_, height_;
  std::string out_;
};

std::string no_data(int width, int height, const std::string& title) {
  Svg svg(width, height, title);
  svg.text(width / 2.0, height / 2.0, "no data",
           "class=\"no-data\" text-anchor=\"middle\" font-size=\"16\" fill=\"#888888\"");
  return std::move(svg).finish();
}

// The box, grid, ticks with their labels, a zero line, and the axis labels of one panel.
void draw_axes(Svg& svg, const Panel& p, std::string_view x_label, std::string_view y_label) {
  const Box& b = p.box;
  for (double v : tick_values(p.y)) {
    const double y = p.px_y(v);
    svg.line(b.x, y, b.x + b.w, y, v == 0.0 ? "stroke=\"#999999\"" : "stroke=\"#e5e5e5\"");
    svg.text(b.x - 6, y, fmt::format("{:.{}f}", v, p.y.decimals),
             "class=\"tick-y\" dy=\"0.35em\" text-anchor=\"end\"");
  }
  for (double v : tick_values(p.x)) {
    const double x = p.px_x(v);
    svg.line(x, b.y + b.h, x, b.y + b.h + 4, "stroke=\"#333333\"");
    svg.text(x, b.y + b.h + 16, fmt::format("{:.{}f}", v, p.x.decimals),
             "class=\"tick-x\" text-anchor=\"middle\"");
  }
  svg.raw(
      fmt::format("<rect class=\"plot-box\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" "
                  "fill=\"none\" stroke=\"#333333\"/>",
                  px(b.x), px(b.y), px(b.w), px(b.h)));
  if (!x_label.empty())
    svg.text(b.x + b.w / 2, b.y + b.h + 34, x_label, "class=\"axis-label\" text-anchor=\"middle\"");
  svg.raw(
      fmt::format("<text class=\"axis-label\" transform=\"translate({},{}) rotate(-90)\" "
                  "text-anchor=\"middle\">{}</text>",
                  px(b.x - 52), px(b.y + b.h / 2), xml_escape(y_label)));
}

using LegendKeys = std::vector<std::pair<std::string, const char*>>;  // (label, colour)

// A row of keys above a box, left to right (widths estimated at 7 px per character).
void legend(Svg& svg, const Box& b, const LegendKeys& keys) {
  double x = b.x;
  for (const auto& [label, colour] : keys) {
    svg.line(x, b.y - 10, x + 14, b.y - 10,
             fmt::format("stroke=\"{}\" stroke-width=\"3\"", colour));
    svg.text(x + 18, b.y - 6, label, fmt::format("class=\"legend\" fill=\"{}\"", colour));
    x += 32 + 7.0 * static_cast<double>(label.size());
  }
}

// "<telescope> <what>", or just <what> for a view without a name.
std::string titled(const std::string& name, std::string_view what) {
  return name.empty() ? std::string(what) : name + " " + std::string(what);
}

// ---- guide graph ----

// One plotted frame: x in the time axis' unit, the rest as in GuidePoint.
struct GraphPoint {
  double x = 0.0;
  const GuidePoint* p = nullptr;
};

// The plotted frames, their x in the time axis' unit since the first.
struct Graph {
  std::vector<GraphPoint> points;
  double t0 = 0.0;      // Unix s of the first plotted point
  double unit_s = 1.0;  // seconds, or minutes for runs longer than 30 min
};

Graph graph_points(const TelescopeView& t, const GuideGraphOptions& o) {
  double newest = -std::numeric_limits<double>::infinity();
  for (const GuidePoint& p : t.guide)
    if (std::isfinite(p.t)) newest = std::max(newest, p.t);
  const bool windowed = std::isfinite(o.window_s) && o.window_s > 0.0;
  Graph g;
  Range time;
  for (const GuidePoint& p : t.guide) {
    const bool mode = p.mode == "guide" || (o.include_acquisition && p.mode == "acquisition");
    if (!mode || !p.measured || !std::isfinite(p.t)) continue;
    if (windowed && p.t < newest - o.window_s) continue;
    g.points.push_back({p.t, &p});
    time.add(p.t);
  }
  if (g.points.empty()) return g;
  g.t0 = time.lo;
  g.unit_s = time.hi - time.lo > 1800.0 ? 60.0 : 1.0;
  for (GraphPoint& q : g.points) q.x = (q.x - g.t0) / g.unit_s;
  return g;
}

std::string guide_title(const TelescopeView& t, const std::vector<GraphPoint>& points) {
  double ra2 = 0.0, dec2 = 0.0;
  int n_ra = 0, n_dec = 0;
  for (const GraphPoint& g : points) {
    if (g.p->mode != "guide") continue;
    if (std::isfinite(g.p->ra_arcsec)) {
      ra2 += g.p->ra_arcsec * g.p->ra_arcsec;
      ++n_ra;
    }
    if (std::isfinite(g.p->dec_arcsec)) {
      dec2 += g.p->dec_arcsec * g.p->dec_arcsec;
      ++n_dec;
    }
  }
  if (n_ra == 0 || n_dec == 0) return titled(t.name, "guiding: RMS n/a");
  const double ra = std::sqrt(ra2 / n_ra), dec = std::sqrt(dec2 / n_dec);
  return titled(t.name, "") +
         fmt::format("guiding: RMS RA {:.2f}\", Dec {:.2f}\", total {:.2f}\" ({} frames)", ra, dec,
                     std::hypot(ra, dec), std::max(n_ra, n_dec));
}

// One series' polyline (one vertex per finite value) and its correction bars.
void draw_series(Svg& svg, const Panel& panel, const std::vector<GraphPoint>& points,
                 double GuidePoint::*value, std::optional<double> GuidePoint::*correction,
                 const char* name, const char* colour) {
  for (const GraphPoint& g : points) {
    const auto& c = g.p->*correction;
    if (!known(c)) continue;
    const double x = panel.px_x(g.x);
    svg.line(
        x, panel.px_y(0.0), x, panel.px_y(*c),
        fmt::format("class=\"corr-{}\" stroke=\"{}\" stroke-opacity=\"0.45\" stroke-width=\"3\"",
                    name, colour));
  }
  std::vector<std::string> vertices;
  for (const GraphPoint& g : points)
    if (std::isfinite(g.p->*value)) vertices.push_back(panel.at(g.x, g.p->*value));
  if (!vertices.empty())
    svg.polyline(vertices,
                 fmt::format("id=\"{}\" stroke=\"{}\" stroke-width=\"1.5\"", name, colour));
  if (vertices.size() == 1) {  // a one-vertex polyline draws nothing
    const GraphPoint& g = *std::find_if(points.begin(), points.end(), [&](const GraphPoint& q) {
      return std::isfinite(q.p->*value);
    });
    svg.circle(panel.px_x(g.x), panel.px_y(g.p->*value), 3, fmt::format("fill=\"{}\"", colour));
  }
}

// The y range of a panel: zero, the values and the corrections.
Axis value_axis(const std::vector<GraphPoint>& points,
                std::initializer_list<double GuidePoint::*> values,
                std::initializer_list<std::optional<double> GuidePoint::*> corrections) {
  Range r;
  r.add(0.0);
  for (const GraphPoint& g : points) {
    for (auto v : values) r.add(g.p->*v);
    for (auto c : corrections)
      if (known(g.p->*c)) r.add(*(g.p->*c));
  }
  return r.axis();
}

}  // namespace

std::string guide_graph_svg(const TelescopeView& t, const GuideGraphOptions& o) {
  const int width = std::max(o.width_px, 320), height = std::max(o.height_px, 240);
  const Graph graph = graph_points(t, o);
  const auto& points = graph.points;
  if (points.empty()) return no_data(width, height, titled(t.name, "guiding"));
  Range xr;
  for (const GraphPoint& g : points) xr.add(g.x);
  const double left = 72, right = 24, top = 52, bottom = 52, gap = 40;
  const double plot_h = height - top - bottom - gap;
  Panel radec{{left, top, width - left - right, 0.62 * plot_h}, xr.axis(), {}};
  radec.y = value_axis(points, {&GuidePoint::ra_arcsec, &GuidePoint::dec_arcsec},
                       {&GuidePoint::corr_ra_arcsec, &GuidePoint::corr_dec_arcsec});
  Panel pa{{left, top + radec.box.h + gap, radec.box.w, plot_h - radec.box.h}, radec.x, {}};
  pa.y = value_axis(points, {&GuidePoint::pa_deg}, {&GuidePoint::corr_pa_deg});
  Svg svg(width, height, guide_title(t, points));
  svg.open("id=\"radec\"");
  draw_axes(svg, radec, "", "RA, Dec error (arcsec)");
  draw_series(svg, radec, points, &GuidePoint::ra_arcsec, &GuidePoint::corr_ra_arcsec, "ra",
              kRaColour);
  draw_series(svg, radec, points, &GuidePoint::dec_arcsec, &GuidePoint::corr_dec_arcsec, "dec",
              kDecColour);
  legend(svg, radec.box,
         {{"RA", kRaColour}, {"Dec", kDecColour}, {"corrections (bars)", "#888888"}});
  svg.close();
  svg.open("id=\"pa\"");
  const std::string x_label =
      fmt::format("{} since {} UTC", graph.unit_s == 1.0 ? "s" : "min", phd2_date_text(graph.t0));
  draw_axes(svg, pa, x_label, "PA error (deg)");
  draw_series(svg, pa, points, &GuidePoint::pa_deg, &GuidePoint::corr_pa_deg, "pa", kPaColour);
  svg.close();
  return std::move(svg).finish();
}

// ---- focus curve ----

namespace {

bool usable(const FocusPoint& p) {
  return std::isfinite(p.focus_dt) && known(p.fwhm_arcsec);
}

bool fit_usable(const std::optional<FocusFit>& f) {
  return f && std::isfinite(f->focus_dt) && std::isfinite(f->fwhm_arcsec);
}

const char* sweep_colour(int sweep) {
  return kSweepColours[static_cast<unsigned>(std::max(sweep, 1) - 1) % std::size(kSweepColours)];
}

double error_of(double e) {
  return std::isfinite(e) && e > 0.0 ? e : 0.0;
}

std::string focus_title(const TelescopeView& t) {
  if (!fit_usable(t.focus_fit)) return titled(t.name, "focus sweep");
  const FocusFit& f = *t.focus_fit;
  return titled(t.name, "") +
         fmt::format("focus: best {:.3f} \u00b1 {:.3f} DT, FWHM {:.2f}\" ({}, R\u00b2 {:.3f})",
                     f.focus_dt, error_of(f.focus_error_dt), f.fwhm_arcsec,
                     f.method.empty() ? "fit" : f.method, f.r2);
}

// The panel covering the points with their error bars, the fit's curve and its minimum.
Panel focus_panel(const TelescopeView& t, const Box& box) {
  Range x, y;
  for (const FocusPoint& p : t.focus_points) {
    if (!usable(p)) continue;
    x.add(p.focus_dt);
    y.add(*p.fwhm_arcsec - error_of(p.fwhm_error_arcsec));
    y.add(*p.fwhm_arcsec + error_of(p.fwhm_error_arcsec));
  }
  if (t.focus_fit) {
    for (const auto& [dt, fwhm] : t.focus_fit->curve)
      if (std::isfinite(dt) && std::isfinite(fwhm)) {
        x.add(dt);
        y.add(fwhm);
      }
    if (fit_usable(t.focus_fit)) {
      x.add(t.focus_fit->focus_dt - error_of(t.focus_fit->focus_error_dt));
      x.add(t.focus_fit->focus_dt + error_of(t.focus_fit->focus_error_dt));
      y.add(t.focus_fit->fwhm_arcsec);
    }
  }
  return Panel{box, x.axis(), y.axis()};
}

void draw_focus_points(Svg& svg, const Panel& panel, const TelescopeView& t) {
  for (const FocusPoint& p : t.focus_points) {
    if (!usable(p)) continue;
    const char* colour = sweep_colour(p.sweep);
    const double x = panel.px_x(p.focus_dt), e = error_of(p.fwhm_error_arcsec);
    if (e > 0.0) {
      const double lo = panel.px_y(*p.fwhm_arcsec - e), hi = panel.px_y(*p.fwhm_arcsec + e);
      const std::string attrs = fmt::format("class=\"error-bar\" stroke=\"{}\"", colour);
      svg.line(x, lo, x, hi, attrs);
      svg.line(x - 3, lo, x + 3, lo, attrs);
      svg.line(x - 3, hi, x + 3, hi, attrs);
    }
    svg.circle(x, panel.px_y(*p.fwhm_arcsec), 3.5,
               fmt::format("class=\"point sweep-{}\" fill=\"{}\"", p.sweep, colour));
  }
}

void draw_fit(Svg& svg, const Panel& panel, const FocusFit& f) {
  std::vector<std::string> vertices;
  for (const auto& [dt, fwhm] : f.curve)
    if (std::isfinite(dt) && std::isfinite(fwhm)) vertices.push_back(panel.at(dt, fwhm));
  if (!vertices.empty())
    svg.polyline(vertices,
                 fmt::format("id=\"fit\" stroke=\"{}\" stroke-width=\"1.5\"", kFitColour));
  if (!std::isfinite(f.focus_dt) || !std::isfinite(f.fwhm_arcsec)) return;
  const double x = panel.px_x(f.focus_dt), y = panel.px_y(f.fwhm_arcsec);
  const double e = error_of(f.focus_error_dt);
  svg.line(x, panel.box.y, x, panel.box.y + panel.box.h,
           fmt::format("class=\"best-focus\" stroke=\"{}\" stroke-dasharray=\"4,3\"", kBestColour));
  if (e > 0.0)
    svg.line(panel.px_x(f.focus_dt - e), y, panel.px_x(f.focus_dt + e), y,
             fmt::format("class=\"best-error\" stroke=\"{}\" stroke-width=\"2\"", kBestColour));
  svg.circle(
      x, y, 5,
      fmt::format("id=\"best\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"", kBestColour));
  svg.text(x + 5, panel.box.y + 14, fmt::format("best {:.3f} DT", f.focus_dt),
           fmt::format("class=\"best-label\" fill=\"{}\"", kBestColour));
}

// A key per sweep when there are several, the fit and the best focus.
LegendKeys focus_legend(const TelescopeView& t) {
  std::vector<int> sweeps;
  for (const FocusPoint& p : t.focus_points)
    if (usable(p) && std::find(sweeps.begin(), sweeps.end(), p.sweep) == sweeps.end())
      sweeps.push_back(p.sweep);
  std::sort(sweeps.begin(), sweeps.end());
  LegendKeys keys;
  if (sweeps.size() > 1)
    for (int s : sweeps) keys.emplace_back(fmt::format("sweep {}", s), sweep_colour(s));
  if (t.focus_fit && !t.focus_fit->curve.empty()) keys.emplace_back("fit", kFitColour);
  if (fit_usable(t.focus_fit)) keys.emplace_back("best focus", kBestColour);
  return keys;
}

}  // namespace

std::string focus_curve_svg(const TelescopeView& t, const FocusCurveOptions& o) {
  const int width = std::max(o.width_px, 320), height = std::max(o.height_px, 240);
  const bool any_point = std::any_of(t.focus_points.begin(), t.focus_points.end(), usable);
  const bool any_curve =
      t.focus_fit &&
      std::any_of(t.focus_fit->curve.begin(), t.focus_fit->curve.end(),
                  [](const auto& c) { return std::isfinite(c.first) && std::isfinite(c.second); });
  if (!any_point && !any_curve && !fit_usable(t.focus_fit))
    return no_data(width, height, titled(t.name, "focus sweep"));
  const double left = 72, right = 24, top = 52, bottom = 52;
  const Panel panel = focus_panel(t, {left, top, width - left - right, height - top - bottom});
  Svg svg(width, height, focus_title(t));
  svg.open("id=\"focus\"");
  draw_axes(svg, panel, "focuser position (DT)", "FWHM (arcsec)");
  draw_focus_points(svg, panel, t);
  if (t.focus_fit) draw_fit(svg, panel, *t.focus_fit);
  legend(svg, panel.box, focus_legend(t));
  svg.close();
  return std::move(svg).finish();
}

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    const std::size_t n = utf8_length(text, i);
    const bool control =
        n == 1 && static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r';
    if (n == 0 || control) {
      out += '?';
      ++i;
      continue;
    }
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out.append(text.substr(i, n));
    }
    i += n;
  }
  return out;
}

}  // namespace lvmagp::view
