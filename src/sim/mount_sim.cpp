#include "sim/mount_sim.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "sim/atmosphere.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {

using optics::Matrix2;
using optics::Matrix3;
using optics::SiderostatAxes;
using optics::Vector3;

constexpr double kArcsecToRad = std::numbers::pi / 180.0 / 3600.0;
constexpr double kArcminToRad = kArcsecToRad * 60.0;

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("mount {} is {}, {}", field, value, rule));
}
core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

// Duration of a rest-to-rest move over `distance` with velocity and acceleration limits.
double trapezoid_duration(double distance, double vmax, double amax) {
  const double d = std::abs(distance);
  if (d * amax < vmax * vmax) return 2.0 * std::sqrt(d / amax);
  return d / vmax + vmax / amax;
}
// Distance covered after `t` seconds of that move (0 .. |distance|).
double trapezoid_progress(double distance, double vmax, double amax, double t) {
  const double d = std::abs(distance);
  const double total = trapezoid_duration(d, vmax, amax);
  if (t >= total) return d;
  if (t <= 0.0) return 0.0;
  const double v = std::min(vmax, std::sqrt(d * amax));  // peak velocity
  const double ta = v / amax;
  if (t < ta) return 0.5 * amax * t * t;
  if (t < total - ta) return 0.5 * amax * ta * ta + v * (t - ta);
  const double tr = total - t;
  return d - 0.5 * amax * tr * tr;
}

Vector3 reflect(const Vector3& n, const Vector3& d) {
  return d - 2.0 * d.dot(n) * n;
}

// Tilts a unit vector by two small angles about axes perpendicular to it.
Vector3 tilt(const Vector3& n, const Vector3& hint, double a, double b) {
  Vector3 u = hint.cross(n);
  if (u.norm() < 1e-9) u = Vector3::UnitX().cross(n);
  u.normalize();
  const Vector3 w = n.cross(u);
  return (n + a * u + b * w).normalized();
}

struct TrueOptics {
  Vector3 n1, n2, sky;
};

// The beam traced backwards from the telescope through the misaligned mirrors (see the header:
// with every parameter 0 this is optics::Siderostat::direction_for, tested).
TrueOptics trace(const optics::SiderostatGeometry& g, const detail::Misalignment& m,
                 const SiderostatAxes& motor, double delta_t_degc = 0.0) {
  const Vector3 up(0, 0, 1);
  const Vector3 p = optics::direction_from_altaz(g.polar_axis_azimuth, core::Angle());
  const Vector3 b0 = p.cross(up);
  const double side = g.telescope_side;
  // The mount as built: tilted polar axis, axis1 not quite perpendicular to it.
  const Vector3 pt = (p + m.polar_tilt_up * up + m.polar_tilt_side * b0).normalized();
  const Vector3 b_perp = (b0 - b0.dot(pt) * pt).normalized();
  const Vector3 b1 = (b_perp + m.non_orthogonality * pt).normalized();
  const Vector3 upt = b_perp.cross(pt);
  const double a0 = motor.axis0.rad() + m.zero0, a1 = motor.axis1.rad() + m.zero1;
  const Eigen::AngleAxisd r0(a0, pt);
  const Eigen::AngleAxisd r1(a1, b1);
  // Mirrors as mounted (tilts), bending under gravity in their cells (flexure): the gravity
  // vector in each cell's own frame, projected on a seeded direction of the cell plane, tilts the
  // mirror linearly, and its square (the sag of the support) adds a fifth of that again.
  const Vector3 down(0, 0, -1);
  auto bend = [](double flex, const Vector3& g_cell, const Vector3& u, const Vector3& w,
                 double phase) {
    const double c = g_cell.dot(std::cos(phase) * u + std::sin(phase) * w);
    const double q = g_cell.dot(std::cos(2.0 * phase) * w - std::sin(2.0 * phase) * u);
    return flex * (c + 0.2 * q * q);
  };
  const Vector3 n1_nominal = (upt - b1).normalized(),
                n2_nominal = (b_perp - side * pt).normalized();
  const Vector3 g1 = (r0 * r1).inverse() * down, g2 = r0.inverse() * down;
  const Vector3 n1_home = tilt(
      n1_nominal, b1, m.m1_tilt_a + bend(m.m1_flex, g1, b1, n1_nominal.cross(b1), m.m1_flex_phase),
      m.m1_tilt_b);
  const Vector3 n2_home =
      tilt(n2_nominal, b_perp,
           m.m2_tilt_a + bend(m.m2_flex, g2, b_perp, n2_nominal.cross(b_perp), m.m2_flex_phase),
           m.m2_tilt_b);
  TrueOptics o;
  o.n2 = r0 * n2_home;
  o.n1 = r0 * (r1 * n1_home);
  // The telescope's optical axis, traced out towards M2.
  const double col_a = m.collimation_a + m.thermal_a * delta_t_degc;
  const double col_b = m.collimation_b + m.thermal_b * delta_t_degc;
  const Vector3 v0 = (p * side + col_a * up + col_b * b0).normalized();
  o.sky = reflect(o.n1, reflect(o.n2, v0));
  return o;
}

// Sky (east, north) -> focal plane (x, y) through the traced mirrors, as optics composes it.
Matrix2 true_map(const optics::SiderostatGeometry& g, const TrueOptics& o, core::Angle latitude) {
  const Vector3 up(0, 0, 1);
  const Vector3 p = optics::direction_from_altaz(g.polar_axis_azimuth, core::Angle());
  const Vector3 beam = -p * static_cast<double>(g.telescope_side);
  const Matrix3 identity = Matrix3::Identity();
  const Matrix3 mirrors =
      (identity - 2.0 * o.n2 * o.n2.transpose()) * (identity - 2.0 * o.n1 * o.n1.transpose());
  const optics::SkyBasis basis = optics::sky_basis(o.sky, latitude);
  const Vector3 ie = -(mirrors * basis.east), in = -(mirrors * basis.north);
  const Vector3 fx = beam.cross(up), fy = up;
  Matrix2 j;
  j << fx.dot(ie), fx.dot(in), fy.dot(ie), fy.dot(in);
  return j;
}

