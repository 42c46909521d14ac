#include "instruments/agcam_actor.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <regex>
#include <system_error>
#include <utility>

#include <spdlog/spdlog.h>
#include <asio/co_spawn.hpp>

#include "core/time.hpp"
#include "image/fits.hpp"

namespace lvmagp::instruments {
namespace {

using actor::CommandContext;
using actor::Json;
using actor::ParamType;

constexpr double kUnknown = -999.0;  // lvmcam's value for an unknown scraper keyword

struct AgcamState {
  AgcamActorOptions options;
  std::string root;  // where the frames go: options.data_dir or its fallback
  std::vector<std::shared_ptr<devices::Camera>> cameras;
  actor::Executor* executor = nullptr;
};
using StatePtr = std::shared_ptr<AgcamState>;

std::string image_type_name(devices::ImageType t) {
  switch (t) {
    case devices::ImageType::kObject:
      return "object";
    case devices::ImageType::kDark:
      return "dark";
    case devices::ImageType::kBias:
      return "bias";
    case devices::ImageType::kFlat:
      return "flat";
  }
  return "object";
}

devices::ImageType parse_image_type(const std::string& s) {
  if (s == "dark") return devices::ImageType::kDark;
  if (s == "bias") return devices::ImageType::kBias;
  if (s == "flat") return devices::ImageType::kFlat;
  return devices::ImageType::kObject;
}

std::string frame_path(const AgcamState& s, long sjd, const std::string& camera, long num) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%08ld", num);
  return (std::filesystem::path(s.root) / std::to_string(sjd) /
          ("lvm." + s.options.telescope + ".agcam." + camera + "_" + buf + ".fits"))
      .string();
}

// One more than the largest frame number of the day's files of this telescope.
long next_frame_number(const AgcamState& s, long sjd) {
  const std::filesystem::path dir = std::filesystem::path(s.root) / std::to_string(sjd);
  std::error_code ec;
  long best = 0;
  if (!std::filesystem::is_directory(dir, ec)) return 1;
  const std::regex re("lvm\\." + s.options.telescope + "\\.agcam\\.[A-Za-z0-9]+_([0-9]{8})\\.fits");
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::smatch m;
    const std::string name = it->path().filename().string();
    if (std::regex_match(name, m, re)) best = std::max(best, std::stol(m[1].str()));
  }
  return best + 1;
}

void set_if_missing(image::Header& h, const std::string& key, image::HeaderCard::Value v,
                    const std::string& comment = {}) {
  if (!h.contains(key)) h.set(key, std::move(v), comment);
}

// The basecam/lvmcam RAW cards the driver's header may lack.
void complete_raw_header(const AgcamState& s, const devices::Frame& f, const std::string& camera,
                         devices::ImageType type, double exptime_requested, double temperature,
                         image::Header& h) {
  const auto& o = s.options;
  set_if_missing(h, "VCAM", std::string("lvmagp ") + kInstrumentsVersion,
                 "Version of the camera library");
  set_if_missing(h, "BASECAMV", std::string(kInstrumentsVersion), "Version of basecam (lvmagp)");
  set_if_missing(h, "CAMNAME", camera, "Camera name");
  auto uid = o.camera_uids.find(camera);
  set_if_missing(h, "CAMUID",
                 uid != o.camera_uids.end() ? uid->second : "sim-" + o.telescope + "-" + camera,
                 "Camera UID");
  set_if_missing(h, "IMAGETYP", image_type_name(type), "The image type of the file");
  set_if_missing(h, "EXPTIME", f.exptime_s, "Exposure time of single integration [s]");
  set_if_missing(h, "EXPTIMEN", exptime_requested, "Total exposure time [s]");
  set_if_missing(h, "STACK", std::int64_t{1}, "Number of stacked frames");
  set_if_missing(h, "STACKFUN", std::string("median"), "Function used for stacking");
  if (!h.contains("DATE-OBS")) {
    auto utc = core::Time::from_time_point(f.start);
    if (utc) {
      if (auto tai = utc->to(core::TimeScale::kTai)) {
        if (auto iso = tai->to_iso(3))
          h.set("DATE-OBS", *iso, "Time of the start of the exposure [TAI]");
      }
    }
    set_if_missing(h, "TIMESYS", std::string("TAI"), "Time reference system");
  } else {
    set_if_missing(h, "TIMESYS", std::string("TAI"), "Time reference system");
  }
  set_if_missing(h, "OBSERVAT", std::string("LCO"), "Observatory");
  set_if_missing(h, "TELESCOP", o.telescope, "Telescope that took the image");
  set_if_missing(h, "INSTRUME", std::string("LVM"), "SDSS-V Local Volume Mapper");
  set_if_missing(h, "GAIN", o.gain_e_per_adu, "[e-/ADU] Camera gain");
  set_if_missing(h, "BINX", std::int64_t{1}, "Horizontal binning");
  set_if_missing(h, "BINY", std::int64_t{1}, "Vertical binning");
  set_if_missing(h, "CamType", o.camera_type, "Camera model");
  // A camera without a temperature sensor reports NaN, which FITS cannot hold.
  set_if_missing(h, "CamTemp", std::isfinite(temperature) ? temperature : kUnknown,
                 "[C] Camera temperature");
  set_if_missing(h, "PIXSIZE", o.pixsize_um, "[um] Pixel size");
  set_if_missing(h, "PIXSCALE", o.pixscale_arcsec, "[arcsec/pix] Scaled pixel size");
  set_if_missing(h, "GenRevX", false, "GenICam ReverseX");
  set_if_missing(h, "GenRevY", true, "GenICam ReverseY");
  for (const char* k :
       {"LMST",     "RA",      "DEC",      "ALT",      "AZ",       "FIELDROT", "AIRMASS",
        "PWA0POS",  "PWA0T",   "PWA1POS",  "PWA1T",    "KMIRDROT", "KMIRSTEP", "FOCUSDT",
        "BENTEMPI", "BENHUMI", "BENPRESI", "BENTEMPO", "BENHUMO",  "BENPRESO"}) {
    set_if_missing(h, k, kUnknown);
  }
}

