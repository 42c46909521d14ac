#include "sim_devices/faults.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lvmagp::sim_devices {

using core::ErrorCode;

namespace {

constexpr std::array<core::EnumName<FaultKind>, 10> kKinds{{
    {"camera-hang", FaultKind::kCameraHang},
    {"camera-corrupt", FaultKind::kCameraCorrupt},
    {"camera-disconnect", FaultKind::kCameraDisconnect},
    {"kmirror-hang", FaultKind::kKMirrorHang},
    {"focuser-hang", FaultKind::kFocuserHang},
    {"mount-offset-stall", FaultKind::kMountOffsetStall},
    {"mount-disconnect", FaultKind::kMountDisconnect},
    {"clouds", FaultKind::kClouds},
    {"guider-pause", FaultKind::kGuiderPause},
    {"disk-full", FaultKind::kDiskFull},
}};

// The kinds that name a camera, a telescope, or the site.
bool camera_kind(FaultKind k) {
  return k == FaultKind::kCameraHang || k == FaultKind::kCameraCorrupt ||
         k == FaultKind::kCameraDisconnect;
}

core::Status check_target(const core::ConfigNode& node, const Fault& f,
                          const FaultTargets& targets) {
  auto in = [&](const std::vector<std::string>& v) {
    return std::find(v.begin(), v.end(), f.target) != v.end();
  };
  if (f.kind == FaultKind::kClouds) {
    if (f.target != "site")
      return tl::unexpected(
          node.error(fmt::format("clouds cover the site: target '{}' must be "
                                 "'site'",
                                 f.target)));
    return core::ok();
  }
  const std::vector<std::string>& known = camera_kind(f.kind)                 ? targets.cameras
                                          : f.kind == FaultKind::kKMirrorHang ? targets.kmirrors
                                                                              : targets.telescopes;
  if (!in(known))
    return tl::unexpected(node.error(
        fmt::format("unknown target '{}' for {} (known: {})", f.target, to_string(f.kind),
                    known.empty() ? "none" : fmt::format("{}", fmt::join(known, ", ")))));
  return core::ok();
}

}  // namespace

// Found by argument-dependent lookup from core::ConfigReader::read.
core::Status decode(const core::ConfigNode& node, FaultKind& out) {
  return core::decode_enum(node, out, std::span<const core::EnumName<FaultKind>>(kKinds));
}

core::Result<Fault> parse_fault(const core::ConfigNode& node, const FaultTargets& targets,
                                double run_s) {
  Fault f;
  core::ConfigReader r(node);
  r.require("at_s", f.at_s)
      .require("kind", f.kind)
      .require("target", f.target)
      .require("duration_s", f.duration_s);
  if (auto s = r.finish(); !s) return tl::unexpected(s.error());
  if (!(f.at_s >= 0.0 && f.at_s < run_s))
    return tl::unexpected(
        node.error(fmt::format("at_s {} must be in [0, {}) (the run's length, s)", f.at_s, run_s)));
  if (!(f.duration_s > 0.0))
    return tl::unexpected(node.error(fmt::format("duration_s {} must be > 0", f.duration_s)));
  if (auto s = check_target(node, f, targets); !s) return tl::unexpected(s.error());
  return f;
}

std::string fault_yaml(const Fault& f) {
  return fmt::format("- {{at_s: {}, kind: {}, target: {}, duration_s: {}}}", f.at_s,
                     to_string(f.kind), f.target, f.duration_s);
}

std::string_view to_string(FaultKind kind) {
  for (const auto& k : kKinds)
    if (k.value == kind) return k.name;
  return "unknown";
}

FaultTargets fault_targets(const core::ObservatoryConfig& config,
                           const std::vector<std::string>& telescopes) {
  FaultTargets targets;
  for (const std::string& tel : telescopes) {
    const auto it = config.telescopes.find(tel);
    if (it == config.telescopes.end()) continue;
    targets.telescopes.push_back(tel);
    for (const std::string& cam : it->second.cameras) targets.cameras.push_back(tel + "." + cam);
    if (it->second.has_kmirror) targets.kmirrors.push_back(tel);
  }
  return targets;
}

