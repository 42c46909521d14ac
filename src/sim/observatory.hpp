// sim/observatory.hpp: the simulated LVM observatory, every device of the configured telescopes.
//
// SimulatedObservatory builds, from a core::ObservatoryConfig, one TelescopeSim per telescope
// (mount, focuser, K-mirror if has_kmirror, fiber selector if has_fiber_selector, one CameraSim
// per camera) sharing one Atmosphere and Weather, all on one injected clock and seeded from one
// seed (each device's stream from its name, so adding a telescope does not change the others).
// It wires the truth: K-mirrors derotate the field of their mount's TRUE pointing, cameras see
// the true sky of their chip (optics/focal_plane.hpp placement through the field map of the true
// mirrors and the true K-mirror angle), the true defocus (focuser - best focus at the bench
// temperature), seeing at the airmass and transparency; their headers get the reported state
// (telescope_cards, lvmcam's scraper keywords; -999 where unknown). Devices are owned by the
// observatory and live as long as it does (stable addresses; actors may hold references).
// Not thread-safe: drive it from the clock's thread. Errors: core::Error naming the problem.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "astrometry/catalog.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/result.hpp"
#include "image/image.hpp"
#include "optics/focal_plane.hpp"
#include "sim/atmosphere.hpp"
#include "sim/camera_sim.hpp"
#include "sim/fiber_selector_sim.hpp"
#include "sim/focuser_sim.hpp"
#include "sim/kmirror_sim.hpp"
#include "sim/mount_sim.hpp"
#include "sim/nebula.hpp"
#include "sim/weather.hpp"
#include "sim/world.hpp"

namespace lvmagp::sim {

struct SimulatedObservatoryOptions {
  // The preset these options started from (world_preset), reported as the demo's `world`.
  std::string world = "ideal";
  // One seed for everything. Default 1.
  std::uint64_t seed = 1;
  MountOptions mount;
  FocuserSimOptions focuser;
  KMirrorSimOptions kmirror;
  FiberSelectorOptions fiber_selector;
  AtmosphereOptions atmosphere;
  WeatherOptions weather;
  // Camera options; the model's name is set to "lvm.<tel>.agcam.<camera>" per camera.
  CameraSimOptions camera;
  // Atmospheric extinction in the guide band, mag per airmass, >= 0. Default 0.12.
  double extinction_mag_per_airmass = 0.12;
  // Seeing grows as airmass^this. Default 0.6 (Kolmogorov).
  double seeing_airmass_exponent = 0.6;
  // Sky surface brightness, mag/arcsec^2. Default 21.
  double sky_mag_per_arcsec2 = 21.0;
  // The focal plane as built against the believed one (sim/world.hpp). Default: none.
  FocalPlaneErrorOptions focal_plane;
  // The sky's diffuse emission every camera renders (sim/nebula.hpp). Default: none.
  NebulaOptions nebula;
  // The IFU fibres' light (fibre_exposure): the spectrograph's throughput against the guide
  // cameras' band per unit area, (0, 10] (assumption: 0.3), and its noise per fibre, e- (read
  // noise summed over the extraction aperture; assumption: 10).
  double fibre_throughput = 0.3;
  double fibre_read_noise_e = 10.0;

  core::Status validate() const;
};

// The options of a named world (sim/world.hpp): "ideal" (the defaults above) or "lco". Unknown
// names: kInvalidArgument listing the known ones.
core::Result<SimulatedObservatoryOptions> world_preset(std::string_view name);

struct TelescopeSim {
  std::string name;
  core::TelescopeConfig config;
  std::unique_ptr<MountSim> mount;
  std::unique_ptr<FocuserSim> focuser;
  std::unique_ptr<KMirrorSim> kmirror;               // null without a K-mirror
  std::unique_ptr<FiberSelectorSim> fiber_selector;  // null without a fiber selector
  std::map<std::string, std::unique_ptr<CameraSim>, std::less<>> cameras;
  std::map<std::string, optics::CameraPlacement, std::less<>> placements;  // as believed
  // The focal plane as built (hidden: the cameras' true placements, the IFU's true centre, the
  // true scale, distortion and flexure); read by the scene and sim/truth.hpp only.
  BuiltFocalPlane built;
};

class SimulatedObservatory {
 public:
  // `catalog` is the sky the cameras render (astrometry::simulated_sky() normally).
  static core::Result<std::unique_ptr<SimulatedObservatory>> create(
      const core::ObservatoryConfig& config, const SimulatedObservatoryOptions& options,
      core::Clock& clock, std::shared_ptr<const astrometry::Catalog> catalog);
  SimulatedObservatory(const SimulatedObservatory&) = delete;
  SimulatedObservatory& operator=(const SimulatedObservatory&) = delete;