// lvmcam's PROC header (models/proc.py) before lvmguider fills it.
image::Header proc_header(const AgcamState& s, const std::string& camera, const std::string& path) {
  image::Header h;
  h.set("TELESCOP", s.options.telescope, "Telescope that took the image");
  h.set("CAMNAME", camera, "Camera name");
  h.set("DARKFILE", std::string(""), "Dark frame used");
  h.set("DIRNAME", std::filesystem::path(path).parent_path().string(), "Directory of the file");
  h.set("GUIDERV", std::string(""), "Version of lvmguider");
  h.set("SOURCESF", std::string(""), "Sources file");
  h.set("FWHM", kUnknown, "[arcsec] Median FWHM of sources");
  h.set("RA", kUnknown, "[deg] Measured RA of the field");
  h.set("DEC", kUnknown, "[deg] Measured Dec of the field");
  h.set("PA", kUnknown, "[deg] Measured PA of the field");
  h.set("ZEROPT", kUnknown, "[mag] Instrumental zero point");
  h.set("ORIGFILE", std::filesystem::path(path).filename().string(), "Original file name");
  h.set("REPROC", false, "Has this file been reprocessed?");
  h.set("REFFILE", std::string(""), "Reference file");
  h.set("ISFSWEEP", false, "Is this a focus sweep frame?");
  h.set("SOLVED", false, "Has the frame been solved?");
  h.set("WCSMODE", std::string("none"), "How the WCS was determined");
  return h;
}

Json exposure_state(const std::string& camera, const std::string& state, devices::ImageType type,
                    double remaining, double exptime) {
  return Json{{"exposure_state",
               {{"camera", camera},
                {"state", state},
                {"image_type", image_type_name(type)},
                {"remaining_time", remaining},
                {"exposure_time", exptime},
                {"current_stack", 1},
                {"n_stack", 1}}}};
}

struct Batch {
  int remaining = 0;
  int failed = 0;
  actor::Event done;
};

