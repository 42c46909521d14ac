// apps/lvmagp/world_cli.hpp: the simulated world of `lvmagp demo`, `sim`, `actor KIND` and
// `survey`: --world NAME and the `sim:` section of --config FILE (sim/world_config.hpp).
//
// The rule (docs/simulation.md): --world, when given, replaces the file's `world:` preset name;
// the file's other `sim:` keys still override fields on top; without --config the preset alone
// (--world, default ideal). --seed is the caller's. Errors read "--world: ..." or
// "--config: FILE:LINE: sim.KEY: ..."; the commands print them and exit 2 before starting
// anything.
#pragma once

#include <memory>
#include <string>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "core/result.hpp"
#include "sim/observatory.hpp"
#include "sim/world_config.hpp"

namespace lvmagp::app {

// The --world option's help text.
inline std::string world_option_help() {
  return "simulated instrument as built: " + sim::world_names() +
         " (default: the --config file's sim.world, else ideal)";
}

// The simulator's options for --config `config` ("" for none) and --world `world` ("" when not
// given); else an error whose message starts with the option at fault ("--world: ...").
inline core::Result<sim::SimulatedObservatoryOptions> world_options(const std::string& config,
                                                                    const std::string& world) {
  auto preset = sim::world_preset(world.empty() ? "ideal" : world);
  if (!preset) return core::fail(preset.error().code, "--world: " + preset.error().message);
  if (config.empty()) return preset;
  auto options = sim::world_from_file(config, world);
  if (!options) return core::fail(options.error().code, "--config: " + options.error().message);
  return options;
}

// The sky the simulator renders, by the name of `lvmagp sim --catalog`: "default" (Tycho-2 +
// synthetic; a missing Tycho-2 index sets *warning) or "synthetic"; else kInvalidArgument naming
// the choices.
inline core::Result<std::shared_ptr<const astrometry::Catalog>> simulated_sky_named(
    const std::string& name, std::string* warning) {
  if (name == "synthetic") {
    auto cat = astrometry::SyntheticCatalog::create({});
    if (!cat) return tl::unexpected(cat.error());
    return std::shared_ptr<const astrometry::Catalog>(*cat);
  }
  if (name != "default")
    return core::fail(core::ErrorCode::kInvalidArgument, name + " must be default or synthetic");
  auto cat = astrometry::simulated_sky({});
  if (!cat) return tl::unexpected(cat.error());
  if (warning) *warning = cat->warning;
  return cat->catalog;
}

}  // namespace lvmagp::app
