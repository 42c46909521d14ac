#include "sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include <fmt/format.h>

namespace lvmagp::sim {

namespace {

// Below this mean a pixel's electrons are drawn from the exact Poisson law (Note 1).
constexpr double kGaussianMinMean = 30.0;

tl::unexpected<core::Error> invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("render {} = {} is invalid: {}", field, value, rule));
}

const char* image_type_name(ImageType type) {
  switch (type) {
    case ImageType::kDark:
      return "dark";
    case ImageType::kBias:
      return "bias";
    default:
      return "object";
  }
}

// Exact Poisson draws for one fixed mean by inversion of its CDF with a guide table
// (Chen & Asau 1974): about two comparisons per draw.
class PoissonTable {
 public:
  explicit PoissonTable(double mean) {
    double p = std::exp(-mean), cdf = 0.0;
    for (int k = 0; cdf < 1.0 - 1e-13 && k < 400; ++k) {
      cdf += p;
      cdf_.push_back(cdf);
      p *= mean / (k + 1);
    }
    cdf_.back() = 1.0;
    guide_.resize(cdf_.size());
    std::size_t k = 0;
    for (std::size_t j = 0; j < guide_.size(); ++j) {
      const double u = static_cast<double>(j) / static_cast<double>(guide_.size());
      while (cdf_[k] <= u) ++k;
      guide_[j] = k;
    }
  }
  int draw(Rng& rng) const {
    const double u = rng.uniform();
    std::size_t k = guide_[static_cast<std::size_t>(u * static_cast<double>(guide_.size()))];
    while (cdf_[k] <= u) ++k;
    return static_cast<int>(k);
  }

 private:
  std::vector<double> cdf_;
  std::vector<std::size_t> guide_;
};

// Electrons above the uniform background, kept only in the 32x32 px tiles that stars or hot
// pixels touch: a frame with ~100 stars fills ~5 % of the chip, and a full-frame float buffer
// (7 MB, zeroed and page-faulted per frame) would cost more than the noise itself.
class SparseSignal {
 public:
  static constexpr int kTile = 32;
  SparseSignal(int width, int height)
      : width_(width),
        height_(height),
        tiles_x_((width + kTile - 1) / kTile),
        tiles_y_((height + kTile - 1) / kTile),
        slot_(static_cast<std::size_t>(tiles_x_) * tiles_y_, -1) {}

  void add(int ix, int iy, float electrons) {
    if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) return;
    const std::size_t t = static_cast<std::size_t>(iy / kTile) * tiles_x_ + ix / kTile;
    if (slot_[t] < 0) {
      slot_[t] = static_cast<int>(pool_.size() / (kTile * kTile));
      pool_.resize(pool_.size() + kTile * kTile, 0.0f);
    }
    pool_[static_cast<std::size_t>(slot_[t]) * kTile * kTile + (iy % kTile) * kTile + ix % kTile] +=
        electrons;
  }
  void add(const PixelPsf::Stamp& st) {
    for (int j = 0; j < st.size; ++j)
      for (int i = 0; i < st.size; ++i)
        add(st.x0 + i, st.y0 + j, st.values[static_cast<std::size_t>(j) * st.size + i]);
  }
  // Row iy of tile column tx (kTile values), or nullptr when the tile holds nothing.
  const float* tile_row(int tx, int iy) const {
    const int s = slot_[static_cast<std::size_t>(iy / kTile) * tiles_x_ + tx];
    if (s < 0) return nullptr;
    return &pool_[static_cast<std::size_t>(s) * kTile * kTile + (iy % kTile) * kTile];
  }
  int width() const { return width_; }
  int height() const { return height_; }
  int tiles_x() const { return tiles_x_; }

 private:
  int width_, height_, tiles_x_, tiles_y_;
  std::vector<int> slot_;
  std::vector<float> pool_;
};

std::uint16_t to_adu(double adu, int max_adu) {
  const double rounded = std::floor(adu + 0.5);
  if (!(rounded > 0.0)) return 0;
  if (rounded >= max_adu) return static_cast<std::uint16_t>(max_adu);
  return static_cast<std::uint16_t>(rounded);
}

