#include "sim/kmirror_sim.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "sim/atmosphere.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {
constexpr double kStepsPerDeg = 18000.0;  // lvmtan TRANS.DEG = [1/18000, -135]

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("kmirror {} is {}, {}", field, value, rule));
}
core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

// The mechanical angle (one of its 180 deg solutions) that puts the field of `field_map` at time t
// at sky PA `pa_deg` leaving the K-mirror.
core::Result<double> angle_for_pa(const FieldMapProvider& field_map, core::TimePoint t,
                                  const core::SkyPosition& target, double pa_deg) {
  auto map = field_map(t, target);
  if (!map) return tl::unexpected(map.error());
  return optics::kmirror_angle_for(*map, core::Angle::from_deg(pa_deg)).deg();
}
}  // namespace

double kmirror_steps_to_deg(double steps) {
  return steps / kStepsPerDeg - 135.0;
}
double kmirror_deg_to_steps(double deg) {
  return (deg + 135.0) * kStepsPerDeg;
}

core::Status KMirrorSimOptions::validate() const {
  if (!(speed_deg_per_s > 0.0 && std::isfinite(speed_deg_per_s)))
    return invalid("options.speed_deg_per_s", speed_deg_per_s, "must be positive");
  if (!(home_speed_deg_per_s > 0.0 && std::isfinite(home_speed_deg_per_s)))
    return invalid("options.home_speed_deg_per_s", home_speed_deg_per_s, "must be positive");
  if (!(move_overhead_s >= 0.0 && move_overhead_s < 60.0))
    return invalid("options.move_overhead_s", move_overhead_s, "must be in [0, 60)");
  if (!(min_deg < max_deg)) return invalid("options.min_deg", min_deg, "must be below max_deg");
  if (!(home_deg >= min_deg && home_deg <= max_deg))
    return invalid("options.home_deg", home_deg, "must be inside the travel");
  if (!(park_deg >= min_deg && park_deg <= max_deg))
    return invalid("options.park_deg", park_deg, "must be inside the travel");
  if (!(backlash_margin_steps >= 0.0))
    return invalid("options.backlash_margin_steps", backlash_margin_steps, "must be >= 0");
  if (!(backlash_steps >= 0.0 && backlash_steps < 1e5))
    return invalid("options.backlash_steps", backlash_steps, "must be in [0, 1e5)");
  if (!(zero_error_sigma_deg >= 0.0 && zero_error_sigma_deg < 5.0))
    return invalid("options.zero_error_sigma_deg", zero_error_sigma_deg, "must be in [0, 5)");
  if (!(segment_time_s > 0.0 && segment_time_s <= 60.0))
    return invalid("options.segment_time_s", segment_time_s, "must be in (0, 60]");
  if (!(gear_ratio_error_sigma >= 0.0 && gear_ratio_error_sigma < 0.01))
    return invalid("options.gear_ratio_error_sigma", gear_ratio_error_sigma,
                   "must be in [0, 0.01)");
  if (segment_min_num < 1)
    return invalid("options.segment_min_num", segment_min_num, "must be at least 1");
  return core::ok();
}

KMirrorSim::KMirrorSim(const KMirrorSimOptions& options, core::Clock& clock, std::uint64_t seed,
                       FieldMapProvider field_map)
    : options_(options), clock_(&clock), field_map_(std::move(field_map)) {
  Rng rng(seed_from_name("kmirror.zero", seed));
  zero_error_deg_ = options.zero_error_sigma_deg * rng.normal();
  gear_error_ = options.gear_ratio_error_sigma * rng.normal();
  knots_.push_back({clock.now(), options.home_deg, options.home_deg});
}

core::Result<std::unique_ptr<KMirrorSim>> KMirrorSim::create(const KMirrorSimOptions& options,
                                                             core::Clock& clock, std::uint64_t seed,
                                                             FieldMapProvider field_map) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  if (!field_map)
    return core::fail(core::ErrorCode::kInvalidArgument, "kmirror field_map provider is empty");
  return std::unique_ptr<KMirrorSim>(new KMirrorSim(options, clock, seed, std::move(field_map)));
}

KMirrorSim::~KMirrorSim() {
  cancel_timer();
}

void KMirrorSim::cancel_timer() {
  if (timer_ != 0) clock_->cancel(timer_);
  timer_ = 0;
}

