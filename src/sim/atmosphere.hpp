// sim/atmosphere.hpp: seeing, transparency and passing clouds over the night, seeded.
//
// Atmosphere gives, for any instant, the zenith seeing FWHM (arcsec, at the guide band), the
// cloud extinction (mag) and the transparency 10^(-0.4 ext) in (0, 1]. Each is a stationary
// AR(1) series (a sampled Ornstein-Uhlenbeck process) on a fixed time grid from the night's
// start, generated in time order from the seed and linearly interpolated, so the values are a
// pure function of (options, seed, start, t): the same whatever the order or density of the
// queries. Times before the start read the start's value. Not thread-safe (the series are
// generated lazily and cached): one Atmosphere per simulation thread. Bad options: core::Error
// from validate() naming the field.
#pragma once

#include <cstdint>
#include <vector>

#include "core/result.hpp"
#include "core/time.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

// A standard-normal AR(1) series on a grid of step_s, correlation exp(-step/correlation_time).
class Ar1Series {
 public:
  Ar1Series(std::uint64_t seed, double step_s, double correlation_time_s);
  // The value at t_s seconds after the start (linear between grid points; t < 0 reads t = 0).
  double at(double t_s);

 private:
  void extend_to(std::size_t index);
  Rng rng_;
  double step_s_;
  double phi_;
  std::vector<double> values_;
};

// A standard-normal value for integer `index` of a seeded stream, without state: white noise
// that any caller can sample at any index in any order.
double hashed_normal(std::uint64_t seed, std::int64_t index);

struct AtmosphereOptions {
  // Median zenith seeing FWHM, arcsec, > 0. Default 1.5 (LVM guide stars through a 16 cm
  // aperture measure 1.5-3"; LCO's median is ~1").
  double seeing_median_arcsec = 1.5;
  // Scatter of ln(seeing), > = 0: 0.25 gives a 1-sigma range of about 1.2-1.9".
  double seeing_log_sigma = 0.25;
  // Correlation time of the seeing, s, > 0 (seeing changes over minutes). Default 600.
  double seeing_correlation_time_s = 600.0;
  // Fraction of the time behind cloud, [0, 1] (1: always). Default 0: a clear night; tests set it.
  double cloud_fraction = 0.0;
  // Extinction of a thick cloud, mag, >= 0. Default 5 (stars to the guide limit vanish).
  double cloud_max_extinction_mag = 5.0;
  // Correlation time of the cloud cover, s, > 0 (a passing cloud takes minutes). Default 300.
  double cloud_correlation_time_s = 300.0;
  // Fast seeing changes: ln(seeing) gains an AR(1) term of this rms, >= 0, with its own
  // correlation time, s, > 0, on a 1 s grid. Default 0; lco 0.12 with 3 s (10-20 % between 5 s
  // guide frames).
  double seeing_fast_log_sigma = 0.0;
  double seeing_fast_correlation_time_s = 3.0;
  // Grid step of the series, s, > 0. Default 5.
  double step_s = 5.0;

  core::Status validate() const;
};

struct AtmosphereState {
  double seeing_fwhm_arcsec = 1.5;  // at the zenith; scale by airmass^0.6 for a target
  double cloud_extinction_mag = 0.0;
  double transparency = 1.0;  // 10^(-0.4 cloud_extinction_mag)
};

class Atmosphere {
 public:
  // Validates the options; `start` is the night's start (t = 0 of the series).
  static core::Result<Atmosphere> create(const AtmosphereOptions& options, std::uint64_t seed,
                                         core::TimePoint start);
  AtmosphereState at(core::TimePoint time);
  const AtmosphereOptions& options() const { return options_; }

 private:
  Atmosphere(const AtmosphereOptions& options, std::uint64_t seed, core::TimePoint start);
  AtmosphereOptions options_;
  core::TimePoint start_;
  double cloud_threshold_ = 0.0;  // N(0,1) quantile above which the sky is clouded
  Ar1Series seeing_;
  Ar1Series seeing_fast_;
  Ar1Series cloud_;
};

// Seconds from `from` to `to` as a double.
double seconds_between(core::TimePoint from, core::TimePoint to);

}  // namespace lvmagp::sim
