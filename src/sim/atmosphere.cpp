#include "sim/atmosphere.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

namespace lvmagp::sim {

namespace {

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("atmosphere.{} is {}, {}", field, value, rule));
}

// Upper-tail quantile of N(0,1): x with P(X > x) = p, by bisection on erfc (p in (0, 1)).
double normal_upper_quantile(double p) {
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double seconds_between(core::TimePoint from, core::TimePoint to) {
  return std::chrono::duration<double>(to - from).count();
}

Ar1Series::Ar1Series(std::uint64_t seed, double step_s, double correlation_time_s)
    : rng_(seed), step_s_(step_s), phi_(std::exp(-step_s / correlation_time_s)) {
  values_.push_back(rng_.normal());
}

void Ar1Series::extend_to(std::size_t index) {
  const double innovation = std::sqrt(1.0 - phi_ * phi_);
  while (values_.size() <= index)
    values_.push_back(phi_ * values_.back() + innovation * rng_.normal());
}

double Ar1Series::at(double t_s) {
  const double u = std::max(0.0, t_s) / step_s_;
  const auto i = static_cast<std::size_t>(u);
  extend_to(i + 1);
  const double f = u - static_cast<double>(i);
  return values_[i] * (1.0 - f) + values_[i + 1] * f;
}

double hashed_normal(std::uint64_t seed, std::int64_t index) {
  Rng rng(seed ^ (static_cast<std::uint64_t>(index) * 0x9E3779B97F4A7C15ull));
  return rng.normal();
}

core::Status AtmosphereOptions::validate() const {
  if (!(seeing_median_arcsec > 0.0 && std::isfinite(seeing_median_arcsec)))
    return invalid("seeing_median_arcsec", seeing_median_arcsec, "must be positive");
  if (!(seeing_log_sigma >= 0.0 && seeing_log_sigma < 3.0))
    return invalid("seeing_log_sigma", seeing_log_sigma, "must be in [0, 3)");
  if (!(seeing_fast_log_sigma >= 0.0 && seeing_fast_log_sigma < 1.0))
    return invalid("seeing_fast_log_sigma", seeing_fast_log_sigma, "must be in [0, 1)");
  if (!(seeing_fast_correlation_time_s > 0.0 && seeing_fast_correlation_time_s <= 3600.0))
    return invalid("seeing_fast_correlation_time_s", seeing_fast_correlation_time_s,
                   "must be in (0, 3600]");
  if (!(seeing_correlation_time_s > 0.0))
    return invalid("seeing_correlation_time_s", seeing_correlation_time_s, "must be positive");
  if (!(cloud_fraction >= 0.0 && cloud_fraction <= 1.0))
    return invalid("cloud_fraction", cloud_fraction, "must be in [0, 1]");
  if (!(cloud_max_extinction_mag >= 0.0 && cloud_max_extinction_mag < 30.0))
    return invalid("cloud_max_extinction_mag", cloud_max_extinction_mag, "must be in [0, 30)");
  if (!(cloud_correlation_time_s > 0.0))
    return invalid("cloud_correlation_time_s", cloud_correlation_time_s, "must be positive");
  if (!(step_s > 0.0 && step_s <= 3600.0)) return invalid("step_s", step_s, "must be in (0, 3600]");
  return core::ok();
}

Atmosphere::Atmosphere(const AtmosphereOptions& options, std::uint64_t seed, core::TimePoint start)
    : options_(options),
      start_(start),
      seeing_(seed_from_name("atmosphere.seeing", seed), options.step_s,
              options.seeing_correlation_time_s),
      seeing_fast_(seed_from_name("atmosphere.seeing_fast", seed), 1.0,
                   options.seeing_fast_correlation_time_s),
      cloud_(seed_from_name("atmosphere.cloud", seed), options.step_s,
             options.cloud_correlation_time_s) {
  // 0: never clouded; 1: always behind thick cloud.
  cloud_threshold_ = options.cloud_fraction <= 0.0 ? 1e300
                     : options.cloud_fraction >= 1.0
                         ? -1e300
                         : normal_upper_quantile(options.cloud_fraction);
}

core::Result<Atmosphere> Atmosphere::create(const AtmosphereOptions& options, std::uint64_t seed,
                                            core::TimePoint start) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  return Atmosphere(options, seed, start);
}

AtmosphereState Atmosphere::at(core::TimePoint time) {
  const double t = seconds_between(start_, time);
  AtmosphereState state;
  const double fast = options_.seeing_fast_log_sigma > 0.0
                          ? options_.seeing_fast_log_sigma * seeing_fast_.at(t)
                          : 0;
  state.seeing_fwhm_arcsec =
      options_.seeing_median_arcsec * std::exp(options_.seeing_log_sigma * seeing_.at(t) + fast);
  // A cloud edge ramps over 0.5 sigma of the latent cover so clouds thicken and thin smoothly.
  const double cover = std::clamp((cloud_.at(t) - cloud_threshold_) / 0.5, 0.0, 1.0);
  state.cloud_extinction_mag = options_.cloud_max_extinction_mag * cover;
  state.transparency = std::pow(10.0, -0.4 * state.cloud_extinction_mag);
  return state;
}

}  // namespace lvmagp::sim
