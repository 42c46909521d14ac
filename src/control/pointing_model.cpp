#include "control/pointing_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include <fmt/format.h>
#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace lvmagp::control {

namespace {

constexpr double kRadToArcsec = 180.0 / std::numbers::pi * 3600.0;

optics::Vector3 reflect(const optics::Vector3& d, const optics::Vector3& n) {
  return d - 2.0 * d.dot(n) * n;
}

}  // namespace

const std::array<const char*, PointingTerms::kCount>& PointingTerms::names() {
  static constexpr std::array<const char*, kCount> kNames = {"zero0",
                                                             "zero1",
                                                             "polar_az",
                                                             "polar_el",
                                                             "nonperp",
                                                             "m1_tilt",
                                                             "tel_x",
                                                             "tel_z",
                                                             "m2_tilt_up",
                                                             "m2_tilt_side",
                                                             "m1_flex_cos",
                                                             "m1_flex_sin",
                                                             "m2_flex_up_cos",
                                                             "m2_flex_up_sin",
                                                             "m2_flex_side_cos",
                                                             "m2_flex_side_sin",
                                                             "tel_x_dT",
                                                             "tel_z_dT"};
  return kNames;
}

std::array<double, PointingTerms::kCount> PointingTerms::as_array() const {
  return {zero0_rad,
          zero1_rad,
          polar_azimuth_rad,
          polar_elevation_rad,
          non_perpendicularity_rad,
          m1_tilt_rad,
          telescope_tilt_x_rad,
          telescope_tilt_z_rad,
          m2_tilt_up_rad,
          m2_tilt_side_rad,
          m1_flex_cos_rad,
          m1_flex_sin_rad,
          m2_flex_up_cos_rad,
          m2_flex_up_sin_rad,
          m2_flex_side_cos_rad,
          m2_flex_side_sin_rad,
          telescope_thermal_x_rad_per_degc,
          telescope_thermal_z_rad_per_degc};
}

PointingTerms PointingTerms::from_array(const std::array<double, kCount>& a) {
  return {a[0], a[1],  a[2],  a[3],  a[4],  a[5],  a[6],  a[7],  a[8],
          a[9], a[10], a[11], a[12], a[13], a[14], a[15], a[16], a[17]};
}

std::string PointingTerms::brief() const {
  std::string out;
  const auto a = as_array();
  for (int i = 0; i < kCount; ++i) {
    if (a[i] == 0.0) continue;
    out += fmt::format("{}{}={:+.2f}\"", out.empty() ? "" : " ", names()[i], a[i] * kRadToArcsec);
  }
  return out.empty() ? "all terms 0" : out;
}

optics::Vector3 model_direction(const optics::Siderostat& siderostat, const PointingTerms& t,
                                const optics::SiderostatAxes& commanded, double delta_t_degc) {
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
  const double a0 = commanded.axis0.rad() + t.zero0_rad;
  const double a1 = commanded.axis1.rad() + t.zero1_rad;
  const Eigen::AngleAxisd turn0(a0, pm);
  const Eigen::AngleAxisd turn1(a1, axis1_home);
  // M2 at 45 deg on the polar axis, turning with axis0, tilted on its cell (and bending).
  const optics::Vector3 n2_home = (b0m + beam_m).normalized();
  const optics::Vector3 n2_side = n2_home.cross(upm);
  const double up2 =
      t.m2_tilt_up_rad + t.m2_flex_up_cos_rad * std::cos(a0) + t.m2_flex_up_sin_rad * std::sin(a0);
  const double side2 = t.m2_tilt_side_rad + t.m2_flex_side_cos_rad * std::cos(a0) +
                       t.m2_flex_side_sin_rad * std::sin(a0);
  const optics::Vector3 n2 = turn0 * (n2_home + up2 * upm + side2 * n2_side).normalized();
  // M1 at 45 deg on axis1, tilted sideways about (its normal x axis1), turning with both axes;
  // its other tilt is a turn about axis1, i.e. zero1.
  const optics::Vector3 n1_home = (upm - b0m).normalized();
  const optics::Vector3 side = n1_home.cross(b0m).normalized();
  const double tilt1 =
      t.m1_tilt_rad + t.m1_flex_cos_rad * std::cos(a0 + a1) + t.m1_flex_sin_rad * std::sin(a0 + a1);
  const optics::Vector3 n1 = turn0 * (turn1 * (Eigen::AngleAxisd(tilt1, side) * n1_home));
  // The ray traced back from the fixed telescope (optical axis tilted against the beam).
  const double tilt_x = t.telescope_tilt_x_rad + t.telescope_thermal_x_rad_per_degc * delta_t_degc;
  const double tilt_z = t.telescope_tilt_z_rad + t.telescope_thermal_z_rad_per_degc * delta_t_degc;
  const optics::Vector3 telescope = (beam + tilt_x * b0 + tilt_z * up).normalized();
  return reflect(reflect(-telescope, n2), n1).normalized();
}

