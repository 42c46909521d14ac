// sim/mount_sim.hpp: a simulated LVM siderostat mount (PlaneWave L-350 under PWI4, alt-alt).
//
// Commands follow PWI4/lvmpwi (reference/lvm-software.md §4.1): goto RA/Dec J2000 (which starts
// tracking), goto alt/az, offsets (ra, dec, axis0, axis1 add_arcsec), tracking on/off, park,
// find home, stop, connect/enable. Kinematics are optics/siderostat.hpp's; a slew moves each axis
// with a trapezoidal velocity profile (velocity and acceleration limits), then the servo error
// decays (ringing exponential; rms_error_arcsec is its envelope), then the mount tracks the
// target's observed place (core/observed.hpp: refraction from MountOptions::conditions).
// Everything is a function of the injected clock's now(): commands return at once, motion ends
// at motion_end(), and the mount owns no timers or threads. Angles are core::Angle; axis angles
// are PWI4 mechanical readings (geometric + SiderostatGeometry offsets).
// Truth: the reported position is what the encoders and the pointing model say; the sky the
// beam really reaches differs by a hidden, seeded misalignment (polar-axis tilt, axis
// non-orthogonality, telescope optical-axis misalignment, mirror mounting tilts, encoder zero
// points, mirror flexure varying with the axis angles as in the paper's FEA), scaled so the
// blind-pointing error has the configured rms and maximum (few arcmin, <= 10'), plus, while
// tracking, a slow drift, periodic error and wind jitter (default 34" rms over 7 min, paper
// Sec. 5.3). Only sim/truth.hpp reads it. Errors (state unchanged): kInvalidArgument (Dec
// outside [-90, 90], non-finite numbers), kOutOfRange (below the altitude limits, beyond the
// axis limits, the siderostat's singular point), kUnavailable (not connected / axes disabled).
// Not thread-safe: drive it from the clock's thread. No exceptions.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "control/pointing_model.hpp"
#include "core/angle.hpp"
#include "core/clock.hpp"
#include "core/observed.hpp"
#include "core/result.hpp"
#include "core/site.hpp"
#include "optics/siderostat.hpp"

