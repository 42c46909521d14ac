// devices_indi/indi_mount.hpp: an INDI telescope mount (the standard telescope interface of
// inditelescope.h: EQUATORIAL_EOD_COORD, ON_COORD_SET, TELESCOPE_TRACK_STATE, TELESCOPE_PARK,
// TELESCOPE_ABORT_MOTION) as a devices::Mount, so lvm.<tel>.pwi (lvmpwi's command set) and the
// guider drive it.
//
// INDI mounts take and report JNow (geocentric apparent RA/Dec, equinox-based); lvmagp speaks
// ICRS J2000: each goto converts the target with ERFA at the site and the injected clock
// (core::ObservationContext), each status converts back. A goto sends ON_COORD_SET TRACK and the
// coordinates and returns when EQUATORIAL_EOD_COORD is Ok again (at most slew_timeout_s; a parked
// mount is unparked first);
// goto_alt_az goes to the ICRS place of the alt/az now and then stops tracking. Offsets (ra: on
// the sky towards east; axis0/axis1 taken as RA/Dec for an equatorial mount) up to
// pulse_guide_max_arcsec per axis are timed guide pulses at the mount's GUIDE_RATE, as PHD2 and
// Ekos guide (a goto lands within the mount's goto accuracy, INDI's simulator's a few arcsec in
// RA), each axis' direction learnt from the place reported after a pulse (a German mount's Dec
// reverses across the pole); larger ones go from the place the mount reports by a new goto (a goto
// ends where the mount's pointing put it, not exactly at its target). The status' offsets are their
// sum since the last goto. The reported altitude and azimuth are computed from the reported place;
// the field angle is fixed (field_angle_deg: an equatorial mount does not turn the field). Limits:
// a target below min_altitude_deg now, or a Dec outside [-90, 90], fails (kOutOfRange,
// kInvalidArgument) before anything is sent. No pointing model (PWI4's model commands fail, as
// the Mount interface's defaults say).
// Errors: IndiLink's, and a slew that ends in Alert (kUnavailable with the device's message) or
// does not end (kTimeout).
//
// Threads: call it on the Executor's thread.
#pragma once

#include <memory>
#include <optional>

#include "core/site.hpp"
#include "devices/mount.hpp"
#include "devices_indi/indi_link.hpp"

namespace lvmagp::devices_indi {

struct IndiMountOptions {
  IndiOptions link;
  core::Site site = core::lco();
  double min_altitude_deg = 20.0;  // in [-90, 90)
  double slew_timeout_s = 300.0;   // > 0
  double field_angle_deg = 0.0;    // PA of the focal-plane +y axis, east of north
  // Offsets up to this on each axis, arcsec, are timed guide pulses when the mount has them
  // (TELESCOPE_TIMED_GUIDE_WE/NS) and each pulse lasts at most 10 s (near the pole RA needs long
  // ones), larger ones gotos; 0: always gotos. >= 0. Default 20.
  double pulse_guide_max_arcsec = 20.0;
  // A goto the mount reports done farther than this from its target (degrees: a driver that
  // dropped or cut it short) is sent once more, then fails naming the distance. > 0. Default 1.
  double goto_tolerance_deg = 1.0;
  core::Status validate() const;
};

class IndiMount final : public devices::Mount {
 public:
  static core::Result<std::unique_ptr<IndiMount>> create(const IndiMountOptions& options,
                                                         actor::Executor& executor);
  devices::Async<devices::MountState> status() override;
  devices::AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) override;
  devices::AsyncStatus goto_alt_az(core::Angle altitude, core::Angle azimuth) override;
  devices::AsyncStatus offset(const devices::MountOffset& offset) override;
  devices::AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) override;
  devices::AsyncStatus set_tracking(bool on) override;
  devices::AsyncStatus park() override;
  devices::AsyncStatus stop() override;

 private:
  IndiMount(const IndiMountOptions& options, std::unique_ptr<IndiLink> link,
            actor::Executor& executor);
  devices::AsyncStatus ready();
  devices::AsyncStatus slew_to(core::SkyPosition target);
  devices::AsyncStatus goto_apparent(double ra_h, double dec_deg);
  double distance_from_deg(double ra_h, double dec_deg) const;
  devices::AsyncStatus pulse_guide(double ra_arcsec, double dec_arcsec);
  devices::AsyncStatus pulse_axis(int axis, double arcsec);
  double pulse_ms(int axis, double arcsec) const;
  bool parked() const;
  devices::AsyncStatus unpark();
  core::Result<devices::MountState> read() const;

  IndiMountOptions options_;
  std::unique_ptr<IndiLink> link_;
  actor::Executor& ex_;
  std::optional<core::SkyPosition> target_;  // the last goto's, ICRS, before offsets
  std::uint64_t stops_ = 0;  // stop() calls: a goto stopped on purpose is not sent again
  double off_ra_ = 0.0, off_dec_ = 0.0;  // arcsec since it
  int pulse_sense_[2] = {1, 1};          // RA, Dec: learnt from the reported place
};

}  // namespace lvmagp::devices_indi
