#include "sim_devices/pwi4_server.hpp"

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <future>
#include <optional>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <httplib.h>

#include "core/time.hpp"

namespace lvmagp::sim_devices {

namespace {

struct Answer {
  int status = 200;
  std::string body;
};

std::string b(bool v) {
  return v ? "true" : "false";
}

std::string iso(core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return "";
  auto s = time->to_iso(6);
  return s ? *s : "";
}

std::string status_body(const sim::MountSim& mount, const std::string& version) {
  const sim::MountStatus s = mount.status();
  const core::Site& site = mount.site();
  std::string out;
  auto kv = [&out](std::string_view key, const auto& value) {
    out += fmt::format("{}={}\n", key, value);
  };
  kv("pwi4.version", version);
  kv("response.timestamp_utc", iso(s.timestamp));
  kv("site.latitude_degs", site.latitude.deg());
  kv("site.longitude_degs", site.longitude.deg());
  kv("site.height_meters", site.height_m);
  kv("mount.is_connected", b(s.is_connected));
  kv("mount.geometry", 1);  // equatorial (ForceEquatorialMode, horizontal polar axis)
  kv("mount.timestamp_utc", iso(s.timestamp));
  kv("mount.ra_apparent_hours", s.apparent.ra.wrap_0_360().hours());
  kv("mount.dec_apparent_degs", s.apparent.dec.deg());
  kv("mount.ra_j2000_hours", s.j2000.ra.wrap_0_360().hours());
  kv("mount.dec_j2000_degs", s.j2000.dec.deg());
  if (s.target_j2000) {
    kv("mount.target_ra_j2000_hours", s.target_j2000->ra.wrap_0_360().hours());
    kv("mount.target_dec_j2000_degs", s.target_j2000->dec.deg());
  }
  kv("mount.azimuth_degs", s.azimuth.wrap_0_360().deg());
  kv("mount.altitude_degs", s.altitude.deg());
  kv("mount.is_slewing", b(s.is_slewing));
  kv("mount.is_tracking", b(s.is_tracking));
  kv("mount.field_angle_here_degs", s.field_angle_here.deg());
  kv("mount.field_angle_at_target_degs", s.field_angle_at_target.deg());
  kv("mount.field_angle_rate_at_target_degs_per_sec", s.field_angle_rate_deg_per_s);
  for (auto [name, a] : {std::pair{"axis0", &s.axis0}, {"axis1", &s.axis1}}) {
    const std::string p = fmt::format("mount.{}.", name);
    kv(p + "is_enabled", b(a->is_enabled));
    kv(p + "rms_error_arcsec", a->rms_error_arcsec);
    kv(p + "dist_to_target_arcsec", a->dist_to_target_arcsec);
    kv(p + "servo_error_arcsec", a->servo_error_arcsec);
    kv(p + "position_degs", a->position.deg());
    kv(p + "position_timestamp", iso(a->position_timestamp));
  }
  for (auto [name, v] : {std::pair{"ra", s.offset_ra_arcsec},
                         {"dec", s.offset_dec_arcsec},
                         {"axis0", s.offset_axis0_arcsec},
                         {"axis1", s.offset_axis1_arcsec}}) {
    kv(fmt::format("mount.offsets.{}_arcsec.total", name), v);
    kv(fmt::format("mount.offsets.{}_arcsec.rate", name), 0.0);
  }
  kv("mount.model.filename", s.model_filename);
  kv("mount.model.num_points_total", s.model_points_total);
  kv("mount.model.num_points_enabled", s.model_points_enabled);
  kv("mount.model.rms_error_arcsec", s.model_rms_arcsec);
  return out;
}

// A query parameter as a number; nullopt when missing or malformed.
std::optional<double> number(const httplib::Request& req, const char* key) {
  if (!req.has_param(key)) return std::nullopt;
  const std::string v = req.get_param_value(key);
  double out = 0.0;
  auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || p != v.data() + v.size()) return std::nullopt;
  return out;
}

Answer bad_request(const std::string& why) {
  return {400, "Bad request\n" + why + "\n"};
}

// PWI4's index=i,j,... list; nullopt when missing or malformed.
std::optional<std::vector<int>> indices(const httplib::Request& req) {
  if (!req.has_param("index")) return std::nullopt;
  const std::string v = req.get_param_value("index");
  std::vector<int> out;
  for (std::size_t at = 0; at <= v.size();) {
    const std::size_t end = std::min(v.find(',', at), v.size());
    int i = 0;
    auto [p, ec] = std::from_chars(v.data() + at, v.data() + end, i);
    if (ec != std::errc() || p != v.data() + end) return std::nullopt;
    out.push_back(i);
    at = end + 1;
  }
  return out;
}

// /mount/model/...: the simulated mount's own model (MountSim keeps and fits the points).
std::optional<Answer> handle_model(sim::MountSim& mount, const httplib::Request& req,
                                   core::Status& s) {
  const std::string& path = req.path;
  if (path == "/mount/model/add_point") {
    auto ra = number(req, "ra_j2000_hours");
    auto dec = number(req, "dec_j2000_degs");
    if (!ra || !dec) return bad_request("ra_j2000_hours and dec_j2000_degs must be numbers");
    s = mount.model_add_point({core::Angle::from_hours(*ra), core::Angle::from_deg(*dec)});
  } else if (path == "/mount/model/delete_point" || path == "/mount/model/enable_point" ||
             path == "/mount/model/disable_point") {
    auto i = indices(req);
    if (!i) return bad_request("index must be a comma-separated list of point numbers");
    s = path == "/mount/model/delete_point"
            ? mount.model_delete_points(*i)
            : mount.model_set_enabled(*i, path == "/mount/model/enable_point");
  } else if (path == "/mount/model/clear_points") {
    mount.model_clear();
  } else if (path == "/mount/model/save" || path == "/mount/model/load") {
    if (!req.has_param("filename") || req.get_param_value("filename").empty())
      return bad_request("filename is missing");
    const std::string f = req.get_param_value("filename");
    s = path == "/mount/model/save" ? mount.model_save(f) : mount.model_load(f);
  } else {
    return Answer{404, "Command not found\n"};
  }
  return std::nullopt;
}

}  // namespace

