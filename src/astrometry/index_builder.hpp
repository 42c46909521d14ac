// astrometry/index_builder.hpp: astrometry.net index files built from the project's catalog,
// cached.
//
// For a sky patch (a cone, default radius 2 deg) the catalog's stars are written as a FITS table
// (RA, DEC in deg ICRS J2000, MAG) and Debian's `build-astrometry-index` turns them into one
// whole-file index per quad scale (-P presets 0..7: quads of 2'-30', Notes 1-2) in a cache
// directory, one sub-directory per patch with a manifest; a later request whose cone lies inside a
// cached patch (same catalog, magnitude limit and scales) reuses it. An all-sky set is built only
// when asked (build_all_sky_index: one patch per HEALPix tile). Every program runs through
// run_program: arguments as a vector (no shell), in its own process group, killed past a time
// limit. Errors are core::Error: a missing program is kUnavailable naming it and the Debian
// package, a build past its limit kTimeout, a failing build kInternal with its log's tail.
// Thread/process safety: a patch is built in a private directory and renamed into place, so
// concurrent builders never see half a patch (the loser of a race uses the winner's patch).
//
// Notes
//  1. -P k is astrometry.net's preset k (build-index.c): quads with diameters 2' * sqrt(2)^k to
//     2' * sqrt(2)^(k+1) and HEALPix Nside 1760 / sqrt(2)^k for quad building; 0..7 span 2'-32',
//     the quads that fit a 26.9' x 18.5' LVM guide frame (the stock Tycho-2 files 4107-4109 are
//     presets 7-9, 22'-60', too big and too bright to solve these frames).
//  2. Time limits are wall time as the kernel measures it (a timerfd and a pidfd waited on with
//     poll), not a clock read by this library: a guard against hangs, not data. Callers that want
//     a build's duration time it with their own clock (`lvmagp index build` does).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::astrometry {

// ---- running a program -------------------------------------------------------------------------

struct ProgramRun {
  int exit_code = -1;      // the program's exit status; -1 when killed by a signal
  int signal = 0;          // the signal that ended it, 0 when it exited
  bool timed_out = false;  // killed (with its process group) because the limit passed
  std::string output;      // the last (up to) 4 kB of its stdout + stderr
};

struct ProgramOptions {
  // Wall-time limit, s; past it the program and its whole process group get SIGKILL. > 0.
  double time_limit_s = 60.0;
  // Where to look for a program given without a '/': a PATH-style list; unset = $PATH. Also the
  // PATH of the child (solve-field starts astrometry-engine through it).
  std::optional<std::string> search_path;
  // File receiving the program's stdout and stderr (created or truncated). Required.
  std::string log_path;
  // Working directory of the child; empty = the caller's.
  std::string working_dir;
};

// The absolute path of `program` (as given when it contains '/', else searched in search_path or
// $PATH, executable files only); kUnavailable naming the program and `package` when absent.
core::Result<std::string> find_program(const std::string& program,
                                       const std::optional<std::string>& search_path,
                                       const std::string& package);

// Runs argv (argv[0] an absolute path, e.g. from find_program) to completion or to the limit.
// A non-zero exit is not an error here (see ProgramRun); failing to start it is (kInternal).
core::Result<ProgramRun> run_program(const std::vector<std::string>& argv,
                                     const ProgramOptions& options);

// The last `n` lines of a program's output (trailing newlines dropped), for an error message.
std::string last_lines(const std::string& output, int n);

// ---- index files
// ---------------------------------------------------------------------------------

struct IndexBuildOptions {
  // Cache root; empty = default_index_cache_dir(). Patches go into <dir>/patch_..., the all-sky
  // set into <dir>/allsky_....
  std::string cache_dir;
  // Radius of a patch around the hint, deg; a request needing more (search radius + half the
  // frame diagonal) gets a patch of that radius instead. In (0, 30].
  double patch_radius_deg = 2.0;
  // Faintest catalog star written to the index input. build-astrometry-index keeps the brightest
  // ~10 stars per quad-building cell anyway (its -n default), so fainter stars only matter where
  // the sky is sparse (the Galactic poles, ~55 stars brighter than 17 per frame). In [4, 25].
  double mag_limit = 17.0;
  // build-astrometry-index -P presets (Note 1): 0..7 = quads of 2'-32'. Each in [-5, 19], no
  // repeats, at least one.
  std::vector<int> scales = {0, 1, 2, 3, 4, 5, 6, 7};
  // The program (a name searched on the path, or a path) and its search path.
  std::string build_program = "build-astrometry-index";
  std::optional<std::string> search_path;
  // Wall-time limit of one build-astrometry-index run (one scale), s. A 2-deg patch takes
  // 0.1-2 s per scale (measured, 5000-70000 stars); all-sky tiles far longer. > 0.
  double time_limit_s = 300.0;
  // build-astrometry-index runs (one per scale, each single-threaded) at once. In [1, 64].
  int parallel_builds = 2;
  // All-sky set: HEALPix (NESTED) tiles of this Nside, one patch per tile covering it plus
  // all_sky_margin_deg. A power of two in [1, 16]. 2 = 48 tiles of ~29 deg.
  int all_sky_tile_nside = 2;
  double all_sky_margin_deg = 0.5;
  // Faintest star of the all-sky set (smaller than mag_limit: all-sky inputs are huge). [4, 25].
  double all_sky_mag_limit = 14.0;

  // Checks every field; the message names the field, its value and the rule it breaks.
  core::Status validate() const;
};

// $XDG_CACHE_HOME/lvmagp/astrometry, else $HOME/.cache/lvmagp/astrometry, else
// /tmp/lvmagp-astrometry.
std::string default_index_cache_dir();

// One cached patch: a cone and its index files (one per scale, absolute paths).
struct IndexPatch {
  std::string dir;
  core::SkyPosition centre;
  double radius_deg = 0.0;
  double mag_limit = 0.0;
  std::string catalog_name;
  std::vector<int> scales;
  std::vector<std::string> files;
  int n_stars = 0;            // catalog stars written to the index input
  bool reused = false;        // true when found in the cache, false when built by this call
  double build_time_s = 0.0;  // the kernel-timed build (0 when reused); see Note 2
};

// The patch covering every point within `needed_radius_deg` of `centre`: a cached one when a
// compatible patch contains that cone, else a new one of radius max(patch_radius_deg,
// needed_radius_deg) centred on `centre`, built now. Errors as in the header comment.
core::Result<IndexPatch> patch_index(const Catalog& catalog, core::SkyPosition centre,
                                     double needed_radius_deg, const IndexBuildOptions& options);

// The all-sky set, one patch per tile (built now where missing, reused otherwise; a slow call:
// hours at the defaults). Only for blind solving.
core::Result<std::vector<IndexPatch>> build_all_sky_index(const Catalog& catalog,
                                                          const IndexBuildOptions& options);

// The complete all-sky set of this catalog in the cache, or kNotFound when any tile is missing
// (nothing is built).
core::Result<std::vector<IndexPatch>> find_all_sky_index(const Catalog& catalog,
                                                         const IndexBuildOptions& options);

}  // namespace lvmagp::astrometry
