// Tests view/svg.hpp by reading its documents back with libxml2: well-formed SVG 1.1, one vertex
// per plotted value, and every vertex mapping back to its value through the axes, whose transform
// is recovered from the tick labels (and checked against the documented plot box).
#include "view/svg.hpp"

#include <gtest/gtest.h>
#include <libxml/parser.h>
#include <libxml/tree.h>
#include <libxml/xpath.h>
#include <libxml/xpathInternals.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace lvmagp::view {
namespace {

// ---- reading SVG back ----

struct DocFree {
  void operator()(xmlDoc* d) const { xmlFreeDoc(d); }
};
using Doc = std::unique_ptr<xmlDoc, DocFree>;

Doc parse(const std::string& svg) {
  return Doc(xmlReadMemory(svg.data(), static_cast<int>(svg.size()), "test.svg", nullptr,
                           XML_PARSE_NONET));
}

// The elements an XPath expression selects; "s:" is the SVG namespace.
std::vector<xmlNode*> select(xmlDoc* doc, const std::string& xpath) {
  std::vector<xmlNode*> out;
  std::unique_ptr<xmlXPathContext, decltype(&xmlXPathFreeContext)> ctx(xmlXPathNewContext(doc),
                                                                       &xmlXPathFreeContext);
  xmlXPathRegisterNs(ctx.get(), BAD_CAST "s", BAD_CAST "http://www.w3.org/2000/svg");
  std::unique_ptr<xmlXPathObject, decltype(&xmlXPathFreeObject)> result(
      xmlXPathEvalExpression(BAD_CAST xpath.c_str(), ctx.get()), &xmlXPathFreeObject);
  if (result && result->nodesetval)
    for (int i = 0; i < result->nodesetval->nodeNr; ++i)
      out.push_back(result->nodesetval->nodeTab[i]);
  return out;
}

std::string attr(xmlNode* node, const char* name) {
  xmlChar* v = xmlGetProp(node, BAD_CAST name);
  std::string s = v ? reinterpret_cast<const char*>(v) : "";
  xmlFree(v);
  return s;
}

double num_attr(xmlNode* node, const char* name) {
  return std::stod(attr(node, name));
}

std::string content(xmlNode* node) {
  xmlChar* v = xmlNodeGetContent(node);
  std::string s = v ? reinterpret_cast<const char*>(v) : "";
  xmlFree(v);
  return s;
}

struct Vertex {
  double x, y;
};

std::vector<Vertex> vertices(xmlNode* polyline) {
  std::vector<Vertex> out;
  std::istringstream in(attr(polyline, "points"));
  for (std::string pair; in >> pair;) {
    const auto comma = pair.find(',');
    out.push_back({std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1))});
  }
  return out;
}

// A linear pixel -> value map recovered from an axis' first and last tick labels.
struct AxisMap {
  double px0 = 0, v0 = 0, px1 = 1, v1 = 1;
  double value(double px) const { return v0 + (px - px0) * (v1 - v0) / (px1 - px0); }
  double value_per_px() const { return std::abs((v1 - v0) / (px1 - px0)); }
};

AxisMap axis_from_ticks(xmlDoc* doc, const std::string& group, const char* axis) {
  const char* coordinate = std::string(axis) == "x" ? "x" : "y";
  auto ticks =
      select(doc, "//s:g[@id='" + group + "']//s:text[@class='tick-" + std::string(axis) + "']");
  EXPECT_GE(ticks.size(), 2u) << group << " " << axis;
  if (ticks.size() < 2) return {};
  return {num_attr(ticks.front(), coordinate), std::stod(content(ticks.front())),
          num_attr(ticks.back(), coordinate), std::stod(content(ticks.back()))};
}

// ---- inputs ----

constexpr double kT0 = 1772330400.0;  // 2026-03-01 02:00:00 UTC

GuidePoint point(std::int64_t frameno, double t, double ra, double dec, double pa) {
  GuidePoint p;
  p.frameno = frameno;
  p.t = t;
  p.measured = true;
  p.mode = "guide";
  p.ra_arcsec = ra;
  p.dec_arcsec = dec;
  p.pa_deg = pa;
  return p;
}

