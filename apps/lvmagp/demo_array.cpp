#include "lvmagp/demo_array.hpp"

#include <erfa.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "core/observed.hpp"
#include "core/rng.hpp"
#include "core/site.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::app {

using core::ErrorCode;

std::vector<std::string> array_names(int n) {
  std::vector<std::string> out;
  const int digits = n < 100 ? 2 : 3;
  for (int i = 1; i <= n; ++i) out.push_back(fmt::format("sci{:0{}d}", i, digits));
  return out;
}

core::Result<core::ObservatoryConfig> array_config(const core::ObservatoryConfig& base, int n) {
  if (n < 1 || n > 999)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("--array {}: the number of telescopes must be in [1, 999]", n));
  auto sci = base.telescopes.find("sci");
  if (sci == base.telescopes.end())
    return core::fail(ErrorCode::kNotFound,
                      "--array: the observatory config has no telescope 'sci' to copy");
  core::TelescopeConfig tc = sci->second;
  for (const std::string& cam : tc.cameras) {
    if (tc.camera_placements.contains(cam)) continue;
    auto p = optics::lvm_camera_placement("sci", cam);
    if (!p) return tl::unexpected(p.error());
    tc.camera_placements[cam] = {p->rotation_deg, p->shift_x_px, p->shift_z_px, p->width_px,
                                 p->height_px};
  }
  core::ObservatoryConfig out = base;
  out.telescopes.clear();
  for (const std::string& name : array_names(n)) out.telescopes.emplace(name, tc);
  if (auto st = out.validate(); !st) return tl::unexpected(st.error());
  return out;
}

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The altitude at LCO of an ICRS direction at `when`, deg.
core::Result<double> altitude_deg(const core::SkyPosition& p, core::TimePoint when) {
  auto t = core::Time::from_time_point(when);
  if (!t) return tl::unexpected(t.error());
  const core::Site site = core::lco();
  auto obs = core::icrs_to_observed(core::IcrsStar{p.ra, p.dec}, *t, site,
                                    core::ObservingConditions::for_site(site));
  if (!obs) return tl::unexpected(obs.error());
  return obs->alt.deg();
}

core::SkyPosition from_galactic(double l_deg, double b_deg) {
  double ra = 0.0, dec = 0.0;
  eraG2icrs(l_deg * kDeg, b_deg * kDeg, &ra, &dec);
  return {core::Angle::from_rad(ra), core::Angle::from_rad(dec)};
}

// A direction drawn uniformly over the sphere in the band of Galactic latitude, deg.
core::SkyPosition draw(core::Rng& rng, bool plane) {
  const double l = 360.0 * rng.uniform();
  if (plane) return from_galactic(l, -3.0 + 6.0 * rng.uniform());
  // |b| in (20, 90): sin b uniform.
  const double s = std::sin(20.0 * kDeg) + (1.0 - std::sin(20.0 * kDeg)) * rng.uniform();
  const double b = std::asin(s) / kDeg * (rng.uniform() < 0.5 ? -1.0 : 1.0);
  return from_galactic(l, b);
}

}  // namespace

core::Result<std::vector<ArrayTarget>> array_targets(int n, core::TimePoint when,
                                                     std::uint64_t seed) {
  const std::vector<std::string> names = array_names(n);
  core::Rng rng(seed ^ 0x61727261795f7467ULL);  // "array_tg"
  std::vector<ArrayTarget> out;
  for (int i = 0; i < n; ++i) {
    ArrayTarget t;
    t.name = names[i];
    t.galactic_plane = i % 2 == 0;
    t.role = t.galactic_plane ? "galactic plane" : "science field";
    bool found = false;
    for (int tries = 0; tries < 10000 && !found; ++tries) {
      t.target = draw(rng, t.galactic_plane);
      auto now = altitude_deg(t.target, when);
      auto later = altitude_deg(t.target, when + std::chrono::seconds(30));
      if (!now || !later) return tl::unexpected(!now ? now.error() : later.error());
      found = *now >= 40.0 && *now <= 80.0 && *later >= 40.0 && *later <= 80.0;
    }
    if (!found)
      return core::fail(ErrorCode::kNotFound,
                        fmt::format("--array: no {} field 40-80 deg high at LCO then", t.role));
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<std::vector<int>> array_shards(int n, int threads) {
  const int k = std::clamp(threads, 1, std::max(n, 1));
  std::vector<std::vector<int>> out(k);
  for (int i = 0; i < n; ++i) out[i % k].push_back(i);
  return out;
}

ArrayLoad array_load(const std::vector<ShardLoad>& shards, double cadence_s, int cores) {
  ArrayLoad out;
  double cpu = 0.0, frames = 0.0;
  for (const ShardLoad& s : shards) {
    cpu += s.cpu_s;
    frames += s.frames;
  }
  if (!(frames > 0) || !(cpu > 0)) {
    out.cpu_s_per_frame = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  out.cpu_s_per_frame = cpu / frames;
  out.telescopes_per_core = static_cast<int>(std::floor(cadence_s / out.cpu_s_per_frame));
  out.telescopes_on_cores = out.telescopes_per_core * std::max(cores, 1);
  return out;
}

}  // namespace lvmagp::app
