// apps/lvmagp/world_cli.hpp: the simulated world of `lvmagp demo`, `sim`, `actor KIND` and
// `survey`: --world NAME and the `sim:` section of --config FILE (sim/world_config.hpp).
//
// The rule (docs/simulation.md): --world, when given, replaces the file's `world:` preset name;
// the file's other `sim:` keys still override fields on top; without --config the preset alone
// (--world, default ideal). --seed is the caller's. Errors read "--world: ..." or
// "--config: FILE:LINE: sim.KEY: ..."; the commands print them and exit 2 before starting
// anything.
#pragma once

#include <string>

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

}  // namespace lvmagp::app