TelescopeView guiding_view() {
  TelescopeView t;
  t.name = "sci";
  for (int i = 0; i < 12; ++i) {
    GuidePoint p = point(i + 1, kT0 + 8.0 * i, 0.8 * std::sin(i), -0.5 + 0.09 * i, 0.01 * (i - 6));
    if (i % 3 == 0) {
      p.corr_ra_arcsec = -0.5 * p.ra_arcsec;
      p.corr_dec_arcsec = 0.4;
      p.corr_pa_deg = 0.005;
    }
    t.guide.push_back(p);
  }
  t.guide[4].measured = false;  // a frame without a solution: no vertex
  GuidePoint acquiring = point(13, kT0 + 100.0, 40.0, -30.0, 2.0);
  acquiring.mode = "acquisition";
  t.guide.push_back(acquiring);  // off by default
  GuidePoint placeholder;        // the frame keyword before measured_pointing
  placeholder.frameno = 14;
  placeholder.t = kT0 + 104.0;
  t.guide.push_back(placeholder);
  return t;
}

std::vector<const GuidePoint*> plotted(const TelescopeView& t) {
  std::vector<const GuidePoint*> out;
  for (const GuidePoint& p : t.guide)
    if (p.mode == "guide" && p.measured) out.push_back(&p);
  return out;
}

// ---- guide graph ----

TEST(GuideGraphSvg, IsAWellFormedSvg11Document) {
  const std::string svg = guide_graph_svg(guiding_view());
  Doc doc = parse(svg);
  ASSERT_TRUE(doc) << svg;
  xmlNode* root = xmlDocGetRootElement(doc.get());
  EXPECT_STREQ(reinterpret_cast<const char*>(root->name), "svg");
  ASSERT_NE(root->ns, nullptr);
  EXPECT_STREQ(reinterpret_cast<const char*>(root->ns->href), "http://www.w3.org/2000/svg");
  EXPECT_EQ(attr(root, "version"), "1.1");
  EXPECT_EQ(attr(root, "width"), "800");
  EXPECT_EQ(select(doc.get(), "//s:g[@id='radec']").size(), 1u);
  EXPECT_EQ(select(doc.get(), "//s:g[@id='pa']").size(), 1u);
}

TEST(GuideGraphSvg, RaPolylineHasOneVertexPerMeasuredPointMappingBackThroughTheTicks) {
  const TelescopeView t = guiding_view();
  const auto points = plotted(t);
  Doc doc = parse(guide_graph_svg(t));
  ASSERT_TRUE(doc);
  auto ra = select(doc.get(), "//s:g[@id='radec']/s:polyline[@id='ra']");
  ASSERT_EQ(ra.size(), 1u);
  const auto v = vertices(ra[0]);
  ASSERT_EQ(v.size(), points.size());  // 11: the unmeasured, acquisition and placeholder are not
  const AxisMap x = axis_from_ticks(doc.get(), "radec", "x");
  const AxisMap y = axis_from_ticks(doc.get(), "radec", "y");
  // Coordinates have 2 decimals: 0.005 px of each axis' value per pixel, plus rounding slack.
  const double tol_s = 0.005 * x.value_per_px() + 1e-9;
  const double tol_arcsec = 0.005 * y.value_per_px() + 1e-9;
  for (std::size_t i = 0; i < v.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(x.value(v[i].x), points[i]->t - kT0, tol_s);  // seconds since the first point
    EXPECT_NEAR(y.value(v[i].y), points[i]->ra_arcsec, tol_arcsec);
  }
  auto dec = select(doc.get(), "//s:g[@id='radec']/s:polyline[@id='dec']");
  ASSERT_EQ(dec.size(), 1u);
  const auto d = vertices(dec[0]);
  ASSERT_EQ(d.size(), points.size());
  EXPECT_NEAR(y.value(d[3].y), points[3]->dec_arcsec, tol_arcsec);
}

