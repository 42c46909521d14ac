#include "sim/observatory.hpp"

#include <cmath>
#include <numbers>
#include <tuple>

#include <Eigen/Dense>

#include <fmt/format.h>

#include "astrometry/fit_tan.hpp"
#include "optics/ifu.hpp"
#include "optics/kmirror.hpp"
#include "sim/rng.hpp"
#include "sim/truth.hpp"

namespace lvmagp::sim {

namespace {

using optics::Matrix2;
using optics::Vector3;

constexpr double kUnknown = -999.0;  // lvmcam's value for a keyword it has no data for

// The chip's sky pointing for a beam direction, the sky -> focal-plane map before the K-mirror,
// the K-mirror angle (if any) and the camera's full-frame placement: the camera centre's
// full-frame offset from the IFU, mapped back to the sky through (K J)^-1; the PA from a second
// point along the chip's +y axis, both converted to ICRS (so precession and refraction are in);
// the chip's CD from points along both of its axes, so the differential refraction within the
// chip is the same as between the chip and the IFU (a 0.5 deg lever: ~1" at 45 deg altitude).
// Full-frame pixels as angles from the beam: the optical axis sits at the full frame's centre,
// `scale` times the nominal rad per px, with a cubic radial distortion r (1 + k r^2) (r in px).
// The chip is drawn in TAN through the map's linearisation at its centre (below: three points),
// which leaves under 0.1 px of the cubic's curvature within a chip for 1 px at the far corner.
struct PlaneModel {
  double scale = 1.0;
  double k = 0.0;
};

Eigen::Vector2d plane_angles(double x_ff, double z_ff, const CameraModel& model,
                             const PlaneModel& plane) {
  const optics::FullFrame ff;
  const double rad_per_px = plane.scale * model.pixel_size_um * 1e-3 / model.focal_length_mm;
  const double dx = x_ff - ff.centre_x, dz = z_ff - ff.centre_z;
  const double f = 1.0 + plane.k * (dx * dx + dz * dz);
  return {dx * f * rad_per_px, dz * f * rad_per_px};
}

core::Result<Pointing> camera_pointing(const Vector3& beam, const Matrix2& sky_to_plane,
                                       std::optional<double> kmirror_deg,
                                       const optics::CameraPlacement& placement,
                                       const CameraModel& model, const PlaneModel& plane_model,
                                       const core::ObservationContext& ctx, core::Angle latitude) {
  const Matrix2 m =
      kmirror_deg ? Matrix2(optics::kmirror_map(core::Angle::from_deg(*kmirror_deg)) * sky_to_plane)
                  : sky_to_plane;
  const Matrix2 inv = m.inverse();
  const double cx = 0.5 * (model.width_px + 1), cy = 0.5 * (model.height_px + 1);
  const auto centre_ff = optics::camera_to_full_frame(placement, cx, cy);
  constexpr double kStepPx = 100.0;  // to the points along the chip's axes
  const auto up_ff = optics::camera_to_full_frame(placement, cx, cy + kStepPx);
  auto sky_of = [&](double x_ff, double z_ff) -> core::Result<core::SkyPosition> {
    const Eigen::Vector2d en = inv * plane_angles(x_ff, z_ff, model, plane_model);
    const optics::SkyBasis basis = optics::sky_basis(beam, latitude);
    const Vector3 d = (beam.normalized() + en.x() * basis.east + en.y() * basis.north).normalized();
    const optics::AltAz aa = optics::altaz_from_direction(d);
    return ctx.observed_to_icrs(core::AzAlt{aa.azimuth, aa.altitude});
  };
  auto centre = sky_of(centre_ff[0], centre_ff[1]);
  if (!centre) return tl::unexpected(centre.error());
  auto up = sky_of(up_ff[0], up_ff[1]);
  if (!up) return tl::unexpected(up.error());
  Pointing p;
  p.centre = *centre;
  p.pa = core::position_angle(centre->ra, centre->dec, up->ra, up->dec);
  const auto right_ff = optics::camera_to_full_frame(placement, cx + kStepPx, cy);
  auto right = sky_of(right_ff[0], right_ff[1]);
  if (!right) return tl::unexpected(right.error());
  const astrometry::TangentPlane tp(centre->ra.deg(), centre->dec.deg());
  double xr = 0, er = 0, xu = 0, eu = 0;
  if (tp.sky_to_plane(right->ra.deg(), right->dec.deg(), xr, er) &&
      tp.sky_to_plane(up->ra.deg(), up->dec.deg(), xu, eu))
    p.cd = std::array<double, 4>{xr / kStepPx, xu / kStepPx, er / kStepPx, eu / kStepPx};
  // The camera's rotation into the full frame keeps the handedness of K J.
  p.parity = m.determinant() < 0 ? +1 : -1;
  return p;
}

core::Result<core::ObservationContext> context_at(core::TimePoint t, const core::Site& site,
                                                  const core::ObservingConditions& c) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  return core::ObservationContext::make(*time, site, c);
}

// lvmtan's field map: the nominal siderostat at the commanded target's observed place, through
// the mount's own refraction model (it knows neither the misalignment nor the offsets).
core::Result<Matrix2> nominal_field_map(const MountSim& mount, const core::Site& site,
                                        core::TimePoint t, const core::SkyPosition& target) {
  auto ctx = context_at(t, site, mount.options().conditions);
  if (!ctx) return tl::unexpected(ctx.error());
  auto place = ctx->icrs_to_observed(core::IcrsStar{target.ra, target.dec});
  if (!place) return tl::unexpected(place.error());
  const optics::Siderostat nominal(mount.options().geometry);
  return nominal.sky_to_focal_plane(optics::direction_from_altaz(place->az, place->alt),
                                    site.latitude);
}

// The farthest chip corner from the IFU centre, full-frame px (the distortion's reference).
double far_corner_px(const std::map<std::string, optics::CameraPlacement, std::less<>>& placements,
                     const CameraModel& model) {
  const optics::FullFrame ff;
  double far = 0.0;
  for (const auto& [name, p] : placements)
    for (double x : {0.5, model.width_px + 0.5})
      for (double y : {0.5, model.height_px + 0.5}) {
        const auto c = optics::camera_to_full_frame(p, x, y);
        far = std::max(far, std::hypot(c[0] - ff.centre_x, c[1] - ff.centre_z));
      }
  return far;
}

// A camera's placement as built at an altitude and bench temperature.
optics::CameraPlacement built_placement(const optics::CameraPlacement& believed,
                                        const BuiltFocalPlane& built,
                                        const FocalPlaneErrorOptions& options, double altitude_deg,
                                        double temperature_degc, double arcsec_per_px) {
  optics::CameraPlacement p = believed;
  if (auto it = built.cameras.find(believed.camera); it != built.cameras.end()) {
    p.rotation_deg += it->second.rotation_deg;
    p.shift_x_px += it->second.shift_x_px;
    p.shift_z_px += it->second.shift_z_px;
  }
  const auto [fx, fz] = built.flexure_px(options, altitude_deg, temperature_degc, arcsec_per_px);
  p.shift_x_px += fx;
  p.shift_z_px += fz;
  return p;
}

}  // namespace