double KMirrorSim::motor_at(core::TimePoint t) const {
  if (t <= knots_.front().time) return knots_.front().motor_deg;
  if (t >= knots_.back().time) return knots_.back().motor_deg;
  auto it = std::upper_bound(knots_.begin(), knots_.end(), t,
                             [](core::TimePoint v, const Knot& k) { return v < k.time; });
  const Knot& b = *it;
  const Knot& a = *(it - 1);
  const double f = seconds_between(a.time, t) / seconds_between(a.time, b.time);
  return a.motor_deg + (b.motor_deg - a.motor_deg) * f;
}

double KMirrorSim::true_at(core::TimePoint t) const {
  const double half = 0.5 * options_.backlash_steps / kStepsPerDeg;
  if (t <= knots_.front().time) return knots_.front().true_deg;
  // The motor is monotonic between knots, so the dead band only needs the last knot's state.
  auto it = std::upper_bound(knots_.begin(), knots_.end(), t,
                             [](core::TimePoint v, const Knot& k) { return v < k.time; });
  const Knot& a = *(it - 1);
  const double m = motor_at(t);
  return std::clamp(a.true_deg, m - half, m + half);
}

void KMirrorSim::append(core::TimePoint t, double motor_deg) {
  const double half = 0.5 * options_.backlash_steps / kStepsPerDeg;
  const Knot& prev = knots_.back();
  if (motor_deg != prev.motor_deg) direction_ = motor_deg > prev.motor_deg ? +1 : -1;
  knots_.push_back({t, motor_deg, std::clamp(prev.true_deg, motor_deg - half, motor_deg + half)});
}

void KMirrorSim::truncate_at(core::TimePoint t) {
  const Knot here{t, motor_at(t), true_at(t)};
  while (!knots_.empty() && knots_.back().time >= t) knots_.pop_back();
  knots_.push_back(here);
  // Keep two minutes of history for truth queries about recent exposures.
  while (knots_.size() > 2 && knots_[1].time < t - std::chrono::seconds(120)) knots_.pop_front();
}

bool KMirrorSim::busy_moving() const {
  return slewing_ || clock_->now() < knots_.back().time;
}

double KMirrorSim::position_deg() const {
  return motor_at(clock_->now());
}

std::optional<core::TimePoint> KMirrorSim::motion_end() const {
  if (slewing_ || clock_->now() >= knots_.back().time) return std::nullopt;
  return knots_.back().time;
}

core::Status KMirrorSim::start_move(double target_deg, bool homing) {
  if (!std::isfinite(target_deg)) return invalid("target (deg)", target_deg, "must be finite");
  if (busy_moving())
    return core::fail(core::ErrorCode::kBusy,
                      "K-mirror is still moving (LvmTanMotorIsStillMoving); stop it first");
  if (target_deg < options_.min_deg || target_deg > options_.max_deg)
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("K-mirror target {} deg is beyond the travel [{}, {}] deg",
                                  target_deg, options_.min_deg, options_.max_deg));
  const core::TimePoint now = clock_->now();
  truncate_at(now);
  const double from = knots_.back().motor_deg;
  const core::TimePoint go = now + seconds(options_.move_overhead_s);
  append(go, from);
  const double speed = homing ? options_.home_speed_deg_per_s : options_.speed_deg_per_s;
  append(go + seconds(std::abs(target_deg - from) / speed), target_deg);
  homed_ = homing;
  last_error_.clear();
  return core::ok();
}

core::Status KMirrorSim::move_absolute_deg(double target_deg) {
  return start_move(target_deg, false);
}
core::Status KMirrorSim::move_relative_deg(double delta_deg) {
  if (!std::isfinite(delta_deg)) return invalid("delta (deg)", delta_deg, "must be finite");
  return start_move(position_deg() + delta_deg, false);
}
core::Status KMirrorSim::move_to_home() {
  return start_move(options_.home_deg, true);
}
core::Status KMirrorSim::park() {
  return start_move(options_.park_deg, false);
}

core::Status KMirrorSim::stop() {
  cancel_timer();
  slewing_ = false;
  pending_adjust_sky_deg_ = 0.0;
  adjust_done_at_.reset();
  truncate_at(clock_->now());
  return core::ok();
}

core::Result<double> KMirrorSim::trajectory_deg(core::TimePoint t, double near_deg) const {
  // slewAdjust offsets are sky degrees added to the target PA (as if slewStart had been given
  // offset_angle + adjustments).
  auto solution = angle_for_pa(field_map_, t, target_, target_pa_deg_ + adjust_total_sky_deg_);
  if (!solution) return solution;
  const double base = *solution;
  // The K-mirror repeats every 180 deg: the solution nearest the mirror that lies in the travel.
  const double k = std::round((near_deg - base) / 180.0);
  for (double dk : {0.0, 1.0, -1.0}) {
    const double theta = base + 180.0 * (k + dk);
    if (theta >= options_.min_deg && theta <= options_.max_deg &&
        std::abs(theta - near_deg) <= 90.0 + 1e-9)
      return theta;
  }
  return core::fail(core::ErrorCode::kOutOfRange,
                    fmt::format("the derotation angle {:.3f} deg (mod 180) leaves the K-mirror "
                                "travel; moveToHome() is required",
                                base));
}

