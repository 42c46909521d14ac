// sim/camera_sim.hpp: a simulated LVM guide camera (lvmcam over a FLIR BFS-PGE-16S7M).
//
// expose() starts an exposure on the injected clock: the exposure time passes (a clock timer),
// then the read-out time; on_done (if given) is called from the clock's callback when the frame
// is ready, and read_frame() renders it (sim::Renderer, ~20 ms: call it from the actor's
// executor, not from the clock callback). What the frame shows comes from a SceneProvider, the
// observatory's view of the TRUE sky of this camera (true pointing, seeing, transparency, true
// defocus), sampled every scene_sample_s through the exposure and averaged, as the sensor
// integrates the moving image (the wind jitter and drift blur in; their mean moves the stars). The
// header carries the REPORTED telescope state (scene.telescope_cards, lvmcam's scraper keywords)
// and a WCS built from the reported pointing, as lvmcam writes it; the true pointing and the
// rendered stars go only to sim/truth.hpp. A second expose while one runs is refused (kBusy) and
// changes nothing; inject_fault() makes the camera fail (kUnavailable) until clear_fault(). Not
// thread-safe; not movable (timers hold `this`); the destructor cancels its timers. No exceptions.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "astrometry/catalog.hpp"
#include "core/clock.hpp"
#include "core/result.hpp"
#include "image/image.hpp"
#include "sim/camera_model.hpp"
#include "sim/nebula.hpp"
#include "sim/renderer.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

// What the camera sees at an instant, as the observatory computes it.
struct CameraScene {
  Pointing true_pointing;                     // the chip's true sky pointing
  std::optional<Pointing> reported_pointing;  // from reported mount/K-mirror state (header WCS)
  double seeing_fwhm_arcsec = 1.5;            // at the target's airmass
  double transparency = 1.0;                  // clouds and extinction, (0, 1]
  double focus_offset_dt = 0.0;               // true focuser position - true best focus
  double sky_mag_per_arcsec2 = 21.0;
  image::Header telescope_cards;  // reported state for the header (RA, DEC, ...)
};
using SceneProvider = std::function<core::Result<CameraScene>(core::TimePoint)>;

struct CameraSimOptions {
  // Sensor and optics (CAMNAME is set per camera by the observatory).
  CameraModel model;
  // Read-out time after the exposure, s, >= 0. Default 0.5.
  double readout_s = 0.5;
  // Longest exposure, s. Default 600.
  double max_exptime_s = 600.0;
  // Interval at which an exposure samples the scene, s, > 0 (and at its start and end). Default
  // 0.5: the mount's wind-jitter correlation time, so the frame's mean pointing is the exposure's
  // (two samples left ~0.15" per axis of jitter in it; 0.25 s cost the demo 25 % more CPU).
  double scene_sample_s = 0.5;
  // Faintest star drawn, Moffat beta, noise-free frames (renderer options).
  double mag_limit = 17.0;
  double moffat_beta = 3.0;
  bool noiseless = false;
  // Sensor temperature reported by status (CamTemp), deg C. Default 20.
  double temperature_degc = 20.0;
  // Detector events per frame (renderer options): cosmic rays per cm^2 per s and satellite
  // trails per hour of exposure. Defaults 0 (none).
  double cosmic_ray_rate_per_cm2_s = 0.0;
  double satellite_trails_per_hour = 0.0;
  // The sky's diffuse emission (sim/nebula.hpp) and its seed (the world's: every camera that
  // looks at a place sees the same clouds). Default: none.
  NebulaOptions nebula;
  std::uint64_t sky_seed = 1;

  core::Status validate() const;
};

enum class CameraState { kIdle, kIntegrating, kReading, kDone, kFailed };
std::string_view to_string(CameraState state);  // basecam names: idle, integrating, ...

struct CameraStatus {
  CameraState state = CameraState::kIdle;
  double exposure_time_s = 0.0;
  double remaining_time_s = 0.0;
  double temperature_degc = 20.0;
  std::uint64_t frames_taken = 0;
  std::string fault;  // non-empty while a fault is injected
};

struct CameraFrame {
  std::uint64_t frame_number = 0;  // 1, 2, ... per camera
  core::TimePoint start{};
  double exposure_s = 0.0;
  ImageType image_type = ImageType::kObject;
  image::ImageU16 image;       // empty when noiseless
  image::ImageF expected_adu;  // only when noiseless
  image::Header header;        // reported state + reported WCS + camera cards
};

namespace detail {
// What a frame really showed (read through sim/truth.hpp).
struct CameraFrameTruth {
  CameraScene scene;             // averaged over the exposure (true pointing, seeing, ...)
  std::vector<TruthStar> stars;  // the rendered stars on the chip, FITS pixels
  image::Header true_header;     // the renderer's header with the TRUE WCS
};
}  // namespace detail

class CameraSim {
 public:
  // `catalog` is shared (immutable, thread-safe); `seed` seeds the noise.
  static core::Result<std::unique_ptr<CameraSim>> create(
      const CameraSimOptions& options, core::Clock& clock,
      std::shared_ptr<const astrometry::Catalog> catalog, SceneProvider scene, std::uint64_t seed);
  ~CameraSim();
  CameraSim(const CameraSim&) = delete;
  CameraSim& operator=(const CameraSim&) = delete;

  // Starts an exposure of exptime_s (a bias forces 0). kBusy while exposing or reading,
  // kInvalidArgument for a bad time, kUnavailable while faulty or if the scene fails.
  core::Status expose(double exptime_s, ImageType type = ImageType::kObject,
                      std::function<void()> on_done = {});
  // Renders the finished exposure and returns the camera to idle. kBusy while exposing,
  // kNotFound with nothing to read, kUnavailable if the camera failed meanwhile.
  core::Result<CameraFrame> read_frame();
  // Abandons a running exposure.
  core::Status abort();

  void inject_fault(std::string message);
  void clear_fault();

  CameraStatus status() const;
  const std::string& name() const { return options_.model.name; }

 private:
  friend struct TruthAccess;
  CameraSim(const CameraSimOptions& options, core::Clock& clock,
            std::shared_ptr<const astrometry::Catalog> catalog, SceneProvider scene,
            std::uint64_t seed);
  void on_exposure_end();
  void on_scene_sample();
  void on_readout_end();
  void cancel_timers();

  CameraSimOptions options_;
  core::Clock* clock_;
  std::shared_ptr<const astrometry::Catalog> catalog_;
  SceneProvider scene_;
  Rng rng_;
  CameraState state_ = CameraState::kIdle;
  std::string fault_;
  double exptime_s_ = 0.0;
  ImageType type_ = ImageType::kObject;
  core::TimePoint start_{}, end_{};
  // The scene at the exposure's start (reported state, header cards) and the running sums of what
  // it showed since.
  struct SceneSum {
    std::array<double, 3> centre{};  // unit vectors
    double pa_cos = 0, pa_sin = 0, seeing = 0, transparency = 0, focus = 0, sky = 0;
    std::array<double, 4> cd{};  // summed while every sample has one
    bool has_cd = false;
    int n = 0;
    void add(const CameraScene& s);
    CameraScene mean(const CameraScene& start) const;
  };
  std::optional<CameraScene> scene_start_;
  SceneSum scene_sum_;
  core::TimerId sample_timer_ = 0;
  std::function<void()> on_done_;
  core::TimerId timer_ = 0;
  std::uint64_t frames_ = 0;
  std::map<std::uint64_t, detail::CameraFrameTruth> truths_;  // the last few frames
};

}  // namespace lvmagp::sim
