#include "sim/truth.hpp"

#include <chrono>
#include <cmath>

#include <Eigen/Dense>

#include "optics/kmirror.hpp"

namespace lvmagp::sim {

namespace {
core::Result<core::SkyPosition> icrs_of(const MountSim& mount, const optics::Vector3& d,
                                        core::TimePoint t,
                                        const core::ObservingConditions& conditions) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  auto ctx = core::ObservationContext::make(*time, mount.site(), conditions);
  if (!ctx) return tl::unexpected(ctx.error());
  const optics::AltAz aa = optics::altaz_from_direction(d);
  return ctx->observed_to_icrs(core::AzAlt{aa.azimuth, aa.altitude});
}
}  // namespace

core::Result<MountTruth> TruthAccess::mount(const MountSim& mount, core::TimePoint t) {
  MountTruth m;
  m.true_direction = mount.true_direction(t);
  m.reported_direction = mount.reported_direction(t);
  m.true_motor_axes = mount.true_motor_axes(t);
  m.pointing_error_arcsec =
      core::Angle::from_rad(std::atan2(m.true_direction.cross(m.reported_direction).norm(),
                                       m.true_direction.dot(m.reported_direction)))
          .arcsec();
  auto tj = icrs_of(mount, m.true_direction, t, mount.options().conditions);
  if (!tj) return tl::unexpected(tj.error());
  auto rj = icrs_of(mount, m.reported_direction, t, mount.options().conditions);
  if (!rj) return tl::unexpected(rj.error());
  m.true_j2000 = *tj;
  m.reported_j2000 = *rj;
  return m;
}

optics::Vector3 TruthAccess::mount_true_direction(const MountSim& mount, core::TimePoint t) {
  return mount.true_direction(t);
}

core::Result<optics::Matrix2> TruthAccess::mount_true_sky_to_focal_plane(const MountSim& mount,
                                                                         core::TimePoint t) {
  return mount.true_sky_to_focal_plane(t);
}

const detail::Misalignment& TruthAccess::mount_misalignment(const MountSim& mount) {
  return mount.misalignment_;
}

double TruthAccess::focuser_true_position_dt(const FocuserSim& focuser, core::TimePoint t) {
  return focuser.true_position_dt(t);
}

double TruthAccess::focuser_true_best_focus_dt(const FocuserSim& focuser, double bench_degc) {
  return focuser.true_best_focus_dt(bench_degc);
}

double TruthAccess::kmirror_true_deg(const KMirrorSim& kmirror, core::TimePoint t) {
  const double home = kmirror.options_.home_deg;
  return home + (kmirror.true_at(t) - home) * (1.0 + kmirror.gear_error_) + kmirror.zero_error_deg_;
}

const detail::CameraFrameTruth* TruthAccess::camera_frame(const CameraSim& camera,
                                                          std::uint64_t frame_number) {
  auto it = camera.truths_.find(frame_number);
  return it == camera.truths_.end() ? nullptr : &it->second;
}

core::Result<FieldTruth> TruthAccess::field(SimulatedObservatory& observatory,
                                            std::string_view telescope, core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  auto map = observatory.true_field_map(**tel, t);
  if (!map) return tl::unexpected(map.error());
  FieldTruth f;
  f.sky_to_full_frame = *map;
  if ((*tel)->kmirror)
    f.kmirror_true_angle = core::Angle::from_deg(kmirror_true_deg(*(*tel)->kmirror, t));
  const optics::FieldOrientation o = optics::orientation_of(f.sky_to_full_frame);
  f.pa = o.pa;
  f.parity = o.parity;
  // ICRS PA: the beam and a point 1' up the full frame's +y axis, both through the real weather.
  const MountSim& mount = *(*tel)->mount;
  const optics::Vector3 beam = mount.true_direction(t).normalized();
  const double up_rad = core::Angle::from_arcsec(60.0).rad();
  const Eigen::Vector2d en = f.sky_to_full_frame.inverse() * Eigen::Vector2d(0.0, up_rad);
  const optics::SkyBasis basis = optics::sky_basis(beam, mount.site().latitude);
  const optics::Vector3 up = (beam + en.x() * basis.east + en.y() * basis.north).normalized();
  const core::ObservingConditions weather = observatory.weather_at(t).conditions();
  auto c = icrs_of(mount, beam, t, weather);
  if (!c) return tl::unexpected(c.error());
  auto u = icrs_of(mount, up, t, weather);
  if (!u) return tl::unexpected(u.error());
  f.sky_pa = core::position_angle(c->ra, c->dec, u->ra, u->dec);
  return f;
}

