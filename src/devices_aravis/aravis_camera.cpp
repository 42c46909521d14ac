#include "devices_aravis/aravis_camera.hpp"

#include <arv.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "devices/worker.hpp"

namespace lvmagp::devices_aravis {

namespace {

using core::ErrorCode;

template <class T>
struct GObjectUnref {
  void operator()(T* p) const {
    if (p != nullptr) g_object_unref(p);
  }
};
using CameraPtr = std::unique_ptr<ArvCamera, GObjectUnref<ArvCamera>>;
using StreamPtr = std::unique_ptr<ArvStream, GObjectUnref<ArvStream>>;
using BufferPtr = std::unique_ptr<ArvBuffer, GObjectUnref<ArvBuffer>>;

// A GError out-parameter that frees itself; text() is Aravis' message.
class GErr {
 public:
  GErr() = default;
  ~GErr() { clear(); }
  GErr(const GErr&) = delete;
  GErr& operator=(const GErr&) = delete;
  GError** out() {
    clear();
    return &e_;
  }
  explicit operator bool() const { return e_ != nullptr; }
  std::string text() const { return e_ != nullptr ? e_->message : "no error text"; }
  // The camera refused a value (outside a feature's range, an enumeration entry it lacks): the
  // request is at fault, not the link.
  bool is_refused_value() const {
    return e_ != nullptr && e_->domain == ARV_GC_ERROR &&
           (e_->code == ARV_GC_ERROR_OUT_OF_RANGE || e_->code == ARV_GC_ERROR_ENUM_ENTRY_NOT_FOUND);
  }
  void clear() {
    if (e_ != nullptr) g_error_free(e_);
    e_ = nullptr;
  }

 private:
  GError* e_ = nullptr;
};

std::string str_or_empty(const char* s) {
  return s != nullptr ? s : "";
}

// Aravis 0.8.26 registers no GEnum for ArvBufferStatus, so its documented meanings are here.
std::string buffer_status_name(ArvBufferStatus status) {
  switch (status) {
    case ARV_BUFFER_STATUS_CLEARED:
      return "buffer cleared";
    case ARV_BUFFER_STATUS_TIMEOUT:
      return "timeout before all packets were received";
    case ARV_BUFFER_STATUS_MISSING_PACKETS:
      return "missing packets (after resend requests)";
    case ARV_BUFFER_STATUS_WRONG_PACKET_ID:
      return "packet with a wrong id";
    case ARV_BUFFER_STATUS_SIZE_MISMATCH:
      return "image larger than the buffer";
    case ARV_BUFFER_STATUS_FILLING:
      return "still filling";
    case ARV_BUFFER_STATUS_ABORTED:
      return "filling aborted";
    default:
      return fmt::format("buffer status {}", static_cast<int>(status));
  }
}

bool is_finite_nonneg(double v) {
  return std::isfinite(v) && v >= 0.0;
}

// Blocks the calling (worker) thread until `clock` reaches `when`.
void wait_until(core::Clock& clock, core::TimePoint when) {
  struct Flag {
    std::mutex mutex;
    std::condition_variable cv;
    bool set = false;
  };
  auto flag = std::make_shared<Flag>();
  clock.schedule_at(when, [flag] {
    std::lock_guard lock(flag->mutex);
    flag->set = true;
    flag->cv.notify_all();
  });
  std::unique_lock lock(flag->mutex);
  flag->cv.wait(lock, [&] { return flag->set; });
}

core::Status unsupported_format(const std::string& f) {
  return core::fail(
      ErrorCode::kInvalidArgument,
      fmt::format("AravisReadout.pixel_format = '{}' must be Mono8, Mono12 or Mono16", f));
}

}  // namespace

core::Status AravisReadout::validate() const {
  if (!std::isnan(gain_db) && !std::isfinite(gain_db))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("AravisReadout.gain_db = {} must be finite or NaN", gain_db));
  if (binning < 1)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("AravisReadout.binning = {} must be >= 1", binning));
  for (auto [field, v] :
       {std::pair{"x", roi.x}, {"y", roi.y}, {"width", roi.width}, {"height", roi.height}})
    if (v < 0)
      return core::fail(ErrorCode::kInvalidArgument,
                        fmt::format("AravisReadout.roi.{} = {} must be >= 0", field, v));
  if (pixel_format != "Mono8" && pixel_format != "Mono12" && pixel_format != "Mono16")
    return unsupported_format(pixel_format);
  return core::ok();
}