core::Status SimulatedObservatoryOptions::validate() const {
  if (auto s = mount.validate(); !s) return s;
  if (auto s = focuser.validate(); !s) return s;
  if (auto s = kmirror.validate(); !s) return s;
  if (auto s = fiber_selector.validate(); !s) return s;
  if (auto s = atmosphere.validate(); !s) return s;
  if (auto s = weather.validate(); !s) return s;
  if (auto s = camera.validate(); !s) return s;
  if (auto s = focal_plane.validate(); !s) return s;
  if (auto s = nebula.validate(); !s) return s;
  if (!(extinction_mag_per_airmass >= 0.0 && extinction_mag_per_airmass < 5.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("observatory.extinction_mag_per_airmass is {}, must be in [0, 5)",
                                  extinction_mag_per_airmass));
  if (!(seeing_airmass_exponent >= 0.0 && seeing_airmass_exponent <= 2.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("observatory.seeing_airmass_exponent is {}, must be in [0, 2]",
                                  seeing_airmass_exponent));
  if (!(fibre_throughput > 0.0 && fibre_throughput <= 10.0))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("observatory.fibre_throughput is {}, must be in (0, 10]", fibre_throughput));
  if (!(fibre_read_noise_e >= 0.0 && fibre_read_noise_e < 1e4))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("observatory.fibre_read_noise_e is {}, must be in [0, 1e4)",
                                  fibre_read_noise_e));
  if (!std::isfinite(sky_mag_per_arcsec2))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "observatory.sky_mag_per_arcsec2 must be finite");
  return core::ok();
}

