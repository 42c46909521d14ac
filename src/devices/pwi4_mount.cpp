#include "devices/pwi4_mount.hpp"

#include <charconv>
#include <cmath>

#include <fmt/format.h>
#include <httplib.h>

#include "devices/proxy_common.hpp"
#include "devices/worker.hpp"

namespace lvmagp::devices {

namespace {

using core::ErrorCode;

std::string num(double v) {
  return fmt::format("{:.8f}", v);
}

std::string url_encode(std::string_view s) {
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~')
      out += static_cast<char>(c);
    else
      out += fmt::format("%{:02X}", c);  // '+' and ' ' included (PWI4 wants %20)
  }
  return out;
}

std::optional<double> to_double(const std::string& s) {
  if (s == "NaN" || s == "nan") return std::nan("");
  double v = 0.0;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || p != end) return std::nullopt;
  return v;
}

}  // namespace

core::Status Pwi4Options::validate() const {
  if (host.empty()) return core::fail(ErrorCode::kInvalidArgument, "Pwi4Options.host is empty");
  if (port < 1 || port > 65535)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("Pwi4Options.port = {} must be in [1, 65535]", port));
  for (auto [name, v] : {std::pair{"http_timeout_s", http_timeout_s},
                         {"poll_period_s", poll_period_s},
                         {"slew_time_limit_s", slew_time_limit_s}})
    if (!(v > 0.0) || !std::isfinite(v))
      return core::fail(ErrorCode::kInvalidArgument,
                        fmt::format("Pwi4Options.{} = {} must be finite and > 0", name, v));
  if (settle_checks < 1)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("Pwi4Options.settle_checks = {} must be >= 1", settle_checks));
  return core::ok();
}

core::Result<Pwi4Reply> parse_pwi4_reply(std::string_view body) {
  Pwi4Reply out;
  std::size_t start = 0;
  int line_no = 0;
  while (start <= body.size()) {
    std::size_t end = body.find('\n', start);
    if (end == std::string_view::npos) end = body.size();
    std::string_view line = body.substr(start, end - start);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!line.empty()) {
      const std::size_t eq = line.find('=');
      if (eq == std::string_view::npos)
        return core::fail(ErrorCode::kParse, fmt::format("PWI4 reply line {} '{}' is not key=value",
                                                         line_no, std::string(line.substr(0, 80))));
      out.insert_or_assign(std::string(line.substr(0, eq)), std::string(line.substr(eq + 1)));
    }
    if (end == body.size()) break;
    start = end + 1;
  }
  return out;
}

core::Result<MountState> pwi4_mount_state(const Pwi4Reply& r) {
  std::string bad;
  auto number = [&](std::string_view key) {
    auto it = r.find(key);
    if (it == r.end()) return std::nan("");
    auto v = to_double(it->second);
    if (!v) {
      if (bad.empty()) bad = fmt::format("{}={}", key, it->second);
      return std::nan("");
    }
    return *v;
  };
  auto boolean = [&](std::string_view key) {
    auto it = r.find(key);
    if (it == r.end()) return false;
    if (it->second == "true" || it->second == "True") return true;
    if (it->second != "false" && it->second != "False" && bad.empty())
      bad = fmt::format("{}={}", key, it->second);
    return false;
  };
  MountState m;
  m.connected = boolean("mount.is_connected");
  m.slewing = boolean("mount.is_slewing");
  m.tracking = boolean("mount.is_tracking");
  m.j2000 = {core::Angle::from_hours(number("mount.ra_j2000_hours")),
             core::Angle::from_deg(number("mount.dec_j2000_degs"))};
  m.altitude = core::Angle::from_deg(number("mount.altitude_degs"));
  m.azimuth = core::Angle::from_deg(number("mount.azimuth_degs"));
  m.field_angle = core::Angle::from_deg(number("mount.field_angle_here_degs"));
  m.field_angle_rate_deg_per_s = number("mount.field_angle_rate_at_target_degs_per_sec");
  auto axis = [&](const std::string& a) {
    MountAxisState s;
    s.enabled = boolean("mount." + a + ".is_enabled");
    s.position_deg = number("mount." + a + ".position_degs");
    s.rms_error_arcsec = number("mount." + a + ".rms_error_arcsec");
    s.dist_to_target_arcsec = number("mount." + a + ".dist_to_target_arcsec");
    return s;
  };
  m.axis0 = axis("axis0");
  m.axis1 = axis("axis1");
  auto offset = [&](const char* a) {
    const std::string key = fmt::format("mount.offsets.{}_arcsec.total", a);
    return r.count(key) ? number(key) : 0.0;
  };
  m.offset_ra_arcsec = offset("ra");
  m.offset_dec_arcsec = offset("dec");
  m.offset_axis0_arcsec = offset("axis0");
  m.offset_axis1_arcsec = offset("axis1");
  if (auto it = r.find("mount.model.filename"); it != r.end()) m.model.filename = it->second;
  auto count = [&](const char* key) {
    return r.count(key) ? static_cast<int>(std::lround(number(key))) : 0;
  };
  m.model.num_points_total = count("mount.model.num_points_total");
  m.model.num_points_enabled = count("mount.model.num_points_enabled");
  m.model.rms_error_arcsec =
      r.count("mount.model.rms_error_arcsec") ? number("mount.model.rms_error_arcsec") : 0.0;
  if (!bad.empty())
    return core::fail(ErrorCode::kParse, fmt::format("PWI4 status value is malformed: {}", bad));
  return m;
}