double angle_between(const Vector3& a, const Vector3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Draws the misalignment with unit-arcminute scales; clipped at 2.5 sigma.
detail::Misalignment draw_misalignment(std::uint64_t seed) {
  Rng rng(seed_from_name("mount.misalignment", seed));
  auto d = [&rng](double sigma_arcmin) {
    return std::clamp(rng.normal(), -2.5, 2.5) * sigma_arcmin * kArcminToRad;
  };
  detail::Misalignment m;
  m.polar_tilt_up = d(1.0);
  m.polar_tilt_side = d(1.0);
  m.non_orthogonality = d(1.0);
  m.collimation_a = d(1.0);
  m.collimation_b = d(1.0);
  m.m1_tilt_a = d(0.5);
  m.m1_tilt_b = d(0.5);
  m.m2_tilt_a = d(0.5);
  m.m2_tilt_b = d(0.5);
  m.zero0 = d(1.0);
  m.zero1 = d(1.0);
  // Flexure: the FEA's alpha tilt changes by ~1' between positions per mirror (Tables 2-3).
  m.m1_flex = d(0.5);
  m.m2_flex = d(0.5);
  m.m1_flex_phase = 2.0 * std::numbers::pi * rng.uniform();
  m.m2_flex_phase = 2.0 * std::numbers::pi * rng.uniform();
  return m;
}

}  // namespace

namespace detail {
Misalignment Misalignment::scaled(double k) const {
  Misalignment m = *this;
  for (double* v : {&m.polar_tilt_up, &m.polar_tilt_side, &m.non_orthogonality, &m.collimation_a,
                    &m.collimation_b, &m.m1_tilt_a, &m.m1_tilt_b, &m.m2_tilt_a, &m.m2_tilt_b,
                    &m.zero0, &m.zero1, &m.m1_flex, &m.m2_flex})
    *v *= k;
  return m;
}
}  // namespace detail

core::Status MountOptions::validate() const {
  if (auto s = geometry.validate(); !s) return s;
  if (auto s = conditions.validate(); !s) return s;
  if (!(min_altitude_deg >= -90.0 && min_altitude_deg < 90.0))
    return invalid("options.min_altitude_deg", min_altitude_deg, "must be in [-90, 90)");
  if (!(min_fixed_altitude_deg >= -90.0 && min_fixed_altitude_deg < 90.0))
    return invalid("options.min_fixed_altitude_deg", min_fixed_altitude_deg,
                   "must be in [-90, 90)");
  if (!(axis1_limit_deg > 0.0 && axis1_limit_deg <= 90.0))
    return invalid("options.axis1_limit_deg", axis1_limit_deg, "must be in (0, 90]");
  if (!(max_velocity_deg_per_s > 0.0 && max_velocity_deg_per_s < 100.0))
    return invalid("options.max_velocity_deg_per_s", max_velocity_deg_per_s, "must be in (0, 100)");
  if (!(acceleration_deg_per_s2 > 0.0 && acceleration_deg_per_s2 < 1000.0))
    return invalid("options.acceleration_deg_per_s2", acceleration_deg_per_s2,
                   "must be in (0, 1000)");
  if (!(settle_amplitude_arcsec >= 0.0 && settle_amplitude_arcsec < 3600.0))
    return invalid("options.settle_amplitude_arcsec", settle_amplitude_arcsec,
                   "must be in [0, 3600)");
  if (!(settle_time_constant_s > 0.0))
    return invalid("options.settle_time_constant_s", settle_time_constant_s, "must be positive");
  if (!(settle_ringing_period_s > 0.0))
    return invalid("options.settle_ringing_period_s", settle_ringing_period_s, "must be positive");
  if (!(servo_floor_rms_arcsec >= 0.0))
    return invalid("options.servo_floor_rms_arcsec", servo_floor_rms_arcsec, "must be >= 0");
  if (!(blind_pointing_rms_arcmin >= 0.0 && blind_pointing_rms_arcmin <= 60.0))
    return invalid("options.blind_pointing_rms_arcmin", blind_pointing_rms_arcmin,
                   "must be in [0, 60]");
  if (!(blind_pointing_max_arcmin >= blind_pointing_rms_arcmin))
    return invalid("options.blind_pointing_max_arcmin", blind_pointing_max_arcmin,
                   "must be >= blind_pointing_rms_arcmin");
  if (!(drift_rms_arcsec >= 0.0 && drift_rms_arcsec < 36000.0))
    return invalid("options.drift_rms_arcsec", drift_rms_arcsec, "must be in [0, 36000)");
  if (!(drift_window_s > 0.0))
    return invalid("options.drift_window_s", drift_window_s, "must be positive");
  if (!(periodic_error_arcsec >= 0.0))
    return invalid("options.periodic_error_arcsec", periodic_error_arcsec, "must be >= 0");
  if (!(periodic_error_period_s > 0.0))
    return invalid("options.periodic_error_period_s", periodic_error_period_s, "must be positive");
  if (!(wind_jitter_rms_arcsec >= 0.0))
    return invalid("options.wind_jitter_rms_arcsec", wind_jitter_rms_arcsec, "must be >= 0");
  if (!(wind_correlation_time_s > 0.0))
    return invalid("options.wind_correlation_time_s", wind_correlation_time_s, "must be positive");
  if (!(random_walk_arcsec_per_sqrt_s >= 0.0 && random_walk_arcsec_per_sqrt_s < 10.0))
    return invalid("options.random_walk_arcsec_per_sqrt_s", random_walk_arcsec_per_sqrt_s,
                   "must be in [0, 10)");
  if (!(thermal_tilt_arcsec_per_degc >= 0.0 && thermal_tilt_arcsec_per_degc <= 600.0))
    return invalid("options.thermal_tilt_arcsec_per_degc", thermal_tilt_arcsec_per_degc,
                   "must be in [0, 600]");
  if (!(pointing_repeatability_arcsec >= 0.0 && pointing_repeatability_arcsec <= 600.0))
    return invalid("options.pointing_repeatability_arcsec", pointing_repeatability_arcsec,
                   "must be in [0, 600]");
  if (!(gust_rate_per_hour >= 0.0 && gust_rate_per_hour <= 3600.0))
    return invalid("options.gust_rate_per_hour", gust_rate_per_hour, "must be in [0, 3600]");
  if (!(gust_amplitude_arcsec >= 0.0 && gust_amplitude_arcsec < 600.0))
    return invalid("options.gust_amplitude_arcsec", gust_amplitude_arcsec, "must be in [0, 600)");
  if (!(gust_duration_s > 0.0 && gust_duration_s <= 600.0))
    return invalid("options.gust_duration_s", gust_duration_s, "must be in (0, 600]");
  if (!(offset_scale_error_max >= 0.0 && offset_scale_error_max < 0.5))
    return invalid("options.offset_scale_error_max", offset_scale_error_max, "must be in [0, 0.5)");
  if (!(offset_backlash_arcsec >= 0.0 && offset_backlash_arcsec < 60.0))
    return invalid("options.offset_backlash_arcsec", offset_backlash_arcsec, "must be in [0, 60)");
  if (!(encoder_step_arcsec >= 0.0 && encoder_step_arcsec < 10.0))
    return invalid("options.encoder_step_arcsec", encoder_step_arcsec, "must be in [0, 10)");
  if (!(std::abs(park_altitude_deg) <= 90.0 && std::isfinite(park_azimuth_deg)))
    return invalid("options.park_altitude_deg", park_altitude_deg, "must be in [-90, 90]");
  return core::ok();
}