core::Status AravisCameraOptions::validate() const {
  if (name.empty())
    return core::fail(ErrorCode::kInvalidArgument, "AravisCameraOptions.name is empty");
  if (device_id.empty())
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("AravisCameraOptions.device_id of camera '{}' is empty", name));
  if (!(readout_margin_s > 0.0) || !std::isfinite(readout_margin_s))
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("AravisCameraOptions.readout_margin_s = {} must be finite and > 0",
                    readout_margin_s));
  if (packet_size_bytes < 0)
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("AravisCameraOptions.packet_size_bytes = {} must be >= 0", packet_size_bytes));
  return readout.validate();
}

core::TimePoint device_to_host_time(const DeviceClockSync& sync, std::uint64_t device_ns) {
  // Unsigned difference read as signed: frames before the latch map before it.
  const auto delta = static_cast<std::int64_t>(device_ns - sync.device_ns);
  return sync.host + core::Duration(delta);
}

namespace {

// Everything that talks to the camera; used on the worker thread only.
class Session {
 public:
  Session(const AravisCameraOptions& options, core::Clock& clock)
      : options_(options), clock_(clock) {}

  bool is_open() const { return camera_ != nullptr; }
  core::Status open();
  void close() {
    stream_.reset();
    camera_.reset();
    sync_.reset();
  }
  // close() for a camera that stopped answering: Aravis' goodbye to it (giving up control,
  // closing the stream channel) waits out a GVCP time-out per register, about 10 s, so it runs on
  // the reaper and the failure is reported at once.
  void close_dead() {
    auto dead =
        std::make_shared<std::pair<StreamPtr, CameraPtr>>(std::move(stream_), std::move(camera_));
    reaper_.submit([dead] {
      dead->first.reset();
      dead->second.reset();
    });
    close();
  }
  core::Result<Frame> expose(double exptime_s, const AravisReadout& readout);
  CameraState state();

 private:
  // kInvalidArgument for a value the camera refused, else kUnavailable (the camera is then
  // closed and opened afresh on the next call).
  core::Status fail(const std::string& step, const GErr& err) const {
    return core::fail(
        err.is_refused_value() ? ErrorCode::kInvalidArgument : ErrorCode::kUnavailable,
        fmt::format("camera {} ({}): {}: {}", options_.name, options_.device_id, step, err.text()));
  }
  bool has_feature(const char* feature) {
    GErr err;
    return arv_camera_is_feature_available(camera_.get(), feature, err.out()) != 0 && !err;
  }
  core::Status take_control();
  core::Status identify();
  // One GVCP read of the control channel privilege: fails for a camera that does not answer,
  // asks for control again (take_control) when it is no longer ours.
  core::Status probe();
  // Frames completed, failed and missed for want of a buffer, as the stream counted them.
  std::string stream_counts();
  core::Status manual_exposure();
  core::Status configure_transport();
  void latch_clock();
  core::Status apply(double exptime_s, const AravisReadout& readout, double* exptime_set_s);
  // One frame: probe, settings, trigger, wait.
  core::Result<Frame> expose_once(double exptime_s, const AravisReadout& readout, bool* lost);
  // One triggered frame; *lost when none arrived in time or one arrived but not whole (its
  // failure says which).
  core::Result<BufferPtr> acquire_once(double exptime_s, bool* lost);
  // The next buffer out of the stream by `deadline` that is not a cleared one; *strays counts
  // those.
  BufferPtr pop_frame(core::TimePoint deadline, guint payload, int* strays);
  core::Result<Frame> to_frame(ArvBuffer* buffer, double exptime_s, const AravisReadout& readout);
  double temperature();

