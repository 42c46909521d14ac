#include "sim/world_config.hpp"

#include <cctype>
#include <optional>
#include <utility>

#include <fmt/format.h>

namespace lvmagp::sim {

namespace {

// Whether `word` occurs in `text` as a whole identifier (not inside a longer name).
bool names(const std::string& text, const std::string& word) {
  auto ident = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) {
    const std::size_t end = at + word.size();
    if ((at == 0 || !ident(text[at - 1])) && (end == text.size() || !ident(text[end]))) return true;
  }
  return false;
}

// The scalar under `node` whose key a validate() message names, where the user set the value the
// rule rejects; with `nested`, also in the maps below it. The longest key wins.
std::optional<core::ConfigNode> named_key(const core::ConfigNode& node, const std::string& message,
                                          bool nested) {
  std::optional<core::ConfigNode> best;
  std::size_t best_size = 0;
  auto consider = [&](const core::ConfigNode& value, std::size_t size) {
    if (size > best_size) {
      best = value;
      best_size = size;
    }
  };
  for (const core::ConfigEntry& e : node.entries()) {
    if (!e.value.is_map()) {
      if (names(message, e.key)) consider(e.value, e.key.size());
    } else if (nested) {
      if (auto inner = named_key(e.value, message, true))
        consider(*inner, inner->path().size() - inner->path().rfind('.') - 1);
    }
  }
  return best;
}

// `s`, a validate() failure, placed in the file: at the key of section `key` of `sim` that its
// message names, else at the section, else at `sim` (key "": sim's own scalars).
core::Status located(const core::ConfigNode& sim, std::string_view key, core::Status s) {
  if (s) return s;
  const std::optional<core::ConfigNode> section = key.empty() ? sim : sim.get(key);
  std::optional<core::ConfigNode> at;
  if (section) at = named_key(*section, s.error().message, !key.empty());
  const core::ConfigNode& where = at ? *at : section ? *section : sim;
  return core::fail(s.error().code, fmt::format("{}: {}", where.location(), s.error().message));
}

// The preset `world:` names (or `override` replaces), checked as a name either way.
core::Result<SimulatedObservatoryOptions> preset(const std::optional<core::ConfigNode>& node,
                                                 std::string_view override) {
  std::string name = "ideal";
  if (node) {
    if (!node->is_scalar())
      return tl::unexpected(
          node->error("expected a world name (" + world_names() + "), got " + node->describe()));
    name = node->text();
    if (auto p = world_preset(name); !p) return tl::unexpected(node->error(p.error().message));
  }
  if (!override.empty()) name = std::string(override);
  return world_preset(name);
}

}  // namespace