namespace lvmagp::sim {

struct MountOptions {
  // Siderostat geometry (polar axis north at LCO, mechanical offsets 0).
  optics::SiderostatGeometry geometry;
  // Refraction model the mount computes observed places with (PWI4 has its own fixed one).
  // Default: the standard atmosphere at LCO's height.
  core::ObservingConditions conditions;
  // RA/Dec targets (tracked sky) below this observed altitude are refused. Default 20 deg.
  double min_altitude_deg = 20.0;
  // Fixed alt/az positions (gotoAltAzJ2000) below this altitude are refused. Default -65 deg:
  // the siderostat's mirrors do point below the horizon and lvmpwi/PWI4 set no altitude limit
  // (only the axis limits), and gort's named positions go there: park alt -60 az 90, the sci and
  // skye selfie alt -16.4 az 272 (lvmgort etc/lvmgort.yml named_positions); 5 deg of margin.
  double min_fixed_altitude_deg = -65.0;
  // |axis1| (mechanical) limit, deg. Default 67.5 (PWI4.cfg Axis1 limits).
  double axis1_limit_deg = 67.5;
  // Per-axis slew limits. Defaults 5 deg/s and 2 deg/s^2 (a 90 deg slew takes ~20 s).
  double max_velocity_deg_per_s = 5.0;
  double acceleration_deg_per_s2 = 2.0;
  // Servo error when a slew ends, arcsec per axis; it decays as exp(-t / settle_time_constant_s)
  // ringing at settle_ringing_period_s. Defaults 30", 2 s, 1.5 s: below lvmpwi's 0.4" axis_error
  // about 9 s after the slew.
  double settle_amplitude_arcsec = 30.0;
  double settle_time_constant_s = 2.0;
  double settle_ringing_period_s = 1.5;
  // rms_error_arcsec reported while tracking settled. Default 0.05.
  double servo_floor_rms_arcsec = 0.05;
  // Blind pointing: rms over the sky of |true - reported|, arcmin, and its maximum. Defaults 4'
  // and 10' (the paper's proto-model left 9' rms after PointXP; LVM at LCO does better).
  // 0 switches the misalignment off.
  double blind_pointing_rms_arcmin = 4.0;
  double blind_pointing_max_arcmin = 10.0;
  // Non-repeatable pointing: each slew lands off by a fresh offset of this rms per axis, arcsec
  // (what no pointing model removes: bearing and encoder noise, mirror settling). Default 0;
  // lco 2.
  double pointing_repeatability_arcsec = 0.0;
  // The telescope's optical axis tilts with the bench temperature (bench and pier bending as they
  // cool): this many arcsec per deg C away from the temperature it was aligned at (hidden, drawn
  // from the seed in 5-15 deg C), in a seeded direction. Needs a temperature source
  // (set_temperature_source). Default 0; lco 3.
  double thermal_tilt_arcsec_per_degc = 0.0;
  // Unguided drift: rms displacement of the true pointing from where a track started, over
  // drift_window_s. Default 34" over 420 s (paper Sec. 5.3: 13 px in 7 minutes). Made of a
  // linear drift in a seeded direction per slew, periodic error and wind jitter below (the
  // linear part takes what the other two leave of the total).
  double drift_rms_arcsec = 34.0;
  double drift_window_s = 420.0;
  // Periodic error amplitude (axis0; half on axis1), arcsec, and period, s. Defaults 2", 300 s.
  double periodic_error_arcsec = 2.0;
  double periodic_error_period_s = 300.0;
  // Wind jitter rms, arcsec, and correlation time, s. Defaults 0.3", 0.5 s.
  double wind_jitter_rms_arcsec = 0.3;
  double wind_correlation_time_s = 0.5;
  // Random walk of the true pointing on top of the drift above, arcsec per sqrt(s) on each axis,
  // restarting at each slew. Default 0; lco 0.03 (a 15-minute track wanders ~0.9").
  double random_walk_arcsec_per_sqrt_s = 0.0;
  // Wind gusts: bursts that push the beam by gust_amplitude_arcsec (each 0.5-1.5x of it, in a
  // random direction) over gust_duration_s (a sin^2 profile), starting gust_rate_per_hour on
  // average (Poisson). Default rate 0; lco 20 per hour, 1.5", 3 s.
  double gust_rate_per_hour = 0.0;
  double gust_amplitude_arcsec = 1.5;
  double gust_duration_s = 3.0;
  // Offset execution: each coordinate of an offset moves (1 + e) times what was asked, e drawn
  // per mount and coordinate in +-offset_scale_error_max; it loses offset_backlash_arcsec when
  // its direction reverses; it lands on a multiple of encoder_step_arcsec. The status reports the
  // offsets asked for. Defaults 0; lco 0.005, 0.3", 0.02".
  double offset_scale_error_max = 0.0;
  double offset_backlash_arcsec = 0.0;
  double encoder_step_arcsec = 0.0;
  // Home and park positions, geometric axis angles, deg: home at the zenith (0, 0); park as
  // PWI4 at LVM, alt 30 az 180 (axes computed from it).
  double home_axis0_deg = 0.0;
  double home_axis1_deg = 0.0;
  double park_altitude_deg = 30.0;
  double park_azimuth_deg = 180.0;
  // Start-up state: connected and enabled (a simulator ready to go; gort's setConnected /
  // setEnabled / findHome still work).
  bool start_connected = true;
  bool start_enabled = true;