TEST(GuideGraphSvg, PlotBoxAndTickLabelsGiveTheSameTransform) {
  const TelescopeView t = guiding_view();
  Doc doc = parse(guide_graph_svg(t));
  ASSERT_TRUE(doc);
  for (const char* group : {"radec", "pa"}) {
    SCOPED_TRACE(group);
    auto box =
        select(doc.get(), std::string("//s:g[@id='") + group + "']/s:rect[@class='plot-box']");
    ASSERT_EQ(box.size(), 1u);
    const double bx = num_attr(box[0], "x"), by = num_attr(box[0], "y");
    const double bw = num_attr(box[0], "width"), bh = num_attr(box[0], "height");
    const AxisMap x = axis_from_ticks(doc.get(), group, "x");
    const AxisMap y = axis_from_ticks(doc.get(), group, "y");
    // svg.hpp: the box spans the axes from the first to the last tick.
    EXPECT_NEAR(x.px0, bx, 0.01);
    EXPECT_NEAR(x.px1, bx + bw, 0.01);
    EXPECT_NEAR(y.px0, by + bh, 0.01);  // the lowest value is at the bottom
    EXPECT_NEAR(y.px1, by, 0.01);
  }
}

TEST(GuideGraphSvg, PaPanelAndCorrectionBars) {
  const TelescopeView t = guiding_view();
  const auto points = plotted(t);
  Doc doc = parse(guide_graph_svg(t));
  ASSERT_TRUE(doc);
  auto pa = select(doc.get(), "//s:g[@id='pa']/s:polyline[@id='pa']");
  ASSERT_EQ(pa.size(), 1u);
  const auto v = vertices(pa[0]);
  ASSERT_EQ(v.size(), points.size());
  const AxisMap y_pa = axis_from_ticks(doc.get(), "pa", "y");
  for (std::size_t i = 0; i < v.size(); ++i)
    EXPECT_NEAR(y_pa.value(v[i].y), points[i]->pa_deg, 0.005 * y_pa.value_per_px() + 1e-9);
  // Frames 1, 4, 7, 10 carry corrections: a bar from 0 to the applied offset.
  auto bars = select(doc.get(), "//s:g[@id='radec']/s:line[@class='corr-ra']");
  ASSERT_EQ(bars.size(), 4u);
  const AxisMap y = axis_from_ticks(doc.get(), "radec", "y");
  const double tol = 0.005 * y.value_per_px() + 1e-9;
  EXPECT_NEAR(y.value(num_attr(bars[1], "y1")), 0.0, tol);
  EXPECT_NEAR(y.value(num_attr(bars[1], "y2")), *t.guide[3].corr_ra_arcsec, tol);
  EXPECT_EQ(select(doc.get(), "//s:g[@id='radec']/s:line[@class='corr-dec']").size(), 4u);
  EXPECT_EQ(select(doc.get(), "//s:g[@id='pa']/s:line[@class='corr-pa']").size(), 4u);
}

TEST(GuideGraphSvg, TitleGivesTelescopeAndRms) {
  const TelescopeView t = guiding_view();
  double ra2 = 0, dec2 = 0;
  const auto points = plotted(t);
  for (const GuidePoint* p : points) {
    ra2 += p->ra_arcsec * p->ra_arcsec;
    dec2 += p->dec_arcsec * p->dec_arcsec;
  }
  const double ra = std::sqrt(ra2 / points.size()), dec = std::sqrt(dec2 / points.size());
  char want[160];
  std::snprintf(want, sizeof want,
                "sci guiding: RMS RA %.2f\", Dec %.2f\", total %.2f\" (11 frames)", ra, dec,
                std::hypot(ra, dec));
  Doc doc = parse(guide_graph_svg(t));
  ASSERT_TRUE(doc);
  auto title = select(doc.get(), "/s:svg/s:title");
  ASSERT_EQ(title.size(), 1u);
  EXPECT_EQ(content(title[0]), want);
}