// ---------------------------------------------------------------------------------------------

struct Pwi4Mount::Impl {
  Pwi4Options options;
  actor::Executor& ex;
  detail::Worker worker;  // last but one: joined before `ex` could go
};

core::Result<std::unique_ptr<Pwi4Mount>> Pwi4Mount::create(const Pwi4Options& options,
                                                           actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto impl = std::shared_ptr<Impl>(new Impl{options, executor, {}});
  return std::unique_ptr<Pwi4Mount>(new Pwi4Mount(std::move(impl)));
}

Pwi4Mount::~Pwi4Mount() = default;

const Pwi4Options& Pwi4Mount::options() const {
  return impl_->options;
}

namespace {
struct Call {
  actor::Event done;
  core::Result<Pwi4Reply> result = core::fail(ErrorCode::kInternal, "no reply");
};

core::Result<Pwi4Reply> http_get(const Pwi4Options& o, const std::string& target) {
  httplib::Client client(o.host, o.port);
  const double t = o.http_timeout_s;
  const auto sec = static_cast<time_t>(t);
  const auto usec = static_cast<time_t>((t - static_cast<double>(sec)) * 1e6);
  client.set_connection_timeout(sec, usec);
  client.set_read_timeout(sec, usec);
  client.set_write_timeout(sec, usec);
  const std::string where = fmt::format("PWI4 at {}:{}", o.host, o.port);
  const std::string path = target.substr(0, target.find('?'));
  httplib::Result res = client.Get(target);
  if (!res)
    return core::fail(ErrorCode::kUnavailable, fmt::format("{}: {} failed: {}", where, path,
                                                           httplib::to_string(res.error())));
  const std::string body = res->body;
  auto fail_http = [&](ErrorCode code, const char* what) -> core::Result<Pwi4Reply> {
    std::string detail = body.substr(0, 300);
    while (!detail.empty() && (detail.back() == '\n' || detail.back() == '\r')) detail.pop_back();
    return core::fail(code, fmt::format("{}: {}: HTTP {} {}{}{}", where, path, res->status, what,
                                        detail.empty() ? "" : ": ", detail));
  };
  switch (res->status) {
    case 200:
      break;
    case 404:
      return fail_http(ErrorCode::kNotFound, "Command not found");
    case 400:
      return fail_http(ErrorCode::kInvalidArgument, "Bad request");
    case 500: {
      ErrorCode code = detail::guess_code(body);
      if (code == ErrorCode::kUnavailable || code == ErrorCode::kNotFound)
        code = ErrorCode::kInternal;
      return fail_http(code, "Internal server error");
    }
    default:
      return fail_http(ErrorCode::kUnavailable, "unexpected status");
  }
  auto parsed = parse_pwi4_reply(body);
  if (!parsed)
    return core::fail(ErrorCode::kParse,
                      fmt::format("{}: {}: {}", where, path, parsed.error().message));
  return parsed;
}
}  // namespace

