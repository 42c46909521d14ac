// devices_aravis/aravis_camera.hpp: a GigE Vision guide camera (LVM's FLIR Blackfly S) through
// libaravis 0.8, as a devices::Camera.
//
// AravisCamera opens the camera by its Aravis device id: an IPv4 address or host name (works
// without broadcast discovery, so on loopback and routed networks), or a discovered camera's
// serial or "vendor-model-serial" id. Each expose sets binning, ROI, pixel format, gain and
// ExposureTime (us, through arv_camera's vendor-neutral setters), then takes one frame by software
// trigger on a stream with packet resend, waiting at most EXPTIME + readout_margin_s. Pixels are
// kept in the camera's readout order, the first line read out becoming FITS row 1, as lvmcam
// writes them; Mono8 and Mono12 (unpacked) values are widened to 16 bits unscaled. The header has
// DATE-OBS (UTC, from the frame's device timestamp), EXPTIME (the camera's value read back),
// CAMNAME, CAMUID (serial), CamType (model), BINX/BINY, the ROI and CCD-TEMP/CamTemp when the
// camera has DeviceTemperature.
// Errors: bad requests kInvalidArgument naming the field (also a value the camera refuses, such as
// a pixel format it lacks, with Aravis' text); EXPTIME above the camera's maximum kOutOfRange; a
// second expose while one runs kBusy; a camera that cannot be reached or stops answering
// kUnavailable naming the camera, its id and Aravis' error text. After a failure the camera is
// closed and the next expose(), status() or reconnect() opens it again by its id. A frame lost
// (incomplete, or none within the time-out from a camera that still answers) is taken once more
// on the camera opened afresh; the error of one lost twice counts the stream's frames. Control
// is asked for again before an expose when the camera no longer grants it (heartbeats missed).
// Opening waits up to GevHeartbeatTimeout + 1 s for a camera another controller still holds.
// Nothing throws; every wait is bounded.
//
// Threads: call it on the Executor's thread, which must outlive it. Aravis calls run on one
// worker thread the camera owns; the destructor waits for the call in flight (bounded by the
// frame time-out or Aravis' GVCP time-out), and for the release of a camera that stopped
// answering (about 10 s of GVCP time-outs).
//
// Notes.
// 1. Time: the device timestamp is mapped to UTC by a pair (device time, clock time) latched when
//    the camera is opened (TimestampLatch/TimestampLatchValue, else GevTimestampControlLatch/
//    GevTimestampValue over the tick frequency). A camera with neither (Aravis' fake camera) is
//    anchored at its first frame instead: clock time at arrival minus the exposure time. The
//    TIMESRC card says which. The frame's timestamp is taken as the start of the exposure.
// 2. No shutter: dark and bias frames are taken as any other (a bias at the shortest exposure).
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "actor/executor.hpp"
#include "devices/camera.hpp"

namespace lvmagp::devices_aravis {

using devices::Async;
using devices::AsyncStatus;
using devices::CameraState;
using devices::ExposeRequest;
using devices::Frame;

// A readout region in binned pixels, as GenICam's OffsetX/OffsetY/Width/Height (offsets 0-based
// from the first pixel read out). width or height 0: the whole (binned) sensor from the offset.
struct AravisRoi {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

// How one frame is read out.
struct AravisReadout {
  // Analog gain, dB (GenICam Gain; GainRaw on cameras that only have that). NaN leaves the
  // camera's setting. Default 0 (LVM's cameras run at gain 0, 5 e-/ADU).
  double gain_db = 0.0;
  // Binning in x and y (BinningHorizontal/BinningVertical), >= 1. Default 1.
  int binning = 1;
  AravisRoi roi;
  // "Mono16" (LVM), "Mono12" (12 bits unpacked in 16) or "Mono8". Default Mono16.
  std::string pixel_format = "Mono16";

  core::Status validate() const;
};

struct AravisCameraOptions {
  // Camera name in frames and replies ("east"). Required.
  std::string name;
  // Aravis device id: address ("10.8.38.101", "127.0.0.1"), serial or vendor-model-serial.
  // Required.
  std::string device_id;
  // Readout of expose(ExposeRequest).
  AravisReadout readout;
  // Added to the exposure time to bound the wait for the frame, s: readout and transfer of a
  // full 1600x1100 Mono16 frame take well under 1 s on GigE. Default 5.
  double readout_margin_s = 5.0;
  // GVSP packet size, bytes; 0 negotiates the largest the path allows (arv_camera_gv_auto_
  // packet_size). Default 0.
  int packet_size_bytes = 0;

  core::Status validate() const;
};

// The mapping of a camera's clock onto the injected core::Clock: the device time `device_ns` was
// read at clock time `host`.
struct DeviceClockSync {
  std::uint64_t device_ns = 0;
  core::TimePoint host{};
};

// The clock time of device time `device_ns` (ns; earlier device times give earlier clock times).
core::TimePoint device_to_host_time(const DeviceClockSync& sync, std::uint64_t device_ns);

class AravisCamera final : public devices::Camera {
 public:
  // Validates `options`; does not touch the camera (the first call opens it), so an actor starts
  // while its camera is unplugged.
  static core::Result<std::unique_ptr<AravisCamera>> create(const AravisCameraOptions& options,
                                                            actor::Executor& executor);
  ~AravisCamera() override;
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  const std::string& name() const override;
  // Opens the camera when it is closed, then reads DeviceTemperature (NaN without it). A camera
  // that fails gives a state with `fault` set, not an error; while exposing, the last state.
  Async<CameraState> status() override;
  // One frame with options().readout.
  Async<Frame> expose(ExposeRequest request) override;
  // One frame with `readout`.
  Async<Frame> expose(ExposeRequest request, AravisReadout readout);
  // Closes the camera and opens it again by its id; kBusy while exposing.
  AsyncStatus reconnect();

  const AravisCameraOptions& options() const;

  struct Impl;

 private:
  explicit AravisCamera(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::devices_aravis
