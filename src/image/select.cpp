#include "image/select.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include <fmt/format.h>
#include <nanoflann.hpp>

#include "core/percentile.hpp"

namespace lvmagp::image {

namespace {

using core::ErrorCode;
using core::fail;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// nanoflann adaptor over detection positions.
struct Cloud {
  std::span<const Detection> d;
  std::size_t kdtree_get_point_count() const { return d.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return dim == 0 ? d[i].x_px : d[i].y_px;
  }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 2>;

// Number of detections within radius of (x, y), the point itself (distance < 1e-6) excluded.
int neighbours(const Tree& tree, double x, double y, double radius) {
  std::vector<std::pair<std::uint32_t, double>> hits;
  const double q[2] = {x, y};
  tree.radiusSearch(q, radius * radius, hits, nanoflann::SearchParams());
  int n = 0;
  for (const auto& h : hits)
    if (h.second > 1e-12) ++n;
  return n;
}

bool near_edge(double x, double y, int w, int h, double edge) {
  // FITS pixels: the frame spans [0.5, w + 0.5]; distance to the nearest edge.
  const double d = std::min({x - 0.5, w + 0.5 - x, y - 0.5, h + 0.5 - y});
  return d < edge;
}

// The blend test of SelectOptions::blend_sigma for a star centred at 0-based (cx, cy): the
// largest significance of the Gaussian-filtered residual (data minus the star's radial median
// profile) at pixels between r_in and r_out of the centre. NaN if the box leaves the frame.
double blend_significance(const ImageF& image, const Background& bkg, const Mask* mask, double cx,
                          double cy, double fwhm_px, double r_in, double r_out, double gain) {
  const double sigma = std::max(0.5, fwhm_px * 0.42466090014400953);
  const int kh = std::max(1, int(std::ceil(1.5 * sigma)));
  const int half = int(std::ceil(r_out)) + kh;
  const int ix = int(std::lround(cx)), iy = int(std::lround(cy));
  if (ix - half < 0 || iy - half < 0 || ix + half >= image.width() || iy + half >= image.height())
    return kNaN;
  const int n = 2 * half + 1;
  const std::size_t nn = std::size_t(n) * n;
  constexpr double kRing = 0.5;
  const int nring = int(std::ceil((half * 1.5) / kRing)) + 1;
  // The answer reads the residual only within r_out + kh sqrt 2 of the centre (the filter's reach
  // from the annulus), whose profile needs the rings up to used_ring: the corner rings beyond are
  // neither sorted nor filled (their pixels' residuals are never read).
  const int used_ring = std::min(nring - 1, int((r_out + kh * std::numbers::sqrt2) / kRing) + 2);
  // Pixels grouped by ring (a counting sort into one buffer): the ring medians of the profile.
  std::vector<double> d(nn), r(nn);
  std::vector<int> ring(nn), start(nring + 1, 0);
  std::vector<unsigned char> ok(nn);
  std::vector<double> level(n);
  for (int j = 0; j < n; ++j) {
    const int y = iy - half + j;
    const float* row = image.data() + std::size_t(y) * image.width();
    const double dy = y - cy;
    bkg.level_span(y, ix - half, n, level.data());
    for (int i = 0; i < n; ++i) {
      const int x = ix - half + i;
      const float v = row[x];
      const std::size_t k = std::size_t(j) * n + i;
      ok[k] = std::isfinite(v) && !(mask && mask->at(x, y));
      d[k] = v - level[i];
      const double dx = x - cx;
      r[k] = std::sqrt(dx * dx + dy * dy);
      ring[k] = ok[k] ? std::min(nring - 1, int(r[k] / kRing)) : -1;
      if (ring[k] > used_ring) ring[k] = -1;
      if (ring[k] >= 0) ++start[ring[k] + 1];
    }
  }
  for (int b = 0; b < nring; ++b) start[b + 1] += start[b];
  std::vector<float> sorted(static_cast<std::size_t>(start[nring]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < nn; ++k)
      if (ring[k] >= 0) sorted[std::size_t(fill[ring[k]]++)] = float(d[k]);
  }
  std::vector<double> prof(nring, 0.0);
  for (int b = 0; b < nring; ++b) {
    const auto first = sorted.begin() + start[b], last = sorted.begin() + start[b + 1];
    if (first == last) continue;
    const auto mid = first + (last - first) / 2;
    std::nth_element(first, mid, last);
    prof[b] = *mid;
  }
  // profile at radius rr: linear between ring centres
  auto profile = [&](double rr) {
    const double t = rr / kRing - 0.5;
    const int b = std::clamp(int(std::floor(t)), 0, nring - 2);
    const double f = std::clamp(t - b, 0.0, 1.0);
    return prof[b] * (1 - f) + prof[b + 1] * f;
  };
  const double rms2 = std::pow(bkg.rms_at(ix, iy), 2);
  std::vector<double> res(nn), var(nn);
  for (std::size_t k = 0; k < nn; ++k) {
    const double p = profile(r[k]);
    res[k] = ok[k] ? d[k] - p : 0.0;
    var[k] = ok[k] ? rms2 + std::max(0.0, p) / gain : 0.0;
  }
  // The Gaussian filter exp(-(a^2 + b^2) / 2 sigma^2) is separable: filter the rows (the
  // residual with g, its variance with g^2), then the columns at the annulus pixels.
  const int kw = 2 * kh + 1;
  std::vector<double> g1(kw), g2(kw);
  for (int a = -kh; a <= kh; ++a) {
    g1[a + kh] = std::exp(-0.5 * a * a / (sigma * sigma));
    g2[a + kh] = g1[a + kh] * g1[a + kh];
  }
  std::vector<double> hs(nn, 0.0), hv(nn, 0.0);
  for (int j = 0; j < n; ++j)
    for (int i = kh; i < n - kh; ++i) {
      const std::size_t k = std::size_t(j) * n + i;
      double s = 0.0, v = 0.0;
      for (int a = -kh; a <= kh; ++a) {
        s += g1[a + kh] * res[k + a];
        v += g2[a + kh] * var[k + a];
      }
      hs[k] = s;
      hv[k] = v;
    }
  double best = 0.0;
  for (int j = kh; j < n - kh; ++j)
    for (int i = kh; i < n - kh; ++i) {
      const std::size_t k = std::size_t(j) * n + i;
      const double rr = r[k];
      if (rr < r_in || rr > r_out) continue;
      double s = 0.0, v = 0.0;
      for (int b = -kh; b <= kh; ++b) {
        s += g1[b + kh] * hs[k + std::ptrdiff_t(b) * n];
        v += g2[b + kh] * hv[k + std::ptrdiff_t(b) * n];
      }
      if (v > 0) best = std::max(best, s / std::sqrt(v));
    }
  return best;
}

}  // namespace

std::string_view to_string(RejectReason r) {
  switch (r) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kNotMeasured:
      return "not_measured";
    case RejectReason::kSaturated:
      return "saturated";
    case RejectReason::kEdge:
      return "edge";
    case RejectReason::kBlend:
      return "blend";
    default:
      return "neighbour";
  }
}

core::Status SelectOptions::validate() const {
  auto bad = [](std::string what) { return fail(ErrorCode::kInvalidArgument, std::move(what)); };
  if (!(saturation_adu > 0))
    return bad(fmt::format("SelectOptions.saturation_adu = {} must be > 0", saturation_adu));
  if (!(edge_px >= 0)) return bad(fmt::format("SelectOptions.edge_px = {} must be >= 0", edge_px));
  if (!(isolation_fwhm >= 0))
    return bad(fmt::format("SelectOptions.isolation_fwhm = {} must be >= 0", isolation_fwhm));
  if (n_best < 1) return bad(fmt::format("SelectOptions.n_best = {} must be >= 1", n_best));
  if (!(blend_sigma >= 0))
    return bad(fmt::format("SelectOptions.blend_sigma = {} must be >= 0", blend_sigma));
  if (!(blend_inner_fwhm >= 0 && blend_inner_fwhm < isolation_fwhm))
    return bad(fmt::format("SelectOptions.blend_inner_fwhm = {} must be in [0, isolation_fwhm)",
                           blend_inner_fwhm));
  if (!(frame_fwhm_percentile >= 0 && frame_fwhm_percentile <= 100))
    return bad(fmt::format("SelectOptions.frame_fwhm_percentile = {} must be in [0, 100]",
                           frame_fwhm_percentile));
  return core::ok();
}

core::Status FindStarsOptions::validate() const {
  if (auto s = background.validate(); !s) return s;
  if (detector == DetectorKind::kDaofind) {
    if (auto s = daofind.validate(); !s) return s;
  } else if (auto s = sep.validate(); !s) {
    return s;
  }
  if (auto s = measure.validate(); !s) return s;
  if (auto s = select.validate(); !s) return s;
  if (auto s = lines.validate(); !s) return s;
  if (max_measured < 1)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("FindStarsOptions.max_measured = {} must be >= 1", max_measured));
  if (max_moffat < 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("FindStarsOptions.max_moffat = {} must be >= 0", max_moffat));
  return core::ok();
}