core::Result<std::vector<Fault>> parse_faults(const core::ConfigNode& root,
                                              const FaultTargets& targets, double run_s) {
  if (!(run_s > 0.0))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("run length {} s must be > 0", run_s));
  if (root.is_null()) return std::vector<Fault>{};
  if (!root.is_sequence())
    return tl::unexpected(
        root.error("a faults file is a list of {at_s, kind, target, "
                   "duration_s}, not " +
                   root.describe()));
  std::vector<Fault> faults;
  for (const core::ConfigNode& item : root.items()) {
    auto f = parse_fault(item, targets, run_s);
    if (!f) return tl::unexpected(f.error());
    faults.push_back(std::move(*f));
  }
  std::stable_sort(faults.begin(), faults.end(),
                   [](const Fault& a, const Fault& b) { return a.at_s < b.at_s; });
  return faults;
}

core::Result<std::vector<Fault>> load_faults(const std::string& path, const FaultTargets& targets,
                                             double run_s) {
  auto root = core::ConfigNode::load(path);
  if (!root) return tl::unexpected(root.error());
  return parse_faults(*root, targets, run_s);
}

// --- the schedule ------------------------------------------------------------------------------

namespace {

std::string telescope_of(const Fault& f) {
  if (f.kind == FaultKind::kClouds) return "";
  return f.target.substr(0, f.target.find('.'));
}

double seconds(core::TimePoint a, core::TimePoint b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

FaultSchedule::FaultSchedule(std::vector<Fault> faults, core::TimePoint start) : start_(start) {
  for (Fault& f : faults) {
    FaultRecord r;
    r.telescope = telescope_of(f);
    r.fault = std::move(f);
    records_.push_back(std::move(r));
  }
}

int FaultSchedule::active(FaultKind kind, std::string_view target, core::TimePoint t) const {
  for (std::size_t i = 0; i < records_.size(); ++i) {
    const Fault& f = records_[i].fault;
    if (f.kind == kind && f.target == target && t >= starts(static_cast<int>(i)) &&
        t < ends(static_cast<int>(i)))
      return static_cast<int>(i);
  }
  return -1;
}

core::TimePoint FaultSchedule::starts(int fault) const {
  return start_ + actor::seconds(records_.at(static_cast<std::size_t>(fault)).fault.at_s);
}

core::TimePoint FaultSchedule::ends(int fault) const {
  const Fault& f = records_.at(static_cast<std::size_t>(fault)).fault;
  return start_ + actor::seconds(f.at_s + f.duration_s);
}

void FaultSchedule::failed_call(int fault, core::TimePoint t) {
  FaultRecord& r = records_.at(static_cast<std::size_t>(fault));
  if (!r.detected_after_s) r.detected_after_s = seconds(starts(fault), t);
}

// A record is open from its start until the telescope's first guide correction after its end.
void FaultSchedule::lost_frame(std::string_view telescope, core::TimePoint t) {
  for (std::size_t i = 0; i < records_.size(); ++i) {
    FaultRecord& r = records_[i];
    if (r.concerns(telescope) && t >= starts(static_cast<int>(i)) &&
        !r.resumed_after_s.contains(telescope))
      ++r.frames_lost;
  }
}

void FaultSchedule::guide_offset(std::string_view telescope, core::TimePoint t) {
  for (std::size_t i = 0; i < records_.size(); ++i) {
    FaultRecord& r = records_[i];
    if (r.concerns(telescope) && t >= ends(static_cast<int>(i)) &&
        !r.resumed_after_s.contains(telescope)) {
      const double after = seconds(ends(static_cast<int>(i)), t);
      r.resumed_after_s.emplace(std::string(telescope), after);
      r.recovered_after_s = std::max(r.recovered_after_s.value_or(0.0), after);
    }
  }
}

void FaultSchedule::limit_violation(std::string_view telescope, core::TimePoint t) {
  for (std::size_t i = 0; i < records_.size(); ++i) {
    FaultRecord& r = records_[i];
    if (r.concerns(telescope) && t >= starts(static_cast<int>(i))) ++r.mount_limit_violations;
  }
}

// --- the wrapped devices -----------------------------------------------------------------------

namespace {

using devices::Async;
using devices::AsyncStatus;

// What the wrappers share: the schedule, the clock, the telescope.
struct Ctx {
  std::shared_ptr<FaultSchedule> schedule;
  actor::Executor* ex;
  std::string telescope;
  core::TimePoint now() const { return ex->now(); }
};

// A call that hangs until the fault ends (then fails: the device has forgotten it), or until the
// caller gives up on it (cancelled: the guider's deadline), which is when it was detected.
template <typename T>
Async<T> hang(Ctx c, int fault, std::string what) {
  auto op = actor::sleep_until(*c.ex, c.schedule->ends(fault));
  core::Status st = co_await std::move(op);
  if (!st) {
    c.schedule->failed_call(fault, c.now());
    co_return tl::unexpected(st.error());
  }
  co_return core::fail(ErrorCode::kTimeout,
                       what + " stopped answering (injected " +
                           std::string(to_string(c.schedule->records().at(fault).fault.kind)) +
                           ")");
}

// A paused guider neither sends a call nor reads its answer: waits for the pause to end (a
// cancellation of the caller ends the wait).
asio::awaitable<core::Status> unpaused(Ctx c) {
  if (int f = c.schedule->active(FaultKind::kGuiderPause, c.telescope, c.now()); f >= 0) {
    auto op = actor::sleep_until(*c.ex, c.schedule->ends(f));
    co_return co_await std::move(op);
  }
  co_return core::ok();
}

// `call()` as a guider that may be paused makes it: sent after the pause, answered after it.
template <typename T, typename Call>
Async<T> through_pause(Ctx c, Call call) {
  auto before = unpaused(c);
  if (core::Status st = co_await std::move(before); !st) co_return tl::unexpected(st.error());
  auto op = call();
  auto r = co_await std::move(op);
  auto after = unpaused(c);
  if (core::Status st = co_await std::move(after); !st) co_return tl::unexpected(st.error());
  co_return r;
}

// Garbage read out: noise over the whole chip on even frames, half the rows on odd ones.
void corrupt(devices::Frame& f) {
  std::uint32_t x = static_cast<std::uint32_t>(f.frame_number) * 2654435761u + 1u;
  const int h = f.frame_number % 2 == 0 ? f.image.height() : std::max(1, f.image.height() / 2);
  image::ImageU16 g(f.image.width(), h, 0);
  for (auto& p : g.pixels()) {
    x = x * 1664525u + 1013904223u;
    p = static_cast<std::uint16_t>(x >> 16);
  }
  f.image = std::move(g);
}

// `call()` (a device call) unless a hang of `kind` on `target` is on: then it hangs.
template <typename T, typename Call>
Async<T> unless_hung(Ctx c, FaultKind kind, std::string target, std::string what, Call call) {
  if (int f = c.schedule->active(kind, target, c.now()); f >= 0) {
    auto h = hang<T>(c, f, std::move(what));
    co_return co_await std::move(h);
  }
  auto op = call();
  co_return co_await std::move(op);
}

class FaultyCamera final : public devices::Camera {
 public:
  FaultyCamera(std::shared_ptr<devices::Camera> inner, Ctx c)
      : inner_(std::move(inner)), c_(std::move(c)), key_(c_.telescope + "." + inner_->name()) {}
  const std::string& name() const override { return inner_->name(); }
  Async<devices::CameraState> status() override {
    return through_pause<devices::CameraState>(c_, [this] {
      return unless_hung<devices::CameraState>(c_, FaultKind::kCameraHang, key_, "camera " + key_,
                                               [this] { return connected_status(); });
    });
  }
  Async<devices::Frame> expose(devices::ExposeRequest r) override {
    return through_pause<devices::Frame>(c_, [this, r] { return faulty_expose(r); });
  }

 private:
  Async<devices::Frame> faulty_expose(devices::ExposeRequest r) {
    if (int f = c_.schedule->active(FaultKind::kCameraDisconnect, key_, c_.now()); f >= 0) {
      c_.schedule->failed_call(f, c_.now());
      c_.schedule->lost_frame(c_.telescope, c_.now());
      co_return disconnected<devices::Frame>();
    }
    auto op = unless_hung<devices::Frame>(c_, FaultKind::kCameraHang, key_, "camera " + key_,
                                          [this, r] { return exposed(r); });
    auto fr = co_await std::move(op);
    if (!fr) c_.schedule->lost_frame(c_.telescope, c_.now());
    co_return fr;
  }
  Async<devices::CameraState> connected_status() {
    if (int f = c_.schedule->active(FaultKind::kCameraDisconnect, key_, c_.now()); f >= 0) {
      c_.schedule->failed_call(f, c_.now());
      co_return disconnected<devices::CameraState>();
    }
    auto op = inner_->status();
    co_return co_await std::move(op);
  }
  // The exposure, hanging when a hang began while it was exposed, garbage when corrupt.
  Async<devices::Frame> exposed(devices::ExposeRequest r) {
    auto op = inner_->expose(r);
    auto fr = co_await std::move(op);
    if (int f = c_.schedule->active(FaultKind::kCameraHang, key_, c_.now()); f >= 0) {
      auto h = hang<devices::Frame>(c_, f, "camera " + key_);
      co_return co_await std::move(h);
    }
    if (int f = c_.schedule->active(FaultKind::kCameraCorrupt, key_, c_.now()); f >= 0 && fr) {
      corrupt(*fr);
      c_.schedule->lost_frame(c_.telescope, c_.now());
    }
    if (int f = c_.schedule->active(FaultKind::kDiskFull, c_.telescope, c_.now()); f >= 0 && fr) {
      // Read out, then lost where lvmcam loses it: writing the file.
      c_.schedule->failed_call(f, c_.now());
      c_.schedule->lost_frame(c_.telescope, c_.now());
      co_return core::fail(ErrorCode::kIo,
                           fmt::format("cannot write lvm.{}.agcam.{}_{:08d}.fits: No space left "
                                       "on device (injected disk-full)",
                                       c_.telescope, inner_->name(), fr->frame_number));
    }
    co_return fr;
  }
  template <typename T>
  core::Result<T> disconnected() const {
    return core::fail(ErrorCode::kUnavailable, "camera " + key_ + " is not connected");
  }
  std::shared_ptr<devices::Camera> inner_;
  Ctx c_;
  std::string key_;
};

class FaultyKMirror final : public devices::KMirror {
 public:
  FaultyKMirror(std::shared_ptr<devices::KMirror> inner, Ctx c)
      : inner_(std::move(inner)), c_(std::move(c)) {}
  Async<devices::KMirrorState> status() override {
    return guard<devices::KMirrorState>([this] { return inner_->status(); });
  }
  Async<devices::KMirrorState> move_absolute_deg(double deg) override {
    return guard<devices::KMirrorState>([this, deg] { return inner_->move_absolute_deg(deg); });
  }
  AsyncStatus slew_start(core::SkyPosition target, double offset_deg) override {
    return guard<void>(
        [this, target, offset_deg] { return inner_->slew_start(target, offset_deg); });
  }
  AsyncStatus slew_adjust(double offset_deg) override {
    return guard<void>([this, offset_deg] { return inner_->slew_adjust(offset_deg); });
  }
  AsyncStatus slew_stop() override {
    return guard<void>([this] { return inner_->slew_stop(); });
  }
  Async<devices::KMirrorState> move_to_home() override {
    return guard<devices::KMirrorState>([this] { return inner_->move_to_home(); });
  }
  AsyncStatus park() override {
    return guard<void>([this] { return inner_->park(); });
  }

 private:
  template <typename T, typename Call>
  Async<T> guard(Call call) {
    return through_pause<T>(c_, [this, call] {
      return unless_hung<T>(c_, FaultKind::kKMirrorHang, c_.telescope, "K-mirror " + c_.telescope,
                            call);
    });
  }
  std::shared_ptr<devices::KMirror> inner_;
  Ctx c_;
};

class FaultyFocuser final : public devices::Focuser {
 public:
  FaultyFocuser(std::shared_ptr<devices::Focuser> inner, Ctx c)
      : inner_(std::move(inner)), c_(std::move(c)) {}
  Async<devices::FocuserState> status() override {
    return guard<devices::FocuserState>([this] { return inner_->status(); });
  }
  Async<devices::FocuserState> move_absolute_dt(double dt) override {
    return guard<devices::FocuserState>([this, dt] { return inner_->move_absolute_dt(dt); });
  }
  Async<devices::FocuserState> move_relative_dt(double dt) override {
    return guard<devices::FocuserState>([this, dt] { return inner_->move_relative_dt(dt); });
  }
  Async<devices::FocuserState> move_to_home() override {
    return guard<devices::FocuserState>([this] { return inner_->move_to_home(); });
  }
  AsyncStatus stop() override {
    return guard<void>([this] { return inner_->stop(); });
  }

 private:
  template <typename T, typename Call>
  Async<T> guard(Call call) {
    return through_pause<T>(c_, [this, call] {
      return unless_hung<T>(c_, FaultKind::kFocuserHang, c_.telescope, "focuser " + c_.telescope,
                            call);
    });
  }
  std::shared_ptr<devices::Focuser> inner_;
  Ctx c_;
};

class FaultyMount final : public devices::Mount {
 public:
  FaultyMount(std::shared_ptr<devices::Mount> inner, Ctx c)
      : inner_(std::move(inner)), c_(std::move(c)) {}
  Async<devices::MountState> status() override {
    return forward<devices::MountState>([this] { return inner_->status(); });
  }
  AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) override {
    return forward<void>([this, target] { return inner_->goto_ra_dec_j2000(target); });
  }
  AsyncStatus goto_alt_az(core::Angle alt, core::Angle az) override {
    return forward<void>([this, alt, az] { return inner_->goto_alt_az(alt, az); });
  }
  AsyncStatus offset(const devices::MountOffset& o) override {
    return forward<void>([this, o] { return offset_unless_stalled(o); });
  }
  AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) override {
    return forward<void>([this, axis_error_arcsec, timeout_s] {
      return inner_->wait_settled(axis_error_arcsec, timeout_s);
    });
  }
  AsyncStatus set_tracking(bool on) override {
    return forward<void>([this, on] { return inner_->set_tracking(on); });
  }
  AsyncStatus park() override {
    return forward<void>([this] { return inner_->park(); });
  }
  AsyncStatus stop() override {
    return forward<void>([this] { return inner_->stop(); });
  }
  Async<devices::PointingModelState> model_add_point(core::SkyPosition actual) override {
    return forward<devices::PointingModelState>(
        [this, actual] { return inner_->model_add_point(actual); });
  }
  Async<devices::PointingModelState> model_set_enabled(std::vector<int> points,
                                                       bool enabled) override {
    return forward<devices::PointingModelState>(
        [this, points, enabled] { return inner_->model_set_enabled(points, enabled); });
  }
  Async<devices::PointingModelState> model_delete_points(std::vector<int> points) override {
    return forward<devices::PointingModelState>(
        [this, points] { return inner_->model_delete_points(points); });
  }
  Async<devices::PointingModelState> model_clear() override {
    return forward<devices::PointingModelState>([this] { return inner_->model_clear(); });
  }
  Async<devices::PointingModelState> model_save(std::string filename) override {
    return forward<devices::PointingModelState>(
        [this, filename] { return inner_->model_save(filename); });
  }
  Async<devices::PointingModelState> model_load(std::string filename) override {
    return forward<devices::PointingModelState>(
        [this, filename] { return inner_->model_load(filename); });
  }

 private:
  // `call()` unless the mount is disconnected (then every call fails at once); a command refused
  // as outside the mount's limits is booked as a limit violation.
  template <typename T, typename Call>
  Async<T> forward(Call call) {
    return through_pause<T>(c_, [this, call] { return connected<T>(call); });
  }
  template <typename T, typename Call>
  Async<T> connected(Call call) {
    if (int f = c_.schedule->active(FaultKind::kMountDisconnect, c_.telescope, c_.now()); f >= 0) {
      c_.schedule->failed_call(f, c_.now());
      co_return core::fail(ErrorCode::kUnavailable, "mount " + c_.telescope + " is not connected");
    }
    auto op = call();
    auto r = co_await std::move(op);
    if (!r && r.error().code == ErrorCode::kOutOfRange)
      c_.schedule->limit_violation(c_.telescope, c_.now());
    co_return r;
  }
  // A stalled offset is not executed: the call waits its own time-out and answers as lvmpwi
  // does then.
  AsyncStatus offset_unless_stalled(devices::MountOffset o) {
    if (c_.schedule->active(FaultKind::kMountOffsetStall, c_.telescope, c_.now()) >= 0) {
      auto op = actor::sleep_for(*c_.ex, actor::seconds(o.timeout_s));
      co_return co_await std::move(op);
    }
    auto op = inner_->offset(o);
    co_return co_await std::move(op);
  }
  std::shared_ptr<devices::Mount> inner_;
  Ctx c_;
};

}  // namespace