MountSim::MountSim(const MountOptions& options, const core::Site& site, core::Clock& clock,
                   std::uint64_t seed)
    : options_(options),
      site_(site),
      clock_(&clock),
      siderostat_(options.geometry),
      seed_(seed),
      connected_(options.start_connected),
      enabled_(options.start_enabled) {
  epoch_ = clock.now();
  settle_start_ = drift_start_ = epoch_;
  fixed_ = {core::Angle::from_deg(options.home_axis0_deg),
            core::Angle::from_deg(options.home_axis1_deg)};
  Rng rng(seed_from_name("mount.phases", seed));
  pe_phase0_ = 2.0 * std::numbers::pi * rng.uniform();
  pe_phase1_ = 2.0 * std::numbers::pi * rng.uniform();
  for (double& e : offset_scale_) e = options.offset_scale_error_max * (2.0 * rng.uniform() - 1.0);
  // P(a second starts a gust) = rate / 3600: the normal quantile of 1 - p, by bisection.
  const double p = options.gust_rate_per_hour / 3600.0;
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  gust_threshold_ = p > 0.0 ? hi : std::numeric_limits<double>::infinity();

  // Scale the unit misalignment to the configured blind-pointing rms, then cap its maximum,
  // both measured over a grid of reachable directions above the altitude limit.
  const detail::Misalignment unit = draw_misalignment(seed);
  auto stats = [&](const detail::Misalignment& m) {
    double sum2 = 0.0, worst = 0.0;
    int n = 0;
    for (double alt = std::max(options.min_altitude_deg, 5.0); alt < 89.0; alt += 10.0)
      for (double az = 0.0; az < 360.0; az += 20.0) {
        const Vector3 d =
            optics::direction_from_altaz(core::Angle::from_deg(az), core::Angle::from_deg(alt));
        auto axes = siderostat_.axes_for(d);
        if (!axes || std::abs(axes->axis1.deg()) > options.axis1_limit_deg) continue;
        const double e =
            angle_between(trace(options.geometry, m, *axes).sky, siderostat_.direction_for(*axes));
        sum2 += e * e;
        worst = std::max(worst, e);
        ++n;
      }
    return std::pair<double, double>{n ? std::sqrt(sum2 / n) : 0.0, worst};
  };
  const auto [rms, worst] = stats(unit);
  double k = rms > 0.0 ? options.blind_pointing_rms_arcmin * kArcminToRad / rms : 0.0;
  if (k * worst > options.blind_pointing_max_arcmin * kArcminToRad)
    k = options.blind_pointing_max_arcmin * kArcminToRad / worst;
  misalignment_ = unit.scaled(k);
  // Its own stream: the geometric draw above stays what it was without it.
  Rng thermal(seed_from_name("mount.thermal", seed));
  const double phase = 2.0 * std::numbers::pi * thermal.uniform();
  misalignment_.thermal_a = options.thermal_tilt_arcsec_per_degc * kArcsecToRad * std::cos(phase);
  misalignment_.thermal_b = options.thermal_tilt_arcsec_per_degc * kArcsecToRad * std::sin(phase);
  misalignment_.aligned_degc = 5.0 + 10.0 * thermal.uniform();

  // The linear drift takes the part of the configured rms the periodic error and the jitter
  // leave: a linear drift at rate r has rms r T / sqrt(3) over a window T.
  const double pe2 = 1.25 * options.periodic_error_arcsec * options.periodic_error_arcsec;
  const double wind2 = options.wind_jitter_rms_arcsec * options.wind_jitter_rms_arcsec;
  const double walk2 = options.random_walk_arcsec_per_sqrt_s *
                       options.random_walk_arcsec_per_sqrt_s * options.drift_window_s;
  const double lin2 =
      std::max(0.0, options.drift_rms_arcsec * options.drift_rms_arcsec - pe2 - wind2 - walk2);
  drift_rate_arcsec_per_s_ = std::sqrt(lin2) * std::sqrt(3.0) / options.drift_window_s;
}

core::Result<MountSim> MountSim::create(const MountOptions& options, const core::Site& site,
                                        core::Clock& clock, std::uint64_t seed) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  if (!(std::abs(site.latitude.deg()) <= 90.0))
    return tl::unexpected(
        invalid("site latitude (deg)", site.latitude.deg(), "must be in [-90, 90]").error());
  return MountSim(options, site, clock, seed);
}

core::Result<core::ObservationContext> MountSim::context(core::TimePoint t) const {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  return core::ObservationContext::make(*time, site_, options_.conditions);
}

core::Status MountSim::check_ready() const {
  if (!connected_)
    return core::fail(core::ErrorCode::kUnavailable,
                      "mount is not connected (PwiActorMountNotConnected)");
  if (!enabled_)
    return core::fail(core::ErrorCode::kUnavailable,
                      "mount axes are not enabled (PwiActorMountAxisNotEnabled)");
  return core::ok();
}

core::Status MountSim::check_reachable(const SiderostatAxes& axes) const {
  const SiderostatAxes mech = siderostat_.to_mechanical(axes);
  if (std::abs(mech.axis1.deg()) > options_.axis1_limit_deg)
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("axis1 would be at {:.2f} deg, beyond its +-{} deg limit "
                                  "(axis1_limit_deg)",
                                  mech.axis1.deg(), options_.axis1_limit_deg));
  return core::ok();
}