void frame_fwhm(std::span<const double> fwhms, double pct, double* fwhm, double* spread) {
  std::vector<double> v;
  for (double f : fwhms)
    if (std::isfinite(f) && f > 0) v.push_back(f);
  if (v.empty()) {
    *fwhm = kNaN;
    *spread = kNaN;
    return;
  }
  *fwhm = core::percentile(v, pct / 100.0);
  *spread = v.size() > 1 ? (core::percentile(v, 0.75) - core::percentile(v, 0.25)) / 1.349 : 0.0;
}

Selection select_stars(std::span<const Star> stars, std::span<const Detection> all, int width,
                       int height, double iso_fwhm, const SelectOptions& o) {
  Selection sel;
  sel.reasons.assign(stars.size(), RejectReason::kNone);
  Cloud cloud{all};
  Tree tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const double radius = o.isolation_fwhm * iso_fwhm;
  std::vector<double> fwhms;
  for (std::size_t k = 0; k < stars.size(); ++k) {
    const Star& s = stars[k];
    RejectReason& r = sel.reasons[k];
    if (!s.measured())
      r = RejectReason::kNotMeasured;
    else if (s.peak_adu > o.saturation_adu)
      r = RejectReason::kSaturated;
    else if (near_edge(s.x_px, s.y_px, width, height, o.edge_px))
      r = RejectReason::kEdge;
    // the star's own detection sits at its detector position: search from there
    else if (radius > 0 && !all.empty() &&
             neighbours(tree, s.detection.x_px, s.detection.y_px, radius) > 0)
      r = RejectReason::kNeighbour;
    else if (o.blend_sigma > 0 && s.blend_snr > o.blend_sigma)
      r = RejectReason::kBlend;
    if (r == RejectReason::kNone) ++sel.n_valid;
  }
  // Frame FWHM from the shape stars (Moffat tried: their FWHM is the better model's) when any
  // is valid, else from every valid star.
  bool any_shape = false;
  for (std::size_t k = 0; k < stars.size(); ++k)
    any_shape |= sel.reasons[k] == RejectReason::kNone && (stars[k].flags & kStarMoffatTried);
  for (std::size_t k = 0; k < stars.size(); ++k)
    if (sel.reasons[k] == RejectReason::kNone &&
        (!any_shape || (stars[k].flags & kStarMoffatTried)))
      fwhms.push_back(stars[k].fwhm_px);
  frame_fwhm(fwhms, o.frame_fwhm_percentile, &sel.frame_fwhm_px, &sel.frame_fwhm_spread_px);
  std::vector<int> order;
  for (std::size_t k = 0; k < stars.size(); ++k)
    if (sel.reasons[k] == RejectReason::kNone) order.push_back(int(k));
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return stars[a].snr > stars[b].snr; });
  if (int(order.size()) > o.n_best) order.resize(o.n_best);
  sel.selected = std::move(order);
  return sel;
}