core::Status Pwi4ServerOptions::validate() const {
  if (host.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "Pwi4ServerOptions.host is empty");
  if (port < 0 || port > 65535)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("Pwi4ServerOptions.port = {} must be in [0, 65535]", port));
  if (!(reply_timeout_s > 0.0))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("Pwi4ServerOptions.reply_timeout_s = {} must be > 0", reply_timeout_s));
  return core::ok();
}

struct Pwi4Server::Impl {
  Pwi4ServerOptions options;
  sim::MountSim& mount;
  actor::Executor& executor;
  httplib::Server server;
  std::thread listener;
  int port = 0;
  std::atomic<std::size_t> requests{0};

  // Runs on the executor thread: the simulator call and the status. Static, so a job that runs
  // after its handler gave up touches only the MountSim (which outlives the server).
  static Answer handle(sim::MountSim& mount, const std::string& version,
                       const httplib::Request& req) {
    const std::string& path = req.path;
    core::Status s = core::ok();
    if (path == "/status") {
    } else if (path == "/mount/connect") {
      s = mount.set_connected(true);
    } else if (path == "/mount/disconnect") {
      s = mount.set_connected(false);
    } else if (path == "/mount/enable" || path == "/mount/disable") {
      s = mount.set_enabled(path == "/mount/enable");  // both axes together
    } else if (path == "/mount/find_home") {
      s = mount.find_home();
    } else if (path == "/mount/stop") {
      s = mount.stop();
    } else if (path == "/mount/park") {
      s = mount.park();
    } else if (path == "/mount/tracking_on" || path == "/mount/tracking_off") {
      s = mount.set_tracking(path == "/mount/tracking_on");
    } else if (path == "/mount/goto_ra_dec_j2000") {
      auto ra = number(req, "ra_hours");
      auto dec = number(req, "dec_degs");
      if (!ra || !dec) return bad_request("ra_hours and dec_degs must be numbers");
      s = mount.goto_ra_dec_j2000({core::Angle::from_hours(*ra), core::Angle::from_deg(*dec)});
    } else if (path == "/mount/goto_alt_az") {
      auto alt = number(req, "alt_degs");
      auto az = number(req, "az_degs");
      if (!alt || !az) return bad_request("alt_degs and az_degs must be numbers");
      s = mount.goto_alt_az(core::Angle::from_deg(*alt), core::Angle::from_deg(*az));
    } else if (path == "/mount/offset") {
      double add[4] = {0, 0, 0, 0};
      bool reset = false, any = false;
      const char* axes[4] = {"ra", "dec", "axis0", "axis1"};
      for (const auto& [key, value] : req.params) {
        bool known = false;
        for (int i = 0; i < 4; ++i) {
          if (key == fmt::format("{}_add_arcsec", axes[i])) {
            auto v = number(req, key.c_str());
            if (!v) return bad_request(key + " must be a number");
            add[i] += *v;
            known = any = true;
          } else if (key == fmt::format("{}_reset", axes[i])) {
            reset = known = any = true;
          }
        }
        if (!known) return bad_request("offset parameter " + key + " is not supported");
      }
      if (!any) return bad_request("offset needs a parameter");
      if (reset) s = mount.offset_reset();
      if (s && (add[0] != 0 || add[1] != 0 || add[2] != 0 || add[3] != 0))
        s = mount.offset_add_arcsec(add[0], add[1], add[2], add[3]);
    } else if (path.starts_with("/mount/model/")) {
      if (auto a = handle_model(mount, req, s)) return *a;
    } else {
      return {404, "Command not found\n"};
    }
    if (!s) return {500, "Internal server error\n" + s.error().message + "\n"};
    return {200, status_body(mount, version)};
  }