  devices::detail::Worker reaper_;  // first: joined after the camera below is released
  const AravisCameraOptions options_;
  core::Clock& clock_;
  CameraPtr camera_;
  StreamPtr stream_;
  std::string serial_, model_, vendor_;
  int sensor_width_ = 0;
  int sensor_height_ = 0;
  std::optional<DeviceClockSync> sync_;
  std::string time_source_;
  std::uint64_t frames_ = 0;
};

core::Status Session::open() {
  close();
  GErr err;
  ArvCamera* c = arv_camera_new(options_.device_id.c_str(), err.out());
  if (c == nullptr) return fail("cannot open", err);
  camera_.reset(c);
  ArvDevice* device = arv_camera_get_device(c);
  const bool controller =
      !ARV_IS_GV_DEVICE(device) || arv_gv_device_is_controller(ARV_GV_DEVICE(device)) != 0;
  core::Status s = controller ? core::ok() : take_control();
  if (s) s = identify();
  if (s) s = manual_exposure();
  if (s) s = configure_transport();
  if (!s) {
    close_dead();
    return s;
  }
  latch_clock();
  return core::ok();
}

// A controller that went away without letting go (an actor killed and restarted, a viewer that
// crashed) holds a GigE camera until its heartbeat times out, GevHeartbeatTimeout (3 s by
// default): control is asked for again until then. Aravis asks once, at arv_camera_new, and
// without control every register write is refused (or, by the fake, ignored until it times out).
core::Status Session::take_control() {
  ArvDevice* device = arv_camera_get_device(camera_.get());
  if (!ARV_IS_GV_DEVICE(device)) return core::ok();
  ArvGvDevice* gv = ARV_GV_DEVICE(device);
  GErr err;
  double heartbeat_ms = static_cast<double>(
      arv_device_get_integer_feature_value(device, "GevHeartbeatTimeout", err.out()));
  if (err || !(heartbeat_ms > 0.0)) heartbeat_ms = 3000.0;
  const core::TimePoint end = clock_.now() + actor::seconds(heartbeat_ms * 1e-3 + 1.0);
  for (;;) {
    if (arv_gv_device_take_control(gv, err.out()) != 0) return core::ok();
    if (clock_.now() >= end) break;
    wait_until(clock_, clock_.now() + actor::seconds(0.5));
  }
  return core::fail(
      ErrorCode::kUnavailable,
      fmt::format("camera {} ({}): another application controls it (GigE Vision "
                  "control channel privilege, still held after {:.0f} ms): {}",
                  options_.name, options_.device_id, heartbeat_ms + 1000.0, err.text()));
}

core::Status Session::identify() {
  ArvCamera* c = camera_.get();
  GErr err;
  serial_ = str_or_empty(arv_camera_get_device_serial_number(c, err.out()));
  if (err) return fail("DeviceSerialNumber", err);
  model_ = str_or_empty(arv_camera_get_model_name(c, err.out()));
  vendor_ = str_or_empty(arv_camera_get_vendor_name(c, err.out()));
  arv_camera_get_sensor_size(c, &sensor_width_, &sensor_height_, err.out());
  if (err) return fail("SensorWidth/SensorHeight", err);
  return core::ok();
}

// One register read: a camera that is gone costs one GVCP time-out (Aravis: 5 tries of 500 ms)
// instead of one for every feature an expose would set. Control is lost when a camera misses
// heartbeats for GevHeartbeatTimeout (a link that stalled, a host that paused): the camera still
// answers, takes register writes from anyone, and streams nothing.
core::Status Session::probe() {
  // GigE Vision bootstrap register 0x0A00 (Control Channel Privilege): bit 1 control, bit 0
  // exclusive.
  constexpr guint64 kCcpRegister = 0x0A00;
  constexpr guint32 kControlBits = 0x3;
  ArvDevice* device = arv_camera_get_device(camera_.get());
  if (!ARV_IS_GV_DEVICE(device)) return core::ok();
  GErr err;
  guint32 ccp = 0;
  arv_device_read_register(device, kCcpRegister, &ccp, err.out());
  if (err) return fail("not answering", err);
  if ((ccp & kControlBits) != 0 && arv_gv_device_is_controller(ARV_GV_DEVICE(device)) != 0)
    return core::ok();
  return take_control();
}

std::string Session::stream_counts() {
  guint64 completed = 0;
  guint64 failures = 0;
  guint64 underruns = 0;
  if (stream_) arv_stream_get_statistics(stream_.get(), &completed, &failures, &underruns);
  return fmt::format("stream: {} frames completed, {} failed, {} without a buffer", completed,
                     failures, underruns);
}

// Exposure and gain as requested: a Blackfly S may come up with ExposureAuto/GainAuto
// Continuous, which would override them (and make ExposureTime read-only).
core::Status Session::manual_exposure() {
  ArvCamera* c = camera_.get();
  GErr err;
  const bool exposure_auto = arv_camera_is_exposure_auto_available(c, err.out()) != 0;
  if (err) return fail("ExposureAuto", err);
  if (exposure_auto) arv_camera_set_exposure_time_auto(c, ARV_AUTO_OFF, err.out());
  if (err) return fail("ExposureAuto Off", err);
  const bool gain_auto = arv_camera_is_gain_auto_available(c, err.out()) != 0;
  if (err) return fail("GainAuto", err);
  if (gain_auto) arv_camera_set_gain_auto(c, ARV_AUTO_OFF, err.out());
  if (err) return fail("GainAuto Off", err);
  return core::ok();
}

// Software-triggered single frames on a stream that asks for lost packets again.
core::Status Session::configure_transport() {
  ArvCamera* c = camera_.get();
  GErr err;
  if (arv_camera_is_gv_device(c)) {
    if (options_.packet_size_bytes > 0)
      arv_camera_gv_set_packet_size(c, options_.packet_size_bytes, err.out());
    else
      arv_camera_gv_auto_packet_size(c, err.out());
    if (err) return fail("GevSCPSPacketSize", err);
  }
  arv_camera_set_acquisition_mode(c, ARV_ACQUISITION_MODE_CONTINUOUS, err.out());
  if (err) return fail("AcquisitionMode", err);
  arv_camera_set_trigger(c, "Software", err.out());
  if (err) return fail("TriggerMode/TriggerSource Software", err);
  ArvStream* s = arv_camera_create_stream(c, nullptr, nullptr, err.out());
  if (s == nullptr) return fail("cannot create the stream", err);
  stream_.reset(s);
  if (ARV_IS_GV_STREAM(s))
    g_object_set(s, "packet-resend", ARV_GV_STREAM_PACKET_RESEND_ALWAYS, nullptr);
  return core::ok();
}

// Note 1 of the header: the (device, clock) pair for DATE-OBS.
void Session::latch_clock() {
  ArvCamera* c = camera_.get();
  GErr err;
  auto latch = [&](const char* command, const char* value) -> std::optional<std::int64_t> {
    const core::TimePoint before = clock_.now();
    arv_camera_execute_command(c, command, err.out());
    const core::TimePoint after = clock_.now();
    if (err) return std::nullopt;
    const std::int64_t v = arv_camera_get_integer(c, value, err.out());
    if (err) return std::nullopt;
    sync_ = DeviceClockSync{0, before + (after - before) / 2};
    return v;
  };
  double tick_hz = 1e9;
  std::optional<std::int64_t> ticks;
  if (has_feature("TimestampLatch") && has_feature("TimestampLatchValue")) {
    if (has_feature("TimestampTickFrequency"))
      tick_hz = static_cast<double>(arv_camera_get_integer(c, "TimestampTickFrequency", err.out()));
    ticks = latch("TimestampLatch", "TimestampLatchValue");
  } else if (has_feature("GevTimestampControlLatch") && has_feature("GevTimestampValue")) {
    ArvDevice* device = arv_camera_get_device(c);
    if (has_feature("GevTimestampTickFrequency"))
      tick_hz =
          static_cast<double>(arv_camera_get_integer(c, "GevTimestampTickFrequency", err.out()));
    else if (ARV_IS_GV_DEVICE(device))
      tick_hz = static_cast<double>(
          arv_gv_device_get_timestamp_tick_frequency(ARV_GV_DEVICE(device), err.out()));
    ticks = latch("GevTimestampControlLatch", "GevTimestampValue");
  }
  if (!ticks || !(tick_hz > 0.0)) {
    sync_.reset();
    return;
  }
  sync_->device_ns = static_cast<std::uint64_t>(static_cast<long double>(*ticks) * 1e9L / tick_hz);
  time_source_ = "camera clock latched at connection";
}

core::Status Session::apply(double exptime_s, const AravisReadout& r, double* exptime_set_s) {
  ArvCamera* c = camera_.get();
  GErr err;
  const int full_w = sensor_width_ / r.binning;
  const int full_h = sensor_height_ / r.binning;
  const int w = r.roi.width > 0 ? r.roi.width : full_w - r.roi.x;
  const int h = r.roi.height > 0 ? r.roi.height : full_h - r.roi.y;
  if (w < 1 || r.roi.x + w > full_w || h < 1 || r.roi.y + h > full_h)
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("AravisReadout.roi = x {} y {} width {} height {} lies outside the "
                    "{}x{} sensor of camera {} at binning {}",
                    r.roi.x, r.roi.y, w, h, full_w, full_h, options_.name, r.binning));
  const bool can_bin = arv_camera_is_binning_available(c, err.out()) != 0;
  if (err) return fail("Binning", err);
  if (can_bin) {
    arv_camera_set_binning(c, r.binning, r.binning, err.out());
    if (err) return fail(fmt::format("Binning {}", r.binning), err);
  } else if (r.binning != 1) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("AravisReadout.binning = {}: camera {} cannot bin", r.binning, options_.name));
  }
  arv_camera_set_region(c, r.roi.x, r.roi.y, w, h, err.out());
  if (err) return fail("OffsetX/OffsetY/Width/Height", err);
  arv_camera_set_pixel_format_from_string(c, r.pixel_format.c_str(), err.out());
  if (err) return fail("PixelFormat " + r.pixel_format, err);
  const bool has_gain = !std::isnan(r.gain_db) && arv_camera_is_gain_available(c, err.out());
  if (err) return fail("Gain", err);
  if (has_gain) {
    arv_camera_set_gain(c, r.gain_db, err.out());
    if (err) return fail(fmt::format("Gain {} dB", r.gain_db), err);
  }
  double min_us = 0.0;
  double max_us = 0.0;
  arv_camera_get_exposure_time_bounds(c, &min_us, &max_us, err.out());
  if (err) return fail("ExposureTime bounds", err);
  if (exptime_s * 1e6 > max_us)
    return core::fail(
        ErrorCode::kOutOfRange,
        fmt::format("ExposeRequest.exptime_s = {} exceeds the {} s maximum of camera {}", exptime_s,
                    max_us * 1e-6, options_.name));
  arv_camera_set_exposure_time(c, std::max(exptime_s * 1e6, min_us), err.out());
  if (err) return fail("ExposureTime", err);
  *exptime_set_s = arv_camera_get_exposure_time(c, err.out()) * 1e-6;
  if (err) return fail("ExposureTime", err);
  return core::ok();
}

