// The camera proxy: lvm.<tel>.agcam (lvmcam/basecam's expose and status), frames read from the
// RAW extension of the file named by the `filename {camera, filename}` keyword.
#include <algorithm>
#include <cmath>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <asio/co_spawn.hpp>
#include <asio/detached.hpp>
#include <asio/post.hpp>
#include <asio/use_awaitable.hpp>

#include "core/time.hpp"
#include "devices/proxy_common.hpp"
#include "image/fits.hpp"

namespace lvmagp::devices {

namespace {

using core::ErrorCode;
using detail::member;

struct Request {
  std::string camera;
  ExposeRequest request;
  actor::Event done;
  std::optional<core::Result<Frame>> result;
};

const char* type_flag(ImageType t) {
  switch (t) {
    case ImageType::kObject:
      return "--object";
    case ImageType::kDark:
      return "--dark";
    case ImageType::kBias:
      return "--bias";
    case ImageType::kFlat:
      return "--flat";
  }
  return "--object";
}

// "/data/agcam/61000/lvm.sci.agcam.east_00000012.fits" -> 12.
std::uint64_t frame_number_of(const std::string& filename) {
  const auto dot = filename.rfind(".fits");
  const auto us = filename.rfind('_', dot);
  if (dot == std::string::npos || us == std::string::npos || us + 1 >= dot) return 0;
  std::uint64_t n = 0;
  for (std::size_t i = us + 1; i < dot; ++i) {
    if (filename[i] < '0' || filename[i] > '9') return 0;
    n = n * 10 + static_cast<std::uint64_t>(filename[i] - '0');
  }
  return n;
}

core::Result<Frame> read_frame(const std::string& camera, const std::string& filename,
                               const ExposeRequest& request) {
  auto fits = image::read_fits_image(filename, "RAW");
  if (!fits) return tl::unexpected(fits.error());
  Frame f;
  f.camera = camera;
  f.filename = filename;
  f.frame_number = frame_number_of(filename);
  const image::ImageF& px = fits->pixels;
  f.image = image::ImageU16(px.width(), px.height());
  auto out = f.image.pixels();
  auto in = px.pixels();
  for (std::size_t i = 0; i < in.size(); ++i)
    out[i] = static_cast<std::uint16_t>(std::clamp(std::lround(in[i]), 0L, 65535L));
  f.header = std::move(fits->header);
  f.exptime_s = f.header.get_double_or("EXPTIME", request.exptime_s);
  if (auto t = image::date_obs(f.header); t && *t)
    if (auto tp = (*t)->to_time_point()) f.start = *tp;
  return f;
}

class AgcamChannel : public std::enable_shared_from_this<AgcamChannel> {
 public:
  AgcamChannel(actor::Client& client, actor::Executor& ex, std::string actor,
               const ProxyOptions& options)
      : link_{client, ex, std::move(actor), options} {}

  Async<Frame> expose(std::string camera, ExposeRequest request) {
    if (!std::isfinite(request.exptime_s) || request.exptime_s < 0.0)
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("camera {}: exptime {} s must be finite and >= 0", camera,
                                       request.exptime_s));
    if (request.type == ImageType::kBias) request.exptime_s = 0.0;
    if (active_.count(camera) != 0)
      co_return core::fail(ErrorCode::kBusy, fmt::format("camera {} is already exposing", camera));
    auto r = std::make_shared<Request>();
    r->camera = camera;
    r->request = request;
    queue_.push_back(r);
    active_.insert(camera);
    if (!dispatching_) {
      dispatching_ = true;
      asio::co_spawn(link_.ex.io(), dispatch(shared_from_this()), asio::detached);
    }
    auto wait = r->done.wait(link_.ex);
    if (core::Status s = co_await std::move(wait); !s) co_return tl::unexpected(s.error());
    co_return std::move(*r->result);
  }

  bool exposing(const std::string& camera) const { return active_.count(camera) != 0; }

  Async<CameraState> status(std::string camera) {
    auto op = detail::send(link_, "status " + camera, link_.options.command_time_limit_s);
    auto r = co_await std::move(op);
    if (!r) co_return tl::unexpected(r.error());
    CameraState c;
    c.camera = camera;
    c.exposing = exposing(camera);
    bool found = false;
    for (const actor::Reply& reply : r->replies) {
      const actor::Json* st = reply.keyword("status");
      const actor::Json* cam = member(st, "camera");
      if (!cam || !cam->is_string() || cam->get<std::string>() != camera) continue;
      found = true;
      const actor::Json* state = member(st, "camera_state");
      if (state && state->is_string() && state->get<std::string>() == "exposing") c.exposing = true;
      c.temperature_degc = detail::as_number(member(st, "temperature")).value_or(std::nan(""));
    }
    if (!found)
      co_return core::fail(ErrorCode::kNotFound,
                           fmt::format("{} status: no status for camera {}", link_.actor, camera));
    co_return c;
  }

 private:
  static asio::awaitable<void> dispatch(std::shared_ptr<AgcamChannel> self) {
    // Let the exposures requested in this executor turn join the batch.
    co_await asio::post(self->link_.ex.io(), asio::use_awaitable);
    while (!self->queue_.empty()) {
      std::vector<std::shared_ptr<Request>> batch{self->queue_.front()};
      self->queue_.pop_front();
      const ExposeRequest& first = batch.front()->request;
      for (auto it = self->queue_.begin(); it != self->queue_.end();) {
        if ((*it)->request.exptime_s == first.exptime_s && (*it)->request.type == first.type) {
          batch.push_back(*it);
          it = self->queue_.erase(it);
        } else {
          ++it;
        }
      }
      auto op = self->run_batch(batch);
      co_await std::move(op);
      for (const auto& r : batch) {
        self->active_.erase(r->camera);
        r->done.set();
      }
    }
    self->dispatching_ = false;
  }

