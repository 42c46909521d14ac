// devices/pwi4_mount.hpp: the real mount driver, a client of PlaneWave PWI4's HTTP API
// (reference/lvm-software.md §4.1: GET http://host:8220/<path>?k=v, replies of `key=value`
// lines, almost every endpoint returning the full status).
//
// Pwi4Mount implements devices::Mount with /status, /mount/goto_ra_dec_j2000, /mount/goto_alt_az,
// /mount/offset, /mount/tracking_on|off, /mount/park, /mount/stop and /mount/model/... (PWI4's
// own pointing model; the status's mount.model block is MountState::model). PWI4 gives no end time,
// so gotos and settle waits ask /status every poll_period_s (on the executor's clock) until the
// mount is idle (settle_checks answers in a row, like lvmpwi) or below the axis error. The HTTP
// calls run on one worker thread owned by the driver, never on the Executor thread; the reply is
// posted back. Units as devices::Mount (hours, degrees, arcsec); numbers go out in fixed
// notation. Errors: no connection or an HTTP time-out kUnavailable (naming host:port), 404
// kNotFound, 400 kInvalidArgument, 500 the code its body suggests (kOutOfRange for a limit,
// else kInternal), a body that is not key=value lines kParse; bad input (Dec outside [-90, 90],
// non-finite numbers) is refused before sending. Threads: call it on the Executor's thread; the
// Executor must outlive it; the destructor waits for a request in flight (at most the HTTP
// time-out). Nothing throws.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "actor/executor.hpp"
#include "devices/mount.hpp"

namespace lvmagp::devices {

struct Pwi4Options {
  // PWI4 host and HTTP port. Defaults "localhost", 8220 (PWI4's default, as at LVM).
  std::string host = "localhost";
  int port = 8220;
  // Connection and read time-out of one HTTP call, s (lvmpwi: 3). Default 3.
  double http_timeout_s = 3.0;
  // How often a running slew or settle is checked, s. Default 0.2.
  double poll_period_s = 0.2;
  // A goto or park is over after this many idle /status answers in a row (lvmpwi: 5 checks 0.1 s
  // apart). Default 3.
  int settle_checks = 3;
  // Longest slew before a goto fails with kTimeout, s. Default 240.
  double slew_time_limit_s = 240.0;

  core::Status validate() const;
};

// One PWI4 reply: the key=value lines, keys as PWI4 writes them ("mount.axis0.position_degs").
using Pwi4Reply = std::map<std::string, std::string, std::less<>>;

// Parses a PWI4 body (lines split at the first '='; blank lines skipped); kParse names the first
// line without '='.
core::Result<Pwi4Reply> parse_pwi4_reply(std::string_view body);
// The MountState a /status reply describes (missing keys: NaN / false); kParse for a key whose
// value is not a number or bool. Offsets from mount.offsets.*_arcsec.total when PWI4 has them.
core::Result<MountState> pwi4_mount_state(const Pwi4Reply& reply);

class Pwi4Mount final : public Mount {
 public:
  static core::Result<std::unique_ptr<Pwi4Mount>> create(const Pwi4Options& options,
                                                         actor::Executor& executor);
  ~Pwi4Mount() override;
  Pwi4Mount(const Pwi4Mount&) = delete;
  Pwi4Mount& operator=(const Pwi4Mount&) = delete;

  Async<MountState> status() override;
  AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) override;
  AsyncStatus goto_alt_az(core::Angle altitude, core::Angle azimuth) override;
  AsyncStatus offset(const MountOffset& offset) override;
  AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) override;
  AsyncStatus set_tracking(bool on) override;
  AsyncStatus park() override;
  AsyncStatus stop() override;
  // PWI4's own pointing model: /mount/model/add_point, enable_point, disable_point, delete_point
  // (index=i,j,...) and clear_points; PWI4 fits and applies it.
  Async<PointingModelState> model_add_point(core::SkyPosition actual) override;
  Async<PointingModelState> model_set_enabled(std::vector<int> points, bool enabled) override;
  Async<PointingModelState> model_delete_points(std::vector<int> points) override;
  Async<PointingModelState> model_clear() override;
  // /mount/model/save and /mount/model/load ?filename=: the file is on PWI4's machine.
  Async<PointingModelState> model_save(std::string filename) override;
  Async<PointingModelState> model_load(std::string filename) override;

  // Any GET endpoint: `path` ("/mount/connect") with query parameters (values URL-encoded here).
  Async<Pwi4Reply> get(std::string path, std::vector<std::pair<std::string, std::string>> query);

  const Pwi4Options& options() const;

  struct Impl;

 private:
  explicit Pwi4Mount(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  asio::awaitable<core::Status> wait_idle();
  Async<PointingModelState> model_call(std::string path,
                                       std::vector<std::pair<std::string, std::string>> query);
  std::shared_ptr<Impl> impl_;
};

}  // namespace lvmagp::devices
