#include <algorithm>
#include <cmath>

#include "view/observatory_view.hpp"

namespace lvmagp::view {

namespace {

using actor::Json;

// JSON has no NaN: a value that is not finite is null.
Json num(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

Json opt(const std::optional<double>& v) {
  return v ? num(*v) : Json(nullptr);
}

Json to_json(const GuidePoint& p) {
  return Json{{"frameno", p.frameno},
              {"t", p.t},
              {"measured", p.measured},
              {"mode", p.mode},
              {"ra", num(p.ra_arcsec)},
              {"dec", num(p.dec_arcsec)},
              {"pa", num(p.pa_deg)},
              {"corr_ra", opt(p.corr_ra_arcsec)},
              {"corr_dec", opt(p.corr_dec_arcsec)},
              {"corr_pa", opt(p.corr_pa_deg)},
              {"n_sources", p.n_sources},
              {"fwhm", opt(p.fwhm_arcsec)}};
}

Json focus_json(const TelescopeView& t) {
  Json points = Json::array();
  for (const auto& p : t.focus_points)
    points.push_back(Json{{"focus", num(p.focus_dt)},
                          {"fwhm", opt(p.fwhm_arcsec)},
                          {"fwhm_error", num(p.fwhm_error_arcsec)},
                          {"sweep", p.sweep}});
  Json fit = nullptr;
  if (t.focus_fit) {
    Json curve = Json::array();
    for (const auto& [x, y] : t.focus_fit->curve) curve.push_back(Json::array({num(x), num(y)}));
    fit = Json{
        {"focus", num(t.focus_fit->focus_dt)},   {"focus_error", num(t.focus_fit->focus_error_dt)},
        {"fwhm", num(t.focus_fit->fwhm_arcsec)}, {"r2", num(t.focus_fit->r2)},
        {"method", t.focus_fit->method},         {"curve", curve}};
  }
  return Json{{"points", points}, {"fit", fit}};
}

Json frame_json(const std::string& telescope, const CameraFrame& f) {
  Json sources = Json::array();
  for (const auto& s : f.sources)
    sources.push_back(Json::array({num(s.x), num(s.y), num(s.flux), s.used ? 1 : 0}));
  Json ifu = nullptr;
  if (f.ifu_xy) ifu = Json::array({num(f.ifu_xy->first), num(f.ifu_xy->second)});
  return Json{{"camera", f.camera},
              {"frameno", f.frameno},
              {"t", f.t},
              {"filename", f.filename},
              {"width", f.width},
              {"height", f.height},
              {"image", f.filename.empty() ? Json(nullptr)
                                           : Json("/api/frame/" + telescope + "/" + f.camera +
                                                  ".png?frameno=" + std::to_string(f.frameno))},
              {"sources", sources},
              {"ifu", ifu}};
}

}  // namespace

Json to_json(const TelescopeView& t) {
  return to_json(t, t.guide.size());
}

Json to_json(const TelescopeView& t, std::size_t last_guide_points) {
  Json guide = Json::array();
  const std::size_t skip = t.guide.size() - std::min(last_guide_points, t.guide.size());
  for (std::size_t i = skip; i < t.guide.size(); ++i) guide.push_back(to_json(t.guide[i]));
  Json acquisition = Json::array();
  for (const auto& a : t.acquisition)
    acquisition.push_back(Json{{"iteration", a.iteration},
                               {"t", a.t},
                               {"solved", a.solved},
                               {"error", num(a.error_arcsec)},
                               {"pa_error", num(a.pa_error_deg)}});
  Json frames = Json::object();
  for (const auto& [camera, f] : t.frames) frames[camera] = frame_json(t.name, f);
  Json devices = Json::object();
  for (const auto& [device, d] : t.devices) {
    Json values = Json::object();
    for (const auto& [k, v] : d.values) values[k] = num(v);
    Json labels = Json::object();
    for (const auto& [k, v] : d.labels) labels[k] = v;
    devices[device] = Json{{"t", d.t}, {"values", values}, {"labels", labels}};
  }
  return Json{{"name", t.name},
              {"status", t.status_labels},
              {"activity", t.activity},
              {"revision", t.revision},
              {"guide", guide},
              {"acquisition", acquisition},
              {"focus", focus_json(t)},
              {"frames", frames},
              {"devices", devices},
              {"guide_summary", t.guide_summary.value_or(Json(nullptr))},
              {"acquisition_result", t.acquisition_result.value_or(Json(nullptr))}};
}

Json to_json(const Event& e) {
  return Json{{"t", e.t}, {"actor", e.actor}, {"code", std::string(1, e.code)}, {"text", e.text}};
}

Json to_json(const ObservatoryView& v) {
  Json telescopes = Json::object();
  for (const auto& [name, t] : v.telescopes()) telescopes[name] = to_json(t);
  Json events = Json::array();
  for (const auto& e : v.events()) events.push_back(to_json(e));
  return Json{{"telescopes", telescopes},
              {"events", events},
              {"ignored_keywords", v.ignored_keywords()},
              {"revision", v.revision()}};
}

}  // namespace lvmagp::view
