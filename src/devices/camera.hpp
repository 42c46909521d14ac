// devices/camera.hpp: one guide camera (lvmcam's view of a FLIR Blackfly S).
//
// expose() returns when the frame has been read out: pixels in FITS order (first pixel centre
// (1, 1)), the RAW header lvmcam writes (reported telescope state, the WCS from the reported
// pointing and K-mirror, DATE-OBS, EXPTIME, IMAGETYP ...), and the file it went to when one was
// written. A camera that is exposing fails a second expose() with kBusy; a camera fault fails
// with kUnavailable naming the camera. Nothing here reads the simulator's truth.
#pragma once

#include <cstdint>
#include <string>

#include "core/time.hpp"
#include "devices/async.hpp"
#include "image/image.hpp"

namespace lvmagp::devices {

enum class ImageType { kObject, kDark, kBias, kFlat };

struct ExposeRequest {
  double exptime_s = 5.0;  // >= 0; a bias forces 0
  ImageType type = ImageType::kObject;
};

struct Frame {
  std::string camera;  // "east", "west"
  std::uint64_t frame_number = 0;
  core::TimePoint start{};  // exposure start
  double exptime_s = 0.0;
  image::ImageU16 image;
  image::Header header;
  std::string filename;  // empty when the driver wrote no file
};

struct CameraState {
  std::string camera;
  bool exposing = false;
  double temperature_degc = 0.0;
  std::string fault;  // non-empty while the camera is failing
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual const std::string& name() const = 0;
  virtual Async<CameraState> status() = 0;
  virtual Async<Frame> expose(ExposeRequest request) = 0;
};

}  // namespace lvmagp::devices
