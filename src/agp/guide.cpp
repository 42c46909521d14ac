// agp/guide.cpp: the guide loop (Reqs. 10, 12, 13) in its two modes.
//
// full: per camera, the frame's stars are matched to the catalog through that camera's previous
// WCS (astrometry tracking mode), all matches go to the full frame and control::solve_guide fits
// translation, rotation and scale against the reference WCS (target at the reference pixel, the
// wanted PA); PIDs per axis turn the errors into mount offsets and K-mirror adjustments; above
// revert_threshold_arcsec the loop re-acquires. paper: three registered stars per camera are
// re-found in search boxes, a frame whose fluxes changed by > 30 % is rejected, the triangle
// centroid's shift (> 0.3 px) is corrected through Eqs. 1-2. In both, stars lost (too few
// matches, flux check failed) pause the corrections until the field is identified again.
#include <cmath>

#include <fmt/format.h>

#include "agp/unit_impl.hpp"
#include "astrometry/fit_tan.hpp"
#include "control/drift.hpp"
#include "control/guide_solution.hpp"
#include "control/offsets.hpp"
#include "control/pid.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

namespace {

struct Registered {
  int camera = -1;
  std::vector<control::GuideStar> stars;  // camera pixels
};

// The brightest star of `stars` inside the box of side `box_px` around (x, y); nullopt if none.
std::optional<control::GuideStar> find_in_box(std::span<const astrometry::ImageStar> stars,
                                              double x, double y, double box_px) {
  std::optional<control::GuideStar> best;
  for (const auto& s : stars) {
    if (std::abs(s.x_px - x) > 0.5 * box_px || std::abs(s.y_px - y) > 0.5 * box_px) continue;
    if (!best || s.flux > best->flux_adu) best = control::GuideStar{s.x_px, s.y_px, s.flux};
  }
  return best;
}

// The 3 brightest stars with no other star within `isolation_px` (paper: 5 FWHM).
std::vector<control::GuideStar> register_stars(std::span<const astrometry::ImageStar> stars, int n,
                                               double isolation_px, int width, int height,
                                               double edge_px) {
  std::vector<control::GuideStar> out;
  for (const auto& s : stars) {
    if (s.x_px < edge_px || s.y_px < edge_px || s.x_px > width - edge_px ||
        s.y_px > height - edge_px)
      continue;
    bool isolated = true;
    for (const auto& o : stars) {
      if (&o == &s) continue;
      if (std::hypot(o.x_px - s.x_px, o.y_px - s.y_px) < isolation_px) {
        isolated = false;
        break;
      }
    }
    if (!isolated) continue;
    out.push_back({s.x_px, s.y_px, s.flux});
    if (static_cast<int>(out.size()) == n) break;
  }
  return out;
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

}  // namespace

UnitImpl::CameraMatches track_camera(const TelescopeUnit& unit, const UnitImpl& impl,
                                     const devices::Frame& frame, int index,
                                     const astrometry::Wcs& previous,
                                     const astrometry::TrackingReference* reference) {
  UnitImpl::CameraMatches cm;
  cm.index = index;
  cm.solution.camera = frame.camera;
  cm.solution.frame_number = frame.frame_number;
  auto st = impl.detect(unit.calibrated(frame), unit.mask(frame.camera), &cm.solution.n_stars);
  if (st) cm.stars = std::move(*st);
  if (reference == nullptr) return cm;
  if (cm.stars.size() < 4) {
    cm.solution.reason = fmt::format("{} stars", cm.stars.size());
    return cm;
  }
  auto so = impl.solve_options(impl.placements[index]);
  auto r = astrometry::track(*reference, previous, cm.stars, so);
  if (r)
    impl.take(cm, std::move(*r));
  else
    cm.solution.reason = r.error().message;
  return cm;
}

core::Result<control::GuideSolution> fit_guide(const UnitImpl& impl,
                                               std::span<const UnitImpl::CameraMatches> cams,
                                               const astrometry::Wcs& reference_wcs,
                                               std::array<double, 2> ref,
                                               const control::GuideSolution* last_full,
                                               int* n_pairs, bool* rotation_fitted) {
  std::vector<control::StarPair> pairs;
  int n_cameras = 0;
  for (const auto& c : cams) {
    if (!c.solution.solved) continue;
    ++n_cameras;
    const auto& p = impl.placements[c.index];
    std::vector<control::PixelPosition> meas;
    std::vector<core::SkyPosition> cat;
    for (const auto& m : c.matches) {
      auto ff = optics::camera_to_full_frame(p, m.x_px, m.y_px);
      meas.push_back({ff[0], ff[1]});
      cat.push_back({core::Angle::from_deg(m.ra_deg), core::Angle::from_deg(m.dec_deg)});
    }
    auto pr = control::pairs_from_catalog(meas, cat, reference_wcs);
    if (pr) pairs.insert(pairs.end(), pr->begin(), pr->end());
  }
  if (n_pairs) *n_pairs = static_cast<int>(pairs.size());
  // One camera of two: translation only, the rotation and scale held at the last two-camera
  // fit's. Its stars sit ~0.5 deg off the guide pixel, where a rotation or scale change about it
  // looks like a translation, and its own orientation differs from the two-camera field's by the
  // differential refraction's shear (up to ~0.02 deg at 35 deg altitude): fitting them moved
  // the guided pixel by ~0.6", holding the reference's by ~0.3" (skye, one camera for 80 s).
  control::GuideSolutionOptions options;
  const bool fit_rotation = n_cameras >= 2 || impl.placements.size() < 2;
  if (rotation_fitted) *rotation_fitted = fit_rotation;
  if (!fit_rotation) {
    options.fit_rotation = false;
    options.fit_scale = false;
    options.min_stars = 1;
    if (last_full) {
      options.held_rotation = last_full->rotation;
      options.held_scale = last_full->scale;
    }
  }
  return control::solve_guide(pairs, reference_wcs, ref[0], ref[1], options);
}

asio::awaitable<core::Result<GuideSummary>> guide_sequence(TelescopeUnit& unit, UnitImpl& impl,
                                                           GuideRequest req) {
  if (auto s = req.validate(); !s) co_return tl::unexpected(s.error());
  auto ref_r = reference_pixel_for(impl, req.reference_pixel, req.fiber);
  if (!ref_r) co_return tl::unexpected(ref_r.error());
  std::array<double, 2> ref = *ref_r;
  devices::Mount& mount = *impl.devices.mount;
  const core::TimePoint t_start = impl.executor.now();
  const std::size_t n_cam = impl.placements.size();

  GuideSummary summary;
  std::vector<double> err_ra, err_dec, err_pa;
  control::GuidePidOptions pid_opts;
  control::Pid pid_ra(pid_opts.axis0), pid_dec(pid_opts.axis1), pid_rot(pid_opts.rotation);
  core::SkyPosition target = req.target;
  double wanted_pa = req.pa_deg;

  // Per camera: the last WCS (tracking), its catalog reference.
  std::vector<std::optional<astrometry::Wcs>> cam_wcs(n_cam);
  std::vector<std::optional<astrometry::TrackingReference>> cam_ref(n_cam);
  std::optional<astrometry::Wcs> reference_wcs;  // full frame: target at ref, wanted PA
  std::vector<Registered> registered;            // paper mode
  // Paper mode: target - pointing when the stars were registered (the acquisition leaves up to
  // its tolerance, 1"); the triangles then measure the motion since, so the sum is the error.
  std::array<double, 2> registration_error{0.0, 0.0};
  control::ImageOrientation ff_orientation;  // paper mode: full-frame orientation
  // Feed-forward of the unguided drift (LVM: ~0.1-0.3"/s, linear over minutes), exponentially
  // smoothed, so each correction leads it by one frame cycle.
  control::DriftEstimator drift(control::DriftOptions{0.3, 0.5});
  bool need_acquire = req.acquire;
  bool have_reference = false;
  double exptime = req.exptime_s;
  core::TimePoint last_correction{};
  // When the last K-mirror correction turns the field (kKMirrorSettleS after it was sent): a frame
  // exposed before that still sees the old PA error, and correcting it again would overshoot.
  core::TimePoint pa_settled_at{};
  // The last fit on every camera against the current reference (its rotation and scale are held
  // while a camera is missing).
  std::optional<control::GuideSolution> last_full_fit;

  // The catalog stars a solved camera is tracked against (nullopt if none).
  auto tracking_reference =
      [&](const UnitImpl::CameraMatches& c) -> std::optional<astrometry::TrackingReference> {
    auto so = impl.solve_options(impl.placements[c.index]);
    auto tr = astrometry::make_tracking_reference(*impl.catalog, *c.wcs, so,
                                                  impl.options.catalog_mag_limit);
    if (!tr) return std::nullopt;
    return std::move(*tr);
  };

  auto make_reference = [&](const FieldSolution& f) -> bool {
    // Reference WCS: the target at the reference pixel, the wanted PA with a K-mirror (else the
    // measured one: spec's field turns and only translation is guided), the measured scale.
    const double pa = impl.devices.kmirror ? wanted_pa : f.pa_deg;
    auto w = astrometry::Wcs::from_pointing(target, ref[0], ref[1], f.scale_arcsec_per_px,
                                            core::Angle::from_deg(pa), f.parity);
    if (!w) return false;
    reference_wcs = std::move(*w);
    ff_orientation.scale_arcsec_per_px = f.scale_arcsec_per_px;
    ff_orientation.pa = core::Angle::from_deg(f.pa_deg);
    ff_orientation.parity = f.parity;
    return true;
  };

  for (std::uint64_t iter = 1;; ++iter) {
    if (auto s = unit.check_stop(); !s) {
      summary.end_reason = "stopped";
      break;
    }
    if (impl.stop_soft) {
      summary.end_reason = "stopped";
      break;
    }
    if (req.max_iterations > 0 && iter > static_cast<std::uint64_t>(req.max_iterations)) {
      summary.end_reason = "max iterations";
      break;
    }
    if (req.duration_s > 0 &&
        std::chrono::duration<double>(impl.executor.now() - t_start).count() >= req.duration_s) {
      summary.end_reason = "duration";
      break;
    }
    // Requests made while guiding.
    if (impl.pending_pixel) {
      ref = *impl.pending_pixel;
      impl.pending_pixel.reset();
      need_acquire = true;  // lvmguider: a new guide pixel reverts to acquisition
    }
    while (!impl.pending_offsets.empty()) {
      const GuideOffset o = impl.pending_offsets.front();
      impl.pending_offsets.pop_front();
      // A sky offset moves the target (the field moves by -offset on the frame); a pixel offset
      // moves the reference pixel; a PA offset the wanted PA.
      astrometry::TangentPlane tp(target.ra.deg(), target.dec.deg());
      double ra = 0, dec = 0;
      tp.plane_to_sky(o.ra_arcsec / 3600.0, o.dec_arcsec / 3600.0, ra, dec);
      target = {core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
      ref[0] += o.dx_px;
      ref[1] += o.dy_px;
      wanted_pa += o.pa_arcsec / 3600.0;
      have_reference = false;
      need_acquire = true;
    }

    if (need_acquire) {
      unit.set_status_bits(kAcquiring | (summary.iterations > 0 ? kDrifting : 0u), kGuiding);
      AcquireRequest ar;
      ar.target = target;
      ar.pa_deg = wanted_pa;
      ar.exptime_s = exptime;
      ar.reference_pixel = ref;
      ar.fiber = req.reference_pixel ? std::string() : req.fiber;
      ar.slew = summary.iterations == 0 && req.acquire && summary.reacquisitions == 0;
      ar.offset_axes = req.offset_axes;
      if (!ar.slew) {
        // Re-acquisition while guiding: back inside the guide loop's reach, quickly (the guide
        // loop then holds position and PA).
        ar.tolerance_arcsec = 0.5 * req.revert_threshold_arcsec;
        ar.pa_tolerance_deg = 10.0 * ar.pa_tolerance_deg;
        ar.max_iterations = 2;
      }
      auto a = acquire_sequence(unit, impl, ar);
      auto acq = co_await std::move(a);
      if (!acq) {
        if (acq.error().code == ErrorCode::kCancelled) {
          summary.end_reason = "stopped";
          break;
        }
        co_return tl::unexpected(acq.error());
      }
      if (summary.iterations > 0) ++summary.reacquisitions;
      // The acquisition's offsets are not in the bookkeeping; its drift velocity is the best
      // guess until the guide frames measure one.
      drift.forget_measurement();
      if (acq->drift_arcsec_per_s) drift.set_velocity(*acq->drift_arcsec_per_s);
      need_acquire = false;
      have_reference = false;
      pid_ra.reset();
      pid_dec.reset();
      pid_rot.reset();
      unit.set_status_bits(kGuiding, kAcquiring | kDrifting);
    }
    unit.set_status_bits(kGuiding, 0);

    GuideIteration gi;
    gi.iteration = iter;
    bool reference_frame = false;  // this frame set the reference
    gi.mode = req.mode;
    auto exp = unit.expose_all({exptime, devices::ImageType::kObject});
    auto frames = co_await std::move(exp);
    if (auto s = unit.check_stop(); !s) {
      summary.end_reason = "stopped";
      break;
    }
    unit.set_status_bits(kProcessing, 0);
    std::vector<UnitImpl::CameraMatches> cams;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (!frames[i]) {
        gi.failed_cameras.push_back(impl.placements[i].camera);
        gi.note +=
            fmt::format("camera {}: {}; ", impl.placements[i].camera, frames[i].error().message);
        continue;
      }
      const devices::Frame& f = *frames[i];
      if (gi.time == core::TimePoint{}) gi.time = f.start;
      UnitImpl::CameraMatches cm;
      // A camera without a tracking reference (not solved on the reference frame) is solved
      // afresh until it is, then tracked: it was dropped for good, and one camera half a degree
      // off axis extrapolates the centre with its own field distortion (0.4" in the demo).
      const bool untracked = req.mode == GuideMode::kFull && !cam_ref[i];
      if (!have_reference || !cam_wcs[i] || untracked) {
        cm = impl.solve_camera(f, unit.calibrated(f), unit.mask(f.camera));
      } else {
        const astrometry::TrackingReference* tr =
            req.mode == GuideMode::kFull && cam_ref[i] ? &*cam_ref[i] : nullptr;
        cm = track_camera(unit, impl, f, static_cast<int>(i), *cam_wcs[i], tr);
      }
      cams.push_back(std::move(cm));
    }

    if (!have_reference) {
      // First frame after an acquisition: the reference and the per-camera tracking state.
      FieldSolution f = impl.combine(cams, ref, gi.time);
      gi.field = f;
      if (f.solved && make_reference(f)) {
        registered.clear();
        last_full_fit.reset();
        registration_error = sky_error_arcsec(target, f.pointing);
        for (auto& c : cams) {
          if (!c.solution.solved || !c.wcs) continue;
          cam_wcs[c.index] = c.wcs;
          cam_ref[c.index] = tracking_reference(c);
          if (req.mode == GuideMode::kPaper) {
            const auto& p = impl.placements[c.index];
            const double fwhm = impl.options.find_stars.daofind.fwhm_px;
            Registered reg;
            reg.camera = c.index;
            reg.stars = register_stars(c.stars, impl.config.thresholds.guide_star_count,
                                       impl.config.thresholds.isolation_fwhm * fwhm, p.width_px,
                                       p.height_px, impl.config.thresholds.edge_margin_px);
            if (!reg.stars.empty()) registered.push_back(std::move(reg));
          }
        }
        have_reference = true;
        gi.note += "reference set; ";
      } else {
        gi.note += "field not solved: " + f.reason + "; ";
        exptime = std::min(exptime * 1.5, req.max_exptime_s);
      }
      if (!have_reference) {
        gi.status = unit.status();
        summary.iterations = iter;
        unit.set_status_bits(0, kProcessing);
        if (impl.iteration_cb) impl.iteration_cb(gi);
        continue;
      }
      reference_frame = true;
    }

    // --- measure ---
    double e_ra = 0, e_dec = 0, e_pa = 0;
    bool measured = false;
    if (reference_frame) {
      // The reference frame's own solve: corrected at once (the next frame would find the drift
      // of a whole cycle more).
      measured = true;
      e_ra = registration_error[0];
      e_dec = registration_error[1];
    } else if (req.mode == GuideMode::kFull) {
      for (auto& c : cams) {
        gi.field.cameras.push_back(c.solution);
        if (!c.solution.solved) continue;
        cam_wcs[c.index] = c.wcs;
        if (!cam_ref[c.index] && c.wcs) cam_ref[c.index] = tracking_reference(c);
      }
      int n_pairs = 0;
      bool rotation_fitted = true;
      auto sol = fit_guide(impl, cams, *reference_wcs, ref,
                           last_full_fit ? &*last_full_fit : nullptr, &n_pairs, &rotation_fitted);
      if (n_pairs >= 6) {
        if (sol) {
          measured = true;
          // Errors as target - measured (the correction's sign). One camera measures no PA.
          e_ra = -sol->ra_error_arcsec;
          e_dec = -sol->dec_error_arcsec;
          e_pa = rotation_fitted ? sol->pa_error.deg() : 0.0;
          if (rotation_fitted) last_full_fit = *sol;
          gi.scale_arcsec_per_px = reference_wcs->scale_arcsec_per_px() / sol->scale;
          gi.field.solved = true;
          gi.field.pointing = sol->measured_pointing;
          gi.field.pa_deg = core::Angle::from_deg(reference_wcs->position_angle().deg() + e_pa)
                                .wrap_0_360()
                                .deg();
          gi.field.n_matched = sol->n_used;
          gi.field.rms_arcsec = sol->rms_arcsec;
          gi.field.scale_arcsec_per_px = gi.scale_arcsec_per_px;
        } else {
          gi.note += "guide fit: " + sol.error().message + "; ";
        }
      } else {
        gi.note += fmt::format("stars lost ({} matched): corrections paused; ", n_pairs);
        for (auto& c : cams)
          if (!c.solution.solved && !c.solution.reason.empty())
            gi.note += c.solution.camera + ": " + c.solution.reason + "; ";
      }
    } else {
      // paper mode: registered stars, re-found in boxes, triangle centroid per camera.
      double sx = 0, sz = 0;
      int n_ok = 0;
      for (const auto& reg : registered) {
        const UnitImpl::CameraMatches* c = nullptr;
        for (const auto& cm : cams)
          if (cm.index == reg.camera) c = &cm;
        if (c == nullptr) continue;
        std::vector<control::GuideStar> cur;
        for (const auto& s : reg.stars) {
          auto f = find_in_box(c->stars, s.x_px, s.y_px, impl.config.thresholds.search_box_px);
          if (!f) break;
          cur.push_back(*f);
        }
        if (cur.size() != reg.stars.size()) continue;
        control::PaperGuideOptions po;
        po.max_flux_change = impl.config.thresholds.max_flux_change_fraction;
        po.correction_threshold_px = impl.config.thresholds.min_correction_px;
        po.search_box_px = impl.config.thresholds.search_box_px;
        auto step = control::paper_guide_step(reg.stars, cur, po);
        if (!step || !step->flux_ok) continue;
        // Camera pixel shift -> full-frame shift (rotation of the placement).
        const auto& p = impl.placements[reg.camera];
        auto a = optics::camera_to_full_frame(p, 0.0, 0.0);
        auto b = optics::camera_to_full_frame(p, step->dx_px, step->dy_px);
        sx += b[0] - a[0];
        sz += b[1] - a[1];
        ++n_ok;
      }
      if (n_ok > 0) {
        sx /= n_ok;
        sz /= n_ok;
        // The stars moved by (sx, sz): the pointing moved by minus their sky vector (Note 2).
        auto d = control::pixel_to_sky_offset({sx, sz}, ff_orientation);
        if (d) {
          measured = true;
          // target - pointing = the registration's error + the star motion's sky vector.
          e_ra = registration_error[0] + d->ra_arcsec;
          e_dec = registration_error[1] + d->dec_arcsec;
          if (std::hypot(e_ra, e_dec) / ff_orientation.scale_arcsec_per_px <=
              impl.config.thresholds.min_correction_px) {
            gi.note += "below the correction threshold; ";
          }
        }
      } else {
        gi.note += "stars lost or flux changed: corrections paused; ";
      }
    }
    unit.set_status_bits(0, kProcessing);
    gi.measured = measured;
    gi.error_ra_arcsec = e_ra;
    gi.error_dec_arcsec = e_dec;
    gi.error_pa_deg = e_pa;
    if (measured) {
      unit.set_status_bits(0, kPaused);
      err_ra.push_back(e_ra);
      err_dec.push_back(e_dec);
      if (req.mode == GuideMode::kFull && !reference_frame) err_pa.push_back(e_pa);
      ++summary.measured;
    } else {
      unit.set_status_bits(kPaused, 0);
      if (req.mode == GuideMode::kFull && cams.empty()) {
        // every camera failed: nothing to do but wait for them
      }
    }

    // --- drift ---
    const core::TimePoint mid = gi.time + std::chrono::duration_cast<core::Duration>(
                                              std::chrono::duration<double>(0.5 * exptime));
    // The error expected at the next frame's middle (one frame cycle on) without a correction.
    double p_ra = e_ra, p_dec = e_dec;
    if (measured) {
      const auto last_mid = drift.last_measured_at();
      const double cycle_s = last_mid ? std::chrono::duration<double>(mid - *last_mid).count() : 0;
      drift.measured(mid, e_ra, e_dec);
      // The next frame's middle: a cycle on, or (no cycle yet) after the offset's second of
      // settling and half an exposure.
      const core::TimePoint next_mid =
          cycle_s > 0.5 ? mid + actor::seconds(cycle_s)
                        : impl.executor.now() + actor::seconds(1.0 + 0.5 * exptime);
      const auto p = drift.predict(next_mid);
      p_ra = p[0];
      p_dec = p[1];
    }

    // --- correct ---
    const double e_tot = std::hypot(e_ra, e_dec);
    if (measured && req.mode == GuideMode::kFull && e_tot > req.revert_threshold_arcsec) {
      gi.note += fmt::format("error {:.2f}\" exceeds {:.1f}\": reverting to acquisition; ", e_tot,
                             req.revert_threshold_arcsec);
      need_acquire = true;
    } else if (measured && req.apply_corrections && impl.corrections) {
      const bool paper_small = req.mode == GuideMode::kPaper &&
                               std::hypot(e_ra, e_dec) / ff_orientation.scale_arcsec_per_px <=
                                   impl.config.thresholds.min_correction_px;
      const double dt = last_correction == core::TimePoint{}
                            ? 0.0
                            : std::chrono::duration<double>(gi.time - last_correction).count();
      if (!paper_small) {
        auto cra = pid_ra.update(p_ra, dt);
        auto cdec = pid_dec.update(p_dec, dt);
        if (cra && cdec) {
          unit.set_status_bits(kCorrecting, 0);
          devices::MountOffset mo;
          mo.axis_error_arcsec = 1.0;  // lvmguider offset.axis_error
          mo.timeout_s = impl.options.guide_offset_timeout_s;
          core::Status os =
              fill_mount_offset(impl, req.offset_axes, gi.time, target, *cra, *cdec, mo);
          if (os) {
            auto off = mount.offset(mo);
            os = co_await std::move(off);
          }
          if (os) {
            gi.corrected = true;
            gi.correction_ra_arcsec = *cra;
            gi.correction_dec_arcsec = *cdec;
            drift.corrected(*cra, *cdec);
            gi.correction_axis0_arcsec = mo.axis0_arcsec;
            gi.correction_axis1_arcsec = mo.axis1_arcsec;
          } else {
            gi.note += "mount offset: " + os.error().message + "; ";
          }
          last_correction = gi.time;
        }
      }
      if (req.mode == GuideMode::kFull && impl.devices.kmirror &&
          std::abs(e_pa) > req.pa_deadband_deg && gi.time >= pa_settled_at) {
        auto crot = pid_rot.update(e_pa, dt);
        if (crot) {
          auto adj = correct_kmirror_pa(impl, target, *crot);
          auto as = co_await std::move(adj);
          if (as) {
            gi.correction_pa_deg = *as;
            pa_settled_at = impl.executor.now() + actor::seconds(kKMirrorSettleS);
          } else {
            gi.note += "K-mirror: " + as.error().message + "; ";
          }
        }
      }
      unit.set_status_bits(0, kCorrecting);
    }
    gi.status = unit.status();
    summary.iterations = iter;
    if (impl.iteration_cb) impl.iteration_cb(gi);
  }
  summary.rms_ra_arcsec = rms(err_ra);
  summary.rms_dec_arcsec = rms(err_dec);
  summary.rms_pa_deg = rms(err_pa);
  unit.set_status_bits(0, kGuiding | kPaused | kStopping);
  co_return summary;
}

asio::awaitable<core::Result<GuideSummary>> TelescopeUnit::guide(GuideRequest request) {
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  auto guard = begin_sequence(request.acquire ? kAcquiring : kGuiding);
  if (!guard) co_return tl::unexpected(guard.error());
  auto body = guide_sequence(*this, *impl_, std::move(request));
  auto r = co_await run_cancellable(std::move(body));
  if (!r && r.error().code != ErrorCode::kCancelled && r.error().code != ErrorCode::kOutOfRange &&
      r.error().code != ErrorCode::kInvalidArgument && r.error().code != ErrorCode::kNotFound)
    guard->fail();
  co_return r;
}

}  // namespace lvmagp::agp
