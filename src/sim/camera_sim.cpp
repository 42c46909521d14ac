#include "sim/camera_sim.hpp"

#include <cmath>

#include <fmt/format.h>

#include "astrometry/wcs.hpp"
#include "sim/atmosphere.hpp"

namespace lvmagp::sim {

namespace {

core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

void erase_wcs(image::Header& header) {
  for (const char* key :
       {"WCSAXES", "CTYPE1", "CTYPE2", "CUNIT1", "CUNIT2", "CRVAL1", "CRVAL2", "CRPIX1", "CRPIX2",
        "CD1_1", "CD1_2", "CD2_1", "CD2_2", "LONPOLE", "LATPOLE", "RADESYS", "EQUINOX"})
    header.erase(key);
}

}  // namespace

std::string_view to_string(CameraState state) {
  switch (state) {
    case CameraState::kIdle:
      return "idle";
    case CameraState::kIntegrating:
      return "integrating";
    case CameraState::kReading:
      return "reading";
    case CameraState::kDone:
      return "done";
    case CameraState::kFailed:
      return "failed";
  }
  return "unknown";
}

core::Status CameraSimOptions::validate() const {
  if (auto s = model.validate(); !s) return s;
  if (!(readout_s >= 0.0 && readout_s < 60.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.readout_s is {}, must be in [0, 60)", readout_s));
  if (!(scene_sample_s > 0.0 && std::isfinite(scene_sample_s)))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.scene_sample_s is {}, must be positive", scene_sample_s));
  if (!(max_exptime_s > 0.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.max_exptime_s is {}, must be positive", max_exptime_s));
  if (!(moffat_beta > 1.0 && moffat_beta <= 20.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.moffat_beta is {}, must be in (1, 20]", moffat_beta));
  if (!std::isfinite(mag_limit))
    return core::fail(core::ErrorCode::kInvalidArgument, "camera.mag_limit must be finite");
  if (!(cosmic_ray_rate_per_cm2_s >= 0.0 && cosmic_ray_rate_per_cm2_s <= kMaxCosmicRayRatePerCm2S))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.cosmic_ray_rate_per_cm2_s is {}, must be in [0, 100]",
                                  cosmic_ray_rate_per_cm2_s));
  if (!(satellite_trails_per_hour >= 0.0 &&
        satellite_trails_per_hour <= kMaxSatelliteTrailsPerHour))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("camera.satellite_trails_per_hour is {}, must be in [0, 36000]",
                                  satellite_trails_per_hour));
  return nebula.validate();
}

CameraSim::CameraSim(const CameraSimOptions& options, core::Clock& clock,
                     std::shared_ptr<const astrometry::Catalog> catalog, SceneProvider scene,
                     std::uint64_t seed)
    : options_(options),
      clock_(&clock),
      catalog_(std::move(catalog)),
      scene_(std::move(scene)),
      rng_(seed_from_name(options.model.name.c_str(), seed)) {}

core::Result<std::unique_ptr<CameraSim>> CameraSim::create(
    const CameraSimOptions& options, core::Clock& clock,
    std::shared_ptr<const astrometry::Catalog> catalog, SceneProvider scene, std::uint64_t seed) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  if (!catalog) return core::fail(core::ErrorCode::kInvalidArgument, "camera catalog is null");
  if (!scene)
    return core::fail(core::ErrorCode::kInvalidArgument, "camera scene provider is empty");
  return std::unique_ptr<CameraSim>(
      new CameraSim(options, clock, std::move(catalog), std::move(scene), seed));
}

CameraSim::~CameraSim() {
  cancel_timers();
}

void CameraSim::cancel_timers() {
  if (timer_ != 0) clock_->cancel(timer_);
  if (sample_timer_ != 0) clock_->cancel(sample_timer_);
  timer_ = sample_timer_ = 0;
}

void CameraSim::SceneSum::add(const CameraScene& s) {
  const core::SkyPosition& p = s.true_pointing.centre;
  centre[0] += p.dec.cos() * p.ra.cos();
  centre[1] += p.dec.cos() * p.ra.sin();
  centre[2] += p.dec.sin();
  pa_cos += s.true_pointing.pa.cos();
  pa_sin += s.true_pointing.pa.sin();
  has_cd = (n == 0 || has_cd) && s.true_pointing.cd.has_value();
  if (has_cd)
    for (int k = 0; k < 4; ++k) cd[k] += (*s.true_pointing.cd)[k];
  seeing += s.seeing_fwhm_arcsec;
  transparency += s.transparency;
  focus += s.focus_offset_dt;
  sky += s.sky_mag_per_arcsec2;
  ++n;
}

CameraScene CameraSim::SceneSum::mean(const CameraScene& start) const {
  CameraScene s = start;  // reported state and header cards: at the start, as lvmcam's scraper
  if (n == 0) return s;
  s.true_pointing.centre = {
      core::Angle::from_rad(std::atan2(centre[1], centre[0])).wrap_0_360(),
      core::Angle::from_rad(std::atan2(centre[2], std::hypot(centre[0], centre[1])))};
  s.true_pointing.pa = core::Angle::from_rad(std::atan2(pa_sin, pa_cos)).wrap_0_360();
  s.true_pointing.cd.reset();
  if (has_cd)
    s.true_pointing.cd = std::array<double, 4>{cd[0] / n, cd[1] / n, cd[2] / n, cd[3] / n};
  s.seeing_fwhm_arcsec = seeing / n;
  s.transparency = transparency / n;
  s.focus_offset_dt = focus / n;
  s.sky_mag_per_arcsec2 = sky / n;
  return s;
}

core::Status CameraSim::expose(double exptime_s, ImageType type, std::function<void()> on_done) {
  if (!fault_.empty())
    return core::fail(core::ErrorCode::kUnavailable,
                      "camera " + name() + " is not responding: " + fault_);
  if (state_ == CameraState::kIntegrating || state_ == CameraState::kReading)
    return core::fail(core::ErrorCode::kBusy, "camera " + name() + " is already exposing (" +
                                                  std::string(to_string(state_)) + ")");
  if (type == ImageType::kBias) exptime_s = 0.0;
  if (!(exptime_s >= 0.0 && exptime_s <= options_.max_exptime_s))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("exposure time {} s is outside [0, {}] s", exptime_s, options_.max_exptime_s));
  const core::TimePoint now = clock_->now();
  auto scene = scene_(now);
  if (!scene)
    return core::fail(core::ErrorCode::kUnavailable,
                      "camera " + name() + " cannot see the sky: " + scene.error().brief());
  scene_sum_ = {};
  scene_sum_.add(*scene);
  scene_start_ = std::move(*scene);
  exptime_s_ = exptime_s;
  type_ = type;
  start_ = now;
  end_ = now + seconds(exptime_s);
  on_done_ = std::move(on_done);
  state_ = CameraState::kIntegrating;
  timer_ = clock_->schedule_at(end_, [this] { on_exposure_end(); });
  if (options_.scene_sample_s < exptime_s)
    sample_timer_ =
        clock_->schedule_at(now + seconds(options_.scene_sample_s), [this] { on_scene_sample(); });
  return core::ok();
}

void CameraSim::on_scene_sample() {
  sample_timer_ = 0;
  if (state_ != CameraState::kIntegrating) return;
  const core::TimePoint now = clock_->now();
  if (auto scene = scene_(now)) scene_sum_.add(*scene);
  const core::TimePoint next = now + seconds(options_.scene_sample_s);
  if (next < end_) sample_timer_ = clock_->schedule_at(next, [this] { on_scene_sample(); });
}

void CameraSim::on_exposure_end() {
  timer_ = 0;
  if (state_ != CameraState::kIntegrating) return;
  if (sample_timer_ != 0) clock_->cancel(sample_timer_);
  sample_timer_ = 0;
  if (auto scene = scene_(clock_->now())) scene_sum_.add(*scene);
  state_ = CameraState::kReading;
  timer_ = clock_->schedule_at(end_ + seconds(options_.readout_s), [this] { on_readout_end(); });
}

void CameraSim::on_readout_end() {
  timer_ = 0;
  if (state_ != CameraState::kReading) return;
  state_ = fault_.empty() ? CameraState::kDone : CameraState::kFailed;
  if (on_done_) {
    auto done = std::move(on_done_);
    on_done_ = nullptr;
    done();
  }
}

core::Status CameraSim::abort() {
  cancel_timers();
  if (state_ == CameraState::kIntegrating || state_ == CameraState::kReading)
    state_ = CameraState::kIdle;
  on_done_ = nullptr;
  return core::ok();
}

void CameraSim::inject_fault(std::string message) {
  fault_ = message.empty() ? "injected fault" : std::move(message);
}

void CameraSim::clear_fault() {
  fault_.clear();
  if (state_ == CameraState::kFailed) state_ = CameraState::kIdle;
}

core::Result<CameraFrame> CameraSim::read_frame() {
  if (state_ == CameraState::kIntegrating || state_ == CameraState::kReading)
    return core::fail(core::ErrorCode::kBusy, "camera " + name() + " is still exposing");
  if (state_ == CameraState::kFailed) {
    state_ = CameraState::kIdle;
    return core::fail(core::ErrorCode::kUnavailable,
                      "camera " + name() + " failed during the exposure: " + fault_);
  }
  if (state_ != CameraState::kDone)
    return core::fail(core::ErrorCode::kNotFound, "camera " + name() + " has no frame to read");
  state_ = CameraState::kIdle;

  const CameraScene scene = scene_sum_.mean(*scene_start_);
  CameraModel model = options_.model;
  // Clouds and extinction dim the stars only (the sky stays), as a thin cloud does at night.
  model.zero_point_e_per_s_cm2 *= std::max(scene.transparency, 1e-12);
  auto renderer = Renderer::create(model);
  if (!renderer) return tl::unexpected(renderer.error());
  RenderOptions ro;
  ro.exposure_s = exptime_s_;
  ro.seeing_fwhm_arcsec = scene.seeing_fwhm_arcsec;
  ro.moffat_beta = options_.moffat_beta;
  ro.focus_offset_dt = scene.focus_offset_dt;
  ro.sky_mag_per_arcsec2 = scene.sky_mag_per_arcsec2;
  ro.mag_limit = options_.mag_limit;
  ro.noiseless = options_.noiseless;
  ro.image_type = type_;
  ro.cosmic_ray_rate_per_cm2_s = options_.cosmic_ray_rate_per_cm2_s;
  ro.satellite_trails_per_hour = options_.satellite_trails_per_hour;
  ro.nebula = nebula_near(scene.true_pointing.centre, model.half_diagonal_deg(), options_.nebula,
                          options_.sky_seed);
  auto mid = core::Time::from_time_point(start_ + seconds(0.5 * exptime_s_));
  if (!mid) return tl::unexpected(mid.error());
  auto rendered = renderer->render(*catalog_, scene.true_pointing, ro, *mid, rng_);
  if (!rendered) return tl::unexpected(rendered.error());

  CameraFrame frame;
  frame.frame_number = ++frames_;
  frame.start = start_;
  frame.exposure_s = exptime_s_;
  frame.image_type = type_;
  frame.image = std::move(rendered->image);
  frame.expected_adu = std::move(rendered->expected_adu);
  frame.header = rendered->header;
  // The header describes what lvmcam knows: the reported pointing, never the true one.
  if (scene.reported_pointing) {
    auto wcs = astrometry::Wcs::from_pointing(
        scene.reported_pointing->centre, 0.5 * (model.width_px + 1), 0.5 * (model.height_px + 1),
        model.plate_scale_arcsec_per_px(), scene.reported_pointing->pa,
        scene.reported_pointing->parity);
    if (!wcs) return tl::unexpected(wcs.error());
    wcs->to_header(frame.header);
  } else {
    erase_wcs(frame.header);
  }
  frame.header.merge(scene.telescope_cards);
  if (auto t0 = core::Time::from_time_point(start_)) {
    if (auto iso = t0->to_iso(3)) frame.header.set("DATE-OBS", *iso, "Start of the exposure (UTC)");
  }
  frame.header.set("TIMESYS", "UTC", "Time system of DATE-OBS");
  frame.header.set("EXPTIMEN", exptime_s_, "Exposure time of one frame [s]");
  frame.header.set("STACK", 1, "Frames stacked");

  detail::CameraFrameTruth truth{scene, std::move(rendered->truth), std::move(rendered->header)};
  truths_.emplace(frame.frame_number, std::move(truth));
  while (truths_.size() > 16) truths_.erase(truths_.begin());
  return frame;
}

CameraStatus CameraSim::status() const {
  CameraStatus s;
  s.state = state_;
  s.exposure_time_s = exptime_s_;
  if (state_ == CameraState::kIntegrating)
    s.remaining_time_s = std::max(0.0, seconds_between(clock_->now(), end_));
  s.temperature_degc = options_.temperature_degc;
  s.frames_taken = frames_;
  s.fault = fault_;
  return s;
}

}  // namespace lvmagp::sim