core::Result<CameraScene> TruthAccess::camera_scene(SimulatedObservatory& observatory,
                                                    std::string_view telescope,
                                                    std::string_view camera, core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  return observatory.scene(**tel, std::string(camera), t);
}

core::Result<core::SkyPosition> TruthAccess::sky_pointing(SimulatedObservatory& observatory,
                                                          std::string_view telescope,
                                                          core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  const MountSim& mount = *(*tel)->mount;
  auto ifu = observatory.true_ifu_direction(**tel, t);
  if (!ifu) return tl::unexpected(ifu.error());
  return icrs_of(mount, *ifu, t, observatory.weather_at(t).conditions());
}

core::Result<double> TruthAccess::defocus_dt(SimulatedObservatory& observatory,
                                             std::string_view telescope, core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  const double bench = observatory.weather_at(t).bench_temperature_degc;
  return (*tel)->focuser->true_position_dt(t) - (*tel)->focuser->true_best_focus_dt(bench);
}

TruthRecorder::TruthRecorder(core::Clock& clock, SimulatedObservatory& observatory,
                             std::string telescope, double interval_s)
    : clock_(&clock),
      observatory_(&observatory),
      telescope_(std::move(telescope)),
      interval_(std::chrono::duration_cast<core::Duration>(
          std::chrono::duration<double>(interval_s > 0.0 ? interval_s : 0.25))) {}

TruthRecorder::~TruthRecorder() {
  if (timer_ != 0) clock_->cancel(timer_);
}

void TruthRecorder::set_target(std::optional<core::SkyPosition> target) {
  target_ = target;
  if (target_ && timer_ == 0)
    timer_ = clock_->schedule_at(clock_->now() + interval_, [this] { on_sample(); });
}

std::array<double, 2> pointing_error_arcsec(core::SkyPosition pointing, core::SkyPosition target) {
  return {(pointing.ra - target.ra).wrap_pm180().arcsec() * target.dec.cos(),
          (pointing.dec - target.dec).arcsec()};
}

core::Result<std::array<double, 2>> TruthRecorder::error_at(core::TimePoint t) const {
  if (!target_) return core::fail(core::ErrorCode::kNotFound, "truth recorder has no target");
  auto p = TruthAccess::sky_pointing(*observatory_, telescope_, t);
  if (!p) return tl::unexpected(p.error());
  return pointing_error_arcsec(*p, *target_);
}

void TruthRecorder::on_sample() {
  timer_ = 0;
  if (!target_) return;
  const core::TimePoint now = clock_->now();
  if (auto e = error_at(now)) samples_.emplace_back(now, *e);
  timer_ = clock_->schedule_at(now + interval_, [this] { on_sample(); });
}

WindowMean window_mean(const TruthSamples& samples, core::TimePoint t0, double length_s) {
  const core::TimePoint t1 =
      t0 + std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(length_s));
  std::array<double, 2> sum{0.0, 0.0};
  WindowMean out;
  for (const auto& [t, v] : samples)
    if (t >= t0 && t <= t1) {
      sum[0] += v[0];
      sum[1] += v[1];
      if (out.count++ == 0) out.first = t;
      out.last = t;
    }
  if (out.count > 0) out.mean = {sum[0] / out.count, sum[1] / out.count};
  return out;
}

std::array<double, 2> TruthRecorder::mean_error(core::TimePoint t0, double length_s) const {
  return window_mean(samples_, t0, length_s).mean;
}

}  // namespace lvmagp::sim