core::Status PointingFitOptions::validate() const {
  auto bad = [](const std::string& what) {
    return core::fail(core::ErrorCode::kInvalidArgument, "pointing fit: " + what);
  };
  if (max_iterations < 1)
    return bad(fmt::format("max_iterations is {}, must be >= 1", max_iterations));
  if (!(svd_threshold > 0.0 && svd_threshold < 1.0))
    return bad(fmt::format("svd_threshold is {}, must be in (0, 1)", svd_threshold));
  if (min_samples < 1) return bad(fmt::format("min_samples is {}, must be >= 1", min_samples));
  if (!(min_spread_deg >= 0.0 && min_spread_deg <= 180.0))
    return bad(fmt::format("min_spread_deg is {}, must be in [0, 180]", min_spread_deg));
  if (!(max_term_sigma_arcsec > 0.0))
    return bad(fmt::format("max_term_sigma_arcsec is {}, must be > 0", max_term_sigma_arcsec));
  if (!(max_noise_gain > 0.0))
    return bad(fmt::format("max_noise_gain is {}, must be > 0", max_noise_gain));
  return core::ok();
}

namespace {

// Not JacobiSVD<MatrixXd>'s default preconditioner: libceres instantiates that one (its BDCSVD
// does) and, built without the sanitizers, allocates with the system malloc where an ASan build
// of Eigen uses its handmade aligned one; sharing the instantiation across the two frees memory
// the other allocated.
using Svd = Eigen::JacobiSVD<Eigen::MatrixXd, Eigen::HouseholderQRPreconditioner>;

constexpr int kP = PointingTerms::kCount;
using Terms = std::array<double, kP>;
using Use = std::array<bool, kP>;

struct Problem {
  const optics::Siderostat& siderostat;
  std::span<const PointingSample> samples;
  std::vector<optics::Vector3> solved;  // normalised
  std::vector<double> delta_t;          // from the reference temperature, deg C (0: unknown)

