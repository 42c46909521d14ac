#include "sim/truth.hpp"

#include <Eigen/Dense>

#include "optics/kmirror.hpp"

namespace lvmagp::sim {

namespace {
core::Result<core::SkyPosition> icrs_of(const MountSim& mount, const optics::Vector3& d,
                                        core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  auto ctx = core::ObservationContext::make(*time, mount.site(), mount.options().conditions);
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
  auto tj = icrs_of(mount, m.true_direction, t);
  if (!tj) return tl::unexpected(tj.error());
  auto rj = icrs_of(mount, m.reported_direction, t);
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
  return kmirror.true_at(t) + kmirror.zero_error_deg_;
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
  auto j = (*tel)->mount->true_sky_to_focal_plane(t);
  if (!j) return tl::unexpected(j.error());
  FieldTruth f;
  f.sky_to_full_frame = *j;
  if ((*tel)->kmirror) {
    const double km = kmirror_true_deg(*(*tel)->kmirror, t);
    f.kmirror_true_angle = core::Angle::from_deg(km);
    f.sky_to_full_frame = optics::kmirror_map(core::Angle::from_deg(km)) * *j;
  }
  const optics::FieldOrientation o = optics::orientation_of(f.sky_to_full_frame);
  f.pa = o.pa;
  f.parity = o.parity;
  return f;
}

core::Result<CameraScene> TruthAccess::camera_scene(SimulatedObservatory& observatory,
                                                    std::string_view telescope,
                                                    std::string_view camera, core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  return observatory.scene(**tel, std::string(camera), t);
}

core::Result<double> TruthAccess::defocus_dt(SimulatedObservatory& observatory,
                                             std::string_view telescope, core::TimePoint t) {
  auto tel = observatory.telescope(telescope);
  if (!tel) return tl::unexpected(tel.error());
  const double bench = observatory.weather_at(t).bench_temperature_degc;
  return (*tel)->focuser->true_position_dt(t) - (*tel)->focuser->true_best_focus_dt(bench);
}

}  // namespace lvmagp::sim
