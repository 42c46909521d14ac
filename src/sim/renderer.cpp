#include "sim/renderer.hpp"

#include <algorithm>
#include <cmath>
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

}  // namespace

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
  return core::ok();
}

std::string RenderedFrame::brief() const {
  const int w = noiseless ? expected_adu.width() : image.width();
  const int h = noiseless ? expected_adu.height() : image.height();
  return fmt::format("{}x{} {}, {} stars on chip ({} drawn), background {:.1f} e-/px", w, h,
                     noiseless ? "noiseless" : "noisy", truth.size(), stars_drawn, background_e);
}

Renderer::Renderer(const CameraModel& camera)
    : camera_(camera), hot_pixels_(hot_pixel_map(camera)) {}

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
  frame.background_e = (sky_rate + camera_.dark_e_per_s) * exposure_s;
  SparseSignal signal(width, height);
  if (options.noiseless) {
    // Expected ADU, stars added straight into it below.
    frame.expected_adu = image::ImageF(
        width, height,
        static_cast<float>(camera_.bias_adu + frame.background_e / camera_.gain_e_per_adu));
  }

  if (options.image_type == ImageType::kObject && exposure_s > 0.0) {
    auto psf = psf_for(options);
    if (!psf) return tl::unexpected(psf.error());
    // Every star whose stamp can reach the chip: the half-diagonal plus the PSF radius.
    astrometry::ConeQuery query;
    query.ra_deg = pointing.centre.ra.wrap_0_360().deg();
    query.dec_deg = dec_deg;
    query.radius_deg = (0.5 * std::hypot(width, height) + psf->radius_px() + 2) * scale / 3600.0;
    query.mag_limit = options.mag_limit;
    auto stars = catalog.cone(query);
    if (!stars) return tl::unexpected(stars.error());
    const double years = time ? time->julian_epoch() - 2000.0 : 0.0;
    const double margin = psf->radius_px();
    for (const auto& star : *stars) {
      const core::SkyPosition sky = astrometry::apply_proper_motion(star, years);
      auto xy = wcs->sky_to_pixel(sky);
      if (!xy) continue;  // behind the tangent plane: not in this frame
      const double x = (*xy)[0], y = (*xy)[1];
      if (!(x > 0.5 - margin && x < width + 0.5 + margin && y > 0.5 - margin &&
            y < height + 0.5 + margin))
        continue;
      const double flux_e = camera_.star_e_per_s(star.mag) * exposure_s;
      if (options.noiseless) {
        psf->add_star(frame.expected_adu, image::from_fits(x), image::from_fits(y),
                      flux_e / camera_.gain_e_per_adu);
      } else {
        signal.add(psf->stamp(image::from_fits(x), image::from_fits(y), flux_e));
      }
      ++frame.stars_drawn;
      if (x >= 0.5 && x < width + 0.5 && y >= 0.5 && y < height + 0.5) {
        frame.truth.push_back(
            TruthStar{star.id, x, y, flux_e, star.mag, sky.ra.deg(), sky.dec.deg()});
      }
    }
  }

  if (!options.noiseless) {
    if (options.hot_pixels && !bias_only) {
      // A hot pixel's dark rate replaces the normal one.
      for (const HotPixel& hot : hot_pixels_)
        signal.add(hot.x_px - 1, hot.y_px - 1,
                   static_cast<float>((hot.dark_e_per_s - camera_.dark_e_per_s) * exposure_s));
    }
    frame.image = expose_noisy(camera_, signal, frame.background_e, rng);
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
