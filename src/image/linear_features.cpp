#include "image/linear_features.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <unordered_map>

#include <fmt/format.h>

namespace lvmagp::image {

namespace {

// Pairs at least this far apart vote (and at most max_gap_px): their centroids' ~0.3 px noise
// leaves the line's angle good to a few degrees, the bins' width; growing refines it.
constexpr double kPairMinPx = 8.0;
constexpr double kAngleBinRad = 3.0 * std::numbers::pi / 180.0;
constexpr double kOffsetBinPx = 20.0;
// A defective column or row is one pixel wide: its detections' centroids lie within this of one
// another across it, where stars scatter over the whole pixel.
constexpr double kPixelLineWidthPx = 0.4;
// A defect's detections are ridges: DAOFIND's roundness2 1.2-1.5 along a column; a star's is
// 0 +- 0.2.
constexpr double kElongatedRoundness = 0.5;
// A chain's line, once found, also takes the detections along it with gaps of up to this many
// max_gap_px (a trail's ridge breaks where it crosses stars or fades).
constexpr double kLineGapFactor = 3.0;

struct Line {
  double x = 0.0, y = 0.0;    // a point on it
  double ux = 1.0, uy = 0.0;  // unit direction
  double offset(const Detection& d) const { return -(d.x_px - x) * uy + (d.y_px - y) * ux; }
  double along(const Detection& d) const { return (d.x_px - x) * ux + (d.y_px - y) * uy; }
};

struct Vote {
  int votes = 0;
  int i = -1, j = -1;
  double length = 0.0;
};

// Votes of every pair kPairMinPx-max_pair apart for its line's (angle, offset from the
// detections' mean position) bin, each bin keeping its longest pair.
std::vector<Vote> vote(const std::vector<Detection>& d, double max_pair) {
  double mx = 0.0, my = 0.0;
  for (const Detection& s : d) mx += s.x_px, my += s.y_px;
  mx /= static_cast<double>(d.size());
  my /= static_cast<double>(d.size());
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  auto cell = [&](double v) { return static_cast<std::int64_t>(std::floor(v / max_pair)); };
  auto key = [](std::int64_t a, std::int64_t b) { return a * 1000003 + b; };
  for (int k = 0; k < static_cast<int>(d.size()); ++k)
    grid[key(cell(d[k].x_px), cell(d[k].y_px))].push_back(k);
  std::unordered_map<std::int64_t, Vote> bins;
  for (int i = 0; i < static_cast<int>(d.size()); ++i) {
    const std::int64_t cx = cell(d[i].x_px), cy = cell(d[i].y_px);
    for (std::int64_t gx = cx - 1; gx <= cx + 1; ++gx)
      for (std::int64_t gy = cy - 1; gy <= cy + 1; ++gy) {
        const auto it = grid.find(key(gx, gy));
        if (it == grid.end()) continue;
        for (int j : it->second) {
          if (j <= i) continue;
          const double dx = d[j].x_px - d[i].x_px, dy = d[j].y_px - d[i].y_px;
          const double length = std::hypot(dx, dy);
          if (length < kPairMinPx || length > max_pair) continue;
          double phi = std::atan2(dy, dx);
          if (phi < 0.0) phi += std::numbers::pi;
          const double rho = -(d[i].x_px - mx) * std::sin(phi) + (d[i].y_px - my) * std::cos(phi);
          const auto a = static_cast<std::int64_t>(phi / kAngleBinRad);
          const auto r = static_cast<std::int64_t>(std::floor(rho / kOffsetBinPx));
          Vote& v = bins[key(a, r)];
          ++v.votes;
          if (length > v.length) v = Vote{v.votes, i, j, length};
        }
      }
  }
  std::vector<Vote> out;
  for (const auto& [k, v] : bins) out.push_back(v);
  std::sort(out.begin(), out.end(), [](const Vote& a, const Vote& b) {
    return a.votes != b.votes ? a.votes > b.votes : a.i < b.i;
  });
  return out;
}

// Total least squares through the detections: their centroid and principal axis.
Line fit(const std::vector<Detection>& d, const std::vector<int>& idx, const Line& prior) {
  double mx = 0.0, my = 0.0;
  for (int k : idx) mx += d[k].x_px, my += d[k].y_px;
  mx /= static_cast<double>(idx.size());
  my /= static_cast<double>(idx.size());
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (int k : idx) {
    const double dx = d[k].x_px - mx, dy = d[k].y_px - my;
    sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
  }
  const double theta = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  Line l{mx, my, std::cos(theta), std::sin(theta)};
  if (l.ux * prior.ux + l.uy * prior.uy < 0.0) l.ux = -l.ux, l.uy = -l.uy;
  return l;
}

std::vector<int> gather(const std::vector<Detection>& d, const Line& l, double width,
                        double reach) {
  std::vector<int> out;
  for (int k = 0; k < static_cast<int>(d.size()); ++k)
    if (std::fabs(l.offset(d[k])) <= width && std::fabs(l.along(d[k])) <= reach) out.push_back(k);
  return out;
}

// The pair's line grown to the whole frame, refitted to its members as the reach doubles.
Line grow(const std::vector<Detection>& d, const Vote& v, double width) {
  const Detection &a = d[v.i], &b = d[v.j];
  Line l{0.5 * (a.x_px + b.x_px), 0.5 * (a.y_px + b.y_px), (b.x_px - a.x_px) / v.length,
         (b.y_px - a.y_px) / v.length};
  for (double reach = 100.0; reach < 5000.0; reach *= 2.0) {
    const std::vector<int> members = gather(d, l, width, reach);
    if (members.size() < 3) break;
    l = fit(d, members, l);
  }
  return l;
}

// Splits the line's members (sorted along it) into runs whose neighbours are at most gap apart.
std::vector<std::pair<std::size_t, std::size_t>> runs(const std::vector<Detection>& d,
                                                      const Line& l, const std::vector<int>& m,
                                                      double gap) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  std::size_t start = 0;
  for (std::size_t k = 1; k <= m.size(); ++k)
    if (k == m.size() || l.along(d[m[k]]) - l.along(d[m[k - 1]]) > gap) {
      out.emplace_back(start, k);
      start = k;
    }
  return out;
}

// Flags the runs of the line's members with at least min_members and gaps of at most max_gap,
// each with the members it reaches along the line with gaps of up to kLineGapFactor x that.
int flag_runs(std::vector<Detection>& d, const Line& l, const LinearFeatureOptions& o) {
  // Only detections no earlier line took: a line through a flagged chain at a slight angle shares
  // a stretch of its members and must not make it a line of its own.
  std::vector<int> members;
  for (int k : gather(d, l, o.width_px, 1e9))
    if ((d[k].flags & kDetectionOnLine) == 0) members.push_back(k);
  std::sort(members.begin(), members.end(),
            [&](int p, int q) { return l.along(d[p]) < l.along(d[q]); });
  std::vector<char> dense(members.size(), 0);
  for (const auto& [a, b] : runs(d, l, members, o.max_gap_px))
    if (static_cast<int>(b - a) >= o.min_members)
      std::fill(dense.begin() + a, dense.begin() + b, 1);
  int flagged = 0;
  for (const auto& [a, b] : runs(d, l, members, kLineGapFactor * o.max_gap_px)) {
    if (std::find(dense.begin() + a, dense.begin() + b, 1) == dense.begin() + b) continue;
    for (std::size_t m = a; m < b; ++m) d[members[m]].flags |= kDetectionOnLine;
    flagged += static_cast<int>(b - a);
  }
  return flagged;
}

// Columns (axis 0) or rows (axis 1) of defects: at least min_members detections whose
// coordinate across the line agrees within kPixelLineWidthPx, however far apart along it.
int flag_pixel_lines(std::vector<Detection>& d, int axis, int min_members) {
  if (min_members == 0) return 0;
  auto across = [axis](const Detection& s) { return axis == 0 ? s.x_px : s.y_px; };
  // Only detections drawn out along the axis count (DAOFIND's marginal roundness: + for a
  // column, - for a row): stars' centroids lock to pixel centres, and in a crowded frame many
  // round stars share a column to 0.4 px.
  std::vector<int> order;
  for (std::size_t k = 0; k < d.size(); ++k)
    if ((axis == 0 ? d[k].roundness2 : -d[k].roundness2) > kElongatedRoundness)
      order.push_back(static_cast<int>(k));
  std::sort(order.begin(), order.end(), [&](int p, int q) { return across(d[p]) < across(d[q]); });
  int flagged = 0;
  for (std::size_t lo = 0, hi = 0; lo < order.size(); ++lo) {
    hi = std::max(hi, lo);
    while (hi + 1 < order.size() &&
           across(d[order[hi + 1]]) - across(d[order[lo]]) <= kPixelLineWidthPx)
      ++hi;
    if (static_cast<int>(hi - lo + 1) < min_members) continue;
    for (std::size_t m = lo; m <= hi; ++m) {
      if ((d[order[m]].flags & kDetectionOnLine) == 0) ++flagged;
      d[order[m]].flags |= kDetectionOnLine;
    }
  }
  return flagged;
}

}  // namespace