SimulatedObservatory::SimulatedObservatory(const core::ObservatoryConfig& config,
                                           const SimulatedObservatoryOptions& options,
                                           core::Clock& clock, Atmosphere atmosphere,
                                           Weather weather)
    : config_(config),
      options_(options),
      clock_(&clock),
      atmosphere_(std::move(atmosphere)),
      weather_(std::move(weather)) {}

core::Result<std::unique_ptr<SimulatedObservatory>> SimulatedObservatory::create(
    const core::ObservatoryConfig& config, const SimulatedObservatoryOptions& options,
    core::Clock& clock, std::shared_ptr<const astrometry::Catalog> catalog) {
  if (auto s = config.validate(); !s) return tl::unexpected(s.error());
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  if (!catalog) return core::fail(core::ErrorCode::kInvalidArgument, "observatory catalog is null");
  const core::TimePoint start = clock.now();
  auto atmosphere = Atmosphere::create(options.atmosphere, options.seed, start);
  if (!atmosphere) return tl::unexpected(atmosphere.error());
  auto weather = Weather::create(options.weather, options.seed, start);
  if (!weather) return tl::unexpected(weather.error());
  std::unique_ptr<SimulatedObservatory> obs(new SimulatedObservatory(
      config, options, clock, std::move(*atmosphere), std::move(*weather)));
  SimulatedObservatory* self = obs.get();
  obs->catalog_ = catalog;

  for (const auto& [name, tc] : config.telescopes) {
    auto seed = [&](const char* device) {
      return seed_from_name((name + "." + device).c_str(), options.seed);
    };
    auto tel = std::make_unique<TelescopeSim>();
    tel->name = name;
    tel->config = tc;
    auto mount = MountSim::create(options.mount, config.site, clock, seed("mount"));
    if (!mount) return tl::unexpected(mount.error());
    tel->mount = std::make_unique<MountSim>(std::move(*mount));
    tel->mount->set_temperature_source(
        [self](core::TimePoint t) { return self->weather_at(t).bench_temperature_degc; });
    auto focuser = FocuserSim::create(tc.focuser, options.focuser, clock, seed("focuser"));
    if (!focuser) return tl::unexpected(focuser.error());
    tel->focuser = std::make_unique<FocuserSim>(std::move(*focuser));
    if (tc.has_kmirror) {
      const MountSim* m = tel->mount.get();
      FieldMapProvider field = [m](core::TimePoint t, const core::SkyPosition&) {
        return TruthAccess::mount_true_sky_to_focal_plane(*m, t);
      };
      if (!options.kmirror.derotate_true_field)
        field = [m, site = config.site](core::TimePoint t, const core::SkyPosition& target) {
          return nominal_field_map(*m, site, t, target);
        };
      auto km = KMirrorSim::create(options.kmirror, clock, seed("kmirror"), std::move(field));
      if (!km) return tl::unexpected(km.error());
      tel->kmirror = std::move(*km);
    }
    if (tc.has_fiber_selector) {
      auto fs = FiberSelectorSim::create(tc.fiber_selector, options.fiber_selector, clock);
      if (!fs) return tl::unexpected(fs.error());
      tel->fiber_selector = std::make_unique<FiberSelectorSim>(std::move(*fs));
    }
    TelescopeSim* tp = tel.get();
    for (const std::string& cam : tc.cameras) {
      auto placement = optics::configured_camera_placement(name, tc, cam);
      if (!placement) return tl::unexpected(placement.error());
      tel->placements.emplace(cam, *placement);
      CameraSimOptions co = options.camera;
      co.model.name = "lvm." + name + ".agcam." + cam;
      // The chip's vignetting is about the optical axis, the full frame's centre (off the chip).
      const optics::FullFrame ff;
      co.model.optical_axis_px = optics::full_frame_to_camera(*placement, ff.centre_x, ff.centre_z);
      co.nebula = options.nebula;
      co.sky_seed = options.seed;
      auto camera = CameraSim::create(
          co, clock, catalog,
          [self, tp, cam](core::TimePoint t) { return self->scene(*tp, cam, t); },
          seed(("camera." + cam).c_str()));
      if (!camera) return tl::unexpected(camera.error());
      tel->cameras.emplace(cam, std::move(*camera));
    }
    tel->built = draw_focal_plane(options.focal_plane, seed("focal_plane"), tc.cameras,
                                  far_corner_px(tel->placements, options.camera.model),
                                  options.camera.model.plate_scale_arcsec_per_px());
    obs->telescopes_.emplace(name, std::move(tel));
  }
  return obs;
}

