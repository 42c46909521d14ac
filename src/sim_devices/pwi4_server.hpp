// sim_devices/pwi4_server.hpp: a simulated mount serving PlaneWave PWI4's HTTP API on loopback,
// so devices::Pwi4Mount (the real driver) is tested, and can run, against sim::MountSim.
//
// Endpoints (reference/lvm-software.md §4.1): /status, /mount/connect, /mount/disconnect,
// /mount/enable|disable?axis=N, /mount/find_home, /mount/stop, /mount/goto_ra_dec_j2000?ra_hours=
// &dec_degs=, /mount/goto_alt_az?alt_degs=&az_degs=, /mount/offset?{ra,dec,axis0,axis1}_
// {add_arcsec,reset}=, /mount/park, /mount/tracking_on|off. Each answers with the full status as
// `key=value` lines (pwi4.*, response.timestamp_utc, site.*, mount.*, mount.axis0|1.*,
// mount.offsets.*). Errors as PWI4: an unknown path 404 "Command not found", a missing or
// non-numeric parameter 400 "Bad request", a refused command (below the altitude limit, Dec > 90)
// 500 "Internal server error" with the simulator's message on the next line.
// Threads: cpp-httplib serves on its own threads; every request is posted into the Executor
// that drives the MountSim (the simulator is not thread-safe) and the handler waits (real time,
// at most reply_timeout_s) for the answer. The MountSim and the Executor must outlive the server;
// stop() (or the destructor) ends serving and joins the listener. Nothing throws.
#pragma once

#include <memory>
#include <string>

#include "actor/executor.hpp"
#include "core/result.hpp"
#include "sim/mount_sim.hpp"

namespace lvmagp::sim_devices {

struct Pwi4ServerOptions {
  // Address to listen on. Default "127.0.0.1" (loopback only).
  std::string host = "127.0.0.1";
  // TCP port; 0 picks a free one (port() tells which). Default 0.
  int port = 0;
  // Longest real time a handler waits for the executor to answer, s; then 503. Default 5.
  double reply_timeout_s = 5.0;
  // Reported as pwi4.version. Default "4.0.99 (lvmagp simulator)".
  std::string version = "4.0.99 (lvmagp simulator)";

  core::Status validate() const;
};

class Pwi4Server {
 public:
  // Binds and starts listening (kUnavailable when the port cannot be bound).
  static core::Result<std::unique_ptr<Pwi4Server>> start(const Pwi4ServerOptions& options,
                                                         sim::MountSim& mount,
                                                         actor::Executor& executor);
  ~Pwi4Server();
  Pwi4Server(const Pwi4Server&) = delete;
  Pwi4Server& operator=(const Pwi4Server&) = delete;

  int port() const;
  // Requests served so far (any status).
  std::size_t requests() const;
  void stop();

  struct Impl;

 private:
  explicit Pwi4Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::sim_devices