devices::TelescopeDevices with_faults(devices::TelescopeDevices d,
                                      std::shared_ptr<FaultSchedule> schedule,
                                      actor::Executor& executor) {
  Ctx c{std::move(schedule), &executor, d.telescope};
  d.mount = std::make_shared<FaultyMount>(std::move(d.mount), c);
  d.focuser = std::make_shared<FaultyFocuser>(std::move(d.focuser), c);
  if (d.kmirror) d.kmirror = std::make_shared<FaultyKMirror>(std::move(d.kmirror), c);
  for (auto& cam : d.cameras) cam = std::make_shared<FaultyCamera>(std::move(cam), c);
  return d;
}

core::Status arm_faults(sim::SimulatedObservatory& observatory, const FaultSchedule& schedule,
                        actor::Executor& executor) {
  const auto& records = schedule.records();
  for (std::size_t i = 0; i < records.size(); ++i) {
    const int f = static_cast<int>(i);
    const Fault& fault = records[i].fault;
    if (fault.kind == FaultKind::kClouds) {
      if (auto s = observatory.add_cloud(schedule.starts(f), schedule.ends(f), 0.0); !s) return s;
    } else if (fault.kind == FaultKind::kMountDisconnect) {
      auto tel = observatory.telescope(fault.target);
      if (!tel) return tl::unexpected(tel.error());
      sim::MountSim* mount = (*tel)->mount.get();
      auto guard = executor.guard();
      executor.clock().schedule_at(schedule.starts(f), [guard, mount] {
        guard->post([mount] { (void)mount->set_connected(false); });
      });
      executor.clock().schedule_at(schedule.ends(f), [guard, mount] {
        guard->post([mount] { (void)mount->set_connected(true); });
      });
    }
  }
  return core::ok();
}

}  // namespace lvmagp::sim_devices