core::Status decode(const core::ConfigNode& node, MountOptions& out) {
  // Not read: `geometry` (optics::SiderostatGeometry) and `conditions`
  // (core::ObservingConditions), structs with core::Angle fields; they keep their defaults.
  core::ConfigReader r(node);
  r.read("min_altitude_deg", out.min_altitude_deg)
      .read("min_fixed_altitude_deg", out.min_fixed_altitude_deg)
      .read("axis1_limit_deg", out.axis1_limit_deg)
      .read("max_velocity_deg_per_s", out.max_velocity_deg_per_s)
      .read("acceleration_deg_per_s2", out.acceleration_deg_per_s2)
      .read("settle_amplitude_arcsec", out.settle_amplitude_arcsec)
      .read("settle_time_constant_s", out.settle_time_constant_s)
      .read("settle_ringing_period_s", out.settle_ringing_period_s)
      .read("servo_floor_rms_arcsec", out.servo_floor_rms_arcsec)
      .read("blind_pointing_rms_arcmin", out.blind_pointing_rms_arcmin)
      .read("blind_pointing_max_arcmin", out.blind_pointing_max_arcmin)
      .read("drift_rms_arcsec", out.drift_rms_arcsec)
      .read("drift_window_s", out.drift_window_s)
      .read("periodic_error_arcsec", out.periodic_error_arcsec)
      .read("periodic_error_period_s", out.periodic_error_period_s)
      .read("wind_jitter_rms_arcsec", out.wind_jitter_rms_arcsec)
      .read("wind_correlation_time_s", out.wind_correlation_time_s)
      .read("random_walk_arcsec_per_sqrt_s", out.random_walk_arcsec_per_sqrt_s)
      .read("pointing_repeatability_arcsec", out.pointing_repeatability_arcsec)
      .read("thermal_tilt_arcsec_per_degc", out.thermal_tilt_arcsec_per_degc)
      .read("gust_rate_per_hour", out.gust_rate_per_hour)
      .read("gust_amplitude_arcsec", out.gust_amplitude_arcsec)
      .read("gust_duration_s", out.gust_duration_s)
      .read("offset_scale_error_max", out.offset_scale_error_max)
      .read("offset_backlash_arcsec", out.offset_backlash_arcsec)
      .read("encoder_step_arcsec", out.encoder_step_arcsec)
      .read("home_axis0_deg", out.home_axis0_deg)
      .read("home_axis1_deg", out.home_axis1_deg)
      .read("park_altitude_deg", out.park_altitude_deg)
      .read("park_azimuth_deg", out.park_azimuth_deg)
      .read("start_connected", out.start_connected)
      .read("start_enabled", out.start_enabled);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, FocuserSimOptions& out) {
  core::ConfigReader r(node);
  r.read("speed_dt_per_s", out.speed_dt_per_s)
      .read("move_overhead_s", out.move_overhead_s)
      .read("backlash_dt", out.backlash_dt)
      .read("best_focus_dt", out.best_focus_dt)
      .read("best_focus_scatter_dt", out.best_focus_scatter_dt)
      .read("focus_dt_per_degc", out.focus_dt_per_degc)
      .read("reference_temperature_degc", out.reference_temperature_degc);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, KMirrorSimOptions& out) {
  core::ConfigReader r(node);
  r.read("speed_deg_per_s", out.speed_deg_per_s)
      .read("home_speed_deg_per_s", out.home_speed_deg_per_s)
      .read("move_overhead_s", out.move_overhead_s)
      .read("min_deg", out.min_deg)
      .read("max_deg", out.max_deg)
      .read("home_deg", out.home_deg)
      .read("park_deg", out.park_deg)
      .read("backlash_margin_steps", out.backlash_margin_steps)
      .read("backlash_steps", out.backlash_steps)
      .read("zero_error_sigma_deg", out.zero_error_sigma_deg)
      .read("gear_ratio_error_sigma", out.gear_ratio_error_sigma)
      .read("derotate_true_field", out.derotate_true_field)
      .read("segment_time_s", out.segment_time_s)
      .read("segment_min_num", out.segment_min_num);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, FiberSelectorOptions& out) {
  core::ConfigReader r(node);
  r.read("speed_steps_per_s", out.speed_steps_per_s)
      .read("move_overhead_s", out.move_overhead_s)
      .read("initial_position", out.initial_position);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, AtmosphereOptions& out) {
  core::ConfigReader r(node);
  r.read("seeing_median_arcsec", out.seeing_median_arcsec)
      .read("seeing_log_sigma", out.seeing_log_sigma)
      .read("seeing_correlation_time_s", out.seeing_correlation_time_s)
      .read("cloud_fraction", out.cloud_fraction)
      .read("cloud_max_extinction_mag", out.cloud_max_extinction_mag)
      .read("cloud_correlation_time_s", out.cloud_correlation_time_s)
      .read("seeing_fast_log_sigma", out.seeing_fast_log_sigma)
      .read("seeing_fast_correlation_time_s", out.seeing_fast_correlation_time_s)
      .read("step_s", out.step_s);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, WeatherOptions& out) {
  core::ConfigReader r(node);
  r.read("bench_start_degc", out.bench_start_degc)
      .read("cooling_degc_per_hour", out.cooling_degc_per_hour)
      .read("wander_degc", out.wander_degc)
      .read("wander_correlation_time_s", out.wander_correlation_time_s)
      .read("outside_minus_bench_degc", out.outside_minus_bench_degc)
      .read("humidity_inside_percent", out.humidity_inside_percent)
      .read("humidity_outside_percent", out.humidity_outside_percent)
      .read("pressure_hpa", out.pressure_hpa);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, CameraModel& out) {
  // `name` is read, but the observatory sets it to "lvm.<tel>.agcam.<camera>" per camera.
  core::ConfigReader r(node);
  r.read("name", out.name)
      .read("width_px", out.width_px)
      .read("height_px", out.height_px)
      .read("pixel_size_um", out.pixel_size_um)
      .read("focal_length_mm", out.focal_length_mm)
      .read("aperture_mm", out.aperture_mm)
      .read("central_obstruction", out.central_obstruction)
      .read("zero_point_e_per_s_cm2", out.zero_point_e_per_s_cm2)
      .read("gain_e_per_adu", out.gain_e_per_adu)
      .read("read_noise_e", out.read_noise_e)
      .read("dark_e_per_s", out.dark_e_per_s)
      .read("bias_adu", out.bias_adu)
      .read("full_well_e", out.full_well_e)
      .read("max_adu", out.max_adu)
      .read("hot_pixel_count", out.hot_pixel_count)
      .read("hot_pixel_min_e_per_s", out.hot_pixel_min_e_per_s)
      .read("hot_pixel_max_e_per_s", out.hot_pixel_max_e_per_s)
      .read("focus_um_per_dt", out.focus_um_per_dt)
      .read("warm_column_count", out.warm_column_count)
      .read("warm_column_min_e_per_s", out.warm_column_min_e_per_s)
      .read("warm_column_max_e_per_s", out.warm_column_max_e_per_s)
      .read("prnu_rms", out.prnu_rms)
      .read("vignetting_at_far_corner", out.vignetting_at_far_corner);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, CameraSimOptions& out) {
  core::ConfigReader r(node);
  r.read("model", out.model)
      .read("readout_s", out.readout_s)
      .read("max_exptime_s", out.max_exptime_s)
      .read("scene_sample_s", out.scene_sample_s)
      .read("mag_limit", out.mag_limit)
      .read("moffat_beta", out.moffat_beta)
      .read("noiseless", out.noiseless)
      .read("temperature_degc", out.temperature_degc)
      .read("cosmic_ray_rate_per_cm2_s", out.cosmic_ray_rate_per_cm2_s)
      .read("satellite_trails_per_hour", out.satellite_trails_per_hour);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, NebulaOptions& out) {
  core::ConfigReader r(node);
  r.read("clouds_per_deg2", out.clouds_per_deg2)
      .read("scale_height_deg", out.scale_height_deg)
      .read("sigma_min_arcsec", out.sigma_min_arcsec)
      .read("sigma_max_arcsec", out.sigma_max_arcsec)
      .read("brightest_mag_per_arcsec2", out.brightest_mag_per_arcsec2)
      .read("brightness_range_mag", out.brightness_range_mag);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, FocalPlaneErrorOptions& out) {
  core::ConfigReader r(node);
  r.read("camera_offset_max_arcsec", out.camera_offset_max_arcsec)
      .read("camera_rotation_max_deg", out.camera_rotation_max_deg)
      .read("ifu_offset_max_arcsec", out.ifu_offset_max_arcsec)
      .read("plate_scale_error_max", out.plate_scale_error_max)
      .read("distortion_corner_px", out.distortion_corner_px)
      .read("flexure_arcsec_per_sin_alt", out.flexure_arcsec_per_sin_alt)
      .read("flexure_arcsec_per_degc", out.flexure_arcsec_per_degc);
  return r.finish();
}