core::Result<SiderostatAxes> MountSim::target_axes(core::TimePoint t, bool executed) const {
  if (!target_) return core::fail(core::ErrorCode::kNotFound, "mount has no RA/Dec target");
  auto ctx = context(t);
  if (!ctx) return tl::unexpected(ctx.error());
  const std::array<double, 4> e = executed ? offset_error_ : std::array<double, 4>{};
  // RA/Dec offsets on the tangent plane (ra towards east).
  const double dec = target_->dec.rad() + (off_dec_ + e[1]) * kArcsecToRad;
  const double ra =
      target_->ra.rad() + (off_ra_ + e[0]) * kArcsecToRad / std::max(1e-9, std::cos(dec));
  auto place = ctx->icrs_to_observed(core::IcrsStar{
      core::Angle::from_rad(ra).wrap_0_360(),
      core::Angle::from_rad(std::clamp(dec, -std::numbers::pi / 2, std::numbers::pi / 2))});
  if (!place) return tl::unexpected(place.error());
  auto axes = siderostat_.axes_for(optics::direction_from_altaz(place->az, place->alt));
  if (!axes) return tl::unexpected(axes.error());
  return SiderostatAxes{axes->axis0 + core::Angle::from_arcsec(off_axis0_ + e[2]),
                        axes->axis1 + core::Angle::from_arcsec(off_axis1_ + e[3])};
}

SiderostatAxes MountSim::base_axes(core::TimePoint t, bool executed) const {
  if (slew_ && t < slew_->end) {
    const double vmax = options_.max_velocity_deg_per_s, amax = options_.acceleration_deg_per_s2;
    const double el = seconds_between(slew_->start, t);
    auto axis = [&](core::Angle from, core::Angle to) {
      const double d = (to - from).deg();
      return from + core::Angle::from_deg(std::copysign(trapezoid_progress(d, vmax, amax, el), d));
    };
    return {axis(slew_->from.axis0, slew_->to.axis0), axis(slew_->from.axis1, slew_->to.axis1)};
  }
  if (tracking_ && target_) {
    if (auto axes = target_axes(t, executed)) return *axes;
  }
  const double e0 = executed ? offset_error_[2] : 0.0, e1 = executed ? offset_error_[3] : 0.0;
  return {fixed_.axis0 + core::Angle::from_arcsec(off_axis0_ + e0),
          fixed_.axis1 + core::Angle::from_arcsec(off_axis1_ + e1)};
}

double MountSim::servo_envelope_arcsec(core::TimePoint t) const {
  const double tau = seconds_between(settle_start_, t);
  if (tau < 0.0) return settle_amplitude_arcsec_;
  return settle_amplitude_arcsec_ * std::exp(-tau / options_.settle_time_constant_s);
}

SiderostatAxes MountSim::servo_error(core::TimePoint t) const {
  const double tau = seconds_between(settle_start_, t);
  if (tau < 0.0) return {};
  const double env = servo_envelope_arcsec(t);
  const double w = 2.0 * std::numbers::pi / options_.settle_ringing_period_s;
  return {core::Angle::from_arcsec(env * std::cos(w * tau + settle_phase0_)),
          core::Angle::from_arcsec(env * std::cos(w * tau + settle_phase1_))};
}

SiderostatAxes MountSim::drift(core::TimePoint t) const {
  // Wind jitter: white noise on a grid of the correlation time, linearly interpolated.
  const double u = seconds_between(epoch_, t) / options_.wind_correlation_time_s;
  const auto i = static_cast<std::int64_t>(std::floor(u));
  const double f = u - static_cast<double>(i);
  const std::uint64_t wseed = seed_from_name("mount.wind", seed_);
  auto jitter = [&](std::uint64_t salt) {
    return (1.0 - f) * hashed_normal(wseed + salt, i) + f * hashed_normal(wseed + salt, i + 1);
  };
  // Interpolating white noise lowers its rms to sqrt(2/3); undo that on average.
  const double w = options_.wind_jitter_rms_arcsec / std::sqrt(2.0) * std::sqrt(1.5);
  double d0 = w * jitter(0) + repeat_arcsec_[0], d1 = w * jitter(1) + repeat_arcsec_[1];
  const bool moving_track = tracking_ && target_ && !(slew_ && t < slew_->end);
  if (moving_track) {
    const double el = std::max(0.0, seconds_between(drift_start_, t));
    d0 += drift_rate_arcsec_per_s_ * el * std::cos(drift_direction_rad_);
    d1 += drift_rate_arcsec_per_s_ * el * std::sin(drift_direction_rad_);
    const double ph =
        2.0 * std::numbers::pi * seconds_between(epoch_, t) / options_.periodic_error_period_s;
    d0 += options_.periodic_error_arcsec * std::sin(ph + pe_phase0_);
    d1 += 0.5 * options_.periodic_error_arcsec * std::sin(ph + pe_phase1_);
    const auto walk = random_walk_arcsec(t);
    d0 += walk[0];
    d1 += walk[1];
  }
  const auto gust = gusts_arcsec(t);
  return {core::Angle::from_arcsec(d0 + gust[0]), core::Angle::from_arcsec(d1 + gust[1])};
}

std::array<double, 2> MountSim::random_walk_arcsec(core::TimePoint t) const {
  const double sigma = options_.random_walk_arcsec_per_sqrt_s;
  const double el = seconds_between(drift_start_, t);
  if (!(sigma > 0.0) || !(el > 0.0)) return {0.0, 0.0};
  // One normal step per second of the track, summed lazily; linear within a second.
  const auto i = static_cast<std::size_t>(el);
  const std::uint64_t wseed = seed_from_name("mount.walk", seed_ + track_count_);
  if (walk_.empty()) walk_.push_back({0.0, 0.0});
  while (walk_.size() < i + 2) {
    const auto k = static_cast<std::int64_t>(walk_.size());
    const auto& last = walk_.back();
    walk_.push_back({last[0] + sigma * hashed_normal(wseed, 2 * k),
                     last[1] + sigma * hashed_normal(wseed, 2 * k + 1)});
  }
  const double f = el - static_cast<double>(i);
  return {(1 - f) * walk_[i][0] + f * walk_[i + 1][0], (1 - f) * walk_[i][1] + f * walk_[i + 1][1]};
}