std::string StarList::brief() const {
  return fmt::format(
      "{} detected, {} measured, {} valid, {} selected, frame FWHM {:.2f} +- {:.2f} px", n_detected,
      stars.size(), selection.n_valid, selection.selected.size(), selection.frame_fwhm_px,
      selection.frame_fwhm_spread_px);
}

namespace {

// Background and the detector of o.detector on one frame.
core::Result<DetectionList> detect_all(const ImageF& image, const FindStarsOptions& o,
                                       const Mask* mask, core::Result<Background>& bkg) {
  bkg = estimate_background(image, o.background, mask);
  if (!bkg) return tl::unexpected(bkg.error());
  auto det = o.detector == DetectorKind::kSep
                 ? SepDetector(o.sep).detect(image, *bkg, mask)
                 : DaofindDetector(o.daofind).detect(image, *bkg, mask);
  if (det) det->n_on_lines = flag_linear_features(det->stars, o.lines);
  return det;
}

// The rules of the pre-selection that need no fit (SourceList).
bool usable_source(const Detection& d, int w, int h, const SelectOptions& o) {
  if (d.peak_adu >= o.saturation_adu) return false;
  if (near_edge(d.x_px, d.y_px, w, h, o.edge_px)) return false;
  return (d.flags & (kDetectionMasked | kDetectionOnLine)) == 0;
}

}  // namespace