// The noise pass over the whole chip, row by row and tile by tile: tiles without signal take
// the fast path of the uniform background.
image::ImageU16 expose_noisy(const CameraModel& camera, const SparseSignal& signal,
                             double background_e, Rng& rng) {
  image::ImageU16 out(signal.width(), signal.height());
  const double rn = camera.read_noise_e;
  const double inv_gain = 1.0 / camera.gain_e_per_adu;
  const double bias = camera.bias_adu;
  const double full_well = camera.full_well_e;
  const int max_adu = camera.max_adu;
  const double bg_sigma = std::sqrt(background_e + rn * rn);
  const bool bg_exact = background_e < kGaussianMinMean;
  const PoissonTable bg_table(bg_exact ? background_e : 0.0);
  auto background_pixel = [&] {
    const double e =
        bg_exact ? bg_table.draw(rng) + rn * rng.normal() : background_e + bg_sigma * rng.normal();
    return to_adu(bias + std::min(e, full_well) * inv_gain, max_adu);
  };
  for (int iy = 0; iy < signal.height(); ++iy) {
    std::uint16_t* o = out.row(iy).data();
    for (int tx = 0; tx < signal.tiles_x(); ++tx) {
      const int x_lo = tx * SparseSignal::kTile;
      const int x_hi = std::min(x_lo + SparseSignal::kTile, signal.width());
      const float* s = signal.tile_row(tx, iy);
      if (s == nullptr) {
        for (int ix = x_lo; ix < x_hi; ++ix) o[ix] = background_pixel();
        continue;
      }
      for (int ix = x_lo; ix < x_hi; ++ix) {
        const double extra = s[ix - x_lo];
        if (extra == 0.0) {
          o[ix] = background_pixel();
          continue;
        }
        const double mean = std::max(background_e + extra, 0.0);
        const double e = mean < kGaussianMinMean
                             ? static_cast<double>(rng.poisson(mean)) + rn * rng.normal()
                             : mean + std::sqrt(mean + rn * rn) * rng.normal();
        o[ix] = to_adu(bias + std::min(e, full_well) * inv_gain, max_adu);
      }
    }
  }
  return out;
}

// The light of the sky and the nebulosity over the chip, e- per pixel in the exposure, vignetted,
// on nodes every kStep px (both vary over tens of pixels at least), bilinear between them.
class LightField {
 public:
  static constexpr int kStep = 16;
  LightField(int width, int height)
      : width_(width),
        nx_((width - 1) / kStep + 2),
        ny_((height - 1) / kStep + 2),
        nodes_(static_cast<std::size_t>(nx_) * ny_, 0.0) {}
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double& node(int i, int j) { return nodes_[static_cast<std::size_t>(j) * nx_ + i]; }
  // Row iy (0-based) at every column.
  void row(int iy, std::vector<float>& out) const {
    const int j = std::min(iy / kStep, ny_ - 2);
    const double fy = (iy - j * kStep) / static_cast<double>(kStep);
    thread_local std::vector<double> nodes;
    nodes.resize(static_cast<std::size_t>(nx_));
    for (int i = 0; i < nx_; ++i)
      nodes[i] = (1.0 - fy) * nodes_[static_cast<std::size_t>(j) * nx_ + i] +
                 fy * nodes_[static_cast<std::size_t>(j + 1) * nx_ + i];
    out.resize(static_cast<std::size_t>(width_));
    for (int ix = 0; ix < width_; ++ix) {
      const int i = std::min(ix / kStep, nx_ - 2);
      const double fx = (ix - i * kStep) / static_cast<double>(kStep);
      out[ix] = static_cast<float>((1.0 - fx) * nodes[i] + fx * nodes[i + 1]);
    }
  }

 private:
  int width_, nx_, ny_;
  std::vector<double> nodes_;
};

// One nebula cloud on the chip: 0-based centre, sigma and peak, px and e- per pixel.
struct ChipCloud {
  double x = 0.0, y = 0.0, sigma_px = 1.0, peak_e = 0.0;
};