core::Result<TelescopeSim*> SimulatedObservatory::telescope(std::string_view name) {
  auto it = telescopes_.find(name);
  if (it == telescopes_.end()) {
    std::string names;
    for (const auto& [n, t] : telescopes_) names += (names.empty() ? "" : ", ") + n;
    return core::fail(core::ErrorCode::kNotFound,
                      "no telescope '" + std::string(name) + "' (known: " + names + ")");
  }
  return it->second.get();
}

std::vector<std::string> SimulatedObservatory::telescope_names() const {
  std::vector<std::string> names;
  for (const auto& [n, t] : telescopes_) names.push_back(n);
  return names;
}

core::Result<CameraSim*> SimulatedObservatory::camera(std::string_view telescope,
                                                      std::string_view camera) {
  auto tel = this->telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  auto it = (*tel)->cameras.find(camera);
  if (it == (*tel)->cameras.end())
    return core::fail(
        core::ErrorCode::kNotFound,
        "telescope '" + std::string(telescope) + "' has no camera '" + std::string(camera) + "'");
  return it->second.get();
}

core::Result<image::Header> SimulatedObservatory::telescope_cards(std::string_view telescope,
                                                                  core::TimePoint t) {
  auto tel = this->telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  const MountStatus ms = (*tel)->mount->status();
  const WeatherState w = weather_.at(t);
  image::Header h;
  h.set("OBSERVAT", "LCO", "Observatory");
  h.set("TELESCOP", std::string(telescope), "Telescope unit");
  h.set("INSTRUME", "LVM", "Instrument");
  h.set("RA", ms.j2000.ra.deg(), "Telescope RA (J2000, reported) [deg]");
  h.set("DEC", ms.j2000.dec.deg(), "Telescope Dec (J2000, reported) [deg]");
  h.set("ALT", ms.altitude.deg(), "Telescope altitude (reported) [deg]");
  h.set("AZ", ms.azimuth.deg(), "Telescope azimuth (reported) [deg]");
  h.set("FIELDROT", ms.field_angle_here.deg(), "Field angle at the telescope [deg]");
  const double z = 90.0 - ms.altitude.deg();
  h.set("AIRMASS", z < 89.0 ? 1.0 / std::cos(z * std::numbers::pi / 180.0) : kUnknown,
        "Airmass (sec z)");
  if (auto time = core::Time::from_time_point(t)) {
    if (auto lmst = core::local_mean_sidereal_time(*time, config_.site))
      h.set("LMST", lmst->hours(), "Local mean sidereal time [h]");
  }
  h.set("PWA0POS", ms.axis0.position.deg(), "Mount axis0 position [deg]");
  h.set("PWA1POS", ms.axis1.position.deg(), "Mount axis1 position [deg]");
  if ((*tel)->kmirror) {
    const KMirrorStatus ks = (*tel)->kmirror->status();
    h.set("KMIRDROT", ks.position_deg, "K-mirror mechanical angle [deg]");
    h.set("KMIRSTEP", static_cast<double>(ks.position_steps), "K-mirror position [steps]");
  } else {
    h.set("KMIRDROT", kUnknown, "K-mirror mechanical angle [deg]");
    h.set("KMIRSTEP", kUnknown, "K-mirror position [steps]");
  }
  h.set("FOCUSDT", (*tel)->focuser->position_dt(), "Focuser position [DT]");
  h.set("BENTEMPI", w.bench_temperature_degc, "Bench temperature inside [C]");
  h.set("BENHUMI", w.humidity_inside_percent, "Bench humidity inside [%]");
  h.set("BENPRESI", w.pressure_hpa, "Bench pressure inside [hPa]");
  h.set("BENTEMPO", w.outside_temperature_degc, "Bench temperature outside [C]");
  h.set("BENHUMO", w.humidity_outside_percent, "Bench humidity outside [%]");
  h.set("BENPRESO", w.pressure_hpa, "Bench pressure outside [hPa]");
  return h;
}