TEST(GuideGraphSvg, HostileTelescopeNameIsEscaped) {
  TelescopeView t = guiding_view();
  t.name = "<script>&\"'\x01\xff";
  const std::string svg = guide_graph_svg(t);
  Doc doc = parse(svg);
  ASSERT_TRUE(doc) << svg;
  EXPECT_TRUE(select(doc.get(), "//*[local-name()='script']").empty());
  auto title = select(doc.get(), "/s:svg/s:title");
  ASSERT_EQ(title.size(), 1u);
  EXPECT_EQ(content(title[0]).substr(0, 16), "<script>&\"'?? gu");
  EXPECT_EQ(svg.find("<script"), std::string::npos);
}

TEST(GuideGraphSvg, NoMeasuredPointsGivesAValidDocumentSayingNoData) {
  TelescopeView t;
  t.name = "spec";
  GuidePoint lost = point(1, kT0, 0, 0, 0);
  lost.measured = false;
  t.guide.push_back(lost);
  for (const TelescopeView& view : {TelescopeView{}, t}) {
    const std::string svg = guide_graph_svg(view);
    Doc doc = parse(svg);
    ASSERT_TRUE(doc) << svg;
    auto text = select(doc.get(), "//s:text[@class='no-data']");
    ASSERT_EQ(text.size(), 1u);
    EXPECT_EQ(content(text[0]), "no data");
    EXPECT_TRUE(select(doc.get(), "//s:polyline").empty());
  }
}

TEST(GuideGraphSvg, NonFiniteValuesAreSkippedPerSeries) {
  TelescopeView t = guiding_view();
  t.guide[0].ra_arcsec = std::nan("");
  t.guide[1].t = std::nan("");
  Doc doc = parse(guide_graph_svg(t));
  ASSERT_TRUE(doc);
  const std::size_t n = plotted(t).size() - 1;  // t NaN: not plotted at all
  EXPECT_EQ(vertices(select(doc.get(), "//s:polyline[@id='ra']")[0]).size(), n - 1);
  EXPECT_EQ(vertices(select(doc.get(), "//s:polyline[@id='dec']")[0]).size(), n);
}

TEST(GuideGraphSvg, WindowAndAcquisitionOptions) {
  const TelescopeView t = guiding_view();
  GuideGraphOptions options;
  options.window_s = 40.0;  // the newest point is the placeholder at 104 s: frames from 64 s on
  Doc doc = parse(guide_graph_svg(t, options));
  ASSERT_TRUE(doc);
  EXPECT_EQ(vertices(select(doc.get(), "//s:polyline[@id='ra']")[0]).size(), 4u);  // 64..88 s
  options = {};
  options.include_acquisition = true;
  doc = parse(guide_graph_svg(t, options));
  ASSERT_TRUE(doc);
  EXPECT_EQ(vertices(select(doc.get(), "//s:polyline[@id='ra']")[0]).size(), 12u);
}

// ---- focus curve ----

TelescopeView focus_view() {
  TelescopeView t;
  t.name = "skye";
  for (int i = 0; i < 7; ++i) {
    FocusPoint p;
    p.focus_dt = 30000.0 + 500.0 * i;
    p.fwhm_arcsec = 1.5 + 0.1 * (i - 3) * (i - 3);
    p.fwhm_error_arcsec = 0.05;
    t.focus_points.push_back(p);
  }
  t.focus_points[6].fwhm_arcsec.reset();  // not measured
  FocusFit fit;
  fit.focus_dt = 31480.0;
  fit.focus_error_dt = 40.0;
  fit.fwhm_arcsec = 1.49;
  fit.r2 = 0.987;
  fit.method = "parabola";
  for (int i = 0; i <= 30; ++i) {
    const double x = 30000.0 + 100.0 * i;
    fit.curve.emplace_back(x, 1.49 + 0.1 * std::pow((x - 31480.0) / 500.0, 2));
  }
  fit.curve[5].second = std::nan("");
  t.focus_fit = fit;
  return t;
}

