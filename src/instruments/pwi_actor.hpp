// instruments/pwi_actor.hpp: lvm.<tel>.pwi, the lvmpwi command set over any devices::Mount
// (reference/lvm-software.md §4.1), so gort and lvmguider drive it as they drive lvmpwi.
//
// Commands: status, site, setConnected ENABLE, setEnabled ENABLE [--axis0 B] [--axis1 B],
// setTracking ENABLE, gotoRaDecJ2000 RA_H DEG_D, gotoRaDecApparent RA_H DEG_D, gotoAltAzJ2000
// ALT_D AZ_D, offset (--{ra,dec,axis0,axis1,path,transverse}_{reset,stop_rate,add_arcsec,
// set_rate_arcsec_per_sec}, NaN = not given; --axis_error 0.4 arcsec; --timeout s), park,
// parkHere, findHome, stop, setSlewTimeConstant, and the pointing-model commands (model,
// modelAddPoint, modelDeletePoint, modelEnablePoint, modelDisablePoint, modelClearPoints,
// modelSave, modelLoad). Units are lvmpwi's: hours for RA, degrees, arcsec for offsets.
// modelAddPoint ra_j2000_hours dec_j2000_degs, modelEnablePoint/modelDisablePoint/
// modelDeletePoint POINTS..., modelClearPoints and modelSave/modelLoad filename keep the points
// in the driver (Mount::model_*; a driver with a model refits and applies it, as PWI4 does; the
// file is the driver's, on PWI4's machine for PWI4) and finish with lvmpwi's `model` keyword,
// also in status; an unknown point index or a file that cannot be read fails naming it. What the
// Mount interface cannot do fails with `f` "... is not supported by this driver" (parkHere,
// path/transverse offsets, offset rates, setSlewTimeConstant). Connection and
// axis-enable state live in the actor (the interface has none): gotos fail while disconnected or
// disabled, as lvmpwi's do. Bad input (Dec outside [-90, 90], RA outside [0, 24), a target below
// the altitude limit) fails with a clear `f` and the mount keeps doing what it did. A background
// task broadcasts lvmpwi's status subset every status_period_s on the injected clock.
#pragma once

#include <memory>
#include <string>

#include "actor/executor.hpp"
#include "actor/transport.hpp"
#include "core/site.hpp"
#include "devices/mount.hpp"
#include "instruments/instrument_actor.hpp"

namespace lvmagp::instruments {

struct PwiActorOptions {
  // Actor name, e.g. "lvm.sci.pwi". Required.
  std::string name;
  // Reported by `site` and used for the apparent place and LMST. Default LCO (PWI4's values).
  core::Site site = core::lco();
  // Period of the status broadcast, s (lvmpwi: 1.0); 0 disables it. Default 1.
  double status_period_s = 1.0;
  // Period of the `i` status stream while a goto runs, s. Default 0.5.
  double slew_stream_period_s = 0.5;
  // Initial connection / axis-enable state (PWI4 connected and both axes enabled, as the LVM
  // containers start it). Default true.
  bool start_connected = true;

  core::Status validate() const;
};

// The lvmpwi keyword schema (additionalProperties false at the root and in axis0/axis1/model).
actor::Json pwi_schema();

core::Result<std::unique_ptr<InstrumentActor>> make_pwi_actor(const PwiActorOptions& options,
                                                              std::shared_ptr<devices::Mount> mount,
                                                              actor::Transport& transport,
                                                              actor::Executor& executor);

}  // namespace lvmagp::instruments
