#include "control/pointing_model.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace lvmagp::control {

namespace {

constexpr double kRadToArcsec = 180.0 / std::numbers::pi * 3600.0;

optics::Vector3 reflect(const optics::Vector3& d, const optics::Vector3& n) {
  return d - 2.0 * d.dot(n) * n;
}

}  // namespace

std::array<double, PointingTerms::kCount> PointingTerms::as_array() const {
  return {zero0_rad,
          zero1_rad,
          polar_azimuth_rad,
          polar_elevation_rad,
          non_perpendicularity_rad,
          m1_tilt_rad,
          telescope_tilt_x_rad,
          telescope_tilt_z_rad};
}

PointingTerms PointingTerms::from_array(const std::array<double, kCount>& a) {
  return {a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]};
}

std::string PointingTerms::brief() const {
  static constexpr const char* kNames[kCount] = {"zero0",   "zero1",   "polar_az", "polar_el",
                                                 "nonperp", "m1_tilt", "tel_x",    "tel_z"};
  std::string out;
  const auto a = as_array();
  for (int i = 0; i < kCount; ++i) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s%s=%+.2f\"", i ? " " : "", kNames[i], a[i] * kRadToArcsec);
    out += buf;
  }
  return out;
}

optics::Vector3 model_direction(const optics::Siderostat& siderostat, const PointingTerms& t,
                                const optics::SiderostatAxes& commanded) {
  const auto& g = siderostat.geometry();
  // Nominal fixed axes (optics/siderostat.hpp): polar axis p, axis1 home b0 = p x up.
  const optics::Vector3 up(0.0, 0.0, 1.0);
  const optics::Vector3 p = optics::direction_from_altaz(g.polar_axis_azimuth, core::Angle{});
  const optics::Vector3 b0 = p.cross(up);
  const optics::Vector3 beam = -p * g.telescope_side;
  // The mount as built: turned by the polar-axis tilts.
  const Eigen::Matrix3d mount =
      (Eigen::AngleAxisd(t.polar_azimuth_rad, up) * Eigen::AngleAxisd(t.polar_elevation_rad, b0))
          .toRotationMatrix();
  const optics::Vector3 pm = mount * p, b0m = mount * b0, upm = mount * up, beam_m = mount * beam;
  const optics::Vector3 axis1_home = (b0m + t.non_perpendicularity_rad * pm).normalized();
  const Eigen::AngleAxisd turn0(commanded.axis0.rad() + t.zero0_rad, pm);
  const Eigen::AngleAxisd turn1(commanded.axis1.rad() + t.zero1_rad, axis1_home);
  // M2 at 45 deg on the polar axis, turning with axis0.
  const optics::Vector3 n2 = turn0 * (b0m + beam_m).normalized();
  // M1 at 45 deg on axis1, tilted sideways about (its normal x axis1), turning with both axes.
  const optics::Vector3 n1_home = (upm - b0m).normalized();
  const optics::Vector3 side = n1_home.cross(b0m).normalized();
  const optics::Vector3 n1 = turn0 * (turn1 * (Eigen::AngleAxisd(t.m1_tilt_rad, side) * n1_home));
  // The ray traced back from the fixed telescope (optical axis tilted against the beam).
  const optics::Vector3 telescope =
      (beam + t.telescope_tilt_x_rad * b0 + t.telescope_tilt_z_rad * up).normalized();
  return reflect(reflect(-telescope, n2), n1).normalized();
}

core::Status PointingFitOptions::validate() const {
  if (max_iterations < 1) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "max_iterations is " + std::to_string(max_iterations) + ", must be >= 1");
  }
  if (!(svd_threshold > 0.0 && svd_threshold < 1.0)) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "svd_threshold is " + std::to_string(svd_threshold) + ", must be in (0, 1)");
  }
  if (min_samples < 1) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "min_samples is " + std::to_string(min_samples) + ", must be >= 1");
  }
  return core::ok();
}