core::Result<BufferPtr> Session::acquire_once(double exptime_s, bool* lost) {
  ArvCamera* c = camera_.get();
  GErr err;
  const guint payload = arv_camera_get_payload(c, err.out());
  if (err) return tl::unexpected(fail("PayloadSize", err).error());
  // Frames left over from an earlier acquisition would be taken for this one.
  while (ArvBuffer* old = arv_stream_try_pop_buffer(stream_.get())) g_object_unref(old);
  arv_stream_push_buffer(stream_.get(), arv_buffer_new_allocate(payload));
  arv_camera_start_acquisition(c, err.out());
  if (err) return tl::unexpected(fail("AcquisitionStart", err).error());
  arv_camera_software_trigger(c, err.out());
  if (err) {
    arv_camera_stop_acquisition(c, nullptr);
    return tl::unexpected(fail("TriggerSoftware", err).error());
  }
  const double timeout_s = exptime_s + options_.readout_margin_s;
  int strays = 0;
  BufferPtr buffer = pop_frame(clock_.now() + actor::seconds(timeout_s), payload, &strays);
  // A stop that fails is not this frame's failure; the next frame's first access tells.
  arv_camera_stop_acquisition(c, nullptr);
  *lost = true;
  const std::string also =
      strays > 0 ? fmt::format("; {} stray packets took a buffer before it", strays) : "";
  if (!buffer)
    return core::fail(
        ErrorCode::kUnavailable,
        fmt::format("camera {} ({}): no frame within {:.1f} s (exposure + {} s; {}{})",
                    options_.name, options_.device_id, timeout_s, options_.readout_margin_s,
                    stream_counts(), also));
  *lost = arv_buffer_get_status(buffer.get()) != ARV_BUFFER_STATUS_SUCCESS;
  if (*lost)
    return core::fail(
        ErrorCode::kUnavailable,
        fmt::format("camera {} ({}): frame lost: {}{}", options_.name, options_.device_id,
                    buffer_status_name(arv_buffer_get_status(buffer.get())), also));
  return buffer;
}