asio::awaitable<void> expose_one(StatePtr s, CommandContext& c,
                                 std::shared_ptr<devices::Camera> cam, devices::ExposeRequest req,
                                 std::string path, std::shared_ptr<Batch> batch) {
  const std::string camera = cam->name();
  auto fail = [&](const std::string& error) {
    c.info(exposure_state(camera, "failed", req.type, 0.0, req.exptime_s));
    c.error(Json{{"error", {{"camera", camera}, {"error", error}}}});
    ++batch->failed;
  };
  c.info(Json{{"text", "exposing camera '" + camera + "'"}});
  c.info(exposure_state(camera, "integrating", req.type, req.exptime_s, req.exptime_s));
  double temperature = std::numeric_limits<double>::quiet_NaN();
  {
    auto sop = cam->status();
    auto st = co_await std::move(sop);
    if (st) temperature = st->temperature_degc;
  }
  auto op = cam->expose(req);
  auto frame = co_await std::move(op);
  if (!frame) {
    fail(error_text(frame.error()));
  } else {
    c.info(exposure_state(camera, "reading", req.type, 0.0, req.exptime_s));
    std::string written = frame->filename;
    if (written.empty() && !path.empty()) {
      image::Header raw = frame->header;
      complete_raw_header(*s, *frame, camera, req.type, req.exptime_s, temperature, raw);
      std::error_code ec;
      std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
      core::Status st =
          ec ? core::fail(core::ErrorCode::kIo,
                          "cannot create " + std::filesystem::path(path).parent_path().string() +
                              ": " + ec.message())
             : image::write_lvmcam_fits(path, frame->image, raw, proc_header(*s, camera, path),
                                        true);
      if (st) {
        written = path;
      } else {
        fail(error_text(st.error()));
      }
    }
    if (!written.empty()) {
      c.info(Json{{"filename", {{"camera", camera}, {"filename", written}}}});
      c.info(exposure_state(camera, "done", req.type, 0.0, req.exptime_s));
    }
  }
  if (--batch->remaining == 0) batch->done.set();
}

// The cameras named by `names` (all when empty); "" and a message for an unknown one.
std::vector<std::shared_ptr<devices::Camera>> select(const AgcamState& s, const Json& names,
                                                     std::string* error) {
  std::vector<std::shared_ptr<devices::Camera>> out;
  if (!names.is_array() || names.empty()) return s.cameras;
  for (const auto& n : names) {
    const std::string name = n.get<std::string>();
    auto it = std::find_if(s.cameras.begin(), s.cameras.end(),
                           [&](const auto& c) { return c->name() == name; });
    if (it == s.cameras.end()) {
      std::string known;
      for (const auto& c : s.cameras) known += (known.empty() ? "" : ", ") + c->name();
      *error = "Unknown camera '" + name + "' (known: " + known + ").";
      return {};
    }
    if (std::find(out.begin(), out.end(), *it) == out.end()) out.push_back(*it);
  }
  return out;
}

asio::awaitable<void> cmd_expose(StatePtr s, CommandContext& c) {
  std::string error;
  auto cams = select(*s, c.param("camera_names"), &error);
  if (cams.empty()) {
    c.fail(error.empty() ? "No cameras to expose." : error);
    co_return;
  }
  const devices::ImageType type =
      parse_image_type(c.param("image_type", "object").get<std::string>());
  double exptime = c.param("exptime").get<double>();
  if (type == devices::ImageType::kBias) exptime = 0.0;
  if (!std::isfinite(exptime) || exptime < 0.0 || exptime > s->options.max_exptime_s) {
    c.fail("EXPTIME " + std::to_string(exptime) + " s is outside [0, " +
           std::to_string(s->options.max_exptime_s) + "] s.");
    co_return;
  }
  const std::int64_t stack = c.param("stack", 1).get<std::int64_t>();
  const std::int64_t count = c.param("count", 1).get<std::int64_t>();
  if (stack != 1) {
    c.fail("expose -s " + std::to_string(stack) + ": stacking is not supported by this actor.");
    co_return;
  }
  if (count < 1) {
    c.fail("expose -c " + std::to_string(count) + ": COUNT must be >= 1.");
    co_return;
  }
  const Json filename = c.param("filename");
  if (!filename.is_null() && cams.size() > 1) {
    c.fail("expose -f FILENAME needs exactly one camera.");
    co_return;
  }
  const Json num_param = c.param("num");
  // A camera that is exposing for someone else: refuse before touching any camera.
  for (const auto& cam : cams) {
    auto sop = cam->status();
    auto st = co_await std::move(sop);
    if (st && st->exposing) {
      c.fail("Camera '" + cam->name() + "' is already exposing.");
      co_return;
    }
  }
  int failures = 0;
  for (std::int64_t k = 0; k < count; ++k) {
    std::string base_path;
    long num = 0;
    const long sjd = sjd_lco(c.now());
    num = num_param.is_number() ? static_cast<long>(num_param.get<std::int64_t>() + k)
                                : next_frame_number(*s, sjd);
    auto batch = std::make_shared<Batch>();
    batch->remaining = static_cast<int>(cams.size());
    for (const auto& cam : cams) {
      std::string path;
      if (!filename.is_null()) {
        std::filesystem::path f(filename.get<std::string>());
        path = f.is_absolute()
                   ? f.string()
                   : (std::filesystem::path(s->root) / std::to_string(sjd) / f).string();
      } else {
        path = frame_path(*s, sjd, cam->name(), num);
      }
      devices::ExposeRequest req;
      req.exptime_s = exptime;
      req.type = type;
      asio::co_spawn(s->executor->io(), expose_one(s, c, cam, req, path, batch),
                     [](std::exception_ptr) {});
    }
    auto wait = batch->done.wait(*s->executor);
    co_await std::move(wait);
    failures += batch->failed;
  }
  if (failures > 0) {
    c.fail("One or more cameras failed to expose.");
    co_return;
  }
  c.finish();
}