  core::Status validate() const;
};

// A PWI4-style status snapshot: what lvmpwi's status command reports (reported, not true).
struct MountAxisStatus {
  bool is_enabled = true;
  core::Angle position;  // mechanical
  double rms_error_arcsec = 0.0;
  double servo_error_arcsec = 0.0;
  double dist_to_target_arcsec = 0.0;
  core::TimePoint position_timestamp{};
};

struct MountStatus {
  core::TimePoint timestamp{};
  bool is_connected = true;
  bool is_slewing = false;
  bool is_tracking = false;
  core::SkyPosition j2000;     // reported ICRS (ra_j2000_hours, dec_j2000_degs)
  core::SkyPosition apparent;  // geocentric apparent, equinox-based
  core::Angle altitude;        // observed, refracted
  core::Angle azimuth;
  std::optional<core::SkyPosition> target_j2000;
  // Field angle (PA of the focal-plane +y axis before the K-mirror) at the reported position and
  // at the target, and its rate for a tracked target (optics field_rotation_rate).
  core::Angle field_angle_here;
  core::Angle field_angle_at_target;
  double field_angle_rate_deg_per_s = 0.0;
  MountAxisStatus axis0, axis1;
  // Accumulated offsets, arcsec (ra: on-sky towards east).
  double offset_ra_arcsec = 0.0, offset_dec_arcsec = 0.0;
  double offset_axis0_arcsec = 0.0, offset_axis1_arcsec = 0.0;
  // Pointing-model points kept (PWI4's mount.model.num_points_total / _enabled), and the rms
  // of the model in use over its points, arcsec (0 without a model).
  int model_points_total = 0;
  int model_points_enabled = 0;
  double model_rms_arcsec = 0.0;
  std::string model_filename;  // the last file saved or loaded (PWI4's mount.model.filename)
};

// One pointing-model calibration point (PWI4 /mount/model/add_point): where the mount reported
// it pointed, the J2000 place it was told it saw there, and what the fit takes from them: the
// geometric axes the motors were at (after the model then in use) and the observed direction of
// the actual place at that time.
struct ModelPoint {
  core::SkyPosition reported_j2000;
  core::SkyPosition actual_j2000;
  core::Angle altitude, azimuth;  // reported, at the time of the point
  core::TimePoint time{};
  optics::SiderostatAxes motor;  // geometric
  optics::Vector3 actual{0.0, 0.0, 1.0};
  bool enabled = true;
  double temperature_degc = std::nan("");  // what the mount's sensor read (NaN: no sensor)
};

// A correction applied to commanded (geometric) axis angles before they reach the motors: the
// pointing-model hook. Identity by default. Reported positions are the uncorrected ones, as
// PWI4 reports the model-corrected sky position.
using PointingCorrection = std::function<optics::SiderostatAxes(const optics::SiderostatAxes&)>;

namespace detail {
// The hidden mechanical truth of one mount (radians), drawn from the seed.
struct Misalignment {
  double polar_tilt_up = 0, polar_tilt_side = 0;  // polar axis azimuth / elevation error
  double non_orthogonality = 0;                   // axis1 component along the polar axis
  double collimation_a = 0, collimation_b = 0;    // telescope optical axis vs. polar axis
  double m1_tilt_a = 0, m1_tilt_b = 0, m2_tilt_a = 0, m2_tilt_b = 0;      // mirror mounting
  double zero0 = 0, zero1 = 0;                                            // encoder zero points
  double m1_flex = 0, m1_flex_phase = 0, m2_flex = 0, m2_flex_phase = 0;  // flexure
  double thermal_a = 0, thermal_b = 0;  // collimation_a / _b per deg C from aligned_degc
  double aligned_degc = 10.0;
  Misalignment scaled(double k) const;
};
}  // namespace detail

class MountSim {
 public:
  static core::Result<MountSim> create(const MountOptions& options, const core::Site& site,
                                       core::Clock& clock, std::uint64_t seed);