// A buffer handed back still cleared was never filled: the stream took it for a datagram that
// began no frame it could size (a stray or foreign packet on the stream port). The frame may yet
// come, so a fresh buffer of `payload` bytes replaces it and the wait goes on to `deadline`;
// strays are bounded in number too, for a clock that does not move.
BufferPtr Session::pop_frame(core::TimePoint deadline, guint payload, int* strays) {
  constexpr int kMaxStrays = 64;
  for (;;) {
    const double left_s =
        std::max(0.0, std::chrono::duration<double>(deadline - clock_.now()).count());
    BufferPtr buffer(
        arv_stream_timeout_pop_buffer(stream_.get(), static_cast<guint64>(left_s * 1e6)));
    if (!buffer || arv_buffer_get_status(buffer.get()) != ARV_BUFFER_STATUS_CLEARED ||
        *strays >= kMaxStrays || left_s <= 0.0)
      return buffer;
    ++*strays;
    arv_stream_push_buffer(stream_.get(), arv_buffer_new_allocate(payload));
  }
}

core::Result<Frame> Session::to_frame(ArvBuffer* buffer, double exptime_s, const AravisReadout& r) {
  const int w = arv_buffer_get_image_width(buffer);
  const int h = arv_buffer_get_image_height(buffer);
  const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
  std::size_t size = 0;
  const auto* data = static_cast<const std::uint8_t*>(arv_buffer_get_image_data(buffer, &size));
  const std::size_t bytes_per_px = format == ARV_PIXEL_FORMAT_MONO_8 ? 1 : 2;
  if (format != ARV_PIXEL_FORMAT_MONO_8 && format != ARV_PIXEL_FORMAT_MONO_12 &&
      format != ARV_PIXEL_FORMAT_MONO_16)
    return core::fail(ErrorCode::kInternal,
                      fmt::format("camera {}: frame in pixel format 0x{:08x}, not Mono8/12/16",
                                  options_.name, static_cast<unsigned>(format)));
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (data == nullptr || size < n * bytes_per_px)
    return core::fail(ErrorCode::kUnavailable,
                      fmt::format("camera {}: frame of {} bytes is short of {}x{} pixels",
                                  options_.name, size, w, h));
  Frame f;
  f.image = image::ImageU16(w, h);
  if (bytes_per_px == 1)
    std::copy(data, data + n, f.image.data());
  else
    std::memcpy(f.image.data(), data, n * 2);  // GigE Vision pixels are little-endian, as we are
  const core::TimePoint arrival = clock_.now();
  const std::uint64_t device_ns = arv_buffer_get_timestamp(buffer);
  if (!sync_) {
    sync_ = DeviceClockSync{device_ns, arrival - actor::seconds(exptime_s)};
    time_source_ = "camera clock anchored at the first frame";
  }
  f.camera = options_.name;
  f.frame_number = ++frames_;
  f.start = device_to_host_time(*sync_, device_ns);
  f.exptime_s = exptime_s;
  image::Header& hd = f.header;
  if (auto t = core::Time::from_time_point(f.start)) {
    if (auto iso = t->to_iso(3)) hd.set("DATE-OBS", *iso, "Start of the exposure (UTC)");
    hd.set("MJD-OBS", t->mjd(), "Start of the exposure [MJD, UTC]");
  }
  hd.set("TIMESYS", std::string("UTC"), "Time system of DATE-OBS");
  hd.set("TIMESRC", time_source_, "How DATE-OBS was derived");
  hd.set("EXPTIME", exptime_s, "Exposure time of single integration [s]");
  hd.set("CAMNAME", options_.name, "Camera name");
  hd.set("CAMUID", serial_, "Camera serial number");
  hd.set("CamType", model_, "Camera model");
  hd.set("CAMVENDR", vendor_, "Camera vendor");
  hd.set("BINX", std::int64_t{r.binning}, "Horizontal binning");
  hd.set("BINY", std::int64_t{r.binning}, "Vertical binning");
  hd.set("OFFSETX", std::int64_t{arv_buffer_get_image_x(buffer)}, "ROI OffsetX [binned px]");
  hd.set("OFFSETY", std::int64_t{arv_buffer_get_image_y(buffer)}, "ROI OffsetY [binned px]");
  hd.set("PIXFMT", r.pixel_format, "GenICam PixelFormat");
  if (!std::isnan(r.gain_db)) hd.set("CAMGAIN", r.gain_db, "[dB] Camera gain setting");
  hd.set("FRAMEID", static_cast<std::int64_t>(arv_buffer_get_frame_id(buffer)), "GVSP block id");
  if (const double t = temperature(); !std::isnan(t)) {
    hd.set("CCD-TEMP", t, "[C] DeviceTemperature");
    hd.set("CamTemp", t, "[C] Camera temperature");
  }
  return f;
}