asio::awaitable<void> cmd_status(StatePtr s, CommandContext& c) {
  std::string error;
  auto cams = select(*s, c.param("cameras"), &error);
  if (cams.empty()) {
    c.fail(error.empty() ? "No cameras." : error);
    co_return;
  }
  for (const auto& cam : cams) {
    auto op = cam->status();
    auto st = co_await std::move(op);
    if (!st) {
      // basecam's status (actor/commands/status.py:29-35): the command fails at once.
      c.fail(Json{{"camera", cam->name()}, {"error", error_text(st.error())}});
      co_return;
    }
    c.info(Json{{"status",
                 {{"camera", cam->name()},
                  {"camera_state", st->exposing ? "exposing" : "idle"},
                  {"temperature", st->temperature_degc},
                  {"cooler", std::numeric_limits<double>::quiet_NaN()}}}});
  }
  c.finish();
}

void cmd_list(const StatePtr& s, CommandContext& c) {
  Json names = Json::array();
  for (const auto& cam : s->cameras) names.push_back(cam->name());
  c.finish(Json{{"cameras", names}, {"default_cameras", names}});
}

// lvmcam's reconnect (actor/commands/reconnect.py:22-70): every camera, a failure reported as
// `e` and the command finished all the same.
asio::awaitable<void> cmd_reconnect(StatePtr s, CommandContext& c) {
  for (const auto& cam : s->cameras) {
    const std::string name = cam->name();
    c.warning(Json{{"text", "reconnecting camera '" + name + "'"}});
    auto op = cam->status();
    auto st = co_await std::move(op);
    if (!st || !st->fault.empty()) {
      c.error(Json{{"text", "Camera " + name + " failed connecting: " +
                                (st ? st->fault : error_text(st.error()))}});
      continue;
    }
    c.info(Json{{"text", "Camera " + name + " connected"}});
  }
  c.finish();
}

}  // namespace

long sjd_lco(core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return 0;
  return static_cast<long>(std::floor(time->mjd() + 0.4));
}

core::Result<std::string> agcam_frame_root(const std::string& wanted, std::string* warning) {
  namespace fs = std::filesystem;
  std::vector<std::pair<fs::path, std::string>> candidates{{fs::path(wanted), ""}};
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg != nullptr && *xdg != '\0')
    candidates.push_back({fs::path(xdg) / "lvmagp" / "agcam", "$XDG_DATA_HOME"});
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0')
    candidates.push_back({fs::path(home) / ".local" / "share" / "lvmagp" / "agcam", "$HOME"});
  std::error_code tmp_ec;
  const fs::path tmp = fs::temp_directory_path(tmp_ec);
  candidates.push_back(
      {(tmp_ec ? fs::path("/tmp") : tmp) / "lvmagp" / "agcam", "the temporary directory"});
  std::string why;
  for (const auto& [dir, source] : candidates) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    // Writable only if a file can be made there (a read-only mount or another user's tree).
    const fs::path probe = dir / ".lvmagp-write-test";
    std::FILE* f = ec ? nullptr : std::fopen(probe.c_str(), "w");
    if (f != nullptr) {
      std::fclose(f);
      fs::remove(probe, ec);
      if (warning != nullptr)
        *warning = source.empty()
                       ? std::string()
                       : "agcam data directory " + wanted + " is not writable (" + why +
                             "); writing frames to " + dir.string() + " (" + source + ")";
      return dir.string();
    }
    if (why.empty()) why = ec ? ec.message() : std::string(std::strerror(errno));
  }
  return core::fail(core::ErrorCode::kIo, "no writable directory for the agcam frames: " + wanted +
                                              " (" + why + ") and every fallback failed");
}