  asio::awaitable<void> run_batch(const std::vector<std::shared_ptr<Request>>& batch) {
    const ExposeRequest& req = batch.front()->request;
    std::string cmd = "expose";
    for (const auto& r : batch) cmd += " " + r->camera;
    cmd += fmt::format(" {} {}", detail::token(req.exptime_s), type_flag(req.type));
    actor::SendOptions options;
    options.time_limit_s = req.exptime_s + link_.options.expose_margin_s;
    const double limit = *options.time_limit_s;
    std::string consumer = link_.actor;
    auto op = link_.client.send_command(std::move(consumer), cmd, std::move(options));
    actor::CommandResult result = co_await std::move(op);
    std::map<std::string, std::string> files, errors;
    for (const actor::Reply& reply : result.replies) {
      if (const actor::Json* fk = reply.keyword("filename")) {
        const actor::Json* cam = member(fk, "camera");
        const actor::Json* name = member(fk, "filename");
        if (cam && cam->is_string() && name && name->is_string())
          files[cam->get<std::string>()] = name->get<std::string>();
      }
      if (const actor::Json* ek = reply.keyword("error")) {
        const actor::Json* cam = member(ek, "camera");
        const actor::Json* text = member(ek, "error");
        if (cam && cam->is_string())
          errors[cam->get<std::string>()] =
              text && text->is_string() ? text->get<std::string>() : actor::dump_json(*ek);
      }
    }
    for (const auto& r : batch) {
      if (auto f = files.find(r->camera); f != files.end()) {
        r->result = read_frame(r->camera, f->second, r->request);
        continue;
      }
      std::string text;
      ErrorCode code = ErrorCode::kUnavailable;
      if (auto e = errors.find(r->camera); e != errors.end()) {
        text = e->second;
        code = detail::guess_code(text);
      } else if (result.timed_out || result.status == actor::CommandStatus::kTimedOut) {
        text = fmt::format("no frame within {} s", limit);
        code = ErrorCode::kTimeout;
      } else if (!result.ok()) {
        text = result.error_text();
        code = text.find("Failed routing") != std::string::npos ? ErrorCode::kUnavailable
                                                                : detail::guess_code(text);
      } else {
        text = "the expose finished without a filename keyword for this camera";
      }
      if (code == ErrorCode::kNotFound) code = ErrorCode::kUnavailable;
      r->result = core::Result<Frame>(
          core::fail(code, fmt::format("{} expose camera {}: {}", link_.actor, r->camera, text)));
    }
  }

  detail::ProxyLink link_;
  std::deque<std::shared_ptr<Request>> queue_;
  std::set<std::string> active_;  // cameras with an exposure queued or running
  bool dispatching_ = false;
};

class ProxyCamera final : public Camera {
 public:
  ProxyCamera(std::shared_ptr<AgcamChannel> channel, std::string name)
      : channel_(std::move(channel)), name_(std::move(name)) {}
  const std::string& name() const override { return name_; }
  Async<CameraState> status() override {
    auto op = channel_->status(name_);
    co_return co_await std::move(op);
  }
  Async<Frame> expose(ExposeRequest request) override {
    auto op = channel_->expose(name_, request);
    co_return co_await std::move(op);
  }

 private:
  std::shared_ptr<AgcamChannel> channel_;
  std::string name_;
};

}  // namespace

std::vector<std::shared_ptr<Camera>> make_proxy_cameras(actor::Client& client,
                                                        actor::Executor& executor,
                                                        std::string actor,
                                                        const std::vector<std::string>& cameras,
                                                        const ProxyOptions& options) {
  auto channel = std::make_shared<AgcamChannel>(client, executor, std::move(actor), options);
  std::vector<std::shared_ptr<Camera>> out;
  for (const std::string& c : cameras) out.push_back(std::make_shared<ProxyCamera>(channel, c));
  return out;
}

core::Result<TelescopeDevices> make_proxy_devices(actor::Client& client, actor::Executor& executor,
                                                  const core::ObservatoryConfig& config,
                                                  std::string_view telescope,
                                                  const ProxyOptions& options) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto it = config.telescopes.find(telescope);
  if (it == config.telescopes.end()) {
    std::string known;
    for (const auto& [name, _] : config.telescopes) known += (known.empty() ? "" : ", ") + name;
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("no telescope '{}' in the config (known: {})", telescope, known));
  }
  const core::TelescopeConfig& tc = it->second;
  ProxyOptions o = options;
  o.focuser = tc.focuser;
  o.fiber_selector = tc.fiber_selector;
  TelescopeDevices d;
  d.telescope = std::string(telescope);
  d.mount = make_proxy_mount(client, executor, pwi_actor(telescope), o);
  d.focuser = make_proxy_focuser(client, executor, focuser_actor(telescope), o);
  if (tc.has_kmirror) d.kmirror = make_proxy_kmirror(client, executor, kmirror_actor(telescope), o);
  if (tc.has_fiber_selector)
    d.fiber_selector = make_proxy_fiber_selector(client, executor, kFiberSelectorActor, o);
  d.cameras = make_proxy_cameras(client, executor, agcam_actor(telescope), tc.cameras, o);
  return d;
}

}  // namespace lvmagp::devices