double Session::temperature() {
  if (!has_feature("DeviceTemperature")) return std::nan("");
  GErr err;
  const double t = arv_camera_get_float(camera_.get(), "DeviceTemperature", err.out());
  return err ? std::nan("") : t;
}

core::Result<Frame> Session::expose_once(double exptime_s, const AravisReadout& readout,
                                         bool* lost) {
  *lost = false;
  if (auto s = probe(); !s) return tl::unexpected(s.error());
  double exptime_set_s = 0.0;
  if (auto s = apply(exptime_s, readout, &exptime_set_s); !s) return tl::unexpected(s.error());
  auto buffer = acquire_once(exptime_set_s, lost);
  if (!buffer) return tl::unexpected(buffer.error());
  return to_frame(buffer->get(), exptime_set_s, readout);
}

// A frame that arrives incomplete (a packet lost on a busy link that the resend did not recover)
// or not at all from a camera that still answers (a trigger taken before the acquisition engine
// was armed, a stream channel the camera no longer serves) is taken once more, on the camera
// opened afresh: control, stream channel and its destination set again. A lost frame is not a
// lost camera; no frame from a camera that stopped answering is.
core::Result<Frame> Session::expose(double exptime_s, const AravisReadout& readout) {
  constexpr int kLostFrameRetries = 1;
  core::Result<Frame> frame = core::fail(ErrorCode::kInternal, "no attempt");
  std::string earlier;
  for (int attempt = 0; attempt <= kLostFrameRetries; ++attempt) {
    if (!is_open()) {
      if (auto s = open(); !s) return tl::unexpected(s.error());
    }
    bool lost = false;
    frame = expose_once(exptime_s, readout, &lost);
    if (frame || !lost || !probe()) break;
    if (attempt < kLostFrameRetries) earlier = frame.error().message;
    close();
  }
  if (!frame && !earlier.empty() && frame.error().message != earlier)
    frame.error().message += fmt::format(" (and before the camera was opened again: {})", earlier);
  // A camera that stopped answering is opened afresh next time (cable pull, power cycle).
  if (!frame && frame.error().code == ErrorCode::kUnavailable) close_dead();
  return frame;
}

