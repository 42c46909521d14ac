// lvmagp actor foc|pwi|km|agcam --driver indi: lvm.<tel>.foc (lvmtan's command set) over an INDI
// focuser, lvm.<tel>.pwi (lvmpwi's) over an INDI telescope mount, lvm.<tel>.km (lvmtan's) over an
// INDI rotator and lvm.<tel>.agcam (lvmcam's) over INDI cameras, on an INDI server (indiserver,
// KStars/Ekos), so the guider runs on them.
//
//   lvmagp actor foc --driver indi --telescope T --indi HOST[:PORT] --device NAME
//                    [--steps-per-dt K] [--amqp URL]
//   lvmagp actor pwi --driver indi --telescope T --indi HOST[:PORT] --device NAME
//                    [--config FILE] [--amqp URL]
//   lvmagp actor km --driver indi --telescope T --indi HOST[:PORT] --device NAME
//                   [--rotator-zero-deg A] [--rotator-sense 1|-1] [--amqp URL]
//   lvmagp actor agcam --driver indi --telescope T --indi HOST[:PORT] --camera east=DEVICE
//                      [--camera west=DEVICE] [--data-dir DIR] [--amqp URL]
//
// The mount's site (for its JNow and altitude limit) is the observatory config's.
// The device is connected on first use, so the actor comes up with the server down and reports
// it per command. Real time (RealClock); no simulator is built or linked into this path. Exit
// status: 0 after SIGINT or SIGTERM, 1 when the actor already runs on the broker, 2 bad
// arguments, 4 no broker.
#include <charconv>
#include <memory>
#include <string>
#include <vector>

#include "actor/executor.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "devices_indi/indi_camera.hpp"
#include "devices_indi/indi_focuser.hpp"
#include "devices_indi/indi_mount.hpp"
#include "devices_indi/indi_rotator.hpp"
#include "instruments/agcam_actor.hpp"
#include "instruments/pwi_actor.hpp"
#include "instruments/tan_actors.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {

core::Result<devices_indi::IndiOptions> parse_indi_address(const std::string& address,
                                                           const std::string& device) {
  if (device.empty())
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "--driver indi needs --device NAME (the INDI device, e.g. \"Telescope "
                      "Simulator\")");
  devices_indi::IndiOptions o;
  o.device = device;
  const std::size_t colon = address.rfind(':');
  o.host = address.substr(0, colon);
  if (colon != std::string::npos) {
    const std::string port = address.substr(colon + 1);
    auto [p, ec] = std::from_chars(port.data(), port.data() + port.size(), o.port);
    if (ec != std::errc() || p != port.data() + port.size())
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "--indi '" + address + "' must be HOST or HOST:PORT");
  }
  if (auto s = o.validate(); !s) return tl::unexpected(s.error());
  return o;
}

namespace {

// lvm.<tel>.agcam over one INDI camera per --camera NAME=DEVICE, all on one server.
core::Result<std::unique_ptr<instruments::InstrumentActor>> make_indi_agcam(
    const IndiActorArgs& args, const devices_indi::IndiOptions& link, const std::string& name,
    actor::Transport& transport, actor::Executor& ex) {
  std::vector<std::shared_ptr<devices::Camera>> cameras;
  for (const std::string& spec : args.cameras) {
    const std::size_t eq = spec.find('=');
    devices_indi::IndiCameraOptions co;
    co.link = link;
    if (eq != std::string::npos) {
      co.name = spec.substr(0, eq);
      co.link.device = spec.substr(eq + 1);
    }
    if (eq == std::string::npos || co.name.empty() || co.link.device.empty())
      return core::fail(
          core::ErrorCode::kInvalidArgument,
          "--camera '" + spec + "' must be NAME=DEVICE (e.g. east=\"CCD Simulator\")");
    auto camera = devices_indi::IndiCamera::create(co, ex);
    if (!camera) return tl::unexpected(camera.error());
    cameras.push_back(std::move(*camera));
  }
  if (cameras.empty())
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "--driver indi needs --camera NAME=DEVICE");
  instruments::AgcamActorOptions ao;
  ao.name = name;
  ao.telescope = args.telescope;
  if (!args.data_dir.empty()) ao.data_dir = args.data_dir;
  return instruments::make_agcam_actor(ao, cameras, transport, ex);
}

// The actor over the INDI device of its kind: lvm.<tel>.foc over an IndiFocuser, lvm.<tel>.pwi
// over an IndiMount.
core::Result<std::unique_ptr<instruments::InstrumentActor>> make_indi_actor(
    const IndiActorArgs& args, const devices_indi::IndiOptions& link, const std::string& name,
    actor::Transport& transport, actor::Executor& ex) {
  if (args.kind == "foc") {
    devices_indi::IndiFocuserOptions fo;
    fo.link = link;
    fo.steps_per_dt = args.steps_per_dt;
    auto focuser = devices_indi::IndiFocuser::create(fo, ex);
    if (!focuser) return tl::unexpected(focuser.error());
    instruments::TanActorOptions ao;
    ao.name = name;
    return instruments::make_focuser_actor(ao, std::move(*focuser), transport, ex);
  }
  if (args.kind == "agcam") return make_indi_agcam(args, link, name, transport, ex);
  if (args.kind == "km") {
    devices_indi::IndiRotatorOptions ro;
    ro.link = link;
    ro.zero_point_deg = args.rotator_zero_deg;
    ro.sense = args.rotator_sense;
    auto rotator = devices_indi::IndiRotator::create(ro, ex);
    if (!rotator) return tl::unexpected(rotator.error());
    instruments::TanActorOptions ao;
    ao.name = name;
    return instruments::make_kmirror_actor(ao, std::move(*rotator), transport, ex);
  }
  auto config = core::load_observatory_config_or_default(args.config);
  if (!config) return tl::unexpected(config.error());
  devices_indi::IndiMountOptions mo;
  mo.link = link;
  mo.site = config->site;
  auto mount = devices_indi::IndiMount::create(mo, ex);
  if (!mount) return tl::unexpected(mount.error());
  instruments::PwiActorOptions po;
  po.name = name;
  po.site = config->site;
  return instruments::make_pwi_actor(po, std::move(*mount), transport, ex);
}

}  // namespace

int run_indi_actor(const IndiActorArgs& args, Context& ctx) {
  const std::string command = "actor " + args.kind;
  // agcam names a device per camera (--camera NAME=DEVICE).
  auto link = parse_indi_address(args.indi, args.kind == "agcam" ? "cameras" : args.device);
  if (!link) {
    ctx.err << "lvmagp " << command << ": " << link.error().message << "\n";
    return 2;
  }
  if (args.kind != "foc" && args.kind != "pwi" && args.kind != "km" && args.kind != "agcam") {
    ctx.err << "lvmagp " << command << ": --driver indi serves foc, pwi, km and agcam\n";
    return 2;
  }
  const std::string actor_name = "lvm." + args.telescope + "." + args.kind;
  core::RealClock clock;
  auto transport = actor_cli::open_transport(clock, args.amqp, command, actor_name, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  auto actor = make_indi_actor(args, *link, actor_name, *transport, ex);
  if (!actor) {
    ctx.err << "lvmagp " << command << ": " << actor.error().message << "\n";
    return 2;
  }
  const int exit_code = actor_cli::serve_until_signal(
      ex, command, [&] { return (*actor)->start(10.0); },
      [&] {
        ctx.out << "lvmagp " << command << ": " << actor_name << " running on amqp over INDI "
                << link->where() << "\n"
                << std::flush;
      },
      ctx.err);
  actor->reset();
  return exit_code;
}

}  // namespace lvmagp::app