TEST(FocusCurveSvg, PointsErrorBarsCurveAndMinimumMapBackThroughTheTicks) {
  const TelescopeView t = focus_view();
  const std::string svg = focus_curve_svg(t);
  Doc doc = parse(svg);
  ASSERT_TRUE(doc) << svg;
  const AxisMap x = axis_from_ticks(doc.get(), "focus", "x");
  const AxisMap y = axis_from_ticks(doc.get(), "focus", "y");
  const double tol_dt = 0.005 * x.value_per_px() + 1e-9;
  const double tol_fwhm = 0.005 * y.value_per_px() + 1e-9;
  auto circles = select(doc.get(), "//s:g[@id='focus']/s:circle[contains(@class, 'point')]");
  ASSERT_EQ(circles.size(), 6u);  // the seventh has no FWHM
  for (std::size_t i = 0; i < circles.size(); ++i) {
    EXPECT_NEAR(x.value(num_attr(circles[i], "cx")), t.focus_points[i].focus_dt, tol_dt);
    EXPECT_NEAR(y.value(num_attr(circles[i], "cy")), *t.focus_points[i].fwhm_arcsec, tol_fwhm);
  }
  auto bars = select(doc.get(), "//s:g[@id='focus']/s:line[@class='error-bar']");
  ASSERT_EQ(bars.size(), 18u);  // a bar and two caps per point
  EXPECT_NEAR(y.value(num_attr(bars[0], "y1")), *t.focus_points[0].fwhm_arcsec - 0.05, tol_fwhm);
  EXPECT_NEAR(y.value(num_attr(bars[0], "y2")), *t.focus_points[0].fwhm_arcsec + 0.05, tol_fwhm);
  auto fit = select(doc.get(), "//s:polyline[@id='fit']");
  ASSERT_EQ(fit.size(), 1u);
  const auto v = vertices(fit[0]);
  ASSERT_EQ(v.size(), 30u);  // one pair is not finite
  EXPECT_NEAR(x.value(v[10].x), t.focus_fit->curve[11].first, tol_dt);
  EXPECT_NEAR(y.value(v[10].y), t.focus_fit->curve[11].second, tol_fwhm);
  auto best = select(doc.get(), "//s:circle[@id='best']");
  ASSERT_EQ(best.size(), 1u);
  EXPECT_NEAR(x.value(num_attr(best[0], "cx")), 31480.0, tol_dt);
  EXPECT_NEAR(y.value(num_attr(best[0], "cy")), 1.49, tol_fwhm);
  auto title = select(doc.get(), "/s:svg/s:title");
  ASSERT_EQ(title.size(), 1u);
  EXPECT_EQ(content(title[0]),
            "skye focus: best 31480.000 \u00b1 40.000 DT, FWHM 1.49\" (parabola, R\u00b2 0.987)");
}

TEST(FocusCurveSvg, EmptySweepSaysNoDataAndPointsAloneArePlotted) {
  TelescopeView t;
  t.name = "a&b";
  Doc doc = parse(focus_curve_svg(t));
  ASSERT_TRUE(doc);
  ASSERT_EQ(select(doc.get(), "//s:text[@class='no-data']").size(), 1u);
  EXPECT_EQ(content(select(doc.get(), "/s:svg/s:title")[0]), "a&b focus sweep");
  t = focus_view();
  t.focus_fit.reset();
  doc = parse(focus_curve_svg(t));
  ASSERT_TRUE(doc);
  EXPECT_TRUE(select(doc.get(), "//s:text[@class='no-data']").empty());
  EXPECT_EQ(select(doc.get(), "//s:circle[contains(@class, 'point')]").size(), 6u);
  EXPECT_TRUE(select(doc.get(), "//s:polyline[@id='fit']").empty());
}

TEST(XmlEscape, EntitiesControlCharactersAndInvalidUtf8) {
  EXPECT_EQ(xml_escape("a&b<c>\"d'"), "a&amp;b&lt;c&gt;&quot;d&#39;");
  EXPECT_EQ(xml_escape("\x01tab\there\xff\xc0\x80"), "?tab\there???");
  EXPECT_EQ(xml_escape("\u00b1 \u2103 \U0001F52D"), "\u00b1 \u2103 \U0001F52D");  // kept
  EXPECT_EQ(xml_escape("\xed\xa0\x80\xef\xbf\xbe"), "??????");  // surrogate, U+FFFE
}

}  // namespace
}  // namespace lvmagp::view