CameraState Session::state() {
  CameraState st;
  st.camera = options_.name;
  st.temperature_degc = std::nan("");
  core::Status s = is_open() ? probe() : open();
  if (!s) {
    close_dead();
    st.fault = s.error().message;
    return st;
  }
  st.temperature_degc = temperature();
  return st;
}

// What the executor thread knows; touched on that thread only.
struct Shared {
  bool exposing = false;
  CameraState last;
};

}  // namespace

struct AravisCamera::Impl {
  Impl(const AravisCameraOptions& o, actor::Executor& executor)
      : options(o), ex(executor), shared(std::make_shared<Shared>()), session(o, executor.clock()) {
    shared->last.camera = o.name;
    shared->last.temperature_degc = std::nan("");
  }

  // Runs `job` on the worker and waits for its result, then `after` on the executor thread (also
  // when the waiter was cancelled or gave up). The wait is bounded by `limit` after which the
  // caller gets kTimeout; the job itself is bounded by Aravis' time-outs.
  template <class T, class Job, class After>
  asio::awaitable<core::Result<T>> run(Job job, After after, core::Duration limit) {
    struct Call {
      actor::Event done;
      std::optional<core::Result<T>> result;
    };
    auto call = std::make_shared<Call>();
    worker.submit([this, job = std::move(job), after = std::move(after), call, shared = shared,
                   guard = ex.guard()]() mutable {
      core::Result<T> r = job(session);
      guard->post([call, shared, after = std::move(after), r = std::move(r)]() mutable {
        after(*shared, r);
        call->result = std::move(r);
        call->done.set();
      });
    });
    auto wait = call->done.wait(ex, ex.now() + limit);
    if (core::Status s = co_await std::move(wait); !s) {
      if (s.error().code == ErrorCode::kTimeout)
        co_return core::fail(
            ErrorCode::kTimeout,
            fmt::format("camera {} ({}): no answer from the driver within {:.0f} s", options.name,
                        options.device_id, std::chrono::duration<double>(limit).count()));
      co_return tl::unexpected(s.error());
    }
    co_return std::move(*call->result);
  }