core::Result<PointingFit> fit_pointing_model(const optics::Siderostat& siderostat,
                                             std::span<const PointingSample> samples,
                                             const PointingFitOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (static_cast<int>(samples.size()) < options.min_samples) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "pointing fit needs at least " + std::to_string(options.min_samples) +
                          " samples, got " + std::to_string(samples.size()));
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (!s.solved.allFinite() || s.solved.norm() < 1e-9 ||
        !std::isfinite(s.commanded.axis0.rad()) || !std::isfinite(s.commanded.axis1.rad())) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "pointing sample " + std::to_string(i) + " is not finite");
    }
  }
  constexpr int kP = PointingTerms::kCount;
  const int n = static_cast<int>(samples.size());
  std::vector<optics::Vector3> solved(samples.size());
  for (int i = 0; i < n; ++i) solved[i] = samples[i].solved.normalized();

  auto residuals = [&](const std::array<double, kP>& a) {
    Eigen::VectorXd r(3 * n);
    const PointingTerms t = PointingTerms::from_array(a);
    for (int i = 0; i < n; ++i) {
      r.segment<3>(3 * i) = model_direction(siderostat, t, samples[i].commanded) - solved[i];
    }
    return r;
  };
  auto rms_of = [&](const Eigen::VectorXd& r) {
    return std::sqrt(r.squaredNorm() / n) * kRadToArcsec;
  };

  std::array<double, kP> a{};
  PointingFit out;
  out.rms_before_arcsec = rms_of(residuals(a));
  for (int it = 0; it < options.max_iterations; ++it) {
    const Eigen::VectorXd r = residuals(a);
    Eigen::MatrixXd j(3 * n, kP);
    const double h = 1e-7;  // rad: central differences, truncation ~1e-14
    for (int k = 0; k < kP; ++k) {
      auto plus = a, minus = a;
      plus[k] += h;
      minus[k] -= h;
      j.col(k) = (residuals(plus) - residuals(minus)) / (2.0 * h);
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(j, Eigen::ComputeThinU | Eigen::ComputeThinV);
    svd.setThreshold(options.svd_threshold);
    const Eigen::VectorXd step = svd.solve(-r);
    out.rank = static_cast<int>(svd.rank());
    for (int k = 0; k < kP; ++k) a[k] += step[k];
    if (step.cwiseAbs().maxCoeff() < 1e-13) break;
  }
  out.terms = PointingTerms::from_array(a);
  const Eigen::VectorXd r = residuals(a);
  out.rms_arcsec = rms_of(r);
  for (int i = 0; i < n; ++i)
    out.residual_arcsec.push_back(r.segment<3>(3 * i).norm() * kRadToArcsec);
  return out;
}

core::Result<optics::SiderostatAxes> corrected_axes(const optics::Siderostat& siderostat,
                                                    const PointingTerms& terms,
                                                    const optics::Vector3& target) {
  auto ideal = siderostat.axes_for(target);
  if (!ideal) return tl::unexpected(ideal.error());
  optics::SiderostatAxes a = *ideal;
  for (int it = 0; it < 20; ++it) {
    auto reached = siderostat.axes_for(model_direction(siderostat, terms, a));
    if (!reached) return tl::unexpected(reached.error());
    // Where the model sends `a` differs from the ideal axes by the model's error: take it off.
    const core::Angle d0 = (ideal->axis0 - reached->axis0).wrap_pm180();
    const core::Angle d1 = ideal->axis1 - reached->axis1;
    a.axis0 += d0;
    a.axis1 += d1;
    if (std::abs(d0.rad()) < 1e-12 && std::abs(d1.rad()) < 1e-12) return a;
  }
  return core::fail(core::ErrorCode::kNotConverged,
                    "pointing correction did not converge (terms too large or near the singular "
                    "point): " +
                        terms.brief());
}

}  // namespace lvmagp::control