std::array<double, 2> MountSim::gusts_arcsec(core::TimePoint t) const {
  if (!std::isfinite(gust_threshold_)) return {0.0, 0.0};
  // A gust may start in any whole second; those started within the last duration push now.
  const double now_s = seconds_between(epoch_, t);
  const double dur = options_.gust_duration_s;
  const std::uint64_t gseed = seed_from_name("mount.gust", seed_);
  std::array<double, 2> d{0.0, 0.0};
  const auto first = static_cast<std::int64_t>(std::floor(now_s - dur));
  for (auto k = std::max<std::int64_t>(first, 0); k <= static_cast<std::int64_t>(now_s); ++k) {
    if (hashed_normal(gseed, 3 * k) <= gust_threshold_) continue;
    const double u = (now_s - static_cast<double>(k)) / dur;
    if (u < 0.0 || u > 1.0) continue;
    const double size = options_.gust_amplitude_arcsec *
                        (1.0 + 0.5 * std::erf(hashed_normal(gseed, 3 * k + 1) / std::sqrt(2.0)));
    const double dir = std::numbers::pi * std::erf(hashed_normal(gseed, 3 * k + 2));
    const double profile = std::pow(std::sin(std::numbers::pi * u), 2);
    d[0] += size * profile * std::cos(dir);
    d[1] += size * profile * std::sin(dir);
  }
  return d;
}

void MountSim::begin_settle(core::TimePoint at, double amplitude_arcsec) {
  settle_start_ = at;
  settle_amplitude_arcsec_ = amplitude_arcsec;
  Rng rng(seed_from_name("mount.settle", seed_ + slew_count_));
  settle_phase0_ = 2.0 * std::numbers::pi * rng.uniform();
  settle_phase1_ = 2.0 * std::numbers::pi * rng.uniform();
}

void MountSim::start_slew(
    const SiderostatAxes& from,
    const std::function<core::Result<SiderostatAxes>(core::TimePoint)>& to_fn) {
  const core::TimePoint now = clock_->now();
  Slew s;
  s.start = now;
  s.from = from;
  s.to = s.from;
  double duration = 0.0;
  const double vmax = options_.max_velocity_deg_per_s, amax = options_.acceleration_deg_per_s2;
  // Aim at where the target will be on arrival (three fixed-point steps: < 0.01" left).
  for (int i = 0; i < 3; ++i) {
    auto to = to_fn(now + seconds(duration));
    if (!to) break;
    s.to = *to;
    duration = std::max(trapezoid_duration((s.to.axis0 - s.from.axis0).deg(), vmax, amax),
                        trapezoid_duration((s.to.axis1 - s.from.axis1).deg(), vmax, amax));
  }
  s.end = now + seconds(duration);
  slew_ = s;
  // A refitted model takes over at a slew: the track in progress keeps its axes.
  applied_terms_ =
      model_fit_ ? std::optional<control::PointingTerms>(model_fit_->terms) : std::nullopt;
  applied_delta_t_ = model_fit_ ? control::delta_t_degc(*model_fit_, bench_temperature(now)) : 0.0;
  ++slew_count_;
  begin_settle(s.end, duration > 0.0 ? options_.settle_amplitude_arcsec : 0.0);
  drift_start_ = s.end;
  new_track();
  Rng rng(seed_from_name("mount.drift", seed_ + slew_count_));
  drift_direction_rad_ = 2.0 * std::numbers::pi * rng.uniform();
  Rng repeat(seed_from_name("mount.repeatability", seed_ + slew_count_));
  for (double& e : repeat_arcsec_) e = options_.pointing_repeatability_arcsec * repeat.normal();
}

core::Status MountSim::goto_ra_dec_j2000(core::SkyPosition target) {
  if (auto s = check_ready(); !s) return s;
  if (!(std::abs(target.dec.deg()) <= 90.0))
    return invalid("target Dec (deg)", target.dec.deg(), "must be in [-90, 90]");
  if (!std::isfinite(target.ra.deg()))
    return invalid("target RA (deg)", target.ra.deg(), "must be finite");
  target.ra = target.ra.wrap_0_360();
  auto ctx = context(clock_->now());
  if (!ctx) return tl::unexpected(ctx.error());
  auto place = ctx->icrs_to_observed(core::IcrsStar{target.ra, target.dec});
  if (!place) return tl::unexpected(place.error());
  if (place->alt.deg() < options_.min_altitude_deg)
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("target RA {:.4f} h Dec {:.4f} deg is at altitude {:.2f} deg, "
                                  "below the {} deg limit",
                                  target.ra.hours(), target.dec.deg(), place->alt.deg(),
                                  options_.min_altitude_deg));
  auto axes = siderostat_.axes_for(optics::direction_from_altaz(place->az, place->alt));
  if (!axes) return tl::unexpected(axes.error());
  if (auto s = check_reachable(*axes); !s) return s;
  // Commit: the earlier target and offsets are gone.
  const SiderostatAxes from = base_axes(clock_->now());
  target_ = target;
  tracking_ = true;
  clear_offsets();
  fixed_ = from;
  slew_.reset();
  start_slew(from, [this](core::TimePoint t) { return target_axes(t); });
  return core::ok();
}

core::Status MountSim::goto_alt_az(core::Angle altitude, core::Angle azimuth) {
  if (auto s = check_ready(); !s) return s;
  if (!(std::abs(altitude.deg()) <= 90.0))
    return invalid("target altitude (deg)", altitude.deg(), "must be in [-90, 90]");
  if (!std::isfinite(azimuth.deg()))
    return invalid("target azimuth (deg)", azimuth.deg(), "must be finite");
  if (altitude.deg() < options_.min_fixed_altitude_deg)
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("altitude {:.2f} deg is below the {} deg limit of fixed "
                                  "alt/az positions (min_fixed_altitude_deg)",
                                  altitude.deg(), options_.min_fixed_altitude_deg));
  auto axes = siderostat_.axes_for(optics::direction_from_altaz(azimuth, altitude));
  if (!axes) return tl::unexpected(axes.error());
  if (auto s = check_reachable(*axes); !s) return s;
  const SiderostatAxes to = *axes;
  const SiderostatAxes from = base_axes(clock_->now());
  tracking_ = false;
  clear_offsets();
  start_slew(from, [to](core::TimePoint) { return core::Result<SiderostatAxes>(to); });
  fixed_ = to;
  return core::ok();
}