Async<Pwi4Reply> Pwi4Mount::get(std::string path,
                                std::vector<std::pair<std::string, std::string>> query) {
  std::string target = path;
  for (std::size_t i = 0; i < query.size(); ++i)
    target += (i == 0 ? "?" : "&") + url_encode(query[i].first) + "=" + url_encode(query[i].second);
  auto call = std::make_shared<Call>();
  // The HTTP call runs on the worker; its result is posted back into the executor, where the
  // waiting coroutine wakes. A call whose waiter was cancelled just drops its result.
  impl_->worker.submit(
      [options = impl_->options, target, call, guard = impl_->ex.guard()]() mutable {
        auto result = http_get(options, target);
        guard->post([call, result = std::move(result)]() mutable {
          call->result = std::move(result);
          call->done.set();
        });
      });
  auto wait = call->done.wait(impl_->ex);
  if (core::Status s = co_await std::move(wait); !s) co_return tl::unexpected(s.error());
  co_return std::move(call->result);
}

Async<MountState> Pwi4Mount::status() {
  auto op = get("/status", {});
  auto r = co_await std::move(op);
  if (!r) co_return tl::unexpected(r.error());
  auto m = pwi4_mount_state(*r);
  if (m) m->timestamp = impl_->ex.now();
  co_return m;
}

asio::awaitable<core::Status> Pwi4Mount::wait_idle() {
  const core::TimePoint deadline =
      impl_->ex.now() + actor::seconds(impl_->options.slew_time_limit_s);
  int idle = 0;
  for (;;) {
    auto sleep = actor::sleep_for(impl_->ex, actor::seconds(impl_->options.poll_period_s));
    if (core::Status s = co_await std::move(sleep); !s) co_return s;
    auto op = status();
    auto st = co_await std::move(op);
    if (!st) co_return tl::unexpected(st.error());
    idle = st->slewing ? 0 : idle + 1;
    if (idle >= impl_->options.settle_checks) co_return core::ok();
    if (impl_->ex.now() >= deadline)
      co_return core::fail(ErrorCode::kTimeout, fmt::format("PWI4 still slewing after {} s",
                                                            impl_->options.slew_time_limit_s));
  }
}

AsyncStatus Pwi4Mount::goto_ra_dec_j2000(core::SkyPosition target) {
  const double ra_h = target.ra.wrap_0_360().hours(), dec = target.dec.deg();
  if (!std::isfinite(ra_h) || !(dec >= -90.0 && dec <= 90.0))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("goto target Dec {} deg is outside [-90, 90]", dec));
  auto op = get("/mount/goto_ra_dec_j2000", {{"ra_hours", num(ra_h)}, {"dec_degs", num(dec)}});
  if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  auto wait = wait_idle();
  co_return co_await std::move(wait);
}

AsyncStatus Pwi4Mount::goto_alt_az(core::Angle altitude, core::Angle azimuth) {
  const double alt = altitude.deg(), az = azimuth.wrap_0_360().deg();
  if (!(alt >= -90.0 && alt <= 90.0) || !std::isfinite(az))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("goto altitude {} deg is outside [-90, 90]", alt));
  auto op = get("/mount/goto_alt_az", {{"alt_degs", num(alt)}, {"az_degs", num(az)}});
  if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  auto wait = wait_idle();
  co_return co_await std::move(wait);
}

AsyncStatus Pwi4Mount::offset(const MountOffset& offset) {
  const MountOffset o = offset;  // copied before the first suspension
  std::vector<std::pair<std::string, std::string>> query;
  for (auto [axis, v] : {std::pair{"ra", o.ra_arcsec},
                         {"dec", o.dec_arcsec},
                         {"axis0", o.axis0_arcsec},
                         {"axis1", o.axis1_arcsec}}) {
    if (!std::isfinite(v))
      co_return core::fail(ErrorCode::kInvalidArgument,
                           fmt::format("offset {} {} arcsec is not finite", axis, v));
    if (v != 0.0) query.emplace_back(fmt::format("{}_add_arcsec", axis), num(v));
  }
  if (!(o.axis_error_arcsec > 0.0) || !(o.timeout_s >= 0.0))
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("offset axis_error {} arcsec must be > 0 and timeout {} s >= 0",
                    o.axis_error_arcsec, o.timeout_s));
  if (!query.empty()) {
    auto op = get("/mount/offset", std::move(query));
    if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  }
  auto wait = wait_settled(o.axis_error_arcsec, o.timeout_s);
  core::Status s = co_await std::move(wait);
  // lvmpwi: "Timed out applying offset." is a warning; the offset stays applied.
  if (!s && s.error().code == ErrorCode::kTimeout) co_return core::ok();
  co_return s;
}