  Eigen::VectorXd residuals(const Terms& a) const {
    const int n = static_cast<int>(samples.size());
    Eigen::VectorXd r(3 * n);
    const PointingTerms t = PointingTerms::from_array(a);
    for (int i = 0; i < n; ++i)
      r.segment<3>(3 * i) =
          model_direction(siderostat, t, samples[i].commanded, delta_t[i]) - solved[i];
    return r;
  }
  // Columns of the used terms, central differences (truncation ~1e-14 at h = 1e-7 rad).
  Eigen::MatrixXd jacobian(const Terms& a, const Use& use) const {
    Eigen::MatrixXd j(3 * static_cast<int>(samples.size()),
                      std::count(use.begin(), use.end(), true));
    const double h = 1e-7;
    for (int k = 0, c = 0; k < kP; ++k) {
      if (!use[k]) continue;
      Terms plus = a, minus = a;
      plus[k] += h;
      minus[k] -= h;
      j.col(c++) = (residuals(plus) - residuals(minus)) / (2.0 * h);
    }
    return j;
  }
};

struct GaussNewton {
  Terms a{};
  int rank = 0;
  Eigen::MatrixXd j;  // at a, used columns
  Eigen::VectorXd r;  // at a
};

GaussNewton gauss_newton(const Problem& problem, const Use& use,
                         const PointingFitOptions& options) {
  GaussNewton g;
  const bool any = std::any_of(use.begin(), use.end(), [](bool u) { return u; });
  for (int it = 0; any && it < options.max_iterations; ++it) {
    const Eigen::VectorXd r = problem.residuals(g.a);
    const Eigen::MatrixXd j = problem.jacobian(g.a, use);
    Svd svd(j, Eigen::ComputeThinU | Eigen::ComputeThinV);
    svd.setThreshold(options.svd_threshold);
    const Eigen::VectorXd step = svd.solve(-r);
    g.rank = static_cast<int>(svd.rank());
    for (int k = 0, c = 0; k < kP; ++k)
      if (use[k]) g.a[k] += step[c++];
    if (step.size() == 0 || step.cwiseAbs().maxCoeff() < 1e-13) break;
  }
  g.r = problem.residuals(g.a);
  g.j = problem.jacobian(g.a, use);
  return g;
}

// 1-sigma of each used term for a per-coordinate scatter `sigma` (rad): sigma sqrt(diag((J^T
// J)^-1)) through the SVD; infinity for a term in a direction the samples do not see.
std::array<double, kP> term_sigmas(const Eigen::MatrixXd& j, const Use& use, double sigma,
                                   double threshold) {
  std::array<double, kP> out;
  out.fill(std::numeric_limits<double>::infinity());
  if (j.cols() == 0) return out;
  Svd svd(j, Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const Eigen::MatrixXd& v = svd.matrixV();
  for (int k = 0, c = 0; k < kP; ++k) {
    if (!use[k]) continue;
    double var = 0.0;
    for (int i = 0; i < s.size(); ++i) {
      if (s[i] <= threshold * s[0]) {
        if (std::abs(v(c, i)) > 1e-6) var = std::numeric_limits<double>::infinity();
        continue;
      }
      var += v(c, i) * v(c, i) / (s[i] * s[i]);
    }
    out[k] = sigma * std::sqrt(var);
    ++c;
  }
  return out;
}

double largest_separation_deg(const std::vector<optics::Vector3>& d) {
  double worst = 0.0;
  for (std::size_t i = 0; i < d.size(); ++i)
    for (std::size_t k = i + 1; k < d.size(); ++k)
      worst = std::max(worst, std::atan2(d[i].cross(d[k]).norm(), d[i].dot(d[k])));
  return worst * 180.0 / std::numbers::pi;
}

// The first flexure-harmonic term in as_array() order; the rest come in pairs (flexure cos and
// sin, then the thermal x and z).
constexpr int kFirstHarmonic = 10;
// The chi-square drop a harmonic pair must bring to be kept: 16 for 2 parameters (p ~ 3e-4).
constexpr double kHarmonicChi2Gain = 16.0;

struct Selected {
  Use use{};
  GaussNewton g;
  std::array<double, kP> sig{};
  double sigma = 0.0;  // rad, per coordinate
  int dof = 0;
};

// Fits the `use` terms, then drops an undetermined one while any 1-sigma exceeds
// max(max_term_sigma_arcsec, max_noise_gain x the scatter) (or no degree of freedom is left)
// and fits again.
Selected select_terms(const Problem& problem, Use use, const PointingFitOptions& options) {
  const int equations = 2 * static_cast<int>(problem.samples.size());
  const double floor_sigma = options.max_term_sigma_arcsec / kRadToArcsec;
  Selected out;
  while (true) {
    out.g = gauss_newton(problem, use, options);
    out.dof = equations - static_cast<int>(std::count(use.begin(), use.end(), true));
    // With no degree of freedom left the scatter is unknown: rank the terms at 1".
    out.sigma = out.dof > 0 ? std::sqrt(out.g.r.squaredNorm() / out.dof) : 1.0 / kRadToArcsec;
    out.sig = term_sigmas(out.g.j, use, out.sigma, options.svd_threshold);
    // Noisy samples widen every term's uncertainty alike: the limit grows with the scatter.
    const double max_sigma = std::max(floor_sigma, options.max_noise_gain * out.sigma);
    // Of the terms the data do not determine, the one whose value means least (|value| /
    // sigma) goes: a large index error with a large uncertainty is still the index error, while
    // its near-degenerate partner at 0 +- 40" is nothing. Without a degree of freedom left, the
    // least significant of all.
    int drop = -1;
    double drop_significance = std::numeric_limits<double>::infinity();
    for (int k = 0; k < kP; ++k) {
      if (!use[k] || (out.dof > 0 && out.sig[k] <= max_sigma)) continue;
      const double significance = std::isinf(out.sig[k]) ? -1.0 : std::abs(out.g.a[k]) / out.sig[k];
      if (significance <= drop_significance) {  // ties: the later term
        drop = k;
        drop_significance = significance;
      }
    }
    if (drop < 0) break;
    use[drop] = false;
  }
  out.use = use;
  return out;
}

// Mean of the samples' known temperatures; NaN when none is known.
double mean_temperature(std::span<const PointingSample> samples) {
  double sum = 0.0;
  int n = 0;
  for (const auto& s : samples)
    if (std::isfinite(s.temperature_degc)) {
      sum += s.temperature_degc;
      ++n;
    }
  return n > 0 ? sum / n : std::nan("");
}

core::Status check_samples(std::span<const PointingSample> samples,
                           const PointingFitOptions& options) {
  if (static_cast<int>(samples.size()) < options.min_samples)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("pointing fit needs at least {} samples, got {}",
                                  options.min_samples, samples.size()));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (!s.solved.allFinite() || s.solved.norm() < 1e-9 ||
        !std::isfinite(s.commanded.axis0.rad()) || !std::isfinite(s.commanded.axis1.rad()))
      return core::fail(core::ErrorCode::kInvalidArgument,
                        fmt::format("pointing sample {} is not finite", i));
  }
  return core::ok();
}

}  // namespace

