#include "sim/weather.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace lvmagp::sim {

namespace {
core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("weather.{} is {}, {}", field, value, rule));
}
}  // namespace

core::Status WeatherOptions::validate() const {
  if (!(bench_start_degc > -60.0 && bench_start_degc < 60.0))
    return invalid("bench_start_degc", bench_start_degc, "must be in (-60, 60)");
  if (!(cooling_degc_per_hour >= 0.0 && cooling_degc_per_hour < 10.0))
    return invalid("cooling_degc_per_hour", cooling_degc_per_hour, "must be in [0, 10)");
  if (!(wander_degc >= 0.0 && wander_degc < 10.0))
    return invalid("wander_degc", wander_degc, "must be in [0, 10)");
  if (!(wander_correlation_time_s > 0.0))
    return invalid("wander_correlation_time_s", wander_correlation_time_s, "must be positive");
  if (!(std::abs(outside_minus_bench_degc) < 30.0))
    return invalid("outside_minus_bench_degc", outside_minus_bench_degc, "must be within +-30");
  if (!(humidity_inside_percent >= 0.0 && humidity_inside_percent <= 100.0))
    return invalid("humidity_inside_percent", humidity_inside_percent, "must be in [0, 100]");
  if (!(humidity_outside_percent >= 0.0 && humidity_outside_percent <= 100.0))
    return invalid("humidity_outside_percent", humidity_outside_percent, "must be in [0, 100]");
  if (!(pressure_hpa > 0.0 && pressure_hpa <= 1100.0))
    return invalid("pressure_hpa", pressure_hpa, "must be in (0, 1100]");
  return core::ok();
}

core::ObservingConditions WeatherState::conditions() const {
  core::ObservingConditions c;
  c.pressure_hpa = pressure_hpa;
  c.temperature_degc = outside_temperature_degc;
  c.relative_humidity = humidity_outside_percent / 100.0;
  return c;
}

Weather::Weather(const WeatherOptions& options, std::uint64_t seed, core::TimePoint start)
    : options_(options),
      start_(start),
      wander_(seed_from_name("weather.wander", seed), 30.0, options.wander_correlation_time_s) {}

core::Result<Weather> Weather::create(const WeatherOptions& options, std::uint64_t seed,
                                      core::TimePoint start) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  return Weather(options, seed, start);
}

WeatherState Weather::at(core::TimePoint time) {
  const double t = std::max(0.0, seconds_between(start_, time));
  WeatherState w;
  w.bench_temperature_degc = options_.bench_start_degc -
                             options_.cooling_degc_per_hour * t / 3600.0 +
                             options_.wander_degc * wander_.at(t);
  w.outside_temperature_degc = w.bench_temperature_degc + options_.outside_minus_bench_degc;
  w.humidity_inside_percent = options_.humidity_inside_percent;
  w.humidity_outside_percent = options_.humidity_outside_percent;
  w.pressure_hpa = options_.pressure_hpa;
  return w;
}

}  // namespace lvmagp::sim