  AravisCameraOptions options;
  actor::Executor& ex;
  std::shared_ptr<Shared> shared;
  Session session;                 // worker thread only; outlives the worker
  devices::detail::Worker worker;  // last: joined first
};

namespace {
// Headroom of the executor-side wait over the camera's own time-outs: opening a camera that is
// gone takes Aravis a few GVCP time-outs (about 3 s each).
constexpr double kDriverSlackS = 60.0;
}  // namespace

core::Result<std::unique_ptr<AravisCamera>> AravisCamera::create(const AravisCameraOptions& options,
                                                                 actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  return std::unique_ptr<AravisCamera>(new AravisCamera(std::make_unique<Impl>(options, executor)));
}

AravisCamera::AravisCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AravisCamera::~AravisCamera() = default;

const std::string& AravisCamera::name() const {
  return impl_->options.name;
}

const AravisCameraOptions& AravisCamera::options() const {
  return impl_->options;
}

Async<CameraState> AravisCamera::status() {
  if (impl_->shared->exposing) {
    CameraState st = impl_->shared->last;
    st.exposing = true;
    co_return st;
  }
  auto op =
      impl_->run<CameraState>([](Session& s) -> core::Result<CameraState> { return s.state(); },
                              [](Shared& sh, const core::Result<CameraState>& r) {
                                if (r) sh.last = *r;
                              },
                              actor::seconds(kDriverSlackS));
  co_return co_await std::move(op);
}

Async<Frame> AravisCamera::expose(ExposeRequest request) {
  return expose(request, impl_->options.readout);
}

Async<Frame> AravisCamera::expose(ExposeRequest request, AravisReadout readout) {
  const std::string& name = impl_->options.name;
  if (request.type == devices::ImageType::kBias) request.exptime_s = 0.0;
  if (!is_finite_nonneg(request.exptime_s))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("ExposeRequest.exptime_s = {} of camera {} must be finite and "
                                     ">= 0",
                                     request.exptime_s, name));
  if (auto s = readout.validate(); !s) co_return tl::unexpected(s.error());
  if (impl_->shared->exposing)
    co_return core::fail(ErrorCode::kBusy, fmt::format("camera {} is already exposing", name));
  impl_->shared->exposing = true;
  const double exptime_s = request.exptime_s;
  auto op = impl_->run<Frame>(
      [exptime_s, readout](Session& s) { return s.expose(exptime_s, readout); },
      [](Shared& sh, const core::Result<Frame>& r) {
        sh.exposing = false;
        sh.last.fault = r ? std::string() : r.error().message;
      },
      actor::seconds(exptime_s + impl_->options.readout_margin_s + kDriverSlackS));
  co_return co_await std::move(op);
}

AsyncStatus AravisCamera::reconnect() {
  if (impl_->shared->exposing)
    co_return core::fail(
        ErrorCode::kBusy,
        fmt::format("camera {} is exposing; reconnect after the frame", impl_->options.name));
  auto op = impl_->run<CameraState>(
      [](Session& s) -> core::Result<CameraState> {
        s.close();
        return s.state();
      },
      [](Shared& sh, const core::Result<CameraState>& r) {
        if (r) sh.last = *r;
      },
      actor::seconds(kDriverSlackS));
  auto st = co_await std::move(op);
  if (!st) co_return tl::unexpected(st.error());
  if (!st->fault.empty()) co_return core::fail(ErrorCode::kUnavailable, st->fault);
  co_return core::ok();
}

}  // namespace lvmagp::devices_aravis
