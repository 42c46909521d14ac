// devices_indi/indi_focuser.hpp: an INDI focuser (the standard focuser interface of
// indifocuserinterface.h: ABS_FOCUS_POSITION, FOCUS_ABORT_MOTION, FOCUS_TEMPERATURE) as a
// devices::Focuser, so lvm.<tel>.foc (lvmtan's command set) and the guider's autofocus drive it.
//
// Positions: lvmtan's DT; the device counts steps, steps_per_dt of them per DT (LVM's PI M-413
// stages: 500). The travel is the property's min and max. A move sends FOCUS_ABSOLUTE_POSITION
// and returns when the property is Ok again at the target (within half a step), at most
// move_timeout_s. move_to_home() moves to the travel's minimum (INDI has no home switch).
// stop() sends FOCUS_ABORT_MOTION, or fails kUnavailable when the device has none.
// Errors as devices::Focuser states (kOutOfRange beyond the travel, the stage left where it was;
// kBusy while the property is Busy), plus IndiLink's (a device that is not found or not
// answering: kNotFound / kUnavailable naming it). bench_temperature_degc is the device's
// FOCUS_TEMPERATURE, NaN without one.
//
// Threads: call it on the Executor's thread.
#pragma once

#include <memory>

#include "devices/focuser.hpp"
#include "devices_indi/indi_link.hpp"

namespace lvmagp::devices_indi {

struct IndiFocuserOptions {
  IndiOptions link;
  double steps_per_dt = 500.0;    // > 0
  double move_timeout_s = 300.0;  // > 0
  core::Status validate() const;
};

class IndiFocuser final : public devices::Focuser {
 public:
  static core::Result<std::unique_ptr<IndiFocuser>> create(const IndiFocuserOptions& options,
                                                           actor::Executor& executor);
  devices::Async<devices::FocuserState> status() override;
  devices::Async<devices::FocuserState> move_absolute_dt(double position_dt) override;
  devices::Async<devices::FocuserState> move_relative_dt(double delta_dt) override;
  devices::Async<devices::FocuserState> move_to_home() override;
  devices::AsyncStatus stop() override;

 private:
  IndiFocuser(const IndiFocuserOptions& options, std::unique_ptr<IndiLink> link);
  core::Result<devices::FocuserState> read() const;
  IndiFocuserOptions options_;
  std::unique_ptr<IndiLink> link_;
};

}  // namespace lvmagp::devices_indi