std::vector<ChipCloud> clouds_on_chip(const CameraModel& camera, const astrometry::Wcs& wcs,
                                      std::span<const NebulaCloud> nebula, double exposure_s) {
  std::vector<ChipCloud> out;
  const double scale = camera.plate_scale_arcsec_per_px();
  for (const NebulaCloud& c : nebula) {
    auto xy = wcs.sky_to_pixel({core::Angle::from_deg(c.ra_deg), core::Angle::from_deg(c.dec_deg)});
    if (!xy) continue;
    const double sigma_px = c.sigma_arcsec / scale;
    const double x = (*xy)[0] - 1.0, y = (*xy)[1] - 1.0;
    const double reach = 4.0 * sigma_px;
    if (x < -reach || y < -reach || x > camera.width_px + reach || y > camera.height_px + reach)
      continue;
    out.push_back({x, y, sigma_px, camera.sky_e_per_px_s(c.peak_mag_per_arcsec2) * exposure_s});
  }
  return out;
}

// Electrons a unit-sigma Gaussian line profile centred at c puts in the pixel [i - 0.5, i + 0.5).
double pixel_share(double i, double c, double sigma) {
  const double k = 1.0 / (std::numbers::sqrt2 * sigma);
  return 0.5 * (std::erf((i + 0.5 - c) * k) - std::erf((i - 0.5 - c) * k));
}

// The noise pass of a frame whose light varies over the chip: per pixel, the light (the field's
// row plus the sparse signal) through the flat field, the dark current with its warm columns,
// then Poisson + read noise as expose_noisy draws them.
struct StructuredPass {
  const CameraModel& camera;
  const SparseSignal& signal;
  const LightField& light;
  double dark_e = 0.0;
  std::vector<double> column_dark_e;  // per 0-based column, added to dark_e
  std::uint64_t prnu_salt = 0;
};

image::ImageU16 expose_structured(const StructuredPass& pass, Rng& rng) {
  const CameraModel& camera = pass.camera;
  image::ImageU16 out(pass.signal.width(), pass.signal.height());
  const double rn = camera.read_noise_e, inv_gain = 1.0 / camera.gain_e_per_adu;
  std::vector<float> light;
  for (int iy = 0; iy < pass.signal.height(); ++iy) {
    pass.light.row(iy, light);
    std::uint16_t* o = out.row(iy).data();
    for (int tx = 0; tx < pass.signal.tiles_x(); ++tx) {
      const int x_lo = tx * SparseSignal::kTile;
      const int x_hi = std::min(x_lo + SparseSignal::kTile, pass.signal.width());
      const float* s = pass.signal.tile_row(tx, iy);
      for (int ix = x_lo; ix < x_hi; ++ix) {
        double e_light = light[ix] + (s != nullptr ? s[ix - x_lo] : 0.0f);
        if (camera.prnu_rms > 0.0) e_light *= prnu_factor(pass.prnu_salt, camera.prnu_rms, ix, iy);
        const double mean = std::max(e_light + pass.dark_e + pass.column_dark_e[ix], 0.0);
        const double e = mean < kGaussianMinMean
                             ? static_cast<double>(rng.poisson(mean)) + rn * rng.normal()
                             : mean + std::sqrt(mean + rn * rn) * rng.normal();
        o[ix] =
            to_adu(camera.bias_adu + std::min(e, camera.full_well_e) * inv_gain, camera.max_adu);
      }
    }
  }
  return out;
}

void fill_light(const Renderer& renderer, std::span<const ChipCloud> clouds, double sky_e,
                LightField& light) {
  for (int j = 0; j < light.ny(); ++j)
    for (int i = 0; i < light.nx(); ++i) {
      const double x = i * LightField::kStep, y = j * LightField::kStep;  // 0-based
      double e = sky_e;
      for (const ChipCloud& c : clouds) {
        const double r2 =
            ((x - c.x) * (x - c.x) + (y - c.y) * (y - c.y)) / (c.sigma_px * c.sigma_px);
        if (r2 < 32.0) e += c.peak_e * std::exp(-0.5 * r2);
      }
      light.node(i, j) = e * renderer.illumination(x + 1.0, y + 1.0);
    }
}

