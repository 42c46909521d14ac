// devices/proxy_devices.hpp: the device interfaces implemented by commanding the LVM instrument
// actors over an actor::Client (CLU), so the same code drives our simulated actors and the real
// lvmpwi, lvmtan and lvmcam.
//
// Commands and keywords are exactly lvmpwi's, lvmtan's and lvmcam's (reference/lvm-software.md
// §4): lvm.<tel>.pwi (status, gotoRaDecJ2000 RA_H DEC_D, gotoAltAzJ2000 ALT AZ, offset
// --{ra,dec,axis0,axis1}_add_arcsec --axis_error --timeout, setTracking, park, stop),
// lvm.<tel>.foc and .km (status, moveAbsolute POS DT|DEG, moveRelative POS DT, moveToHome, stop,
// slewStart RA_H DEC --offset_angle, slewAdjust --offset_angle, slewStop; park is moveAbsolute 90
// DEG as gort does), lvm.spec.fibsel (moveToNamedPosition, status) and lvm.<tel>.agcam
// (expose CAMERA EXPTIME --object|--dark|--bias|--flat, then the RAW extension of the FITS file
// named by the `filename {camera, filename}` keyword is read, so the file system must be shared).
// Units: as the interfaces. State the actors do not report is kept by the proxy: the mount
// offsets summed since the proxy's last goto, the focuser travel (from the config), the K-mirror's
// slewing flag and SkyPA while the actor sends none (lvmtan has no Slewing keyword). Errors: bad
// input caught before sending (Dec outside
// [-90, 90], non-finite numbers, a focuser target beyond the configured travel, a fiber name not
// in the configured wheel, a camera that is already exposing through this proxy) with the
// interface's code; a command the actor fails becomes an Error with its text, the code guessed from
// it (kBusy "still moving"/"already running", kNotFound, kOutOfRange, kInvalidArgument, otherwise
// kUnavailable); no reply within the time limit is kTimeout; no such actor is kUnavailable.
// Threads: everything on the Client's Executor thread. The Client, the Executor and (for
// cameras) the file system must outlive the proxies. Nothing throws.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "core/config.hpp"
#include "devices/telescope.hpp"

namespace lvmagp::devices {

struct ProxyOptions {
  // Time limit of a command that returns at once (status, setTracking, stop), s. Default 30.
  double command_time_limit_s = 30.0;
  // Time limit of a command that waits for a motion (goto, moveAbsolute, park), s. Default 240
  // (a 180 deg siderostat slew takes ~40 s; lvmtan's K-mirror needs 135 s for its full travel).
  double motion_time_limit_s = 240.0;
  // wait_settled() asks the mount for its status this often, s (no actor command waits on the
  // axis error alone). Default 0.5.
  double settle_poll_s = 0.5;
  // An expose may take exptime + this before it times out, s (lvmcam: 2 t + 5 s per frame).
  // Default 30.
  double expose_margin_s = 30.0;
  // Focuser travel, which lvmtan does not report. Default: core::FocuserConfig (-2 .. 82 DT);
  // make_proxy_devices() takes it from the telescope's config instead.
  core::FocuserConfig focuser;
  // K-mirror park angle, mechanical deg (gort: moveAbsolute 90 DEG). Default 90.
  double kmirror_park_deg = 90.0;
  // The fiber selector's named holes, which lvmtan's status does not name. Default:
  // core::FiberSelectorConfig (the LVM wheel); make_proxy_devices() takes it from the
  // telescope's config instead.
  core::FiberSelectorConfig fiber_selector;

  core::Status validate() const;
};

// The actor names of telescope `tel` ("sci" -> "lvm.sci.pwi" ...).
std::string pwi_actor(std::string_view tel);
std::string focuser_actor(std::string_view tel);
std::string kmirror_actor(std::string_view tel);
std::string agcam_actor(std::string_view tel);
inline constexpr const char* kFiberSelectorActor = "lvm.spec.fibsel";

std::shared_ptr<Mount> make_proxy_mount(actor::Client& client, actor::Executor& executor,
                                        std::string actor, const ProxyOptions& options = {});
std::shared_ptr<Focuser> make_proxy_focuser(actor::Client& client, actor::Executor& executor,
                                            std::string actor, const ProxyOptions& options = {});
std::shared_ptr<KMirror> make_proxy_kmirror(actor::Client& client, actor::Executor& executor,
                                            std::string actor, const ProxyOptions& options = {});
std::shared_ptr<FiberSelector> make_proxy_fiber_selector(actor::Client& client,
                                                         actor::Executor& executor,
                                                         std::string actor = kFiberSelectorActor,
                                                         const ProxyOptions& options = {});
// The cameras of one agcam actor share it: lvmcam runs one expose at a time (@unique), so
// exposures of several cameras requested in the same executor turn with equal exptime and type
// go out as one `expose east west EXPTIME ...`; others wait their turn.
std::vector<std::shared_ptr<Camera>> make_proxy_cameras(actor::Client& client,
                                                        actor::Executor& executor,
                                                        std::string actor,
                                                        const std::vector<std::string>& cameras,
                                                        const ProxyOptions& options = {});

// Every device of `telescope` as `config` describes it (K-mirror and fiber selector when the
// telescope has one, cameras in config order). kNotFound for a telescope not in the config;
// kInvalidArgument for bad options.
core::Result<TelescopeDevices> make_proxy_devices(actor::Client& client, actor::Executor& executor,
                                                  const core::ObservatoryConfig& config,
                                                  std::string_view telescope,
                                                  const ProxyOptions& options = {});

}  // namespace lvmagp::devices