  // lvmpwi gotoRaDecJ2000: slews and then tracks; resets the offsets.
  core::Status goto_ra_dec_j2000(core::SkyPosition target);
  // lvmpwi gotoAltAzJ2000: slews to a fixed observed alt/az, tracking off.
  core::Status goto_alt_az(core::Angle altitude, core::Angle azimuth);
  // lvmpwi offset --ra/--dec/--axis0/--axis1_add_arcsec (ra on-sky towards east).
  core::Status offset_add_arcsec(double ra_arcsec, double dec_arcsec, double axis0_arcsec,
                                 double axis1_arcsec);
  core::Status offset_reset();
  core::Status set_tracking(bool on);
  core::Status park();
  core::Status find_home();
  core::Status stop();
  core::Status set_connected(bool connected);
  core::Status set_enabled(bool enabled);

  void set_pointing_correction(PointingCorrection correction);
  // The bench temperature at an instant, deg C: it bends the optics (thermal_tilt_arcsec_per_degc)
  // and is what the mount's own sensor reads for its model (a point's temperature, and the
  // model's temperature terms at each slew). Without one there is no thermal tilt and the model
  // points have no temperature.
  void set_temperature_source(std::function<double(core::TimePoint)> bench_degc);

  // The mount's own pointing model, as PWI4 keeps one: after every change of the points the
  // enabled ones are fitted (control/pointing_model.hpp) and, when the fit succeeds, every slew
  // from then on and its track go through it (the motors turn to the corrected axes; the
  // reported position stays the target's). A track in progress keeps the model it started with,
  // so a point added while guiding does not move the beam. When the fit fails (too few points, a
  // patch of sky) the previous model stays in use and model_error() says why; with no point left
  // there is none.
  //
  // lvmpwi modelAddPoint RA_H DEC_D: maps the current reported pointing to `actual_j2000`. Fails
  // (nothing kept) with kInvalidArgument for Dec outside [-90, 90] or a non-finite RA,
  // kUnavailable when not connected/enabled.
  core::Status model_add_point(core::SkyPosition actual_j2000);
  // lvmpwi modelEnablePoint / modelDisablePoint / modelDeletePoint POINTS...: 0-based indices;
  // an index outside [0, points) fails with kOutOfRange naming it and no point changes.
  core::Status model_set_enabled(const std::vector<int>& points, bool enabled);
  core::Status model_delete_points(const std::vector<int>& points);
  // lvmpwi modelClearPoints: no point, no model.
  void model_clear();
  // lvmpwi modelSave FILENAME / modelLoad FILENAME (PWI4's /mount/model/save and /load): every
  // point, enabled or not, as text (a header line naming the columns, then one point per line);
  // a load replaces the points and refits, so a model built on one night serves the next. A file
  // that cannot be written, read or parsed fails (kUnavailable, kNotFound, kParse) naming the file
  // and line, and the points and the model in use stay as they were.
  core::Status model_save(const std::string& path);
  core::Status model_load(const std::string& path);
  const std::vector<ModelPoint>& model_points() const { return model_points_; }
  // The model in use (nullopt: none) and why the last refit failed ("" when it did not).
  const std::optional<control::PointingFit>& model_fit() const { return model_fit_; }
  const std::string& model_error() const { return model_error_; }

  MountStatus status() const;
  bool is_slewing() const;
  // When the running slew ends (nullopt when not slewing).
  std::optional<core::TimePoint> motion_end() const;
  // First instant at which both axes' rms_error_arcsec is below the threshold (lvmpwi offset's
  // --axis_error); nullopt if the floor is not below it.
  std::optional<core::TimePoint> settled_at(double axis_error_arcsec) const;
  const MountOptions& options() const { return options_; }
  const core::Site& site() const { return site_; }
  // The local-frame direction (x east, y north, z up) the reported axes point at, at time t
  // evaluated with the current state (t near now).
  optics::Vector3 reported_direction(core::TimePoint t) const;

 private:
  void refit_model();
  optics::SiderostatAxes through_model(const optics::SiderostatAxes& base) const;
  friend struct TruthAccess;
  MountSim(const MountOptions& options, const core::Site& site, core::Clock& clock,
           std::uint64_t seed);