core::Status AgcamActorOptions::validate() const {
  auto bad = [](const std::string& what) {
    return core::fail(core::ErrorCode::kInvalidArgument, what);
  };
  if (name.empty()) return bad("AgcamActorOptions.name is empty");
  if (data_dir.empty())
    return bad(
        "AgcamActorOptions.data_dir is empty (frames are always written; lvmcam: "
        "/data/agcam)");
  if (telescope.empty()) return bad("AgcamActorOptions.telescope is empty");
  if (!(max_exptime_s > 0.0)) return bad("AgcamActorOptions.max_exptime_s must be > 0");
  if (!(gain_e_per_adu > 0.0)) return bad("AgcamActorOptions.gain_e_per_adu must be > 0");
  return core::ok();
}

Json agcam_schema() {
  auto obj = [](Json props) { return Json{{"type", "object"}, {"properties", std::move(props)}}; };
  Json p = Json::object();
  p["exposure_state"] = obj({{"camera", {{"type", "string"}}},
                             {"state", {{"type", "string"}}},
                             {"image_type", {{"type", "string"}}},
                             {"remaining_time", {{"type", "number"}}},
                             {"exposure_time", {{"type", "number"}}},
                             {"current_stack", {{"type", "integer"}}},
                             {"n_stack", {{"type", "integer"}}}});
  p["filename"] = obj({{"camera", {{"type", "string"}}}, {"filename", {{"type", "string"}}}});
  p["error"] = {
      {"oneOf", Json::array({{{"type", "string"}}, {{"type", "array"}}, {{"type", "object"}}})}};
  p["status"] = obj({{"camera", {{"type", "string"}}},
                     {"camera_state", {{"type", "string"}}},
                     {"temperature", {{"type", "number"}}},
                     {"cooler", {{"type", "number"}}}});
  p["cameras"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  p["default_cameras"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  return Json{{"$schema", "http://json-schema.org/draft-07/schema#"},
              {"type", "object"},
              {"properties", p},
              {"additionalProperties", true}};
}

core::Result<std::unique_ptr<InstrumentActor>> make_agcam_actor(
    const AgcamActorOptions& options, std::vector<std::shared_ptr<devices::Camera>> cameras,
    actor::Transport& transport, actor::Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (cameras.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "make_agcam_actor: no cameras");
  for (const auto& c : cameras) {
    if (!c) return core::fail(core::ErrorCode::kInvalidArgument, "make_agcam_actor: null camera");
  }
  auto s = std::make_shared<AgcamState>();
  s->options = options;
  std::string warning;
  auto root = agcam_frame_root(options.data_dir, &warning);
  if (!root) return tl::unexpected(root.error());
  if (!warning.empty()) spdlog::warn("actor {}: {}", options.name, warning);
  s->root = *root;
  s->cameras = std::move(cameras);
  s->executor = &executor;

  using actor::argument;
  using actor::flag;
  using actor::make_command;
  using actor::option;
  std::vector<actor::CommandDef> cmds;
  cmds.push_back(make_command(
      "expose", "Exposes the cameras.",
      {argument("CAMERA_NAMES", {.nargs = -1}),
       argument("EXPTIME", {.type = ParamType::float_type()}),
       flag({"--object", "image_type"}, {.default_value = "object", .flag_value = "object"}),
       flag({"--flat", "image_type"}, {.flag_value = "flat"}),
       flag({"--dark", "image_type"}, {.flag_value = "dark"}),
       flag({"--bias", "image_type"}, {.flag_value = "bias"}),
       option({"--filename", "-f"}, {.type = ParamType::string_type()}),
       option({"--num", "-n"}, {.type = ParamType::int_type()}),
       option({"--stack", "-s"}, {.type = ParamType::int_type(), .default_value = 1}),
       option({"--count", "-c"}, {.type = ParamType::int_type(), .default_value = 1}),
       flag({"--no-postprocess"}, {})},
      [s](CommandContext& c) { return cmd_expose(s, c); }, {.unique = true}));
  cmds.push_back(make_command("status", "Returns the status of the cameras.",
                              {argument("CAMERAS", {.nargs = -1})},
                              [s](CommandContext& c) { return cmd_status(s, c); }));
  cmds.push_back(actor::make_sync_command("list", "Lists the connected cameras.",
                                          {flag({"--available"}, {})},
                                          [s](CommandContext& c) { cmd_list(s, c); }));
  cmds.push_back(make_command("reconnect", "Reconnects the cameras.", {},
                              [s](CommandContext& c) { return cmd_reconnect(s, c); }));
  auto a = make_actor(options.name, kInstrumentsVersion, agcam_schema(), std::move(cmds), transport,
                      executor);
  if (!a) return tl::unexpected(a.error());
  return std::make_unique<InstrumentActor>(std::move(*a), std::move(s));
}

}  // namespace lvmagp::instruments
