// lvmagp actor agcam --driver aravis: lvm.<tel>.agcam (lvmcam's command set and FITS layout) over
// the telescope's GigE Vision guide cameras through Aravis, as lvmcam runs at LCO.
//
//   lvmagp actor agcam --driver aravis --telescope T --camera east=ID [--camera west=ID]
//                      [--amqp URL] [--data-dir DIR]
//
// ID is what Aravis opens: the camera's address (the way to reach a camera on another subnet,
// and the only one on loopback), its serial or "vendor-model-serial". The cameras are opened on
// first use, so the actor comes up with a camera unplugged and reports it per command. Real time
// (RealClock); no simulator is built or linked into this path. Exit status: 0 after SIGINT or
// SIGTERM, 1 when lvm.<tel>.agcam already runs on the broker, 2 bad arguments, 4 no broker.
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "actor/executor.hpp"
#include "core/clock.hpp"
#include "devices_aravis/aravis_camera.hpp"
#include "instruments/agcam_actor.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::app {
namespace {

constexpr const char* kCommand = "actor agcam";

// "NAME=ID" pairs as camera options; an empty vector after writing why to `err`.
std::vector<devices_aravis::AravisCameraOptions> parse_cameras(const std::vector<std::string>& in,
                                                               std::ostream& err) {
  std::vector<devices_aravis::AravisCameraOptions> out;
  std::set<std::string> names;
  for (const std::string& spec : in) {
    const std::size_t eq = spec.find('=');
    devices_aravis::AravisCameraOptions o;
    if (eq != std::string::npos) {
      o.name = spec.substr(0, eq);
      o.device_id = spec.substr(eq + 1);
    }
    if (auto s = o.validate(); eq == std::string::npos || !s) {
      err << "lvmagp " << kCommand << ": --camera '" << spec
          << "' must be NAME=ID (e.g. east=10.8.38.101)" << (s ? "" : ": " + s.error().message)
          << "\n";
      return {};
    }
    if (!names.insert(o.name).second) {
      err << "lvmagp " << kCommand << ": camera '" << o.name << "' is given twice\n";
      return {};
    }
    out.push_back(o);
  }
  if (out.empty()) err << "lvmagp " << kCommand << ": --driver aravis needs --camera NAME=ID\n";
  return out;
}

}  // namespace

int run_aravis_agcam(const AravisAgcamArgs& args, Context& ctx) {
  const auto camera_options = parse_cameras(args.cameras, ctx.err);
  if (camera_options.empty()) return 2;
  const std::string actor_name = "lvm." + args.telescope + ".agcam";
  core::RealClock clock;
  auto transport = actor_cli::open_transport(clock, args.amqp, kCommand, actor_name, 10.0, ctx.err);
  if (!transport) return actor_cli::kExitCannotConnect;
  actor::Executor ex(clock);
  std::vector<std::shared_ptr<devices::Camera>> cameras;
  for (const auto& o : camera_options) {
    auto c = devices_aravis::AravisCamera::create(o, ex);
    if (!c) {
      ctx.err << "lvmagp " << kCommand << ": " << c.error().message << "\n";
      return 2;
    }
    cameras.push_back(std::move(*c));
  }
  instruments::AgcamActorOptions ao;
  ao.name = actor_name;
  ao.telescope = args.telescope;
  if (!args.data_dir.empty()) ao.data_dir = args.data_dir;
  auto actor = instruments::make_agcam_actor(ao, cameras, *transport, ex);
  if (!actor) {
    ctx.err << "lvmagp " << kCommand << ": " << actor.error().message << "\n";
    return 2;
  }
  const int exit_code = actor_cli::serve_until_signal(
      ex, kCommand, [&] { return (*actor)->start(10.0); },
      [&] {
        ctx.out << "lvmagp " << kCommand << ": " << actor_name << " running on amqp over Aravis:";
        for (const auto& o : camera_options) ctx.out << " " << o.name << "=" << o.device_id;
        ctx.out << "\n" << std::flush;
      },
      ctx.err);
  actor->reset();
  cameras.clear();
  return exit_code;
}

}  // namespace lvmagp::app
