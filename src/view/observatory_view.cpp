#include "view/observatory_view.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>

#include <fmt/format.h>

namespace lvmagp::view {

namespace {

using actor::Json;

std::optional<double> number(const Json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

// [a, b] of two numbers.
std::optional<std::pair<double, double>> pair_of(const Json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 2) return std::nullopt;
  if (!(*it)[0].is_number() || !(*it)[1].is_number()) return std::nullopt;
  return std::pair{(*it)[0].get<double>(), (*it)[1].get<double>()};
}

// Json::value() throws on a field of another type; a reply from the wire must not.
bool bool_or(const Json& j, const char* key, bool fallback) {
  auto it = j.find(key);
  return it != j.end() && it->is_boolean() ? it->get<bool>() : fallback;
}

std::int64_t int_or(const Json& j, const char* key, std::int64_t fallback) {
  auto it = j.find(key);
  return it != j.end() && it->is_number_integer() ? it->get<std::int64_t>() : fallback;
}

std::string string_or(const Json& j, const char* key, std::string fallback = {}) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : fallback;
}

std::vector<std::string> split_labels(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = std::min(s.find(',', start), s.size());
    if (comma > start) out.push_back(s.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

// lvmcam's file name "lvm.sci.agcam.east_00000012.fits" -> {"east", 12}.
std::optional<std::pair<std::string, std::int64_t>> camera_of_file(const std::string& path) {
  const std::string name = path.substr(path.find_last_of('/') + 1);
  const std::size_t under = name.rfind('_');
  const std::size_t agcam = name.find(".agcam.");
  if (under == std::string::npos || agcam == std::string::npos || under < agcam + 7)
    return std::nullopt;
  std::int64_t n = 0;
  std::size_t i = under + 1;
  for (; i < name.size() && std::isdigit(static_cast<unsigned char>(name[i])) != 0; ++i)
    n = n * 10 + (name[i] - '0');
  if (i == under + 1) return std::nullopt;
  return std::pair{name.substr(agcam + 7, under - agcam - 7), n};
}

GuidePoint* find_point(TelescopeView& t, std::int64_t frameno) {
  for (auto it = t.guide.rbegin(); it != t.guide.rend(); ++it)
    if (it->frameno == frameno) return &*it;
  return nullptr;
}

// The device keys each actor's status carries (lvmpwi's and lvmtan's names).
struct DeviceKeys {
  const char* device;
  std::vector<std::pair<const char*, const char*>> values;  // keyword, view key
  std::vector<std::pair<const char*, const char*>> labels;
};

const DeviceKeys* device_keys(const std::string& role) {
  static const std::map<std::string, DeviceKeys> kKeys = {
      {"pwi",
       {"mount",
        {{"ra_j2000_hours", "ra_h"},
         {"dec_j2000_degs", "dec_deg"},
         {"altitude_degs", "alt_deg"},
         {"azimuth_degs", "az_deg"},
         {"field_angle_here_degs", "field_angle_deg"}},
        {{"is_tracking", "tracking"}, {"is_slewing", "slewing"}}}},
      {"km",
       {"kmirror",
        {{"Position", "position_deg"}, {"SkyPA", "sky_pa_deg"}},
        {{"Moving", "moving"}}}},
      {"foc",
       {"focuser",
        {{"Position", "position_dt"}, {"BenchTemperature", "bench_temperature_degc"}},
        {{"Moving", "moving"}}}},
      {"fibsel",
       {"fibsel",
        {{"Position", "position_steps"}},
        {{"Moving", "moving"}, {"NamedPosition", "named"}}}},
  };
  auto it = kKeys.find(role);
  return it == kKeys.end() ? nullptr : &it->second;
}

std::string label_text(const Json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  return v.dump();
}

}  // namespace

std::optional<std::pair<std::string, std::string>> split_actor(const std::string& actor) {
  if (actor.rfind("lvm.", 0) != 0) return std::nullopt;
  // Names go into JSON and URLs: letters, digits, '_', '-' and the dots only (an AMQP sender
  // header is any bytes).
  for (char c : actor)
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '.' && c != '_' && c != '-')
      return std::nullopt;
  const std::size_t dot = actor.find('.', 4);
  if (dot == std::string::npos || dot == 4 || dot + 1 >= actor.size()) return std::nullopt;
  return std::pair{actor.substr(4, dot - 4), actor.substr(dot + 1)};
}

const TelescopeView* ObservatoryView::telescope(const std::string& name) const {
  auto it = telescopes_.find(name);
  return it == telescopes_.end() ? nullptr : &it->second;
}

TelescopeView& ObservatoryView::tel(const std::string& name) {
  TelescopeView& t = telescopes_[name];
  t.name = name;
  return t;
}

void ObservatoryView::event(const actor::Reply& r, std::string text) {
  events_.push_back(Event{static_cast<double>(r.timestamp_s.value_or(0)), r.sender,
                          actor::to_char(r.code), std::move(text)});
  while (events_.size() > options_.max_events) events_.pop_front();
  ++events_total_;
  ++revision_;
}

namespace {

// One keyword of a guider's reply folded into its telescope; false when it is malformed.
using GuiderStep = std::function<bool(TelescopeView&, const Json&, double t)>;

bool on_measured_pointing(TelescopeView& t, const Json& m, double time, std::size_t max_points) {
  if (!m.is_object() || !m.contains("frameno")) return false;
  GuidePoint p;
  p.frameno = m["frameno"].is_number_integer() ? m["frameno"].get<std::int64_t>() : 0;
  p.t = time;
  p.measured = bool_or(m, "measured", false);
  p.mode = string_or(m, "mode");
  if (auto off = pair_of(m, "radec_offset")) std::tie(p.ra_arcsec, p.dec_arcsec) = *off;
  p.pa_deg = number(m, "pa_offset").value_or(0.0);
  if (GuidePoint* pending = find_point(t, p.frameno);
      pending != nullptr && !pending->measured && pending->mode.empty()) {
    p.n_sources = pending->n_sources;
    p.fwhm_arcsec = pending->fwhm_arcsec;
    *pending = p;
  } else {
    t.guide.push_back(p);
  }
  while (t.guide.size() > max_points) t.guide.pop_front();
  t.activity = p.mode == "acquisition" ? "acquire" : "guide";
  return true;
}

bool on_correction(TelescopeView& t, const Json& c) {
  if (!c.is_object() || !c.contains("frameno") || !c["frameno"].is_number_integer()) return false;
  GuidePoint* p = find_point(t, c["frameno"].get<std::int64_t>());
  if (p == nullptr) return true;
  if (auto radec = pair_of(c, "radec_applied")) {
    p->corr_ra_arcsec = radec->first;
    p->corr_dec_arcsec = radec->second;
  }
  p->corr_pa_deg = number(c, "rot_applied");
  return true;
}

// The guider's frame keyword comes before measured_pointing: a placeholder point holds its counts.
bool on_frame(TelescopeView& t, const Json& f, double time, std::size_t max_points) {
  if (!f.is_object() || !f.contains("seqno") || !f["seqno"].is_number_integer()) return false;
  const std::int64_t seqno = f["seqno"].get<std::int64_t>();
  // Only a guide loop's frames are guide points (expose's are numbered from 1 again).
  const bool guiding = std::count(t.status_labels.begin(), t.status_labels.end(), "GUIDING") > 0 ||
                       std::count(t.status_labels.begin(), t.status_labels.end(), "ACQUIRING") > 0;
  GuidePoint* p = guiding ? find_point(t, seqno) : nullptr;
  if (p == nullptr && guiding) {
    GuidePoint placeholder;
    placeholder.frameno = seqno;
    placeholder.t = time;
    t.guide.push_back(placeholder);
    while (t.guide.size() > max_points) t.guide.pop_front();
    p = &t.guide.back();
  }
  if (p != nullptr) {
    if (auto n = number(f, "n_sources")) p->n_sources = static_cast<std::int64_t>(*n);
    p->fwhm_arcsec = number(f, "fwhm");
  }
  if (auto it = f.find("filenames"); it != f.end() && it->is_array())
    for (const auto& name : *it) {
      if (!name.is_string()) continue;
      auto cam = camera_of_file(name.get<std::string>());
      if (!cam) continue;
      CameraFrame& cf = t.frames[cam->first];
      cf.camera = cam->first;
      if (cf.filename != name.get<std::string>()) cf.sources.clear();
      cf.filename = name.get<std::string>();
      cf.frameno = cam->second;
      cf.t = time;
    }
  return true;
}

bool on_sources(TelescopeView& t, const Json& s, double time) {
  if (!s.is_object() || !s.contains("camera") || !s["camera"].is_string()) return false;
  CameraFrame& cf = t.frames[s["camera"].get<std::string>()];
  cf.camera = s["camera"].get<std::string>();
  cf.frameno = int_or(s, "frameno", cf.frameno);
  if (auto name = string_or(s, "filename"); !name.empty()) cf.filename = name;
  cf.width = static_cast<int>(int_or(s, "width", 0));
  cf.height = static_cast<int>(int_or(s, "height", 0));
  cf.t = time;
  cf.sources.clear();
  if (auto it = s.find("xy"); it != s.end() && it->is_array())
    for (const auto& row : *it) {
      if (!row.is_array() || row.size() < 4 || !row[0].is_number() || !row[1].is_number()) continue;
      cf.sources.push_back(Source{row[0].get<double>(), row[1].get<double>(),
                                  row[2].is_number() ? row[2].get<double>() : 0.0,
                                  row[3].is_number() && row[3].get<double>() != 0.0});
    }
  cf.ifu_xy = pair_of(s, "ifu");
  return true;
}

bool on_acquisition_step(TelescopeView& t, const Json& a, double time) {
  if (!a.is_object()) return false;
  AcquisitionStep step;
  step.iteration = static_cast<int>(int_or(a, "iteration", 0));
  if (step.iteration == 0) t.acquisition.clear();
  step.t = time;
  step.solved = bool_or(a, "solved", false);
  step.error_arcsec = number(a, "error").value_or(std::nan(""));
  step.pa_error_deg = number(a, "pa_error").value_or(std::nan(""));
  t.acquisition.push_back(step);
  t.activity = "acquire";
  return true;
}

bool on_focus_point(TelescopeView& t, const Json& f) {
  if (!f.is_object() || !number(f, "focus")) return false;
  if (t.focus_fit) {  // a new focus command
    t.focus_fit.reset();
    t.focus_points.clear();
  }
  t.focus_points.push_back(FocusPoint{*number(f, "focus"), number(f, "fwhm"),
                                      number(f, "fwhm_error").value_or(0.0),
                                      static_cast<int>(int_or(f, "sweep", 1))});
  t.activity = "focus";
  return true;
}

bool on_best_focus(TelescopeView& t, const Json& b) {
  if (!b.is_object() || !number(b, "focus")) return false;
  FocusFit fit = t.focus_fit.value_or(FocusFit{});
  fit.focus_dt = *number(b, "focus");
  fit.focus_error_dt = number(b, "focus_error").value_or(0.0);
  fit.fwhm_arcsec = number(b, "fwhm").value_or(std::nan(""));
  fit.r2 = number(b, "r2").value_or(std::nan(""));
  fit.method = string_or(b, "fit_method");
  t.focus_fit = fit;
  t.activity.clear();
  return true;
}

bool on_focus_curve(TelescopeView& t, const Json& c) {
  if (!c.is_object() || !c.contains("points") || !c["points"].is_array()) return false;
  FocusFit fit = t.focus_fit.value_or(FocusFit{});
  fit.curve.clear();
  for (const auto& p : c["points"])
    if (p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number())
      fit.curve.emplace_back(p[0].get<double>(), p[1].get<double>());
  t.focus_fit = fit;
  return true;
}

}  // namespace

std::string ObservatoryView::ingest(const actor::Reply& r) {
  auto who = split_actor(r.sender);
  if (!who || !r.keywords.is_object()) return {};
  const auto& [name, role] = *who;
  const double time = static_cast<double>(r.timestamp_s.value_or(0));
  bool changed = false;
  auto fold = [&](const char* key, const std::function<bool(TelescopeView&, const Json&)>& step) {
    auto it = r.keywords.find(key);
    if (it == r.keywords.end()) return;
    bool folded = false;
    try {
      folded = step(tel(name), *it);
    } catch (const nlohmann::json::exception&) {
      folded = false;  // a shape the steps did not foresee: ignored as a malformed keyword
    }
    if (folded)
      changed = true;
    else
      ++ignored_;
  };
  if (role == "guider") {
    const std::size_t max_points = options_.max_guide_points;
    fold("status_labels", [](TelescopeView& t, const Json& j) {
      if (!j.is_string()) return false;
      t.status_labels = split_labels(j.get<std::string>());
      return true;
    });
    fold("frame",
         [&](TelescopeView& t, const Json& j) { return on_frame(t, j, time, max_points); });
    fold("measured_pointing", [&](TelescopeView& t, const Json& j) {
      return on_measured_pointing(t, j, time, max_points);
    });
    fold("correction_applied", [](TelescopeView& t, const Json& j) { return on_correction(t, j); });
    fold("sources", [&](TelescopeView& t, const Json& j) { return on_sources(t, j, time); });
    fold("acquisition_step",
         [&](TelescopeView& t, const Json& j) { return on_acquisition_step(t, j, time); });
    fold("focus_point", [](TelescopeView& t, const Json& j) { return on_focus_point(t, j); });
    fold("best_focus", [](TelescopeView& t, const Json& j) { return on_best_focus(t, j); });
    fold("focus_curve", [](TelescopeView& t, const Json& j) { return on_focus_curve(t, j); });
    fold("guide_summary", [](TelescopeView& t, const Json& j) {
      t.guide_summary = j;
      t.activity.clear();
      return j.is_object();
    });
    fold("acquisition", [](TelescopeView& t, const Json& j) {
      t.acquisition_result = j;
      return j.is_object();
    });
  } else if (role == "agcam") {
    fold("filename", [&](TelescopeView& t, const Json& j) {
      if (!j.is_object() || !j.contains("camera") || !j["camera"].is_string()) return false;
      CameraFrame& cf = t.frames[j["camera"].get<std::string>()];
      cf.camera = j["camera"].get<std::string>();
      const std::string filename = string_or(j, "filename");
      if (filename != cf.filename) {  // a new frame: the old one's sources are not on it
        cf.sources.clear();
        cf.ifu_xy.reset();
      }
      cf.filename = filename;
      if (auto parsed = camera_of_file(cf.filename)) cf.frameno = parsed->second;
      cf.t = time;
      return true;
    });
  } else if (const DeviceKeys* keys = device_keys(role)) {
    bool any = false;
    DeviceState& d = tel(name).devices[keys->device];
    for (const auto& [key, as] : keys->values)
      if (auto v = number(r.keywords, key)) {
        d.values[as] = *v;
        any = true;
      }
    for (const auto& [key, as] : keys->labels)
      if (auto it = r.keywords.find(key); it != r.keywords.end()) {
        d.labels[as] = label_text(*it);
        any = true;
      }
    if (any) d.t = time;
    changed = any;
  }
  const bool noteworthy =
      r.code == actor::MessageCode::kWarning || r.code == actor::MessageCode::kError ||
      r.code == actor::MessageCode::kFailed || r.code == actor::MessageCode::kCritical;
  // lvmcam's "exposing camera" lines are every frame's: the log keeps the rest.
  const bool chatter = role == "agcam" && r.code == actor::MessageCode::kInfo;
  if (auto text = r.keywords.find("text"); text != r.keywords.end() && text->is_string()) {
    if (!chatter) event(r, text->get<std::string>());
  } else if (auto err = r.keywords.find("error"); err != r.keywords.end())
    event(r, err->is_string() ? err->get<std::string>() : err->dump());
  else if (noteworthy)
    event(r, r.keywords.dump());
  for (const char* key : {"best_focus", "acquisition", "guide_summary", "ifu_calibration"})
    if (auto it = r.keywords.find(key); it != r.keywords.end())
      event(r, fmt::format("{}: {}", key, it->dump()));
  if (!changed) return {};
  TelescopeView& t = tel(name);
  ++t.revision;
  ++revision_;
  return name;
}

}  // namespace lvmagp::view