core::Status decode(const core::ConfigNode& node, SimulatedObservatoryOptions& out) {
  // `world` is the preset world_from_config applies before this; `seed` is the --seed option.
  core::ConfigReader r(node);
  r.read_with("world", [](const core::ConfigNode&) { return core::ok(); })
      .read("mount", out.mount)
      .read("focuser", out.focuser)
      .read("kmirror", out.kmirror)
      .read("fiber_selector", out.fiber_selector)
      .read("atmosphere", out.atmosphere)
      .read("weather", out.weather)
      .read("camera", out.camera)
      .read("extinction_mag_per_airmass", out.extinction_mag_per_airmass)
      .read("seeing_airmass_exponent", out.seeing_airmass_exponent)
      .read("sky_mag_per_arcsec2", out.sky_mag_per_arcsec2)
      .read("fibre_throughput", out.fibre_throughput)
      .read("fibre_read_noise_e", out.fibre_read_noise_e)
      .read("focal_plane", out.focal_plane)
      .read("nebula", out.nebula);
  return r.finish();
}

core::Result<SimulatedObservatoryOptions> world_from_config(const core::ConfigNode& root,
                                                            std::string_view world) {
  const std::optional<core::ConfigNode> sim = root.get("sim");
  auto options = preset(sim ? sim->get("world") : std::nullopt, world);
  if (!options || !sim) return options;
  SimulatedObservatoryOptions& o = *options;
  if (core::Status s = decode(*sim, o); !s) return tl::unexpected(s.error());
  // Section by section, so an error is placed in the section whose rule it broke.
  for (core::Status s :
       {located(*sim, "mount", o.mount.validate()), located(*sim, "focuser", o.focuser.validate()),
        located(*sim, "kmirror", o.kmirror.validate()),
        located(*sim, "fiber_selector", o.fiber_selector.validate()),
        located(*sim, "atmosphere", o.atmosphere.validate()),
        located(*sim, "weather", o.weather.validate()),
        located(*sim, "camera", o.camera.validate()),
        located(*sim, "focal_plane", o.focal_plane.validate()),
        located(*sim, "nebula", o.nebula.validate()), located(*sim, "", o.validate())})
    if (!s) return tl::unexpected(s.error());
  return options;
}

core::Result<SimulatedObservatoryOptions> world_from_yaml(std::string_view text, std::string file,
                                                          std::string_view world) {
  auto root = core::ConfigNode::parse(text, std::move(file));
  if (!root) return tl::unexpected(root.error());
  return world_from_config(*root, world);
}

core::Result<SimulatedObservatoryOptions> world_from_file(const std::string& path,
                                                          std::string_view world) {
  auto root = core::ConfigNode::load(path);
  if (!root) return tl::unexpected(root.error());
  return world_from_config(*root, world);
}

}  // namespace lvmagp::sim