core::Result<PointingFit> fit_pointing_model(const optics::Siderostat& siderostat,
                                             std::span<const PointingSample> samples,
                                             const PointingFitOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (auto st = check_samples(samples, options); !st) return tl::unexpected(st.error());
  Problem problem{siderostat, samples, {}, {}};
  for (const auto& s : samples) problem.solved.push_back(s.solved.normalized());
  const double reference_t = mean_temperature(samples);
  for (const auto& s : samples)
    problem.delta_t.push_back(std::isfinite(s.temperature_degc) && std::isfinite(reference_t)
                                  ? s.temperature_degc - reference_t
                                  : 0.0);
  if (const double spread = largest_separation_deg(problem.solved); spread < options.min_spread_deg)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("pointing samples span only {:.1f} deg of sky (at least {} "
                                  "needed to tell the terms apart)",
                                  spread, options.min_spread_deg));
  // The geometric terms first, then each flexure harmonic (a cos, sin pair) only when it
  // explains what they leave: near the degeneracy of a fixed telescope tilt with M2 turning on
  // axis0, the single cause is kept.
  Use geometric = options.use;
  for (int k = kFirstHarmonic; k < kP; ++k) geometric[k] = false;
  Selected best = select_terms(problem, geometric, options);
  // Greedy: the pair that explains most, while one explains enough; then each kept pair must
  // still earn its place next to the others.
  auto gain = [](const Selected& without, const Selected& with) {
    if (with.dof <= 0) return 0.0;
    const double s2 = with.sigma * with.sigma;
    return (without.g.r.squaredNorm() - with.g.r.squaredNorm()) / s2;
  };
  auto with_pair = [&](const Selected& from, int k, bool on) {
    Use trial = from.use;
    trial[k] = on && options.use[k];
    trial[k + 1] = on && options.use[k + 1];
    return select_terms(problem, trial, options);
  };
  for (bool added = true; added;) {
    added = false;
    std::optional<Selected> pick;
    double pick_gain = kHarmonicChi2Gain;
    for (int k = kFirstHarmonic; k + 1 < kP; k += 2) {
      if (best.use[k] || best.use[k + 1] || !(options.use[k] || options.use[k + 1])) continue;
      Selected with = with_pair(best, k, true);
      if (const double g = gain(best, with); g > pick_gain && (with.use[k] || with.use[k + 1])) {
        pick_gain = g;
        pick = std::move(with);
      }
    }
    if (pick) {
      best = std::move(*pick);
      added = true;
    }
  }
  for (int k = kFirstHarmonic; k + 1 < kP; k += 2) {
    if (!best.use[k] && !best.use[k + 1]) continue;
    Selected without = with_pair(best, k, false);
    if (gain(without, best) <= kHarmonicChi2Gain) best = std::move(without);
  }
  const Use& use = best.use;
  const GaussNewton& g = best.g;
  const std::array<double, kP>& sig = best.sig;
  const double sigma = best.sigma;
  if (std::none_of(use.begin(), use.end(), [](bool u) { return u; }))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("the {} pointing samples determine no term to within {}\"",
                                  samples.size(), options.max_term_sigma_arcsec));
  PointingFit out;
  out.terms = PointingTerms::from_array(g.a);
  out.reference_temperature_degc = reference_t;
  out.rank = g.rank;
  const int n = static_cast<int>(samples.size());
  out.rms_before_arcsec = std::sqrt(problem.residuals(Terms{}).squaredNorm() / n) * kRadToArcsec;
  out.rms_arcsec = std::sqrt(g.r.squaredNorm() / n) * kRadToArcsec;
  out.sigma_arcsec = sigma * kRadToArcsec;
  for (int i = 0; i < n; ++i)
    out.residual_arcsec.push_back(g.r.segment<3>(3 * i).norm() * kRadToArcsec);
  for (int k = 0; k < kP; ++k)
    out.report.push_back({PointingTerms::names()[k], g.a[k] * kRadToArcsec,
                          use[k] ? sig[k] * kRadToArcsec : std::numeric_limits<double>::infinity(),
                          use[k]});
  return out;
}

double delta_t_degc(const PointingFit& fit, double temperature_degc) {
  const double d = temperature_degc - fit.reference_temperature_degc;
  return std::isfinite(d) ? d : 0.0;
}

core::Result<optics::SiderostatAxes> corrected_axes(const optics::Siderostat& siderostat,
                                                    const PointingTerms& terms,
                                                    const optics::Vector3& target,
                                                    double delta_t_degc) {
  auto ideal = siderostat.axes_for(target);
  if (!ideal) return tl::unexpected(ideal.error());
  optics::SiderostatAxes a = *ideal;
  for (int it = 0; it < 20; ++it) {
    auto reached = siderostat.axes_for(model_direction(siderostat, terms, a, delta_t_degc));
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