core::Result<double> KMirrorSim::start_solution_deg(core::TimePoint t, double from_deg) const {
  auto solution = angle_for_pa(field_map_, t, target_, target_pa_deg_);
  if (!solution) return solution;
  const double base = *solution;
  // A new slew may start from any of the (one or two) solutions inside the travel: the nearest
  // one that leaves kStartRoomDeg to both ends (an hour of the fastest field rotation), else the
  // one with the most room.
  constexpr double kStartRoomDeg = 30.0;
  std::optional<double> best_near, best_room;
  double best_near_dist = 0.0, best_room_margin = -1.0;
  for (double k = std::floor((options_.min_deg - base) / 180.0);
       base + 180.0 * k <= options_.max_deg; k += 1.0) {
    const double theta = base + 180.0 * k;
    if (theta < options_.min_deg) continue;
    const double margin = std::min(theta - options_.min_deg, options_.max_deg - theta);
    if (margin >= kStartRoomDeg && (!best_near || std::abs(theta - from_deg) < best_near_dist)) {
      best_near = theta;
      best_near_dist = std::abs(theta - from_deg);
    }
    if (margin > best_room_margin) {
      best_room = theta;
      best_room_margin = margin;
    }
  }
  if (best_near) return *best_near;
  if (best_room) return *best_room;
  return core::fail(core::ErrorCode::kOutOfRange,
                    fmt::format("the derotation angle {:.3f} deg (mod 180) has no solution in the "
                                "K-mirror travel",
                                base));
}

core::Status KMirrorSim::slew_start(double ra_hours, double dec_deg, double offset_angle_deg) {
  if (!(ra_hours >= 0.0 && ra_hours < 24.0))
    return invalid("slewStart RA (h)", ra_hours, "must be in [0, 24)");
  if (!(dec_deg >= -90.0 && dec_deg <= 90.0))
    return invalid("slewStart Dec (deg)", dec_deg, "must be in [-90, 90]");
  if (!std::isfinite(offset_angle_deg))
    return invalid("slewStart offset_angle (deg)", offset_angle_deg, "must be finite");
  if (!slewing_ && busy_moving())
    return core::fail(core::ErrorCode::kBusy,
                      "K-mirror is still moving (LvmTanMotorIsStillMoving); stop it first");

  // Plan with the new PA; a failure restores it so that nothing changes.
  const double old_pa = target_pa_deg_, old_adjust = adjust_total_sky_deg_;
  const core::SkyPosition old_target = target_;
  target_pa_deg_ = offset_angle_deg;
  target_ =
      core::SkyPosition{core::Angle::from_deg(15.0 * ra_hours), core::Angle::from_deg(dec_deg)};
  adjust_total_sky_deg_ = 0.0;
  const core::TimePoint now = clock_->now();
  const double from = motor_at(now);
  const double margin = options_.backlash_margin_steps / kStepsPerDeg;
  const core::Duration seg = seconds(options_.segment_time_s);
  core::TimePoint t1 = now + seconds(options_.move_overhead_s);
  double start = from;
  int dir = 1;
  core::Status planned = core::ok();
  for (int i = 0; i < 3 && planned; ++i) {
    auto a = i == 0 ? start_solution_deg(t1, from) : trajectory_deg(t1, start);
    auto b = a ? trajectory_deg(t1 + seg, *a) : a;
    if (!a || !b) {
      planned = tl::unexpected(a ? b.error() : a.error());
      break;
    }
    dir = *b >= *a ? 1 : -1;
    // Start behind the trajectory by the margin so the approach takes up the backlash.
    start = *a - dir * margin;
    t1 =
        now + seconds(options_.move_overhead_s + std::abs(start - from) / options_.speed_deg_per_s);
  }
  if (planned && (start < options_.min_deg || start > options_.max_deg))
    planned = core::fail(core::ErrorCode::kOutOfRange,
                         fmt::format("K-mirror slew start {:.3f} deg is beyond the travel", start));
  if (!planned) {
    target_pa_deg_ = old_pa;
    target_ = old_target;
    adjust_total_sky_deg_ = old_adjust;
    return planned;
  }

  cancel_timer();
  truncate_at(now);
  append(now + seconds(options_.move_overhead_s), from);
  append(t1, start);
  double prev = start;
  for (int k = 1; k <= options_.segment_min_num; ++k) {
    auto theta = trajectory_deg(t1 + k * seg, prev);
    if (!theta) break;  // the timer below ends the slew with the message
    append(t1 + k * seg, *theta);
    prev = *theta;
  }
  slewing_ = true;
  homed_ = false;
  pending_adjust_sky_deg_ = 0.0;
  adjust_done_at_.reset();
  last_error_.clear();
  next_knot_time_ = t1 + (options_.segment_min_num + 1) * seg;
  track_start_ = t1;
  timer_ = clock_->schedule_at(t1 + seg, [this] { on_segment(); });
  return core::ok();
}