void fill_expected(const CameraModel& camera, const LightField& light, double dark_e,
                   image::ImageF& expected) {
  std::vector<float> row;
  for (int iy = 0; iy < expected.height(); ++iy) {
    light.row(iy, row);
    float* o = expected.row(iy).data();
    for (int ix = 0; ix < expected.width(); ++ix)
      o[ix] = static_cast<float>(camera.bias_adu + (row[ix] + dark_e) / camera.gain_e_per_adu);
  }
}

// The flat field on a noiseless frame: the light above bias and dark scaled per pixel.
void apply_prnu(const CameraModel& camera, double dark_e, std::uint64_t salt,
                image::ImageF& expected) {
  const double floor = camera.bias_adu + dark_e / camera.gain_e_per_adu;
  for (int iy = 0; iy < expected.height(); ++iy) {
    float* o = expected.row(iy).data();
    for (int ix = 0; ix < expected.width(); ++ix)
      o[ix] =
          static_cast<float>(floor + (o[ix] - floor) * prnu_factor(salt, camera.prnu_rms, ix, iy));
  }
}

core::Status draw_stars(const Renderer& renderer, const astrometry::Catalog& catalog,
                        const Pointing& pointing, const astrometry::Wcs& wcs,
                        const RenderOptions& options, const std::optional<core::Time>& time,
                        RenderedFrame& frame, SparseSignal& signal) {
  const CameraModel& camera = renderer.camera();
  const int width = camera.width_px, height = camera.height_px;
  auto psf = renderer.psf_for(options);
  if (!psf) return tl::unexpected(psf.error());
  // Every star whose stamp can reach the chip: the half-diagonal plus the PSF radius.
  astrometry::ConeQuery query;
  query.ra_deg = pointing.centre.ra.wrap_0_360().deg();
  query.dec_deg = pointing.centre.dec.deg();
  query.radius_deg = (0.5 * std::hypot(width, height) + psf->radius_px() + 2) *
                     camera.plate_scale_arcsec_per_px() / 3600.0;
  query.mag_limit = options.mag_limit;
  auto stars = catalog.cone(query);
  if (!stars) return tl::unexpected(stars.error());
  const double years = time ? time->julian_epoch() - 2000.0 : 0.0;
  const double margin = psf->radius_px();
  for (const auto& star : *stars) {
    const core::SkyPosition sky = astrometry::apply_proper_motion(star, years);
    auto xy = wcs.sky_to_pixel(sky);
    if (!xy) continue;  // behind the tangent plane: not in this frame
    const double x = (*xy)[0], y = (*xy)[1];
    if (!(x > 0.5 - margin && x < width + 0.5 + margin && y > 0.5 - margin &&
          y < height + 0.5 + margin))
      continue;
    const double flux_e = camera.star_e_per_s(star.mag) * options.exposure_s;
    const double landed_e = flux_e * renderer.illumination(x, y);
    if (options.noiseless) {
      psf->add_star(frame.expected_adu, image::from_fits(x), image::from_fits(y),
                    landed_e / camera.gain_e_per_adu);
    } else {
      signal.add(psf->stamp(image::from_fits(x), image::from_fits(y), landed_e));
    }
    ++frame.stars_drawn;
    if (x >= 0.5 && x < width + 0.5 && y >= 0.5 && y < height + 0.5)
      frame.truth.push_back(
          TruthStar{star.id, x, y, flux_e, star.mag, sky.ra.deg(), sky.dec.deg()});
  }
  return core::ok();
}

