#include "sim_devices/observatory_actors.hpp"

#include <algorithm>
#include <utility>

#include "instruments/agcam_actor.hpp"
#include "instruments/pwi_actor.hpp"
#include "instruments/tan_actors.hpp"
#include "sim_devices/sim_drivers.hpp"

namespace lvmagp::sim_devices {

using instruments::InstrumentActor;

core::Result<std::unique_ptr<ObservatoryActors>> ObservatoryActors::create(
    sim::SimulatedObservatory& observatory, actor::Executor& executor, TransportFactory connect,
    const ObservatoryActorsOptions& options) {
  if (!connect)
    return core::fail(core::ErrorCode::kInvalidArgument, "ObservatoryActors: no transport factory");
  std::vector<std::string> tels = options.telescopes;
  if (tels.empty()) tels = observatory.telescope_names();
  std::unique_ptr<ObservatoryActors> out(new ObservatoryActors());
  auto transport_for = [&](const std::string& name) -> core::Result<actor::Transport*> {
    auto t = connect(name);
    if (!t) return tl::unexpected(t.error());
    if (!*t) {
      if (options.skip_missing_transports) return static_cast<actor::Transport*>(nullptr);
      return core::fail(core::ErrorCode::kUnavailable, "no transport for " + name);
    }
    out->transports_.push_back(std::move(*t));
    return out->transports_.back().get();
  };
  auto add = [&](core::Result<std::unique_ptr<InstrumentActor>> a) -> core::Status {
    if (!a) return tl::unexpected(a.error());
    out->actors_.push_back(std::move(*a));
    return core::ok();
  };
  // Creates the actor `name` on its own connection (skipped when the factory gives none).
  auto serve = [&](const std::string& name, const auto& make) -> core::Status {
    auto t = transport_for(name);
    if (!t) return tl::unexpected(t.error());
    if (*t == nullptr) return core::ok();
    return add(make(**t));
  };
  for (const auto& tel : tels) {
    auto devs = make_sim_devices(observatory, executor, tel);
    if (!devs) return tl::unexpected(devs.error());
    out->devices_.push_back(options.wrap_devices ? options.wrap_devices(std::move(*devs)) : *devs);
    const devices::TelescopeDevices& d = out->devices_.back();
    const std::string prefix = "lvm." + tel + ".";
    core::Status st = serve(prefix + "pwi", [&](actor::Transport& t) {
      instruments::PwiActorOptions o;
      o.name = prefix + "pwi";
      o.site = observatory.config().site;
      o.status_period_s = options.status_period_s;
      return instruments::make_pwi_actor(o, d.mount, t, executor);
    });
    if (st && d.focuser) {
      st = serve(prefix + "foc", [&](actor::Transport& t) {
        return instruments::make_focuser_actor({.name = prefix + "foc"}, d.focuser, t, executor);
      });
    }
    if (st && d.kmirror) {
      st = serve(prefix + "km", [&](actor::Transport& t) {
        return instruments::make_kmirror_actor({.name = prefix + "km"}, d.kmirror, t, executor);
      });
    }
    if (st && d.fiber_selector) {
      st = serve(prefix + "fibsel", [&](actor::Transport& t) {
        return instruments::make_fiber_selector_actor({.name = prefix + "fibsel"}, d.fiber_selector,
                                                      t, executor);
      });
    }
    if (st && !d.cameras.empty()) {
      st = serve(prefix + "agcam", [&](actor::Transport& t) {
        instruments::AgcamActorOptions o;
        o.name = prefix + "agcam";
        o.telescope = tel;
        o.data_dir =
            options.data_dir.empty() ? observatory.config().agcam_data_dir : options.data_dir;
        return instruments::make_agcam_actor(o, d.cameras, t, executor);
      });
    }
    if (!st) return tl::unexpected(st.error());
  }
  return out;
}

ObservatoryActors::~ObservatoryActors() {
  actors_.clear();
  for (auto& t : transports_) t->close();
  transports_.clear();
}

asio::awaitable<core::Status> ObservatoryActors::start(double time_limit_s) {
  for (auto& a : actors_) {
    auto op = a->start(time_limit_s);
    core::Status st = co_await std::move(op);
    if (!st) {
      co_return core::fail(st.error().code, a->name() + ": " + st.error().message);
    }
  }
  co_return core::ok();
}

std::vector<std::string> ObservatoryActors::actor_names() const {
  std::vector<std::string> out;
  for (const auto& a : actors_) out.push_back(a->name());
  return out;
}

const devices::TelescopeDevices* ObservatoryActors::devices(std::string_view telescope) const {
  for (const auto& d : devices_) {
    if (d.telescope == telescope) return &d;
  }
  return nullptr;
}

}  // namespace lvmagp::sim_devices
