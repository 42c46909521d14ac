// sim/truth.hpp: what really happens in the simulated observatory, for tests and the demo report.
//
// DESIGN.md "Truth stays in the simulator": only the report of `lvmagp demo` and the tests may
// include this header; nothing in agp/, control/, astrometry/ or devices/ does. The simulators
// keep their hidden state private and name TruthAccess their friend; these functions read it.
// Directions are unit vectors in the local horizontal frame (x east, y north, z up; observed,
// i.e. refracted, places); the field PA is of the full-frame +y axis, east of north in the
// local sky basis (optics::sky_basis: north towards the celestial pole of date). Reads only;
// not thread-safe (like the simulators). Failures: core::Error.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "optics/siderostat.hpp"
#include "sim/camera_sim.hpp"
#include "sim/focuser_sim.hpp"
#include "sim/kmirror_sim.hpp"
#include "sim/mount_sim.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim {

struct MountTruth {
  optics::Vector3 true_direction;      // where the beam really goes
  optics::Vector3 reported_direction;  // where the encoders and the model say it goes
  core::SkyPosition true_j2000;        // ICRS of the true direction (mount's refraction model)
  core::SkyPosition reported_j2000;
  double pointing_error_arcsec = 0.0;      // angle between the two directions
  optics::SiderostatAxes true_motor_axes;  // geometric angles incl. servo error and drift
};

struct FieldTruth {
  optics::Matrix2 sky_to_full_frame;  // sky (east, north; rad) -> full frame (x, z; rad)
  core::Angle pa;                     // PA of the full-frame +y axis, east of north
  // The same PA in ICRS as the cameras see it (the real weather's refraction turns the field by
  // up to ~0.01 deg as the altitude changes): what a solved WCS of the full frame reports.
  core::Angle sky_pa;
  int parity = 1;
  core::Angle kmirror_true_angle;  // true mechanical K-mirror angle (0 without one)
};

struct TruthAccess {
  static core::Result<MountTruth> mount(const MountSim& mount, core::TimePoint t);
  static optics::Vector3 mount_true_direction(const MountSim& mount, core::TimePoint t);
  // Sky -> focal plane (before the K-mirror) through the true mirrors at the true pointing.
  static core::Result<optics::Matrix2> mount_true_sky_to_focal_plane(const MountSim& mount,
                                                                     core::TimePoint t);
  static const detail::Misalignment& mount_misalignment(const MountSim& mount);

  static double focuser_true_position_dt(const FocuserSim& focuser, core::TimePoint t);
  static double focuser_true_best_focus_dt(const FocuserSim& focuser, double bench_degc);

  // True mechanical angle: motor angle after the lost motion, plus the zero-point error.
  static double kmirror_true_deg(const KMirrorSim& kmirror, core::TimePoint t);

  // The truth of one of the camera's last 16 frames; nullptr if unknown.
  static const detail::CameraFrameTruth* camera_frame(const CameraSim& camera,
                                                      std::uint64_t frame_number);

  // The telescope's true field on the full frame (mount truth + true K-mirror angle).
  static core::Result<FieldTruth> field(SimulatedObservatory& observatory,
                                        std::string_view telescope, core::TimePoint t);
  // What a camera of the observatory would see at t (true and reported pointing, seeing, ...).
  static core::Result<CameraScene> camera_scene(SimulatedObservatory& observatory,
                                                std::string_view telescope, std::string_view camera,
                                                core::TimePoint t);
  // ICRS of the telescope's true beam through the real weather's refraction: the sky at the IFU
  // centre as the cameras see it (MountTruth::true_j2000 takes the mount's own refraction model,
  // 0.1-0.2" off at 50 deg altitude when the night is a degree warmer than that model).
  static core::Result<core::SkyPosition> sky_pointing(SimulatedObservatory& observatory,
                                                      std::string_view telescope,
                                                      core::TimePoint t);
  // True focuser position minus the true best focus at the bench temperature of t.
  static core::Result<double> defocus_dt(SimulatedObservatory& observatory,
                                         std::string_view telescope, core::TimePoint t);
};

// pointing - target on the sky, (east, north) arcsec (RA difference times cos Dec of the target).
std::array<double, 2> pointing_error_arcsec(core::SkyPosition pointing, core::SkyPosition target);

// Timed true errors (east, north arcsec), as a TruthRecorder or the demo's lvm.sim queries take
// them.
using TruthSamples = std::vector<std::pair<core::TimePoint, std::array<double, 2>>>;
struct WindowMean {
  std::array<double, 2> mean{NAN, NAN};  // NaN when count is 0
  int count = 0;
  core::TimePoint first{}, last{};  // the first and last sample taken in the window
};
// The mean of the samples in [t0, t0 + length_s] (an exposure, as the frame saw it).
WindowMean window_mean(const TruthSamples& samples, core::TimePoint t0, double length_s);

// Samples a telescope's true pointing error against a target every interval_s of clock time, so
// an exposure's error can be averaged over it as the frame saw it (the truth has no history: a
// later offset moves it; instantaneous samples carry the wind jitter, ~0.3" rms on sub-second
// scales). The pointing is TruthAccess::sky_pointing: the sky at the IFU centre through the real
// weather's refraction, as the cameras see it. Errors are true pointing - target, (east, north)
// arcsec on the sky. Drive it from the clock's thread; the destructor cancels its timer. Keep the
// observatory alive while it records.
class TruthRecorder {
 public:
  TruthRecorder(core::Clock& clock, SimulatedObservatory& observatory, std::string telescope,
                double interval_s = 0.25);
  ~TruthRecorder();
  TruthRecorder(const TruthRecorder&) = delete;
  TruthRecorder& operator=(const TruthRecorder&) = delete;

  // Records against `target` from now on; nullopt pauses. Earlier samples stay.
  void set_target(std::optional<core::SkyPosition> target);
  const std::optional<core::SkyPosition>& target() const { return target_; }
  // The true error at t (now or later than the last offset: the truth has no history).
  core::Result<std::array<double, 2>> error_at(core::TimePoint t) const;
  // Mean of the samples in [t0, t0 + length_s]; NaN when there are none.
  std::array<double, 2> mean_error(core::TimePoint t0, double length_s) const;
  const TruthSamples& samples() const { return samples_; }

 private:
  void on_sample();
  core::Clock* clock_;
  SimulatedObservatory* observatory_;
  std::string telescope_;
  core::Duration interval_;
  std::optional<core::SkyPosition> target_;
  TruthSamples samples_;
  core::TimerId timer_ = 0;
};

}  // namespace lvmagp::sim