core::Status MountSim::offset_add_arcsec(double ra_arcsec, double dec_arcsec, double axis0_arcsec,
                                         double axis1_arcsec) {
  if (auto s = check_ready(); !s) return s;
  for (double v : {ra_arcsec, dec_arcsec, axis0_arcsec, axis1_arcsec})
    if (!std::isfinite(v)) return invalid("offset (arcsec)", v, "must be finite");
  if ((ra_arcsec != 0.0 || dec_arcsec != 0.0) && !(tracking_ && target_))
    return core::fail(core::ErrorCode::kUnavailable,
                      "an RA/Dec offset needs a tracked RA/Dec target (use axis offsets)");
  const double magnitude =
      std::hypot(std::hypot(ra_arcsec, dec_arcsec), std::hypot(axis0_arcsec, axis1_arcsec));
  if (magnitude > 3600.0)
    return core::fail(
        core::ErrorCode::kOutOfRange,
        fmt::format("offset of {:.1f} arcsec exceeds 3600 arcsec; slew instead", magnitude));
  const core::TimePoint now = clock_->now();
  off_ra_ += ra_arcsec;
  off_dec_ += dec_arcsec;
  off_axis0_ += axis0_arcsec;
  off_axis1_ += axis1_arcsec;
  const std::array<double, 4> asked{ra_arcsec, dec_arcsec, axis0_arcsec, axis1_arcsec};
  for (std::size_t i = 0; i < asked.size(); ++i) {
    if (asked[i] == 0.0) continue;
    const int dir = asked[i] > 0.0 ? 1 : -1;
    double moved = asked[i] * (1.0 + offset_scale_[i]);
    if (offset_direction_[i] != 0 && dir != offset_direction_[i])
      moved -= dir * std::min(std::abs(moved), options_.offset_backlash_arcsec);
    offset_direction_[i] = dir;
    // The axis lands on an encoder step: the error is where it lands minus where it was sent.
    double landed = asked[i] + offset_error_[i] + (moved - asked[i]);
    if (options_.encoder_step_arcsec > 0.0)
      landed = options_.encoder_step_arcsec * std::round(landed / options_.encoder_step_arcsec);
    offset_error_[i] = landed - asked[i];
  }
  if (!(slew_ && now < slew_->end)) {
    // A small step: the servo error starts at a fraction of it and settles as after a slew.
    const double amp = std::clamp(0.25 * magnitude, 0.3, options_.settle_amplitude_arcsec);
    ++slew_count_;
    begin_settle(now, std::max(amp, servo_envelope_arcsec(now)));
  }
  return core::ok();
}

void MountSim::new_track() {
  ++track_count_;
  walk_.clear();
}

void MountSim::clear_offsets() {
  off_ra_ = off_dec_ = off_axis0_ = off_axis1_ = 0.0;
  offset_error_ = {};
}

core::Status MountSim::offset_reset() {
  if (auto s = check_ready(); !s) return s;
  clear_offsets();
  return core::ok();
}

void MountSim::freeze(core::TimePoint t) {
  fixed_ = base_axes(t);
  clear_offsets();
  const bool was_slewing = slew_ && t < slew_->end;
  slew_.reset();
  tracking_ = false;
  if (was_slewing) begin_settle(t, options_.settle_amplitude_arcsec);
}

core::Status MountSim::set_tracking(bool on) {
  if (auto s = check_ready(); !s) return s;
  const core::TimePoint now = clock_->now();
  if (!on) {
    if (tracking_) freeze(now);
    return core::ok();
  }
  if (tracking_) return core::ok();
  // PWI4 tracking_on: track the sky position the mount points at now.
  auto ctx = context(now);
  if (!ctx) return tl::unexpected(ctx.error());
  const optics::AltAz aa = optics::altaz_from_direction(reported_direction(now));
  auto icrs = ctx->observed_to_icrs(core::AzAlt{aa.azimuth, aa.altitude});
  if (!icrs) return tl::unexpected(icrs.error());
  fixed_ = base_axes(now);
  target_ = *icrs;
  clear_offsets();
  slew_.reset();
  tracking_ = true;
  drift_start_ = now;
  new_track();
  return core::ok();
}

core::Status MountSim::park() {
  if (auto s = check_ready(); !s) return s;
  auto axes = siderostat_.axes_for(
      optics::direction_from_altaz(core::Angle::from_deg(options_.park_azimuth_deg),
                                   core::Angle::from_deg(options_.park_altitude_deg)));
  if (!axes) return tl::unexpected(axes.error());
  const SiderostatAxes to = *axes;
  const SiderostatAxes from = base_axes(clock_->now());
  tracking_ = false;
  clear_offsets();
  start_slew(from, [to](core::TimePoint) { return core::Result<SiderostatAxes>(to); });
  fixed_ = to;
  return core::ok();
}

core::Status MountSim::find_home() {
  if (auto s = check_ready(); !s) return s;
  const SiderostatAxes to{core::Angle::from_deg(options_.home_axis0_deg),
                          core::Angle::from_deg(options_.home_axis1_deg)};
  const SiderostatAxes from = base_axes(clock_->now());
  tracking_ = false;
  clear_offsets();
  start_slew(from, [to](core::TimePoint) { return core::Result<SiderostatAxes>(to); });
  fixed_ = to;
  return core::ok();
}

core::Status MountSim::stop() {
  freeze(clock_->now());
  return core::ok();
}

core::Status MountSim::set_connected(bool connected) {
  if (!connected) freeze(clock_->now());
  connected_ = connected;
  return core::ok();
}

core::Status MountSim::set_enabled(bool enabled) {
  if (!connected_)
    return core::fail(core::ErrorCode::kUnavailable,
                      "mount is not connected (PwiActorMountNotConnected)");
  if (!enabled) freeze(clock_->now());
  enabled_ = enabled;
  return core::ok();
}

void MountSim::set_pointing_correction(PointingCorrection correction) {
  correction_ = std::move(correction);
}

bool MountSim::is_slewing() const {
  return slew_ && clock_->now() < slew_->end;
}

std::optional<core::TimePoint> MountSim::motion_end() const {
  if (!is_slewing()) return std::nullopt;
  return slew_->end;
}

std::optional<core::TimePoint> MountSim::settled_at(double axis_error_arcsec) const {
  const double floor = options_.servo_floor_rms_arcsec;
  if (!(axis_error_arcsec > floor)) return std::nullopt;
  const core::TimePoint now = clock_->now();
  const double a = settle_amplitude_arcsec_ / std::sqrt(2.0);
  if (a + floor < axis_error_arcsec) return std::max(now, settle_start_);
  const double tau = options_.settle_time_constant_s * std::log(a / (axis_error_arcsec - floor));
  return std::max(now, settle_start_ + seconds(tau));
}

optics::Vector3 MountSim::reported_direction(core::TimePoint t) const {
  const SiderostatAxes base = base_axes(t), servo = servo_error(t);
  return siderostat_.direction_for({base.axis0 + servo.axis0, base.axis1 + servo.axis1});
}

