// instruments/agcam_actor.hpp: lvm.<tel>.agcam, the lvmcam (basecam) command set over the
// telescope's devices::Camera drivers (reference/lvm-software.md §4.3).
//
// Commands: expose [CAMERA_NAMES...] EXPTIME [--object|--flat|--dark|--bias] [-f FILENAME]
// [-n NUM] [-s STACK] [-c COUNT] [--no-postprocess] (@unique: an expose while one runs fails);
// status [CAMERAS...]; list [--available]; reconnect. expose exposes
// the chosen cameras (default: all) at once and replies, per camera, `i` exposure_state{camera,
// state, image_type, remaining_time, exposure_time, current_stack, n_stack}, `i`
// filename{camera, filename} once the file is written, `e` error{camera, error} on a failure,
// then `:` or `f` "One or more cameras failed to expose.". A bias forces EXPTIME 0.
// Files: <data_dir>/<sjd>/lvm.<tel>.agcam.<camera>_<num:08d>.fits (sjd = floor(MJD + 0.4), the
// SDSS day at LCO; num = -n NUM, else one more than the largest number of that day's files, the
// same for every camera of one exposure), an empty primary HDU, a RICE_1 RAW extension with the
// driver's header completed with the basecam/lvmcam cards (VCAM ... DATE-OBS in TAI, camera
// cards, -999 for scraper keywords the driver did not give) and an empty PROC extension with
// lvmcam's PROC keywords at their unset values. Frames are always written, as lvmcam does; the
// numbers continue across restarts from the files of the night's directory. status replies `i`
// status{camera, camera_state, temperature, cooler} per camera and, as basecam, fails the
// command with {camera, error} at the first camera that does not answer (gort reads
// status.camera_state from every reply). reconnect, as lvmcam's: per camera a `w` text, then `i`
// "Camera NAME connected" or `e` "Camera NAME failed connecting: ...", and always `:`. Stacking
// (-s > 1) is not supported (`f`).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "actor/executor.hpp"
#include "actor/transport.hpp"
#include "devices/camera.hpp"
#include "instruments/instrument_actor.hpp"

namespace lvmagp::instruments {

struct AgcamActorOptions {
  // Actor name, e.g. "lvm.sci.agcam". Required.
  std::string name;
  // Telescope name for TELESCOP and the file names ("sci"). Required.
  std::string telescope;
  // Root of the frames, not empty. Default /data/agcam (lvmcam's etc/lvm.<tel>.agcam.yml
  // dirname /data/agcam/{sjd}); when it cannot be written, agcam_frame_root()'s fallback.
  std::string data_dir = "/data/agcam";
  // Camera cards (lvmcam's etc/lvm.camera_param.agcam.yml).
  double gain_e_per_adu = 5.0;
  double pixsize_um = 9.0;
  double pixscale_arcsec = 1.009;
  std::string camera_type = "BFS-PGE-16S7M";
  // CAMUID per camera; missing ones are "sim-<tel>-<camera>". Default empty.
  std::map<std::string, std::string> camera_uids;
  // Longest EXPTIME accepted, s. Default 600.
  double max_exptime_s = 600.0;

  core::Status validate() const;
};

// The keyword schema (additionalProperties true, as lvmcam forces).
actor::Json agcam_schema();

// SDSS day number at LCO for a time: floor(MJD + 0.4).
long sjd_lco(core::TimePoint t);

// The first writable directory of `wanted`, $XDG_DATA_HOME/lvmagp/agcam,
// $HOME/.local/share/lvmagp/agcam and /tmp/lvmagp/agcam (created when missing), so a laptop
// without /data still writes frames. When it is not `wanted`, *warning says where the frames go
// and why; kIo when none can be written.
core::Result<std::string> agcam_frame_root(const std::string& wanted, std::string* warning);

core::Result<std::unique_ptr<InstrumentActor>> make_agcam_actor(
    const AgcamActorOptions& options, std::vector<std::shared_ptr<devices::Camera>> cameras,
    actor::Transport& transport, actor::Executor& executor);

}  // namespace lvmagp::instruments