core::Result<CameraScene> SimulatedObservatory::scene(TelescopeSim& tel, const std::string& camera,
                                                      core::TimePoint t) {
  auto placement = tel.placements.find(camera);
  if (placement == tel.placements.end())
    return core::fail(core::ErrorCode::kNotFound,
                      "telescope '" + tel.name + "' has no camera '" + camera + "'");
  const WeatherState w = weather_.at(t);
  const AtmosphereState a = atmosphere_at(t);
  const core::Angle latitude = config_.site.latitude;
  const CameraModel& model = options_.camera.model;
  CameraScene s;

  // The true sky, with the refraction of the real weather.
  auto true_ctx = context_at(t, config_.site, w.conditions());
  if (!true_ctx) return tl::unexpected(true_ctx.error());
  const Vector3 beam = TruthAccess::mount_true_direction(*tel.mount, t);
  auto j_true = TruthAccess::mount_true_sky_to_focal_plane(*tel.mount, t);
  if (!j_true) return tl::unexpected(j_true.error());
  std::optional<double> km_true;
  if (tel.kmirror) km_true = TruthAccess::kmirror_true_deg(*tel.kmirror, t);
  const double beam_alt_deg = optics::altaz_from_direction(beam).altitude.deg();
  const optics::CameraPlacement built =
      built_placement(placement->second, tel.built, options_.focal_plane, beam_alt_deg,
                      w.bench_temperature_degc, model.plate_scale_arcsec_per_px());
  const PlaneModel true_plane{tel.built.scale_factor, tel.built.distortion_k};
  auto true_pointing =
      camera_pointing(beam, *j_true, km_true, built, model, true_plane, *true_ctx, latitude);
  if (!true_pointing) return tl::unexpected(true_pointing.error());
  s.true_pointing = *true_pointing;

  // What lvmcam would compute from the reported state (the mount's own refraction model).
  auto rep_ctx = context_at(t, config_.site, tel.mount->options().conditions);
  if (!rep_ctx) return tl::unexpected(rep_ctx.error());
  const Vector3 rep_beam = tel.mount->reported_direction(t);
  optics::Siderostat ideal(tel.mount->options().geometry);
  if (auto j_rep = ideal.sky_to_focal_plane(rep_beam, latitude)) {
    std::optional<double> km_rep;
    if (tel.kmirror) km_rep = tel.kmirror->position_deg();
    if (auto rp = camera_pointing(rep_beam, *j_rep, km_rep, placement->second, model, PlaneModel{},
                                  *rep_ctx, latitude))
      s.reported_pointing = *rp;
  }

  std::tie(s.seeing_fwhm_arcsec, s.transparency) = seeing_and_transparency(a, beam_alt_deg);
  s.focus_offset_dt =
      TruthAccess::focuser_true_position_dt(*tel.focuser, t) -
      TruthAccess::focuser_true_best_focus_dt(*tel.focuser, w.bench_temperature_degc);
  s.sky_mag_per_arcsec2 = options_.sky_mag_per_arcsec2;
  auto cards = telescope_cards(tel.name, t);
  if (!cards) return tl::unexpected(cards.error());
  s.telescope_cards = std::move(*cards);
  return s;
}