void add_cosmic_rays(const CameraModel& camera, const RenderOptions& options, double exposure_s,
                     RenderedFrame& frame, SparseSignal& signal, Rng& rng) {
  if (options.cosmic_ray_rate_per_cm2_s <= 0.0) return;
  const double pitch_cm = camera.pixel_size_um * 1e-4;
  const double area_cm2 = camera.width_px * pitch_cm * camera.height_px * pitch_cm;
  const std::int64_t n = rng.poisson(options.cosmic_ray_rate_per_cm2_s * area_cm2 * exposure_s);
  frame.cosmic_ray_events += static_cast<int>(n);
  for (std::int64_t k = 0; k < n; ++k) {
    const double x0 = rng.uniform() * camera.width_px - 0.5;
    const double y0 = rng.uniform() * camera.height_px - 0.5;
    const double length = 8.0 * rng.uniform();
    const double phi = 2.0 * std::numbers::pi * rng.uniform();
    const double e_per_px = std::exp(std::log(300.0) + std::log(10.0) * rng.uniform());
    const int steps = std::max(1, static_cast<int>(std::ceil(4.0 * length)));
    const double e_step = e_per_px * std::max(length, 1.0) / steps;
    std::map<std::pair<int, int>, double> hits;
    for (int s = 0; s < steps; ++s) {
      const double t = steps == 1 ? 0.0 : length * s / (steps - 1);
      const int ix = static_cast<int>(std::lround(x0 + t * std::cos(phi)));
      const int iy = static_cast<int>(std::lround(y0 + t * std::sin(phi)));
      if (ix < 0 || iy < 0 || ix >= camera.width_px || iy >= camera.height_px) continue;
      hits[{ix, iy}] += e_step;
    }
    for (const auto& [pixel, e] : hits) {
      signal.add(pixel.first, pixel.second, static_cast<float>(e));
      frame.cosmic_rays.push_back({pixel.first, pixel.second, e});
    }
  }
}

// One trail's light, column by column (or row by row when it is steeper than 45 deg).
void draw_trail(const Renderer& renderer, const SatelliteTrail& trail, SparseSignal& signal) {
  const double a = trail.angle_deg * std::numbers::pi / 180.0;
  const bool along_x = std::fabs(std::cos(a)) >= std::fabs(std::sin(a));
  const double slope = along_x ? std::tan(a) : 1.0 / std::tan(a);
  const double stretch = along_x ? 1.0 / std::fabs(std::cos(a)) : 1.0 / std::fabs(std::sin(a));
  const double sigma = trail.sigma_px * stretch;
  const int n_major = along_x ? signal.width() : signal.height();
  const int n_minor = along_x ? signal.height() : signal.width();
  const double u0 = (along_x ? trail.x_px : trail.y_px) - 1.0;
  const double v0 = (along_x ? trail.y_px : trail.x_px) - 1.0;
  for (int u = 0; u < n_major; ++u) {
    const double vc = v0 + (u - u0) * slope;
    const int lo = std::max(0, static_cast<int>(std::floor(vc - 4.0 * sigma)));
    const int hi = std::min(n_minor - 1, static_cast<int>(std::ceil(vc + 4.0 * sigma)));
    for (int v = lo; v <= hi; ++v) {
      const int ix = along_x ? u : v, iy = along_x ? v : u;
      const double e = trail.e_per_px * stretch * pixel_share(v, vc, sigma) *
                       renderer.illumination(ix + 1.0, iy + 1.0);
      signal.add(ix, iy, static_cast<float>(e));
    }
  }
}

void add_satellite_trails(const Renderer& renderer, const RenderOptions& options, double exposure_s,
                          RenderedFrame& frame, SparseSignal& signal, Rng& rng) {
  if (options.satellite_trails_per_hour <= 0.0) return;
  const CameraModel& camera = renderer.camera();
  const std::int64_t n = rng.poisson(options.satellite_trails_per_hour * exposure_s / 3600.0);
  for (std::int64_t k = 0; k < n; ++k) {
    SatelliteTrail trail;
    trail.x_px = 0.5 + rng.uniform() * camera.width_px;
    trail.y_px = 0.5 + rng.uniform() * camera.height_px;
    trail.angle_deg = 180.0 * rng.uniform();
    const double mag = 5.0 + 4.0 * rng.uniform();
    const double arcsec_per_s = (0.3 + 0.7 * rng.uniform()) * 3600.0;
    // The time the satellite spends on one pixel of its path times its light.
    trail.e_per_px = camera.star_e_per_s(mag) * camera.plate_scale_arcsec_per_px() / arcsec_per_s;
    trail.sigma_px = options.seeing_fwhm_arcsec / camera.plate_scale_arcsec_per_px() / 2.354820045;
    draw_trail(renderer, trail, signal);
    frame.satellite_trails.push_back(trail);
  }
}

}  // namespace

