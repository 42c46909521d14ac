// devices/mount.hpp: a telescope mount (the LVM siderostat driven by PWI4) as the guider sees it.
//
// Positions are what the mount REPORTS (encoders through its pointing model), never the truth.
// goto_*() return when the slew has ended (the axes may still be settling: offset() and
// wait_settled() wait on the axis RMS error, as lvmpwi's offset does). Targets below the
// altitude limit, Dec outside [-90, 90] or beyond an axis limit fail with kOutOfRange and the
// mount keeps doing what it did. Offsets are in arcsec: ra on the sky (towards east, i.e. already
// multiplied by cos Dec), dec towards north, axis0/axis1 along the mount's mechanical axes.
#pragma once

#include <string>
#include <vector>

#include "core/angle.hpp"
#include "core/time.hpp"
#include "devices/async.hpp"

namespace lvmagp::devices {

struct MountAxisState {
  bool enabled = false;
  double position_deg = 0.0;      // mechanical
  double rms_error_arcsec = 0.0;  // servo RMS error (settle indicator)
  double dist_to_target_arcsec = 0.0;
};

// PWI4's mount.model block (lvmpwi's `model` keyword). A mount with a model applies it to every
// slew; rms_error_arcsec is the model's rms over its enabled points (0 without a model).
struct PointingModelState {
  std::string filename;
  int num_points_total = 0;
  int num_points_enabled = 0;
  double rms_error_arcsec = 0.0;
};

struct MountState {
  core::TimePoint timestamp{};
  bool connected = false;
  bool slewing = false;
  bool tracking = false;
  core::SkyPosition j2000;  // reported ICRS position
  core::Angle altitude;     // observed
  core::Angle azimuth;
  // PA (east of north) of the focal-plane +y axis before any K-mirror, at the reported position,
  // and its rate for the tracked target (PWI4's field_angle_here / _rate_at_target).
  core::Angle field_angle;
  double field_angle_rate_deg_per_s = 0.0;
  MountAxisState axis0, axis1;
  // Offsets accumulated since the last goto, arcsec.
  double offset_ra_arcsec = 0.0, offset_dec_arcsec = 0.0;
  double offset_axis0_arcsec = 0.0, offset_axis1_arcsec = 0.0;
  PointingModelState model;
};

struct MountOffset {
  // Added to the current offsets, arcsec. 0 = no change on that axis.
  double ra_arcsec = 0.0;
  double dec_arcsec = 0.0;
  double axis0_arcsec = 0.0;
  double axis1_arcsec = 0.0;
  // Wait until both axes' rms_error_arcsec < this, arcsec. Default 0.4 (lvmpwi).
  double axis_error_arcsec = 0.4;
  // Give up waiting after this many seconds (the offset stays applied; the call still succeeds,
  // as lvmpwi's "Timed out applying offset." warning does). Default 30.
  double timeout_s = 30.0;
};

class Mount {
 public:
  virtual ~Mount() = default;
  virtual Async<MountState> status() = 0;
  virtual AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) = 0;
  virtual AsyncStatus goto_alt_az(core::Angle altitude, core::Angle azimuth) = 0;
  virtual AsyncStatus offset(const MountOffset& offset) = 0;
  // Waits until both axes' RMS error is below `axis_error_arcsec` (or `timeout_s`: kTimeout).
  virtual AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) = 0;
  virtual AsyncStatus set_tracking(bool on) = 0;
  virtual AsyncStatus park() = 0;
  virtual AsyncStatus stop() = 0;
  // Pointing-model points (lvmpwi modelAddPoint / modelEnablePoint / modelDisablePoint): adds
  // the current pointing as the J2000 place `actual`, or flags 0-based points; returns the
  // model after the change. An unknown index fails with kOutOfRange and nothing changes. Drivers
  // without a model: kUnavailable.
  virtual Async<PointingModelState> model_add_point(core::SkyPosition actual) {
    (void)actual;
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
  virtual Async<PointingModelState> model_set_enabled(std::vector<int> points, bool enabled) {
    (void)points;
    (void)enabled;
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
  // lvmpwi modelDeletePoint POINTS... (0-based; the later points move down) and
  // modelClearPoints. Same errors as model_set_enabled.
  virtual Async<PointingModelState> model_delete_points(std::vector<int> points) {
    (void)points;
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
  virtual Async<PointingModelState> model_clear() {
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
  // lvmpwi modelSave FILENAME / modelLoad FILENAME: the model's points to or from a file the
  // mount keeps (PWI4: a path on its own machine); a load makes it the model in use. A file
  // that cannot be written or read fails naming it and the model in use stays.
  virtual Async<PointingModelState> model_save(std::string filename) {
    (void)filename;
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
  virtual Async<PointingModelState> model_load(std::string filename) {
    (void)filename;
    co_return core::fail(core::ErrorCode::kUnavailable,
                         "this mount driver keeps no pointing-model points");
  }
};

}  // namespace lvmagp::devices
