// sim/weather.hpp: the bench and outside weather over the night, seeded.
//
// Weather gives, for any instant, the temperature inside the telescope bench (what moves the
// true best focus, focuser_sim.hpp), the outside temperature, humidity and pressure (refraction,
// and the BENTEMPI/BENTEMPO/BENHUMI/... header cards of lvmcam). Temperatures fall linearly over
// the night plus an AR(1) wander (atmosphere.hpp's Ar1Series), so values are a pure function of
// (options, seed, start, t). Not thread-safe (lazy cached series). Bad options: core::Error from
// validate() naming the field.
#pragma once

#include <cstdint>

#include "core/observed.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "sim/atmosphere.hpp"

namespace lvmagp::sim {

struct WeatherOptions {
  // Bench temperature at the start of the night, deg C. Default 12 (an LCO evening).
  double bench_start_degc = 12.0;
  // Cooling of bench and air over the night, deg C per hour, >= 0. Default 0.5.
  double cooling_degc_per_hour = 0.5;
  // Wander around the linear cooling, deg C rms, >= 0. Default 0.2.
  double wander_degc = 0.2;
  // Correlation time of the wander, s, > 0. Default 1800.
  double wander_correlation_time_s = 1800.0;
  // Outside minus bench temperature, deg C. Default -1 (the bench lags the night air).
  double outside_minus_bench_degc = -1.0;
  // Relative humidity inside and outside, percent, [0, 100]. Defaults 20 and 25 (dry LCO).
  double humidity_inside_percent = 20.0;
  double humidity_outside_percent = 25.0;
  // Air pressure, hPa, > 0. Default 773.45: the standard atmosphere at LCO's 2280 m.
  double pressure_hpa = 773.45;

  core::Status validate() const;
};

struct WeatherState {
  double bench_temperature_degc = 12.0;    // BENTEMPI
  double outside_temperature_degc = 11.0;  // BENTEMPO
  double humidity_inside_percent = 20.0;   // BENHUMI
  double humidity_outside_percent = 25.0;  // BENHUMO
  double pressure_hpa = 773.45;            // BENPRESI, BENPRESO
  // Refraction inputs for core/observed.hpp from the outside values.
  core::ObservingConditions conditions() const;
};

class Weather {
 public:
  static core::Result<Weather> create(const WeatherOptions& options, std::uint64_t seed,
                                      core::TimePoint start);
  WeatherState at(core::TimePoint time);
  const WeatherOptions& options() const { return options_; }

 private:
  Weather(const WeatherOptions& options, std::uint64_t seed, core::TimePoint start);
  WeatherOptions options_;
  core::TimePoint start_;
  Ar1Series wander_;
};

}  // namespace lvmagp::sim