AtmosphereState SimulatedObservatory::atmosphere_at(core::TimePoint t) {
  AtmosphereState a = atmosphere_.at(t);
  for (const Cloud& c : clouds_)
    if (t >= c.from && t < c.to) a.transparency *= c.transmission;
  return a;
}

core::Status SimulatedObservatory::add_cloud(core::TimePoint from, core::TimePoint to,
                                             double transmission) {
  if (!(transmission >= 0.0 && transmission <= 1.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("cloud transmission {} must be in [0, 1]", transmission));
  if (!(to > from))
    return core::fail(core::ErrorCode::kInvalidArgument, "a cloud must end after it starts");
  clouds_.push_back({from, to, transmission});
  return core::ok();
}

std::pair<double, double> SimulatedObservatory::seeing_and_transparency(const AtmosphereState& a,
                                                                        double altitude_deg) const {
  const double airmass =
      altitude_deg > 1.0 ? core::airmass_pickering2002(core::Angle::from_deg(altitude_deg)) : 40.0;
  return {a.seeing_fwhm_arcsec * std::pow(airmass, options_.seeing_airmass_exponent),
          a.transparency * std::pow(10.0, -0.4 * options_.extinction_mag_per_airmass * airmass)};
}

core::Result<Matrix2> SimulatedObservatory::true_field_map(const TelescopeSim& tel,
                                                           core::TimePoint t) {
  auto j = TruthAccess::mount_true_sky_to_focal_plane(*tel.mount, t);
  if (!j) return tl::unexpected(j.error());
  if (!tel.kmirror) return *j;
  return Matrix2(
      optics::kmirror_map(core::Angle::from_deg(TruthAccess::kmirror_true_deg(*tel.kmirror, t))) *
      *j);
}

core::Result<Vector3> SimulatedObservatory::true_ifu_direction(const TelescopeSim& tel,
                                                               core::TimePoint t) {
  const Vector3 beam = TruthAccess::mount_true_direction(*tel.mount, t).normalized();
  if (tel.built.ifu_x_px == 0.0 && tel.built.ifu_z_px == 0.0) return beam;
  auto field = true_field_map(tel, t);
  if (!field) return tl::unexpected(field.error());
  const Matrix2& m = *field;
  const optics::FullFrame ff;
  const PlaneModel plane{tel.built.scale_factor, tel.built.distortion_k};
  const Eigen::Vector2d en =
      m.inverse() * plane_angles(ff.centre_x + tel.built.ifu_x_px, ff.centre_z + tel.built.ifu_z_px,
                                 options_.camera.model, plane);
  const optics::SkyBasis basis = optics::sky_basis(beam, config_.site.latitude);
  return Vector3((beam + en.x() * basis.east + en.y() * basis.north).normalized());
}

namespace {
// The fraction of a Moffat star image (FWHM and beta, px) centred rho px from a fibre's centre
// that falls on its core of radius r px: a polar grid over the core.
double moffat_disc_fraction(double rho, double radius, double fwhm, double beta) {
  const double alpha = fwhm / (2.0 * std::sqrt(std::pow(2.0, 1.0 / beta) - 1.0));
  if (rho > radius + 40.0 * alpha) return 0.0;
  constexpr int kRings = 48, kSpokes = 96;
  const double norm = (beta - 1.0) / (std::numbers::pi * alpha * alpha);
  double sum = 0.0;
  for (int i = 0; i < kRings; ++i) {
    const double r = (i + 0.5) * radius / kRings;
    for (int j = 0; j < kSpokes; ++j) {
      const double a = (j + 0.5) * 2.0 * std::numbers::pi / kSpokes;
      const double dx = r * std::cos(a) - rho, dy = r * std::sin(a);
      sum += r * std::pow(1.0 + (dx * dx + dy * dy) / (alpha * alpha), -beta);
    }
  }
  return norm * sum * (radius / kRings) * (2.0 * std::numbers::pi / kSpokes);
}
}  // namespace

core::Result<std::vector<std::pair<std::string, std::array<double, 2>>>>
SimulatedObservatory::fibre_exposure(std::string_view telescope, core::TimePoint start,
                                     double exptime_s, std::uint64_t exposure) {
  if (!(exptime_s > 0.0 && exptime_s <= 3600.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fibre exposure time {} s must be in (0, 3600]", exptime_s));
  auto tp = this->telescope(telescope);
  if (!tp) return tl::unexpected(tp.error());
  TelescopeSim& tel = **tp;
  const CameraModel& model = options_.camera.model;
  const optics::IfuLayout layout = optics::lvm_ifu_layout(2);
  const optics::FullFrame ff;
  const double ifu_x = ff.centre_x + tel.built.ifu_x_px, ifu_z = ff.centre_z + tel.built.ifu_z_px;
  const double rad_per_px =
      tel.built.scale_factor * model.pixel_size_um * 1e-3 / model.focal_length_mm;
  std::vector<double> counts(layout.fibres.size(), 0.0);
  const int samples = std::max(2, static_cast<int>(std::ceil(exptime_s / 0.5)) + 1);
  std::vector<astrometry::CatalogStar> stars;
  for (int k = 0; k < samples; ++k) {
    const core::TimePoint t =
        start + std::chrono::duration_cast<core::Duration>(
                    std::chrono::duration<double>(exptime_s * k / (samples - 1)));
    auto ctx = context_at(t, config_.site, weather_.at(t).conditions());
    if (!ctx) return tl::unexpected(ctx.error());
    const Vector3 beam = TruthAccess::mount_true_direction(*tel.mount, t).normalized();
    auto field = true_field_map(tel, t);
    if (!field) return tl::unexpected(field.error());
    const Matrix2& m = *field;
    if (k == 0) {
      // The stars near the IFU, once: the exposure moves it by arcseconds, not 3'.
      auto ifu = true_ifu_direction(tel, t);
      if (!ifu) return tl::unexpected(ifu.error());
      const optics::AltAz aa = optics::altaz_from_direction(*ifu);
      auto centre = ctx->observed_to_icrs(core::AzAlt{aa.azimuth, aa.altitude});
      if (!centre) return tl::unexpected(centre.error());
      auto cone =
          catalog_->cone({centre->ra.deg(), centre->dec.deg(), 0.05, options_.camera.mag_limit});
      if (!cone) return tl::unexpected(cone.error());
      stars = std::move(*cone);
    }
    const auto [seeing, transparency] = seeing_and_transparency(
        atmosphere_at(t), optics::altaz_from_direction(beam).altitude.deg());
    const double fwhm_px = seeing / model.plate_scale_arcsec_per_px();
    const optics::SkyBasis basis = optics::sky_basis(beam, config_.site.latitude);
    const double weight = (k == 0 || k == samples - 1 ? 0.5 : 1.0) * exptime_s / (samples - 1);
    const double years = ctx->utc().julian_epoch() - astrometry::kCatalogEpochYr;
    for (const auto& star : stars) {
      const core::SkyPosition sky = astrometry::apply_proper_motion(star, years);
      auto place = ctx->icrs_to_observed(core::IcrsStar{sky.ra, sky.dec});
      if (!place) continue;
      const Vector3 d = optics::direction_from_altaz(place->az, place->alt);
      const double w = d.dot(beam);
      if (!(w > 0.0)) continue;
      const Eigen::Vector2d plane =
          m * Eigen::Vector2d(d.dot(basis.east) / w, d.dot(basis.north) / w);
      // Invert the cubic distortion (two fixed-point steps: k r^2 is below 1e-3).
      double dx = plane.x() / rad_per_px, dz = plane.y() / rad_per_px;
      for (int it = 0; it < 2; ++it) {
        const double f = 1.0 + tel.built.distortion_k * (dx * dx + dz * dz);
        dx = plane.x() / rad_per_px / f;
        dz = plane.y() / rad_per_px / f;
      }
      const double x = ff.centre_x + dx, z = ff.centre_z + dz;
      const double flux = model.star_e_per_s(star.mag) * options_.fibre_throughput * transparency;
      for (std::size_t i = 0; i < layout.fibres.size(); ++i) {
        const double rho =
            std::hypot(x - (ifu_x + layout.fibres[i].dx_px), z - (ifu_z + layout.fibres[i].dz_px));
        counts[i] +=
            weight * flux *
            moffat_disc_fraction(rho, layout.core_radius_px, fwhm_px, options_.camera.moffat_beta);
      }
    }
  }
  // Photon noise of the star and the sky it sits on, and the extraction's read noise.
  const double sky_e = model.sky_e_per_px_s(options_.sky_mag_per_arcsec2) *
                       options_.fibre_throughput * std::numbers::pi * layout.core_radius_px *
                       layout.core_radius_px * exptime_s;
  Rng rng(seed_from_name(("fibres." + tel.name).c_str(), options_.seed + exposure));
  std::vector<std::pair<std::string, std::array<double, 2>>> out;
  for (std::size_t i = 0; i < layout.fibres.size(); ++i) {
    const double var =
        counts[i] + sky_e + options_.fibre_read_noise_e * options_.fibre_read_noise_e;
    const double sigma = std::sqrt(var);
    out.push_back({layout.fibres[i].name, {counts[i] + sigma * rng.normal(), sigma}});
  }
  return out;
}

core::Result<SimulatedObservatoryOptions> world_preset(std::string_view name) {
  SimulatedObservatoryOptions o;
  if (name == "ideal") return o;
  if (name != "lco")
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("unknown world '{}' (known: {})", name, world_names()));
  // Each value and its source: docs/simulation.md.
  o.world = "lco";
  o.focal_plane.camera_offset_max_arcsec = 30.0;
  o.focal_plane.camera_rotation_max_deg = 0.1;
  o.focal_plane.ifu_offset_max_arcsec = 3.0;
  o.focal_plane.plate_scale_error_max = 0.003;
  o.focal_plane.distortion_corner_px = 1.0;
  o.focal_plane.flexure_arcsec_per_sin_alt = 2.0;
  o.focal_plane.flexure_arcsec_per_degc = 0.15;
  o.kmirror.derotate_true_field = false;
  o.kmirror.gear_ratio_error_sigma = 1e-4;
  o.kmirror.speed_deg_per_s = 16.666;
  o.mount.random_walk_arcsec_per_sqrt_s = 0.03;
  o.mount.pointing_repeatability_arcsec = 2.0;
  o.mount.thermal_tilt_arcsec_per_degc = 3.0;
  o.mount.gust_rate_per_hour = 20.0;
  o.mount.gust_amplitude_arcsec = 1.5;
  o.mount.gust_duration_s = 3.0;
  o.mount.offset_scale_error_max = 0.005;
  o.mount.offset_backlash_arcsec = 0.3;
  o.mount.encoder_step_arcsec = 0.02;
  o.atmosphere.seeing_fast_log_sigma = 0.12;
  o.atmosphere.cloud_fraction = 0.1;
  o.camera.cosmic_ray_rate_per_cm2_s = 0.04;
  o.camera.satellite_trails_per_hour = 10.0;
  o.camera.model.warm_column_count = 4;
  o.camera.model.prnu_rms = 0.01;
  o.camera.model.vignetting_at_far_corner = 0.1;
  o.nebula.clouds_per_deg2 = 60.0;
  return o;
}

}  // namespace lvmagp::sim
