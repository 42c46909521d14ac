// sim_devices/observatory_actors.hpp: every instrument actor of the chosen telescopes of a
// sim::SimulatedObservatory (the embedded observatory of `lvmagp sim`, `lvmagp demo` and the
// guider tests): lvm.<tel>.pwi, .foc, .km (with a K-mirror), .agcam, and lvm.spec.fibsel (with a
// fiber selector), each over the sim_devices/sim_drivers.hpp drivers of that telescope and each on
// its own connection from `connect` (one InProcessBus connection, or one AMQP connection, per
// actor, as each deployed actor has its own). Threads: as InstrumentActor (the executor's thread);
// the observatory, executor and bus/broker must outlive this object. Errors: core::Result.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "actor/executor.hpp"
#include "actor/transport.hpp"
#include "devices/telescope.hpp"
#include "instruments/instrument_actor.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim_devices {

// A new connection for the actor `actor_name`.
using TransportFactory =
    std::function<core::Result<std::unique_ptr<actor::Transport>>(const std::string& actor_name)>;

struct ObservatoryActorsOptions {
  // Telescopes to serve; empty: every telescope of the observatory. Default empty.
  std::vector<std::string> telescopes;
  // Where lvm.<tel>.agcam writes its frames; "" = the observatory config's agcam_data_dir
  // (/data/agcam, with the actor's fallback when not writable). Default "".
  std::string data_dir;
  // lvmpwi's status broadcast period, s; 0 disables it. Default 1.
  double status_period_s = 1.0;
  // When `connect` returns a null transport for an actor, leave that actor out instead of
  // failing (`lvmagp actor KIND` serves one actor). Default false.
  bool skip_missing_transports = false;
  // Applied to each telescope's simulator drivers before its actors are built (`lvmagp sim
  // --faults`: sim_devices/faults.hpp's with_faults). Default none.
  std::function<devices::TelescopeDevices(devices::TelescopeDevices)> wrap_devices;
};

class ObservatoryActors {
 public:
  static core::Result<std::unique_ptr<ObservatoryActors>> create(
      sim::SimulatedObservatory& observatory, actor::Executor& executor, TransportFactory connect,
      const ObservatoryActorsOptions& options = {});
  ~ObservatoryActors();  // actors first, then their connections
  ObservatoryActors(const ObservatoryActors&) = delete;
  ObservatoryActors& operator=(const ObservatoryActors&) = delete;

  // Starts every actor (binds its queues); the first failure is returned.
  asio::awaitable<core::Status> start(double time_limit_s = 10.0);

  std::vector<std::string> actor_names() const;
  // The drivers the actors serve, per telescope (nullptr for an unknown one).
  const devices::TelescopeDevices* devices(std::string_view telescope) const;
  std::size_t size() const { return actors_.size(); }

 private:
  ObservatoryActors() = default;
  std::vector<std::unique_ptr<actor::Transport>> transports_;
  std::vector<devices::TelescopeDevices> devices_;
  std::vector<std::unique_ptr<instruments::InstrumentActor>> actors_;
};

}  // namespace lvmagp::sim_devices