SiderostatAxes MountSim::true_motor_axes(core::TimePoint t) const {
  SiderostatAxes base = through_model(base_axes(t, true));
  if (correction_) base = correction_(base);
  const SiderostatAxes servo = servo_error(t), d = drift(t);
  // Drift is a sky displacement: an axis0 turn moves the beam by cos(axis1) of it.
  const double c1 = std::max(0.05, base.axis1.cos());
  return {base.axis0 + servo.axis0 + d.axis0 / c1, base.axis1 + servo.axis1 + d.axis1};
}

optics::Vector3 MountSim::true_direction(core::TimePoint t) const {
  return trace(options_.geometry, misalignment_, true_motor_axes(t), thermal_delta(t)).sky;
}

void MountSim::set_temperature_source(std::function<double(core::TimePoint)> bench_degc) {
  temperature_ = std::move(bench_degc);
}

double MountSim::bench_temperature(core::TimePoint t) const {
  return temperature_ ? temperature_(t) : std::nan("");
}

double MountSim::thermal_delta(core::TimePoint t) const {
  const double d = bench_temperature(t) - misalignment_.aligned_degc;
  return std::isfinite(d) ? d : 0.0;
}

core::Result<optics::Matrix2> MountSim::true_sky_to_focal_plane(core::TimePoint t) const {
  const TrueOptics o =
      trace(options_.geometry, misalignment_, true_motor_axes(t), thermal_delta(t));
  const Vector3 pole = optics::north_celestial_pole(site_.latitude);
  if (std::abs(o.sky.dot(pole)) > 1.0 - 1e-12)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "the field orientation is undefined at the celestial pole itself");
  return true_map(options_.geometry, o, site_.latitude);
}

MountStatus MountSim::status() const {
  const core::TimePoint now = clock_->now();
  MountStatus s;
  s.timestamp = now;
  s.is_connected = connected_;
  s.is_slewing = is_slewing();
  s.is_tracking = tracking_ && target_.has_value();
  s.target_j2000 = target_;
  const SiderostatAxes base = base_axes(now), servo = servo_error(now);
  const SiderostatAxes reported{base.axis0 + servo.axis0, base.axis1 + servo.axis1};
  // The encoders read where the model sent the motors; the sky position is the model's (the
  // target's), as PWI4 reports them.
  const SiderostatAxes motor = through_model(base);
  const SiderostatAxes mech =
      siderostat_.to_mechanical({motor.axis0 + servo.axis0, motor.axis1 + servo.axis1});
  const double env = servo_envelope_arcsec(now);
  const double rms = s.is_slewing ? options_.settle_amplitude_arcsec
                                  : env / std::sqrt(2.0) + options_.servo_floor_rms_arcsec;
  for (int k = 0; k < 2; ++k) {
    MountAxisStatus& a = k == 0 ? s.axis0 : s.axis1;
    a.is_enabled = enabled_;
    a.position = k == 0 ? mech.axis0 : mech.axis1;
    a.rms_error_arcsec = rms;
    a.servo_error_arcsec = std::abs((k == 0 ? servo.axis0 : servo.axis1).arcsec());
    a.position_timestamp = now;
    if (s.is_slewing)
      a.dist_to_target_arcsec = std::abs(k == 0 ? (slew_->to.axis0 - base.axis0).arcsec()
                                                : (slew_->to.axis1 - base.axis1).arcsec());
  }
  s.offset_ra_arcsec = off_ra_;
  s.offset_dec_arcsec = off_dec_;
  s.offset_axis0_arcsec = off_axis0_;
  s.offset_axis1_arcsec = off_axis1_;

  const Vector3 dir = siderostat_.direction_for(reported);
  const optics::AltAz aa = optics::altaz_from_direction(dir);
  s.altitude = aa.altitude;
  s.azimuth = aa.azimuth;
  if (auto ctx = context(now)) {
    if (auto icrs = ctx->observed_to_icrs(core::AzAlt{aa.azimuth, aa.altitude})) {
      s.j2000 = *icrs;
      if (auto place = ctx->icrs_to_observed(core::IcrsStar{icrs->ra, icrs->dec}))
        s.apparent = {place->ra_app, place->dec_app};
    }
    if (target_) {
      if (auto place = ctx->icrs_to_observed(core::IcrsStar{target_->ra, target_->dec})) {
        const Vector3 td = optics::direction_from_altaz(place->az, place->alt);
        if (auto fo = siderostat_.field_orientation(td, site_.latitude))
          s.field_angle_at_target = fo->pa;
        if (auto rate = siderostat_.field_rotation_rate(td, site_.latitude))
          s.field_angle_rate_deg_per_s = *rate * 180.0 / std::numbers::pi;
      }
    }
  }
  if (auto fo = siderostat_.field_orientation(dir, site_.latitude)) s.field_angle_here = fo->pa;
  s.model_points_total = static_cast<int>(model_points_.size());
  s.model_points_enabled = static_cast<int>(std::count_if(
      model_points_.begin(), model_points_.end(), [](const ModelPoint& p) { return p.enabled; }));
  s.model_rms_arcsec = model_fit_ ? model_fit_->rms_arcsec : 0.0;
  s.model_filename = model_filename_;
  return s;
}

core::Status MountSim::model_add_point(core::SkyPosition actual_j2000) {
  if (auto s = check_ready(); !s) return s;
  if (!(std::abs(actual_j2000.dec.deg()) <= 90.0))
    return invalid("model point Dec (deg)", actual_j2000.dec.deg(), "must be in [-90, 90]");
  if (!std::isfinite(actual_j2000.ra.deg()))
    return invalid("model point RA (deg)", actual_j2000.ra.deg(), "must be finite");
  const core::TimePoint now = clock_->now();
  auto ctx = context(now);
  if (!ctx) return tl::unexpected(ctx.error());
  auto place = ctx->icrs_to_observed(core::IcrsStar{actual_j2000.ra, actual_j2000.dec});
  if (!place) return tl::unexpected(place.error());
  const MountStatus st = status();
  // What the encoders read: the axes the model sent the motors to, and the servo error.
  const SiderostatAxes motor = through_model(base_axes(now, true)), servo = servo_error(now);
  model_points_.push_back(ModelPoint{st.j2000,
                                     {actual_j2000.ra.wrap_0_360(), actual_j2000.dec},
                                     st.altitude,
                                     st.azimuth,
                                     now,
                                     {motor.axis0 + servo.axis0, motor.axis1 + servo.axis1},
                                     optics::direction_from_altaz(place->az, place->alt),
                                     true,
                                     bench_temperature(now)});
  refit_model();
  return core::ok();
}

