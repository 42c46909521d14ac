// devices_indi/indi_camera.hpp: an INDI CCD (the standard camera interface of indiccd.h:
// CCD_EXPOSURE, CCD1 BLOB, UPLOAD_MODE, CCD_FRAME_TYPE, CCD_TEMPERATURE) as a devices::Camera, so
// lvm.<tel>.agcam (lvmcam's command set and FITS layout) serves it.
//
// An expose asks for the device's BLOBs, sets UPLOAD_MODE to the client, the frame type (light,
// bias, dark, flat) and CCD_EXPOSURE_VALUE (a bias at the property's minimum), and waits for the
// next CCD1 BLOB, at most EXPTIME + readout_margin_s. The BLOB must be a FITS file (".fits"); its
// primary image becomes the frame (16-bit, rounded and clipped), its header the frame's header
// with CAMNAME and EXPTIME (what was asked) set; DATE-OBS is the driver's when it wrote one, else
// the clock's at the request. status() reports CCD_TEMPERATURE (NaN without one).
// Errors: IndiLink's; a second expose while one runs kBusy; a BLOB that is not FITS kParse; an
// exposure the device does not answer kTimeout.
//
// Threads: call it on the Executor's thread.
#pragma once

#include <memory>
#include <string>

#include "devices/camera.hpp"
#include "devices_indi/indi_link.hpp"

namespace lvmagp::devices_indi {

struct IndiCameraOptions {
  IndiOptions link;
  std::string name = "east";       // the camera's name in lvm.<tel>.agcam
  double readout_margin_s = 60.0;  // > 0: readout and transfer after the exposure
  core::Status validate() const;
};

class IndiCamera final : public devices::Camera {
 public:
  static core::Result<std::unique_ptr<IndiCamera>> create(const IndiCameraOptions& options,
                                                          actor::Executor& executor);
  const std::string& name() const override;
  devices::Async<devices::CameraState> status() override;
  devices::Async<devices::Frame> expose(devices::ExposeRequest request) override;

 private:
  IndiCamera(const IndiCameraOptions& options, std::unique_ptr<IndiLink> link,
             actor::Executor& executor);
  devices::AsyncStatus prepare(const devices::ExposeRequest& request, double* exptime_s);
  devices::Async<devices::Frame> take(devices::ExposeRequest request);

  IndiCameraOptions options_;
  std::unique_ptr<IndiLink> link_;
  actor::Executor& ex_;
  bool exposing_ = false;
  std::uint64_t frames_ = 0;
};

}  // namespace lvmagp::devices_indi