  struct Slew {
    core::TimePoint start{}, end{};
    optics::SiderostatAxes from, to;
  };
  core::Status check_ready() const;
  // With `executed`, the offsets as the axes really carried them out (the hidden errors).
  core::Result<optics::SiderostatAxes> target_axes(core::TimePoint t, bool executed = false) const;
  // No servo error, ideal mirrors.
  optics::SiderostatAxes base_axes(core::TimePoint t, bool executed = false) const;
  std::array<double, 2> random_walk_arcsec(core::TimePoint t) const;
  std::array<double, 2> gusts_arcsec(core::TimePoint t) const;
  void clear_offsets();
  void new_track();  // a new drift and random walk start at drift_start_
  optics::SiderostatAxes servo_error(core::TimePoint t) const;
  double servo_envelope_arcsec(core::TimePoint t) const;
  optics::SiderostatAxes drift(core::TimePoint t) const;
  core::Status check_reachable(const optics::SiderostatAxes& axes) const;
  void start_slew(const optics::SiderostatAxes& from,
                  const std::function<core::Result<optics::SiderostatAxes>(core::TimePoint)>& to);
  void begin_settle(core::TimePoint at, double amplitude_arcsec);
  void freeze(core::TimePoint t);
  core::Result<core::ObservationContext> context(core::TimePoint t) const;

  // Truth (through TruthAccess).
  optics::SiderostatAxes true_motor_axes(core::TimePoint t) const;
  optics::Vector3 true_direction(core::TimePoint t) const;
  core::Result<optics::Matrix2> true_sky_to_focal_plane(core::TimePoint t) const;
  double bench_temperature(core::TimePoint t) const;  // NaN without a source
  double thermal_delta(core::TimePoint t) const;      // from the aligned temperature; 0 without

  MountOptions options_;
  core::Site site_;
  core::Clock* clock_;
  optics::Siderostat siderostat_;
  std::uint64_t seed_;
  detail::Misalignment misalignment_;
  PointingCorrection correction_;
  bool connected_ = true, enabled_ = true;
  bool tracking_ = false;
  std::optional<core::SkyPosition> target_;
  optics::SiderostatAxes fixed_;                                     // geometric, when not tracking
  double off_ra_ = 0, off_dec_ = 0, off_axis0_ = 0, off_axis1_ = 0;  // arcsec
  std::optional<Slew> slew_;
  core::TimePoint settle_start_{};
  double settle_amplitude_arcsec_ = 0.0;
  double settle_phase0_ = 0.0, settle_phase1_ = 0.0;
  core::TimePoint drift_start_{};
  double drift_direction_rad_ = 0.0;
  double drift_rate_arcsec_per_s_ = 0.0;
  double pe_phase0_ = 0.0, pe_phase1_ = 0.0;
  // Offset execution (hidden): per-coordinate scale errors (ra, dec, axis0, axis1), the error
  // accumulated since the offsets were last cleared, the last direction of each coordinate.
  std::array<double, 4> offset_scale_{}, offset_error_{};
  std::vector<ModelPoint> model_points_;
  std::optional<control::PointingFit> model_fit_;
  std::optional<control::PointingTerms> applied_terms_;  // model_fit_'s as of the last slew
  double applied_delta_t_ = 0.0;  // from the model's reference temperature, at the last slew
  std::function<double(core::TimePoint)> temperature_;
  std::string model_error_;
  std::string model_filename_;
  std::array<double, 2> repeat_arcsec_{};  // this slew's non-repeatable pointing error
  std::array<int, 4> offset_direction_{};
  // Random walk of the current track: cumulative sums per second, extended on demand.
  mutable std::vector<std::array<double, 2>> walk_;
  std::uint64_t track_count_ = 0;
  double gust_threshold_ = 0.0;  // N(0,1) value above which a second starts a gust
  std::uint64_t slew_count_ = 0;
  core::TimePoint epoch_{};
};

}  // namespace lvmagp::sim