void KMirrorSim::on_segment() {
  timer_ = 0;
  if (!slewing_) return;
  if (pending_adjust_sky_deg_ != 0.0) {
    adjust_total_sky_deg_ += pending_adjust_sky_deg_;
    pending_adjust_sky_deg_ = 0.0;
    adjust_done_at_ = next_knot_time_;
  }
  auto theta = trajectory_deg(next_knot_time_, knots_.back().motor_deg);
  if (!theta) {
    // Like lvmtan: the profile runs out and the mirror stops at the last buffered point.
    last_error_ = theta.error().message;
    slewing_ = false;
    return;
  }
  append(next_knot_time_, *theta);
  const core::Duration seg = seconds(options_.segment_time_s);
  next_knot_time_ += seg;
  const core::TimePoint now = clock_->now();
  while (knots_.size() > 2 && knots_[1].time < now - std::chrono::seconds(120)) knots_.pop_front();
  timer_ = clock_->schedule_at(next_knot_time_ - options_.segment_min_num * seg,
                               [this] { on_segment(); });
}

core::Status KMirrorSim::slew_adjust(double offset_angle_deg) {
  if (!std::isfinite(offset_angle_deg))
    return invalid("slewAdjust offset_angle (deg)", offset_angle_deg, "must be finite");
  if (!slewing_)
    return core::fail(core::ErrorCode::kUnavailable, "K-mirror is not slewing; slewStart first");
  const core::TimePoint now = clock_->now();
  if (pending_adjust_sky_deg_ != 0.0 || (adjust_done_at_ && now < *adjust_done_at_))
    return core::fail(core::ErrorCode::kBusy,
                      "a K-mirror offset is still being applied (LvmTanOffsetNotDone)");
  // Only in the current direction of motion (the mechanical effect of the sky offset: the PA
  // turns at +-2x the mirror angle, the sign set by the optics).
  const double pa = target_pa_deg_ + adjust_total_sky_deg_;
  auto after = angle_for_pa(field_map_, now, target_, pa + offset_angle_deg);
  auto before = after ? angle_for_pa(field_map_, now, target_, pa) : after;
  if (!before) return tl::unexpected(before.error());
  const double mech_delta = std::remainder(*after - *before, 180.0);
  if (mech_delta * direction_ < 0.0)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("slewAdjust {} deg is against the direction of motion "
                                  "(LvmTanNotImplemented: the mirror turns {})",
                                  offset_angle_deg, direction_ > 0 ? "positive" : "negative"));
  pending_adjust_sky_deg_ = offset_angle_deg;
  return core::ok();
}

std::optional<core::TimePoint> KMirrorSim::trajectory_start() const {
  if (!slewing_) return std::nullopt;
  return track_start_;
}

KMirrorStatus KMirrorSim::status() const {
  const core::TimePoint now = clock_->now();
  KMirrorStatus s;
  s.position_deg = motor_at(now);
  s.position_steps = std::llround(kmirror_deg_to_steps(s.position_deg));
  s.slewing = slewing_;
  s.moving = slewing_ || now < knots_.back().time;
  s.at_home = !s.moving && homed_ && std::abs(s.position_deg - options_.home_deg) < 1e-9;
  s.moving_in_positive_direction = s.moving && direction_ > 0;
  s.sky_pa_deg = target_pa_deg_;
  s.offset_in_sky_deg = adjust_total_sky_deg_ + pending_adjust_sky_deg_;
  s.adjustment_pending =
      pending_adjust_sky_deg_ != 0.0 || (adjust_done_at_ && now < *adjust_done_at_);
  s.last_error = last_error_;
  return s;
}

}  // namespace lvmagp::sim