  void serve(const httplib::Request& req, httplib::Response& res) {
    ++requests;
    auto promise = std::make_shared<std::promise<Answer>>();
    std::future<Answer> future = promise->get_future();
    // httplib's Request lives until this handler returns; the executor job may outlive a
    // time-out here, so it gets its own copy.
    auto copy = std::make_shared<httplib::Request>(req);
    sim::MountSim* m = &mount;
    const bool posted = executor.post([m, version = options.version, promise, copy] {
      promise->set_value(handle(*m, version, *copy));
    });
    Answer a{503, "Service unavailable\nsimulator executor is gone\n"};
    if (posted) {
      const auto wait = std::chrono::duration<double>(options.reply_timeout_s);
      if (future.wait_for(wait) == std::future_status::ready)
        a = future.get();
      else
        a = {503, "Service unavailable\nsimulator did not answer in time\n"};
    }
    res.status = a.status;
    res.set_content(a.body, "text/plain");
  }
};

core::Result<std::unique_ptr<Pwi4Server>> Pwi4Server::start(const Pwi4ServerOptions& options,
                                                            sim::MountSim& mount,
                                                            actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto impl = std::unique_ptr<Impl>(new Impl{options, mount, executor, {}, {}, 0, {}});
  Impl* p = impl.get();
  auto handler = [p](const httplib::Request& req, httplib::Response& res) { p->serve(req, res); };
  p->server.Get(".*", handler);
  p->server.Post(".*", handler);
  if (options.port == 0) {
    p->port = p->server.bind_to_any_port(options.host);
  } else {
    p->port = p->server.bind_to_port(options.host, options.port) ? options.port : -1;
  }
  if (p->port <= 0)
    return core::fail(
        core::ErrorCode::kUnavailable,
        fmt::format("PWI4 simulator cannot listen on {}:{}", options.host, options.port));
  p->listener = std::thread([p] { p->server.listen_after_bind(); });
  return std::unique_ptr<Pwi4Server>(new Pwi4Server(std::move(impl)));
}

Pwi4Server::Pwi4Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Pwi4Server::~Pwi4Server() {
  stop();
}

int Pwi4Server::port() const {
  return impl_->port;
}

std::size_t Pwi4Server::requests() const {
  return impl_->requests.load();
}

void Pwi4Server::stop() {
  if (!impl_->listener.joinable()) return;
  impl_->server.stop();
  impl_->listener.join();
}

}  // namespace lvmagp::sim_devices
