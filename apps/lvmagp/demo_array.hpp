// apps/lvmagp/demo_array.hpp: `lvmagp demo --array N`, the pure parts: N telescopes of the sci
// kind (names sci01..sciNN, each LVM's sci: its K-mirror, two cameras at sci's placements, its
// focuser), their targets (every other one in the Galactic plane, where half of LVM's science
// fields lie), how they are shared among threads, and the figures of the run.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/angle.hpp"
#include "core/config.hpp"
#include "core/result.hpp"
#include "core/time.hpp"

namespace lvmagp::app {

// The names of an array of n telescopes: sci01.. (two digits up to 99, then three).
std::vector<std::string> array_names(int n);

// `base` with its telescopes replaced by n copies of its "sci", named array_names(n), each with
// sci's camera placements written out (LVM's when the base lists none). kInvalidArgument for n
// outside [1, 999]; kNotFound when base has no "sci".
core::Result<core::ObservatoryConfig> array_config(const core::ObservatoryConfig& base, int n);

struct ArrayTarget {
  std::string name;  // array_names(n)[i]
  std::string role;  // "galactic plane" or "science field"
  bool galactic_plane = false;
  core::SkyPosition target;  // ICRS
};

// Targets for telescope i of n at `when` (seeded by `seed`): even i in the Galactic plane
// (|b| < 3 deg), odd i away from it (|b| > 20 deg), each drawn until it stands 40-80 deg high at
// LCO at `when` and 30 s on. Deterministic for (n, when, seed).
core::Result<std::vector<ArrayTarget>> array_targets(int n, core::TimePoint when,
                                                     std::uint64_t seed);

// The telescopes of each of `threads` shards (at most n): round robin. With an even number of
// threads the Galactic-plane fields and the others fall on separate threads, so each shard's
// window gives one kind's cost.
std::vector<std::vector<int>> array_shards(int n, int threads);

// The CPU a guide frame costs, from a shard's window in which all its telescopes guided: its
// thread's CPU seconds over the guide frames its telescopes measured meanwhile.
struct ShardLoad {
  double cpu_s = 0.0;  // thread CPU in the window
  double frames = 0;   // guide frames in the window
  double virtual_s = 0.0;
  int galactic_plane = 0;  // of the shard's telescopes
};
struct ArrayLoad {
  double cpu_s_per_frame = 0.0;  // all shards' CPU over all their frames (NaN without frames)
  // How many telescopes one core keeps at a cadence of `cadence_s` per frame (floor of
  // cadence / CPU per frame), and `cores` of them.
  int telescopes_per_core = 0;
  int telescopes_on_cores = 0;
};
ArrayLoad array_load(const std::vector<ShardLoad>& shards, double cadence_s, int cores);

}  // namespace lvmagp::app