AsyncStatus Pwi4Mount::wait_settled(double axis_error_arcsec, double timeout_s) {
  return detail::poll_settled(
      impl_->ex, [this] { return status(); }, axis_error_arcsec, timeout_s,
      impl_->options.poll_period_s,
      fmt::format("PWI4 at {}:{}", impl_->options.host, impl_->options.port));
}

AsyncStatus Pwi4Mount::set_tracking(bool on) {
  auto op = get(on ? "/mount/tracking_on" : "/mount/tracking_off", {});
  if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  co_return core::ok();
}

AsyncStatus Pwi4Mount::park() {
  auto op = get("/mount/park", {});
  if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  auto wait = wait_idle();
  co_return co_await std::move(wait);
}

AsyncStatus Pwi4Mount::stop() {
  auto op = get("/mount/stop", {});
  if (auto r = co_await std::move(op); !r) co_return tl::unexpected(r.error());
  co_return core::ok();
}

// The model endpoints answer with the full status: its mount.model block.
Async<PointingModelState> Pwi4Mount::model_call(
    std::string path, std::vector<std::pair<std::string, std::string>> q) {
  auto op = get(std::move(path), std::move(q));
  auto r = co_await std::move(op);
  if (!r) co_return tl::unexpected(r.error());
  auto m = pwi4_mount_state(*r);
  if (!m) co_return tl::unexpected(m.error());
  co_return m->model;
}

namespace {
std::string index_list(const std::vector<int>& points) {
  std::string out;
  for (int p : points) out += (out.empty() ? "" : ",") + std::to_string(p);
  return out;
}
}  // namespace

Async<PointingModelState> Pwi4Mount::model_add_point(core::SkyPosition actual) {
  const double ra_h = actual.ra.wrap_0_360().hours(), dec = actual.dec.deg();
  if (!std::isfinite(ra_h) || !(dec >= -90.0 && dec <= 90.0))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("model point Dec {} deg is outside [-90, 90]", dec));
  auto op = model_call("/mount/model/add_point",
                       {{"ra_j2000_hours", num(ra_h)}, {"dec_j2000_degs", num(dec)}});
  co_return co_await std::move(op);
}

Async<PointingModelState> Pwi4Mount::model_set_enabled(std::vector<int> points, bool enabled) {
  auto op = model_call(enabled ? "/mount/model/enable_point" : "/mount/model/disable_point",
                       {{"index", index_list(points)}});
  co_return co_await std::move(op);
}

Async<PointingModelState> Pwi4Mount::model_delete_points(std::vector<int> points) {
  auto op = model_call("/mount/model/delete_point", {{"index", index_list(points)}});
  co_return co_await std::move(op);
}

Async<PointingModelState> Pwi4Mount::model_clear() {
  auto op = model_call("/mount/model/clear_points", {});
  co_return co_await std::move(op);
}

Async<PointingModelState> Pwi4Mount::model_save(std::string filename) {
  if (filename.empty())
    co_return core::fail(ErrorCode::kInvalidArgument, "the pointing-model file name is empty");
  auto op = model_call("/mount/model/save", {{"filename", filename}});
  co_return co_await std::move(op);
}

Async<PointingModelState> Pwi4Mount::model_load(std::string filename) {
  if (filename.empty())
    co_return core::fail(ErrorCode::kInvalidArgument, "the pointing-model file name is empty");
  auto op = model_call("/mount/model/load", {{"filename", filename}});
  co_return co_await std::move(op);
}

}  // namespace lvmagp::devices