double SatelliteTrail::distance_px(double x, double y) const {
  const double a = angle_deg * std::numbers::pi / 180.0;
  return std::fabs(-(x - x_px) * std::sin(a) + (y - y_px) * std::cos(a));
}

core::Status RenderOptions::validate() const {
  if (!(std::isfinite(exposure_s) && exposure_s >= 0.0))
    return invalid("exposure_s", exposure_s, "must be >= 0");
  if (!(std::isfinite(seeing_fwhm_arcsec) && seeing_fwhm_arcsec > 0.0))
    return invalid("seeing_fwhm_arcsec", seeing_fwhm_arcsec, "must be > 0");
  if (!(std::isfinite(moffat_beta) && moffat_beta > 1.0 && moffat_beta <= 20.0))
    return invalid("moffat_beta", moffat_beta, "must be in (1, 20]");
  if (!std::isfinite(focus_offset_dt))
    return invalid("focus_offset_dt", focus_offset_dt, "must be finite");
  if (!std::isfinite(sky_mag_per_arcsec2))
    return invalid("sky_mag_per_arcsec2", sky_mag_per_arcsec2, "must be finite");
  if (sky_e_per_px_s && !(std::isfinite(*sky_e_per_px_s) && *sky_e_per_px_s >= 0.0))
    return invalid("sky_e_per_px_s", *sky_e_per_px_s, "must be >= 0");
  if (!std::isfinite(mag_limit)) return invalid("mag_limit", mag_limit, "must be finite");
  if (!(cosmic_ray_rate_per_cm2_s >= 0.0 && cosmic_ray_rate_per_cm2_s <= kMaxCosmicRayRatePerCm2S))
    return invalid("cosmic_ray_rate_per_cm2_s", cosmic_ray_rate_per_cm2_s, "must be in [0, 100]");
  if (!(satellite_trails_per_hour >= 0.0 &&
        satellite_trails_per_hour <= kMaxSatelliteTrailsPerHour))
    return invalid("satellite_trails_per_hour", satellite_trails_per_hour, "must be in [0, 36000]");
  for (const NebulaCloud& c : nebula)
    if (!(std::isfinite(c.ra_deg) && std::isfinite(c.dec_deg) && c.sigma_arcsec > 0.0 &&
          std::isfinite(c.sigma_arcsec) && std::isfinite(c.peak_mag_per_arcsec2)))
      return invalid("nebula cloud sigma_arcsec", c.sigma_arcsec,
                     "a cloud needs a finite position, brightness and sigma > 0");
  return core::ok();
}

std::string RenderedFrame::brief() const {
  const int w = noiseless ? expected_adu.width() : image.width();
  const int h = noiseless ? expected_adu.height() : image.height();
  std::string events;
  if (cosmic_ray_events > 0) events += fmt::format(", {} cosmic rays", cosmic_ray_events);
  if (!satellite_trails.empty())
    events += fmt::format(", {} satellite trail{}", satellite_trails.size(),
                          satellite_trails.size() == 1 ? "" : "s");
  return fmt::format("{}x{} {}, {} stars on chip ({} drawn), background {:.1f} e-/px{}", w, h,
                     noiseless ? "noiseless" : "noisy", truth.size(), stars_drawn, background_e,
                     events);
}

Renderer::Renderer(const CameraModel& camera)
    : camera_(camera), hot_pixels_(hot_pixel_map(camera)), warm_columns_(warm_column_map(camera)) {
  axis_x_ = camera_.optical_axis_px ? (*camera_.optical_axis_px)[0] : 0.5 * (camera_.width_px + 1);
  axis_y_ = camera_.optical_axis_px ? (*camera_.optical_axis_px)[1] : 0.5 * (camera_.height_px + 1);
  // The farthest chip corner (pixel edges) from the axis.
  const double fx = std::max(std::fabs(0.5 - axis_x_), std::fabs(camera_.width_px + 0.5 - axis_x_));
  const double fy =
      std::max(std::fabs(0.5 - axis_y_), std::fabs(camera_.height_px + 0.5 - axis_y_));
  far2_ = fx * fx + fy * fy;
}