core::Status LinearFeatureOptions::validate() const {
  if (min_members != 0 && (min_members < 3 || min_members > 10000))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("lines.min_members {} must be 0 (off) or in [3, 10000]", min_members));
  if (min_pixel_line_members != 0 && (min_pixel_line_members < 3 || min_pixel_line_members > 10000))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("lines.min_pixel_line_members {} must be 0 (off) or in [3, 10000]",
                    min_pixel_line_members));
  if (!(max_gap_px >= 2.0 * kPairMinPx && max_gap_px <= 200.0))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("lines.max_gap_px {} must be in [{}, 200]", max_gap_px, 2.0 * kPairMinPx));
  if (!(width_px > 0.0 && width_px <= 20.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("lines.width_px {} must be in (0, 20]", width_px));
  return core::ok();
}

int flag_linear_features(std::vector<Detection>& detections, const LinearFeatureOptions& options) {
  if (options.min_members == 0) return 0;
  // A chain of n members spaced under kPairMinPx casts ~n pair votes in its bin, at least
  // n / 2 even when its votes straddle two bins.
  const int min_votes = std::max(3, options.min_members / 2);
  // At most this many lines are grown (each costs a few passes over the detections): far more
  // than a frame's trails and columns.
  constexpr int kMaxLines = 200;
  int flagged = flag_pixel_lines(detections, 0, options.min_pixel_line_members) +
                flag_pixel_lines(detections, 1, options.min_pixel_line_members);
  if (static_cast<int>(detections.size()) < options.min_members) return flagged;
  int grown = 0;
  for (const Vote& v : vote(detections, options.max_gap_px)) {
    if (v.votes < min_votes || ++grown > kMaxLines) break;
    if (((detections[v.i].flags | detections[v.j].flags) & kDetectionOnLine) != 0) continue;
    flagged += flag_runs(detections, grow(detections, v, options.width_px), options);
  }
  return flagged;
}

}  // namespace lvmagp::image
