// sim/world_config.hpp: the `sim:` section of the observatory YAML, the simulator's own options.
//
// The observatory file (core/config.hpp, docs/configuration.md) describes the observatory as the
// guider believes it; its top-level `sim:` map, which core accepts and skips, describes the
// instrument as built: `world: ideal|lco` (the preset, sim/world.hpp, applied first; default
// ideal), then any field of SimulatedObservatoryOptions overriding it: `mount:`, `kmirror:`,
// `focuser:`, `fiber_selector:`, `atmosphere:`, `weather:`, `camera:` (with `model:`, the
// CameraModel), `focal_plane:` and the scalars extinction_mag_per_airmass,
// seeing_airmass_exponent, sky_mag_per_arcsec2. Keys are the field names with their units
// (docs/simulation.md lists every one with its ideal and lco values). The seed is not read here:
// it is the commands' --seed. Only the simulator and the apps read this; the guider never does.
// Errors (nothing throws): kParse "file:line: sim.mount.gust_rat: unknown key (known keys: ...)"
// for unknown keys and wrong types, kInvalidArgument "file:line: sim.mount.gust_rate_per_hour:
// mount options.gust_rate_per_hour is -5, must be in [0, 3600]" for a value validate() rejects
// (at the key the rule names, else at `sim`), kNotFound / kIo for a file that cannot be read.
// Pure functions; thread-safe.
#pragma once

#include <string>
#include <string_view>

#include "core/config.hpp"
#include "core/result.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim {

// The simulator's options of a parsed observatory document (`root` is the whole file). A
// non-empty `world` replaces the file's `world:` preset name (the commands' --world; the file's
// value must still be a known name); the file's other keys still override fields on top. No
// `sim:` section: the preset alone (ideal by default). The result is validated.
core::Result<SimulatedObservatoryOptions> world_from_config(const core::ConfigNode& root,
                                                            std::string_view world = {});
// As world_from_config, parsing YAML text; `file` names it in messages.
core::Result<SimulatedObservatoryOptions> world_from_yaml(std::string_view text, std::string file,
                                                          std::string_view world = {});
// As world_from_config, reading the observatory file at `path`.
core::Result<SimulatedObservatoryOptions> world_from_file(const std::string& path,
                                                          std::string_view world = {});

// One decoder per options struct (found by argument-dependent lookup from core::ConfigReader):
// every plain field (numbers, booleans, strings) under its own name; an absent key keeps the
// field's current value. They check types and keys only; validate() checks the rules.
core::Status decode(const core::ConfigNode& node, MountOptions& out);
core::Status decode(const core::ConfigNode& node, FocuserSimOptions& out);
core::Status decode(const core::ConfigNode& node, KMirrorSimOptions& out);
core::Status decode(const core::ConfigNode& node, FiberSelectorOptions& out);
core::Status decode(const core::ConfigNode& node, AtmosphereOptions& out);
core::Status decode(const core::ConfigNode& node, WeatherOptions& out);
core::Status decode(const core::ConfigNode& node, CameraModel& out);
core::Status decode(const core::ConfigNode& node, CameraSimOptions& out);
core::Status decode(const core::ConfigNode& node, FocalPlaneErrorOptions& out);
// The `sim:` map itself, except `world:` (world_from_config applies the preset before it).
core::Status decode(const core::ConfigNode& node, SimulatedObservatoryOptions& out);

}  // namespace lvmagp::sim