core::Result<SourceList> find_sources(const ImageF& image, const FindStarsOptions& o,
                                      const Mask* mask) {
  if (auto s = o.validate(); !s) return tl::unexpected(s.error());
  core::Result<Background> bkg = tl::unexpected(core::Error{});
  auto det = detect_all(image, o, mask, bkg);
  if (!det) return tl::unexpected(det.error());
  return sources_of(*det, image.width(), image.height(), o.select);
}

SourceList sources_of(const DetectionList& detections, int width, int height,
                      const SelectOptions& select) {
  SourceList out;
  out.n_detected = static_cast<int>(detections.stars.size());
  for (const Detection& d : detections.stars)
    if (usable_source(d, width, height, select)) out.sources.push_back(d);
  std::stable_sort(out.sources.begin(), out.sources.end(),
                   [](const Detection& a, const Detection& b) { return a.flux_adu > b.flux_adu; });
  return out;
}

core::Result<StarList> find_stars(const ImageF& image, const FindStarsOptions& o,
                                  const Mask* mask) {
  if (auto s = o.validate(); !s) return tl::unexpected(s.error());
  StarList out;
  out.width = image.width();
  out.height = image.height();
  core::Result<Background> bkg = tl::unexpected(core::Error{});
  core::Result<DetectionList> det = detect_all(image, o, mask, bkg);
  if (!det) return tl::unexpected(det.error());
  out.background_adu = bkg->global_level_adu();
  out.background_rms_adu = bkg->global_rms_adu();
  out.detections = std::move(*det);
  out.n_detected = int(out.detections.stars.size());
  const auto& all = out.detections.stars;
  // Pre-selection on detector values (isolation at the guess FWHM), best detector SNR first.
  Cloud cloud{all};
  Tree tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const double guess = o.measure.fwhm_guess_px;
  std::vector<int> cand;
  for (std::size_t k = 0; k < all.size(); ++k) {
    const Detection& d = all[k];
    if (!usable_source(d, out.width, out.height, o.select)) continue;
    if (o.select.isolation_fwhm > 0 &&
        neighbours(tree, d.x_px, d.y_px, o.select.isolation_fwhm * guess) > 0)
      continue;
    cand.push_back(int(k));
  }
  std::stable_sort(cand.begin(), cand.end(), [&](int a, int b) { return all[a].snr > all[b].snr; });
  if (int(cand.size()) > o.max_measured) cand.resize(o.max_measured);
  out.stars.reserve(cand.size());
  MeasureOptions gaussian_only = o.measure;
  gaussian_only.fit_moffat = false;
  for (std::size_t n = 0; n < cand.size(); ++n) {
    const bool shape = o.measure.fit_moffat && int(n) < o.max_moffat;
    out.stars.push_back(
        measure_star(image, *bkg, mask, all[cand[n]], shape ? o.measure : gaussian_only));
  }
  // Final selection, isolation scaled by the measured frame FWHM when there is one.
  std::vector<double> fwhms;
  for (const Star& s : out.stars)
    if (s.measured()) fwhms.push_back(s.fwhm_px);
  double f = kNaN, spread = kNaN;
  frame_fwhm(fwhms, o.select.frame_fwhm_percentile, &f, &spread);
  const double iso = std::isfinite(f) ? f : guess;
  if (o.select.blend_sigma > 0 && o.select.isolation_fwhm > 0) {
    const double gain = o.measure.fit.gain_e_per_adu;
    for (Star& s : out.stars)
      if (s.measured())
        s.blend_snr = blend_significance(image, *bkg, mask, s.x_px - 1.0, s.y_px - 1.0, iso,
                                         o.select.blend_inner_fwhm * iso,
                                         o.select.isolation_fwhm * iso, gain);
  }
  out.selection = select_stars(out.stars, all, out.width, out.height, iso, o.select);
  // The selected stars always get the Moffat (their FWHM feeds autofocus); re-rank after. The
  // Moffat changes a star's SNR, so a re-ranking may select a star fitted with the Gaussian only:
  // repeat until every selected star has had its Moffat (each round fits at least one more star,
  // so this ends after at most stars.size() rounds).
  if (o.measure.fit_moffat) {
    for (bool added = true; added;) {
      added = false;
      for (int k : out.selection.selected)
        if (!(out.stars[k].flags & kStarMoffatTried) && out.stars[k].gaussian.usable()) {
          add_moffat_fit(image, *bkg, mask, out.stars[k], o.measure);
          added = true;
        }
      if (added) out.selection = select_stars(out.stars, all, out.width, out.height, iso, o.select);
    }
  }
  return out;
}

}  // namespace lvmagp::image