double Renderer::illumination(double x, double y) const {
  const double v = camera_.vignetting_at_far_corner;
  if (v <= 0.0) return 1.0;
  const double r2 = ((x - axis_x_) * (x - axis_x_) + (y - axis_y_) * (y - axis_y_)) / far2_;
  return std::max(0.0, 1.0 - v * r2);
}

core::Result<Renderer> Renderer::create(const CameraModel& camera) {
  if (auto status = camera.validate(); !status) return tl::unexpected(status.error());
  return Renderer(camera);
}

core::Result<PixelPsf> Renderer::psf_for(const RenderOptions& options) const {
  PsfOptions psf;
  psf.fwhm_px = options.seeing_fwhm_arcsec / camera_.plate_scale_arcsec_per_px();
  psf.moffat_beta = options.moffat_beta;
  // Geometric blur of the f/N beam: a disc of diameter |dz| / N in the focal plane.
  const double dz_um = options.focus_offset_dt * camera_.focus_um_per_dt;
  psf.defocus_diameter_px = std::fabs(dz_um) / camera_.focal_ratio() / camera_.pixel_size_um;
  psf.obstruction = camera_.central_obstruction;
  return PixelPsf::build(psf);
}

core::Result<RenderedFrame> Renderer::render(const astrometry::Catalog& catalog,
                                             const Pointing& pointing, const RenderOptions& options,
                                             const std::optional<core::Time>& time,
                                             Rng& rng) const {
  if (auto status = options.validate(); !status) return tl::unexpected(status.error());
  const double dec_deg = pointing.centre.dec.deg();
  if (!(std::isfinite(dec_deg) && dec_deg >= -90.0 && dec_deg <= 90.0))
    return invalid("pointing.centre.dec (deg)", dec_deg, "must be in [-90, 90]");
  if (!std::isfinite(pointing.centre.ra.deg()))
    return invalid("pointing.centre.ra (deg)", pointing.centre.ra.deg(), "must be finite");
  if (pointing.parity != 1 && pointing.parity != -1)
    return invalid("pointing.parity", pointing.parity, "must be +1 or -1");

  const int width = camera_.width_px, height = camera_.height_px;
  const double scale = camera_.plate_scale_arcsec_per_px();
  auto wcs =
      pointing.cd
          ? astrometry::Wcs::tan({pointing.centre.ra.wrap_0_360().deg(), pointing.centre.dec.deg(),
                                  0.5 * (width + 1), 0.5 * (height + 1), *pointing.cd})
          : astrometry::Wcs::from_pointing({pointing.centre.ra.wrap_0_360(), pointing.centre.dec},
                                           0.5 * (width + 1), 0.5 * (height + 1), scale,
                                           pointing.pa, pointing.parity);
  if (!wcs) return tl::unexpected(wcs.error());

  const bool bias_only = options.image_type == ImageType::kBias;
  const double exposure_s = bias_only ? 0.0 : options.exposure_s;
  const double sky_rate = options.image_type != ImageType::kObject ? 0.0
                          : options.sky_e_per_px_s
                              ? *options.sky_e_per_px_s
                              : camera_.sky_e_per_px_s(options.sky_mag_per_arcsec2);

  RenderedFrame frame;
  frame.noiseless = options.noiseless;
  const double dark_e = camera_.dark_e_per_s * exposure_s;
  frame.background_e = sky_rate * exposure_s + dark_e;
  const bool light_frame = options.image_type == ImageType::kObject && exposure_s > 0.0;
  const std::vector<ChipCloud> clouds =
      light_frame ? clouds_on_chip(camera_, *wcs, options.nebula, exposure_s)
                  : std::vector<ChipCloud>{};
  // A chip whose light varies (nebulosity, flat field) or whose dark does (warm columns) takes
  // the per-pixel path; a uniform one keeps the fast one.
  const bool structured = !clouds.empty() || camera_.vignetting_at_far_corner > 0.0 ||
                          camera_.prnu_rms > 0.0 || (!warm_columns_.empty() && !bias_only);
  std::optional<LightField> light;
  if (structured) {
    light.emplace(width, height);
    fill_light(*this, clouds, sky_rate * exposure_s, *light);
  }
  const std::uint64_t prnu_salt = seed_from_name(camera_.name.c_str(), 0x9f1a7u);
  SparseSignal signal(width, height);
  if (options.noiseless) {
    frame.expected_adu = image::ImageF(
        width, height,
        static_cast<float>(camera_.bias_adu + frame.background_e / camera_.gain_e_per_adu));
    if (structured) fill_expected(camera_, *light, dark_e, frame.expected_adu);
  }
  if (light_frame) {
    auto drawn = draw_stars(*this, catalog, pointing, *wcs, options, time, frame, signal);
    if (!drawn) return tl::unexpected(drawn.error());
  }
  if (options.noiseless && camera_.prnu_rms > 0.0)
    apply_prnu(camera_, dark_e, prnu_salt, frame.expected_adu);

  if (!options.noiseless) {
    if (options.hot_pixels && !bias_only) {
      // A hot pixel's dark rate replaces the normal one.
      for (const HotPixel& hot : hot_pixels_)
        signal.add(hot.x_px - 1, hot.y_px - 1,
                   static_cast<float>((hot.dark_e_per_s - camera_.dark_e_per_s) * exposure_s));
    }
    if (!bias_only) add_cosmic_rays(camera_, options, exposure_s, frame, signal, rng);
    if (light_frame) add_satellite_trails(*this, options, exposure_s, frame, signal, rng);
    if (structured) {
      StructuredPass pass{camera_,
                          signal,
                          *light,
                          dark_e,
                          std::vector<double>(static_cast<std::size_t>(width), 0.0),
                          prnu_salt};
      if (!bias_only)
        for (const WarmColumn& c : warm_columns_)
          pass.column_dark_e[static_cast<std::size_t>(c.x_px - 1)] = c.extra_e_per_s * exposure_s;
      frame.image = expose_structured(pass, rng);
    } else {
      frame.image = expose_noisy(camera_, signal, frame.background_e, rng);
    }
  }

  // Header: the true WCS, then the cards lvmcam writes that the renderer knows.
  image::Header& header = frame.header;
  wcs->to_header(header);
  header.set("IMAGETYP", image_type_name(options.image_type), "Image type");
  header.set("EXPTIME", exposure_s, "Exposure time [s]");
  header.set("CAMNAME", camera_.name, "Camera name");
  header.set("GAIN", camera_.gain_e_per_adu, "Conversion gain [e-/ADU]");
  header.set("RDNOISE", camera_.read_noise_e, "Read noise [e-]");
  header.set("BINX", 1, "Binning in x");
  header.set("BINY", 1, "Binning in y");
  header.set("PIXSIZE", camera_.pixel_size_um, "Pixel size [um]");
  header.set("PIXSCALE", scale, "Plate scale [arcsec/pix]");
  header.set("BUNIT", "ADU", "Pixel unit");
  header.set("SATURATE", static_cast<double>(camera_.max_adu), "Largest pixel value [ADU]");
  if (time) {
    auto utc = time->to(core::TimeScale::kUtc);
    if (!utc) return tl::unexpected(utc.error());
    auto iso = utc->to_iso(3);
    if (!iso) return tl::unexpected(iso.error());
    std::string date = *iso;
    if (!date.empty() && date.back() == 'Z') date.pop_back();
    header.set("TIMESYS", "UTC", "Time scale of DATE-OBS");
    header.set("DATE-OBS", date, "Start of the exposure (UTC)");
    header.set("MJD-OBS", utc->mjd(), "Start of the exposure [MJD, UTC]");
  }
  header.set("SIMULATD", true, "Rendered by lvmagp sim::Renderer");
  frame.wcs = std::move(*wcs);
  return frame;
}

std::string truth_to_csv(std::span<const TruthStar> truth) {
  std::string out = "id,x,y,flux_e,mag,ra_deg,dec_deg\n";
  for (const TruthStar& s : truth) {
    out += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", s.id, s.x_px, s.y_px,
                       s.flux_e, s.mag, s.ra_deg, s.dec_deg);
  }
  return out;
}

}  // namespace lvmagp::sim