namespace {
core::Status check_indices(const std::vector<int>& points, std::size_t size) {
  for (int i : points) {
    if (i < 0 || static_cast<std::size_t>(i) >= size)
      return core::fail(core::ErrorCode::kOutOfRange,
                        fmt::format("pointing-model point {} does not exist (the model has {} "
                                    "points, indices 0 to {})",
                                    i, size, static_cast<long>(size) - 1));
  }
  return core::ok();
}
}  // namespace

core::Status MountSim::model_set_enabled(const std::vector<int>& points, bool enabled) {
  if (auto s = check_indices(points, model_points_.size()); !s) return s;
  for (int i : points) model_points_[static_cast<std::size_t>(i)].enabled = enabled;
  refit_model();
  return core::ok();
}

core::Status MountSim::model_delete_points(const std::vector<int>& points) {
  if (auto s = check_indices(points, model_points_.size()); !s) return s;
  std::vector<bool> gone(model_points_.size(), false);
  for (int i : points) gone[static_cast<std::size_t>(i)] = true;
  std::vector<ModelPoint> kept;
  for (std::size_t i = 0; i < model_points_.size(); ++i)
    if (!gone[i]) kept.push_back(model_points_[i]);
  model_points_ = std::move(kept);
  refit_model();
  return core::ok();
}

void MountSim::model_clear() {
  model_points_.clear();
  refit_model();
}

namespace {
constexpr const char* kModelFileHeader =
    "# lvmagp simulated PWI4 pointing model 1: enabled time_ns motor_axis0_deg motor_axis1_deg "
    "actual_east actual_north actual_up reported_ra_deg reported_dec_deg actual_ra_deg "
    "actual_dec_deg altitude_deg azimuth_deg temperature_degc";

std::string model_line(const ModelPoint& p) {
  return fmt::format(
      "{:d} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} "
      "{:.17g} {:.17g} {:.17g} {:.17g}",
      p.enabled ? 1 : 0, p.time.time_since_epoch().count(), p.motor.axis0.deg(),
      p.motor.axis1.deg(), p.actual.x(), p.actual.y(), p.actual.z(), p.reported_j2000.ra.deg(),
      p.reported_j2000.dec.deg(), p.actual_j2000.ra.deg(), p.actual_j2000.dec.deg(),
      p.altitude.deg(), p.azimuth.deg(), p.temperature_degc);
}

// One point of a model file; nullopt when the line is not 14 numbers or not a point.
std::optional<ModelPoint> parse_model_line(const std::string& line) {
  std::istringstream in(line);
  in.imbue(std::locale::classic());
  int enabled = 0;
  long long ns = 0;
  std::array<double, 12> v{};
  std::string temperature;  // "nan" is not read by operator>>
  in >> enabled >> ns;
  for (std::size_t i = 0; i < 11; ++i) in >> v[i];
  in >> temperature;
  std::string rest;
  if (!in || (in >> rest) || (enabled != 0 && enabled != 1)) return std::nullopt;
  char* end = nullptr;
  v[11] = std::strtod(temperature.c_str(), &end);
  if (end == temperature.c_str() || *end != '\0') return std::nullopt;
  const optics::Vector3 actual(v[2], v[3], v[4]);
  if (!std::all_of(v.begin(), v.begin() + 11, [](double x) { return std::isfinite(x); }) ||
      std::abs(actual.norm() - 1.0) > 1e-9 || std::abs(v[6]) > 90.0 || std::abs(v[8]) > 90.0)
    return std::nullopt;
  ModelPoint p;
  p.enabled = enabled == 1;
  p.time = core::TimePoint(core::Duration(ns));
  p.motor = {core::Angle::from_deg(v[0]), core::Angle::from_deg(v[1])};
  p.actual = actual;
  p.reported_j2000 = {core::Angle::from_deg(v[5]), core::Angle::from_deg(v[6])};
  p.actual_j2000 = {core::Angle::from_deg(v[7]), core::Angle::from_deg(v[8])};
  p.altitude = core::Angle::from_deg(v[9]);
  p.azimuth = core::Angle::from_deg(v[10]);
  p.temperature_degc = v[11];
  return p;
}
}  // namespace

core::Status MountSim::model_save(const std::string& path) {
  if (path.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "the pointing-model file name is empty");
  std::ofstream out(path);
  out << kModelFileHeader << "\n";
  for (const ModelPoint& p : model_points_) out << model_line(p) << "\n";
  out.close();
  if (!out)
    return core::fail(core::ErrorCode::kUnavailable,
                      fmt::format("cannot write the pointing model to '{}'", path));
  model_filename_ = path;
  return core::ok();
}

core::Status MountSim::model_load(const std::string& path) {
  if (path.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "the pointing-model file name is empty");
  std::ifstream in(path);
  if (!in)
    return core::fail(core::ErrorCode::kNotFound,
                      fmt::format("cannot read the pointing model '{}'", path));
  std::string line;
  if (!std::getline(in, line) || line != kModelFileHeader)
    return core::fail(core::ErrorCode::kParse,
                      fmt::format("'{}' line 1 is not the header of an lvmagp simulated PWI4 "
                                  "pointing model",
                                  path));
  std::vector<ModelPoint> points;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    auto p = parse_model_line(line);
    if (!p)
      return core::fail(
          core::ErrorCode::kParse,
          fmt::format("'{}' line {} is not a pointing-model point: '{}'", path, n, line));
    points.push_back(*p);
  }
  model_points_ = std::move(points);
  model_filename_ = path;
  refit_model();
  return core::ok();
}

void MountSim::refit_model() {
  std::vector<control::PointingSample> samples;
  for (const ModelPoint& p : model_points_)
    if (p.enabled) samples.push_back({p.motor, p.actual, p.temperature_degc});
  model_error_.clear();
  if (samples.empty()) {
    model_fit_.reset();
    return;
  }
  auto fit = control::fit_pointing_model(siderostat_, samples);
  if (!fit) {
    model_error_ = fit.error().message;  // the previous model stays in use
    return;
  }
  model_fit_ = std::move(*fit);
}

SiderostatAxes MountSim::through_model(const SiderostatAxes& base) const {
  if (!applied_terms_) return base;
  auto a = control::corrected_axes(siderostat_, *applied_terms_, siderostat_.direction_for(base),
                                   applied_delta_t_);
  return a ? *a : base;  // at the singular point the model has nothing to say
}

}  // namespace lvmagp::sim