  // A telescope by name; kNotFound lists the known ones.
  core::Result<TelescopeSim*> telescope(std::string_view name);
  std::vector<std::string> telescope_names() const;
  core::Result<CameraSim*> camera(std::string_view telescope, std::string_view camera);

  AtmosphereState atmosphere_at(core::TimePoint t);
  // A cloud put in by hand (fault injection): over [from, to) every telescope's transparency is
  // multiplied by `transmission`, in [0, 1] (kInvalidArgument otherwise, or for to <= from).
  core::Status add_cloud(core::TimePoint from, core::TimePoint to, double transmission);
  WeatherState weather_at(core::TimePoint t) { return weather_.at(t); }
  // lvmcam's scraper cards for a telescope at t, from reported state only: RA DEC ALT AZ
  // FIELDROT AIRMASS LMST PWA0POS PWA1POS KMIRDROT KMIRSTEP FOCUSDT BENTEMPI BENHUMI BENPRESI
  // BENTEMPO BENHUMO BENPRESO OBSERVAT TELESCOP INSTRUME.
  core::Result<image::Header> telescope_cards(std::string_view telescope, core::TimePoint t);

  // The counts of the IFU fibres near the centre (optics::lvm_ifu_layout(2), placed on the IFU's
  // true centre) over [start, start + exptime_s]: the rendered sky's stars through the true
  // pointing path (sampled every 0.5 s) in the seeing (a Moffat profile as the cameras'), with
  // photon and read noise, sky subtracted; `exposure` seeds the noise. kInvalidArgument for a bad
  // exposure time.
  core::Result<std::vector<std::pair<std::string, std::array<double, 2>>>> fibre_exposure(
      std::string_view telescope, core::TimePoint start, double exptime_s, std::uint64_t exposure);

  const core::ObservatoryConfig& config() const { return config_; }
  const SimulatedObservatoryOptions& options() const { return options_; }
  core::Clock& clock() { return *clock_; }

 private:
  friend struct TruthAccess;
  SimulatedObservatory(const core::ObservatoryConfig& config,
                       const SimulatedObservatoryOptions& options, core::Clock& clock,
                       Atmosphere atmosphere, Weather weather);
  core::Result<CameraScene> scene(TelescopeSim& tel, const std::string& camera, core::TimePoint t);
  // The direction (local horizontal frame) of the sky on the IFU's true centre at t.
  core::Result<optics::Vector3> true_ifu_direction(const TelescopeSim& tel, core::TimePoint t);
  // Sky (east, north; rad) -> full frame (x, z; rad) through the true mirrors at the true pointing
  // and the true K-mirror angle (none without one).
  core::Result<optics::Matrix2> true_field_map(const TelescopeSim& tel, core::TimePoint t);
  // Seeing FWHM (arcsec) and transparency at the beam's altitude: the zenith values of `a` through
  // the airmass.
  std::pair<double, double> seeing_and_transparency(const AtmosphereState& a,
                                                    double altitude_deg) const;

  core::ObservatoryConfig config_;
  SimulatedObservatoryOptions options_;
  core::Clock* clock_;
  Atmosphere atmosphere_;
  Weather weather_;
  std::map<std::string, std::unique_ptr<TelescopeSim>, std::less<>> telescopes_;
  std::shared_ptr<const astrometry::Catalog> catalog_;
  struct Cloud {
    core::TimePoint from, to;
    double transmission;
  };
  std::vector<Cloud> clouds_;
};

}  // namespace lvmagp::sim
