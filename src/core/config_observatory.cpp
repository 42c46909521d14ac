// ObservatoryConfig: LVM defaults, decoding, validation and YAML output.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "core/config.hpp"

namespace lvmagp::core {

namespace {

tl::unexpected<Error> invalid(std::string message) {
  return tl::unexpected(Error{ErrorCode::kInvalidArgument, std::move(message)});
}

std::string join_path(std::string_view path, std::string_view field) {
  return path.empty() ? std::string(field) : fmt::format("{}.{}", path, field);
}

// Telescope and camera names become parts of actor names (lvm.<tel>.agcam), so they are kept
// to lower-case letters, digits and '_', starting with a letter.
bool is_device_name(std::string_view name) {
  if (name.empty() || !(name[0] >= 'a' && name[0] <= 'z')) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

Status validate_site(const Site& site) {
  if (site.name.empty()) return invalid("site.name is empty; it must name the site");
  const double lat = site.latitude.deg(), lon = site.longitude.deg();
  if (!std::isfinite(lat) || lat < -90.0 || lat > 90.0) {
    return invalid(fmt::format("site.latitude_deg = {} is outside [-90, 90]", lat));
  }
  if (!std::isfinite(lon) || lon < -180.0 || lon > 360.0) {
    return invalid(fmt::format("site.longitude_deg = {} is outside [-180, 360]", lon));
  }
  // Dead Sea shore to above any observatory; beyond that the refraction model is meaningless.
  if (!std::isfinite(site.height_m) || site.height_m < -500.0 || site.height_m > 9000.0) {
    return invalid(fmt::format("site.height_m = {} is outside [-500, 9000]", site.height_m));
  }
  return ok();
}

std::string quoted(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// validate()

Status FocuserConfig::validate(std::string_view path) const {
  for (auto [name, value] :
       {std::pair{"travel_min_dt", travel_min_dt}, std::pair{"travel_max_dt", travel_max_dt},
        std::pair{"home_dt", home_dt}}) {
    if (!std::isfinite(value)) {
      return invalid(fmt::format("{} = {} must be finite", join_path(path, name), value));
    }
  }
  if (!(travel_min_dt < travel_max_dt)) {
    return invalid(fmt::format("{} = {} must be less than travel_max_dt = {}",
                               join_path(path, "travel_min_dt"), travel_min_dt, travel_max_dt));
  }
  if (home_dt < travel_min_dt || home_dt > travel_max_dt) {
    return invalid(fmt::format("{} = {} is outside the travel [{}, {}]", join_path(path, "home_dt"),
                               home_dt, travel_min_dt, travel_max_dt));
  }
  return ok();
}

Status FiberSelectorConfig::validate(std::string_view path) const {
  if (full_turn_steps <= 0) {
    return invalid(fmt::format("{} = {} must be positive", join_path(path, "full_turn_steps"),
                               full_turn_steps));
  }
  const std::string where = join_path(path, "positions");
  if (positions.empty()) return invalid(where + " is empty: a wheel needs a named position");
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const FiberPosition& p = positions[i];
    const bool blank = std::any_of(p.name.begin(), p.name.end(), [](char c) {
      return std::isspace(static_cast<unsigned char>(c)) ||
             std::iscntrl(static_cast<unsigned char>(c));
    });
    if (p.name.empty() || blank) {
      return invalid(
          fmt::format("{}[{}] name '{}' must be non-empty, without white space", where, i, p.name));
    }
    if (p.steps < 0 || p.steps >= full_turn_steps) {
      return invalid(fmt::format("{}.{} = {} steps is outside [0, {})", where, p.name, p.steps,
                                 full_turn_steps));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (positions[j].name == p.name) {
        return invalid(fmt::format("{}.{} is listed twice", where, p.name));
      }
      if (positions[j].steps == p.steps) {
        return invalid(fmt::format("{}.{} and {} are both at {} steps", where, positions[j].name,
                                   p.name, p.steps));
      }
    }
  }
  return ok();
}

const FiberPosition* FiberSelectorConfig::find(std::string_view name) const {
  for (const FiberPosition& p : positions) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

const FiberPosition* FiberSelectorConfig::at_steps(double steps) const {
  if (!std::isfinite(steps) || full_turn_steps <= 0) return nullptr;
  const double full = full_turn_steps;
  for (const FiberPosition& p : positions) {
    const double d = std::abs(std::remainder(steps - p.steps, full));
    if (d < 0.5) return &p;
  }
  return nullptr;
}

std::string FiberSelectorConfig::names() const {
  std::string out;
  for (const FiberPosition& p : positions) out += (out.empty() ? "" : ", ") + p.name;
  return out;
}

Status CameraPlacementConfig::validate(std::string_view path) const {
  for (auto [name, value] :
       {std::pair{"rotation_deg", rotation_deg}, std::pair{"shift_x_px", shift_x_px},
        std::pair{"shift_z_px", shift_z_px}}) {
    if (!std::isfinite(value))
      return invalid(fmt::format("{} = {} must be finite", join_path(path, name), value));
  }
  if (width_px < 16 || height_px < 16)
    return invalid(
        fmt::format("{}: the chip {} x {} px must be at least 16 x 16", path, width_px, height_px));
  return ok();
}

Status TelescopeConfig::validate(std::string_view path) const {
  if (cameras.empty()) {
    return invalid(
        fmt::format("{} is empty: a telescope needs at least one guide camera (is the telescope "
                    "name misspelt?)",
                    join_path(path, "cameras")));
  }
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (!is_device_name(cameras[i])) {
      return invalid(fmt::format("{}[{}] = '{}' must be lower-case letters, digits and '_'",
                                 join_path(path, "cameras"), i, cameras[i]));
    }
    if (std::find(cameras.begin(), cameras.begin() + static_cast<std::ptrdiff_t>(i), cameras[i]) !=
        cameras.begin() + static_cast<std::ptrdiff_t>(i)) {
      return invalid(
          fmt::format("{}[{}] = '{}' is listed twice", join_path(path, "cameras"), i, cameras[i]));
    }
  }
  if (!(ifu_pixel[0] >= 0.5 && ifu_pixel[0] <= 5000.5 && ifu_pixel[1] >= 0.5 &&
        ifu_pixel[1] <= 2000.5))
    return invalid(fmt::format("{} = [{}, {}] must be inside the 5000 x 2000 full frame",
                               join_path(path, "ifu_pixel"), ifu_pixel[0], ifu_pixel[1]));
  for (const auto& [camera, placement] : camera_placements) {
    const std::string where = join_path(join_path(path, "camera_placements"), camera);
    if (std::find(cameras.begin(), cameras.end(), camera) == cameras.end())
      return invalid(fmt::format("{}: '{}' is not one of this telescope's cameras", where, camera));
    if (Status st = placement.validate(where); !st) return st;
  }
  if (!(plate_scale_arcsec_per_px > 0.0) || !std::isfinite(plate_scale_arcsec_per_px))
    return invalid(fmt::format("{} = {} must be finite and > 0",
                               join_path(path, "plate_scale_arcsec_per_px"),
                               plate_scale_arcsec_per_px));
  if (Status st = focuser.validate(join_path(path, "focuser")); !st) return st;
  return fiber_selector.validate(join_path(path, "fiber_selector"));
}

Status ThresholdsConfig::validate(std::string_view path) const {
  for (auto [name, value] :
       {std::pair{"saturation_adu", saturation_adu}, std::pair{"isolation_fwhm", isolation_fwhm},
        std::pair{"max_flux_change_fraction", max_flux_change_fraction},
        std::pair{"acquisition_tolerance_arcsec", acquisition_tolerance_arcsec}}) {
    if (!std::isfinite(value) || value <= 0) {
      return invalid(fmt::format("{} = {} must be positive", join_path(path, name), value));
    }
  }
  for (auto [name, value] : {std::pair{"edge_margin_px", edge_margin_px},
                             std::pair{"min_correction_px", min_correction_px}}) {
    if (!std::isfinite(value) || value < 0) {
      return invalid(fmt::format("{} = {} must be zero or positive", join_path(path, name), value));
    }
  }
  // A 16-bit camera cannot report more than 65535 ADU.
  if (saturation_adu > 65535.0) {
    return invalid(fmt::format("{} = {} exceeds the 16-bit maximum 65535",
                               join_path(path, "saturation_adu"), saturation_adu));
  }
  if (max_flux_change_fraction > 1.0) {
    return invalid(fmt::format("{} = {} must be at most 1 (a fraction of the registered flux)",
                               join_path(path, "max_flux_change_fraction"),
                               max_flux_change_fraction));
  }
  if (guide_star_count < 1) {
    return invalid(fmt::format("{} = {} must be at least 1", join_path(path, "guide_star_count"),
                               guide_star_count));
  }
  // A box smaller than 3x3 cannot hold a centroid.
  if (search_box_px < 3) {
    return invalid(
        fmt::format("{} = {} must be at least 3", join_path(path, "search_box_px"), search_box_px));
  }
  return ok();
}

Status ObservatoryConfig::validate() const {
  if (Status s = validate_site(site); !s) return s;
  if (telescopes.empty()) return invalid("telescopes is empty: an observatory needs a telescope");
  for (const auto& [name, telescope] : telescopes) {
    if (!is_device_name(name)) {
      return invalid(
          fmt::format("telescopes.{}: the name must be lower-case letters, digits and '_'", name));
    }
    if (Status s = telescope.validate("telescopes." + name); !s) return s;
  }
  if (catalogs.empty()) return invalid("catalogs is empty: the plate solver needs a catalog");
  if (agcam_data_dir.empty())
    return invalid("agcam_data_dir is empty: lvm.<tel>.agcam always writes its frames");
  for (std::size_t i = 0; i < catalogs.size(); ++i)
    if (catalogs[i].empty()) return invalid(fmt::format("catalogs[{}] is an empty string", i));
  return thresholds.validate("thresholds");
}

bool ObservatoryConfig::operator==(const ObservatoryConfig& o) const {
  // Site has no operator== of its own.
  return site.name == o.site.name && site.latitude == o.site.latitude &&
         site.longitude == o.site.longitude && site.height_m == o.site.height_m &&
         telescopes == o.telescopes && thresholds == o.thresholds && catalogs == o.catalogs &&
         agcam_data_dir == o.agcam_data_dir;
}

// ---------------------------------------------------------------------------------------------
// Defaults

std::vector<FiberPosition> lvm_fiber_positions() {
  return {{"P1-1", 1650},  {"P1-2", 215},   {"P1-3", 16610}, {"P1-4", 15180}, {"P1-5", 13640},
          {"P1-6", 12205}, {"P1-7", 10645}, {"P1-8", 9205},  {"P1-9", 7665},  {"P1-10", 6205},
          {"P1-11", 4645}, {"P1-12", 3210}, {"P2-1", 15885}, {"P2-2", 14335}, {"P2-3", 12885},
          {"P2-4", 11375}, {"P2-5", 9915},  {"P2-6", 8395},  {"P2-7", 6940},  {"P2-8", 5405},
          {"P2-9", 3945},  {"P2-10", 2395}, {"P2-11", 935},  {"P2-12", 17340}};
}

ObservatoryConfig default_observatory_config() {
  ObservatoryConfig config;
  // sci, skye, skyw: K-mirror, cameras east and west; spec: fiber selector, camera east only
  // (reference/lvm-software.md §6).
  for (const char* name : {"sci", "skye", "skyw"}) {
    TelescopeConfig t;
    t.cameras = {"east", "west"};
    config.telescopes.emplace(name, t);
  }
  TelescopeConfig spec;
  spec.has_kmirror = false;
  spec.has_fiber_selector = true;
  spec.cameras = {"east"};
  config.telescopes.emplace("spec", spec);
  return config;
}

// ---------------------------------------------------------------------------------------------
// decode()

Status decode(const ConfigNode& node, FocuserConfig& out) {
  ConfigReader r(node);
  r.read("travel_min_dt", out.travel_min_dt)
      .read("travel_max_dt", out.travel_max_dt)
      .read("home_dt", out.home_dt);
  return r.finish();
}

Status decode(const ConfigNode& node, FiberSelectorConfig& out) {
  // A map in the wheel's listing order (ConfigNode keeps document order; keys are unique).
  auto positions = [&out](const ConfigNode& n) -> Status {
    if (!n.is_map())
      return tl::unexpected(n.error("expected a map NAME: STEPS, got " + n.describe()));
    std::vector<FiberPosition> table;
    for (const ConfigEntry& entry : n.entries()) {
      FiberPosition p{entry.key, 0};
      if (Status s = decode(entry.value, p.steps); !s) return s;
      table.push_back(std::move(p));
    }
    out.positions = std::move(table);
    return ok();
  };
  ConfigReader r(node);
  r.read("full_turn_steps", out.full_turn_steps).read_with("positions", positions);
  return r.finish();
}

Status decode(const ConfigNode& node, CameraPlacementConfig& out) {
  ConfigReader r(node);
  r.read("rotation_deg", out.rotation_deg)
      .read("shift_x_px", out.shift_x_px)
      .read("shift_z_px", out.shift_z_px)
      .read("width_px", out.width_px)
      .read("height_px", out.height_px);
  return r.finish();
}

Status decode(const ConfigNode& node, TelescopeConfig& out) {
  ConfigReader r(node);
  r.read("has_kmirror", out.has_kmirror)
      .read("has_fiber_selector", out.has_fiber_selector)
      .read("cameras", out.cameras)
      .read("focuser", out.focuser)
      .read("fiber_selector", out.fiber_selector)
      .read_with("ifu_pixel",
                 [&out](const ConfigNode& n) -> Status {
                   std::vector<double> v;
                   if (Status s = decode(n, v); !s) return s;
                   if (v.size() != 2)
                     return tl::unexpected(n.error("must be a list [x, z] of two numbers"));
                   out.ifu_pixel = {v[0], v[1]};
                   return ok();
                 })
      .read("camera_placements", out.camera_placements)
      .read("plate_scale_arcsec_per_px", out.plate_scale_arcsec_per_px);
  return r.finish();
}

Status decode(const ConfigNode& node, ThresholdsConfig& out) {
  ConfigReader r(node);
  r.read("saturation_adu", out.saturation_adu)
      .read("edge_margin_px", out.edge_margin_px)
      .read("isolation_fwhm", out.isolation_fwhm)
      .read("guide_star_count", out.guide_star_count)
      .read("search_box_px", out.search_box_px)
      .read("max_flux_change_fraction", out.max_flux_change_fraction)
      .read("min_correction_px", out.min_correction_px)
      .read("acquisition_tolerance_arcsec", out.acquisition_tolerance_arcsec);
  return r.finish();
}

Status decode(const ConfigNode& node, ObservatoryConfig& out) {
  ConfigReader r(node);
  r.read("site", out.site)
      .read("telescopes", out.telescopes)
      .read("thresholds", out.thresholds)
      .read("catalogs", out.catalogs)
      .read("agcam_data_dir", out.agcam_data_dir)
      // The simulator's section (sim/world_config.hpp reads it); not the observatory's.
      .read_with("sim", [](const ConfigNode&) { return ok(); });
  return r.finish();
}

Result<ObservatoryConfig> parse_observatory_config(std::string_view text, std::string_view name) {
  auto root = ConfigNode::parse(text, std::string(name));
  if (!root) return tl::unexpected(root.error());
  ObservatoryConfig config = default_observatory_config();
  if (Status s = decode(*root, config); !s) return tl::unexpected(s.error());
  if (Status s = config.validate(); !s) {
    return invalid(fmt::format("{}: {}", name, s.error().message));
  }
  return config;
}

Result<ObservatoryConfig> load_observatory_config_or_default(const std::string& path) {
  if (path.empty()) return default_observatory_config();
  return load_observatory_config(path);
}

Result<ObservatoryConfig> load_observatory_config(const std::string& path) {
  auto root = ConfigNode::load(path);
  if (!root) return tl::unexpected(root.error());
  ObservatoryConfig config = default_observatory_config();
  if (Status s = decode(*root, config); !s) return tl::unexpected(s.error());
  if (Status s = config.validate(); !s) {
    return invalid(fmt::format("{}: {}", path, s.error().message));
  }
  return config;
}

// ---------------------------------------------------------------------------------------------
// to_yaml()

std::string to_yaml(const ObservatoryConfig& config) {
  std::string out;
  auto line = [&out](int indent, std::string_view key, std::string_view value) {
    out += fmt::format("{:{}}{}:{}{}\n", "", indent, key, value.empty() ? "" : " ", value);
  };
  auto number = [](double v) { return fmt::format("{}", v); };
  auto boolean = [](bool v) { return std::string(v ? "true" : "false"); };

  line(0, "site", "");
  // A preset by name when the site is exactly one: round-trips bit for bit.
  bool is_preset = false;
  for (const std::string& preset_name : site_names()) {
    auto preset = site_by_name(preset_name);
    if (preset && preset->name == config.site.name && preset->latitude == config.site.latitude &&
        preset->longitude == config.site.longitude && preset->height_m == config.site.height_m) {
      line(2, "preset", quoted(preset_name));
      is_preset = true;
    }
  }
  if (!is_preset) {
    line(2, "name", quoted(config.site.name));
    line(2, "latitude_deg", number(config.site.latitude.deg()));
    line(2, "longitude_deg", number(config.site.longitude.deg()));
    line(2, "height_m", number(config.site.height_m));
  }

  line(0, "telescopes", "");
  for (const auto& [name, t] : config.telescopes) {
    line(2, name, "");
    line(4, "has_kmirror", boolean(t.has_kmirror));
    line(4, "has_fiber_selector", boolean(t.has_fiber_selector));
    std::string cameras = "[";
    for (std::size_t i = 0; i < t.cameras.size(); ++i) {
      cameras += (i ? ", " : "") + quoted(t.cameras[i]);
    }
    line(4, "cameras", cameras + "]");
    line(4, "ifu_pixel", "[" + number(t.ifu_pixel[0]) + ", " + number(t.ifu_pixel[1]) + "]");
    line(4, "plate_scale_arcsec_per_px", number(t.plate_scale_arcsec_per_px));
    if (!t.camera_placements.empty()) line(4, "camera_placements", "");
    for (const auto& [camera, c] : t.camera_placements) {
      line(6, quoted(camera), "");
      line(8, "rotation_deg", number(c.rotation_deg));
      line(8, "shift_x_px", number(c.shift_x_px));
      line(8, "shift_z_px", number(c.shift_z_px));
      line(8, "width_px", std::to_string(c.width_px));
      line(8, "height_px", std::to_string(c.height_px));
    }
    line(4, "focuser", "");
    line(6, "travel_min_dt", number(t.focuser.travel_min_dt));
    line(6, "travel_max_dt", number(t.focuser.travel_max_dt));
    line(6, "home_dt", number(t.focuser.home_dt));
    // Only where it matters or differs: the parse starts every telescope from the LVM wheel.
    if (t.has_fiber_selector || t.fiber_selector != FiberSelectorConfig{}) {
      line(4, "fiber_selector", "");
      line(6, "full_turn_steps", std::to_string(t.fiber_selector.full_turn_steps));
      line(6, "positions", "");
      for (const FiberPosition& p : t.fiber_selector.positions) {
        line(8, quoted(p.name), std::to_string(p.steps));
      }
    }
  }

  const ThresholdsConfig& th = config.thresholds;
  line(0, "thresholds", "");
  line(2, "saturation_adu", number(th.saturation_adu));
  line(2, "edge_margin_px", number(th.edge_margin_px));
  line(2, "isolation_fwhm", number(th.isolation_fwhm));
  line(2, "guide_star_count", std::to_string(th.guide_star_count));
  line(2, "search_box_px", std::to_string(th.search_box_px));
  line(2, "max_flux_change_fraction", number(th.max_flux_change_fraction));
  line(2, "min_correction_px", number(th.min_correction_px));
  line(2, "acquisition_tolerance_arcsec", number(th.acquisition_tolerance_arcsec));
  std::string catalogs = "[";
  for (std::size_t i = 0; i < config.catalogs.size(); ++i)
    catalogs += (i ? ", " : "") + quoted(config.catalogs[i]);
  line(0, "catalogs", catalogs + "]");
  line(0, "agcam_data_dir", quoted(config.agcam_data_dir));
  return out;
}

}  // namespace lvmagp::core
