// lvmagp render: a simulated LVM guide-camera frame of a pointing (sim::Renderer).
//
//   lvmagp render --ra DEG --dec DEG [--pa DEG] [--parity 1|-1] [--exptime S] [--seeing ARCSEC]
//                 [--focus-offset DT] [--sky MAG_PER_ARCSEC2] [--seed N] [--noiseless]
//                 [--utc ISO] [--camera NAME] [--mag-limit MAG] [--world NAME] [--config FILE]
//                 [--lvmcam] -o FILE.fits [--truth FILE.csv]
//
// --world / --config choose the camera as built and the sky's effects as `lvmagp demo` does
// (world_cli.hpp): in `lco`, cosmic rays, satellite trails, warm columns, the flat field with the
// vignetting about the optical axis of an LVM camera name, and the nebulosity of the field.
// Stars come from the default catalog (Tycho-2 + synthetic faint stars). The FITS file is a plain
// primary HDU (uint16 ADU, or float expected ADU with --noiseless), or with --lvmcam the lvmcam
// layout (empty primary, RICE_1 'RAW', empty 'PROC'); an existing file is replaced. --truth writes
// the stars on the chip as CSV (id, x, y in FITS pixels, flux_e, mag, ra_deg, dec_deg). Prints
// one summary line. Bad arguments print one line on stderr and exit with 2; a failure to read the
// catalog or write a file exits with 1.
#include <array>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "astrometry/catalog.hpp"
#include "core/time.hpp"
#include "image/fits.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/world_cli.hpp"
#include "optics/focal_plane.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::app {
namespace {

struct RenderArgs {
  double ra_deg = 0.0;
  double dec_deg = 0.0;
  double pa_deg = 0.0;
  int parity = 1;
  double exptime_s = 5.0;
  double seeing_arcsec = 2.0;
  double focus_offset_dt = 0.0;
  double sky_mag_per_arcsec2 = sim::RenderOptions{}.sky_mag_per_arcsec2;
  std::uint64_t seed = 1;
  bool noiseless = false;
  std::string utc;
  std::string camera = sim::CameraModel{}.name;
  double mag_limit = 17.0;
  std::string world;
  std::string config;
  bool lvmcam = false;
  std::string output;
  std::string truth;
};

int bad_argument(Context& ctx, const std::string& message) {
  ctx.err << "lvmagp render: " << message << "\n";
  return 2;
}

int failure(Context& ctx, const std::string& message) {
  ctx.err << "lvmagp render: " << message << "\n";
  return 1;
}

// The checks a user can get wrong, phrased with the option names.
std::optional<std::string> check_arguments(const RenderArgs& a) {
  if (!std::isfinite(a.ra_deg) || a.ra_deg < 0.0 || a.ra_deg > 360.0)
    return fmt::format("--ra {} is outside [0, 360] deg", a.ra_deg);
  if (!std::isfinite(a.dec_deg) || std::abs(a.dec_deg) > 90.0)
    return fmt::format("--dec {} is outside [-90, 90] deg", a.dec_deg);
  if (!std::isfinite(a.pa_deg)) return fmt::format("--pa {} is not a finite angle", a.pa_deg);
  if (a.parity != 1 && a.parity != -1) return fmt::format("--parity {} must be 1 or -1", a.parity);
  if (!std::isfinite(a.exptime_s) || a.exptime_s < 0.0)
    return fmt::format("--exptime {} s is negative; it must be >= 0", a.exptime_s);
  if (!std::isfinite(a.seeing_arcsec) || a.seeing_arcsec <= 0.0)
    return fmt::format("--seeing {} arcsec must be > 0", a.seeing_arcsec);
  if (!std::isfinite(a.focus_offset_dt))
    return fmt::format("--focus-offset {} DT is not finite", a.focus_offset_dt);
  if (!std::isfinite(a.sky_mag_per_arcsec2))
    return fmt::format("--sky {} mag/arcsec^2 is not finite", a.sky_mag_per_arcsec2);
  if (a.lvmcam && a.noiseless)
    return std::string(
        "--lvmcam writes a uint16 RAW frame; it cannot be combined with --noiseless");
  if (a.output.empty()) return std::string("-o FILE.fits is required");
  return std::nullopt;
}

// The full frame's centre in the chip of an LVM camera named lvm.<tel>.agcam.<camera>; none for
// another name (the vignetting is then about the chip's centre).
std::optional<std::array<double, 2>> lvm_optical_axis(const std::string& name) {
  const std::string prefix = "lvm.", middle = ".agcam.";
  const auto at = name.find(middle);
  if (name.rfind(prefix, 0) != 0 || at == std::string::npos) return std::nullopt;
  auto placement = optics::lvm_camera_placement(name.substr(prefix.size(), at - prefix.size()),
                                                name.substr(at + middle.size()));
  if (!placement) return std::nullopt;
  const optics::FullFrame ff;
  return optics::full_frame_to_camera(*placement, ff.centre_x, ff.centre_z);
}

int run_render(const RenderArgs& a, Context& ctx) {
  if (auto problem = check_arguments(a)) return bad_argument(ctx, *problem);
  std::optional<core::Time> time;
  if (!a.utc.empty()) {
    auto t = core::Time::from_iso(a.utc, core::TimeScale::kUtc);
    if (!t) return bad_argument(ctx, "--utc: " + t.error().message);
    time = *t;
  }
  auto world = world_options(a.config, a.world);
  if (!world) return bad_argument(ctx, world.error().message);
  sim::CameraModel camera = world->camera.model;
  camera.name = a.camera;
  camera.optical_axis_px = lvm_optical_axis(a.camera);
  auto renderer = sim::Renderer::create(camera);
  if (!renderer) return bad_argument(ctx, "--camera: " + renderer.error().message);

  sim::RenderOptions options;
  options.cosmic_ray_rate_per_cm2_s = world->camera.cosmic_ray_rate_per_cm2_s;
  options.satellite_trails_per_hour = world->camera.satellite_trails_per_hour;
  options.nebula =
      sim::nebula_near({core::Angle::from_deg(a.ra_deg), core::Angle::from_deg(a.dec_deg)},
                       camera.half_diagonal_deg(), world->nebula, a.seed);
  options.exposure_s = a.exptime_s;
  options.seeing_fwhm_arcsec = a.seeing_arcsec;
  options.focus_offset_dt = a.focus_offset_dt;
  options.sky_mag_per_arcsec2 = a.sky_mag_per_arcsec2;
  options.mag_limit = a.mag_limit;
  options.noiseless = a.noiseless;
  if (auto s = options.validate(); !s) return bad_argument(ctx, s.error().message);

  auto catalog = astrometry::simulated_sky(astrometry::CatalogOptions{});
  if (!catalog) return failure(ctx, "catalog: " + catalog.error().brief());
  if (!catalog->warning.empty()) ctx.err << "lvmagp render: warning: " << catalog->warning << "\n";

  const sim::Pointing pointing{{core::Angle::from_deg(a.ra_deg), core::Angle::from_deg(a.dec_deg)},
                               core::Angle::from_deg(a.pa_deg),
                               a.parity};
  sim::Rng rng(a.seed);
  auto frame = renderer->render(*catalog->catalog, pointing, options, time, rng);
  if (!frame) {
    if (frame.error().code == core::ErrorCode::kInvalidArgument ||
        frame.error().code == core::ErrorCode::kOutOfRange)
      return bad_argument(ctx, frame.error().message);
    return failure(ctx, frame.error().brief());
  }
  frame->header.set("CATALOG", catalog->catalog->name(), "Star catalog of the simulation");
  frame->header.set("SIMSEED", static_cast<std::int64_t>(a.seed), "Noise seed of the simulation");

  core::Status written = core::ok();
  if (a.lvmcam) {
    image::Header proc;
    proc.set("CAMNAME", camera.name, "Camera name");
    written = image::write_lvmcam_fits(a.output, frame->image, frame->header, proc, true);
  } else {
    image::FitsWriteOptions fits;
    fits.overwrite = true;
    written = a.noiseless ? image::write_fits(a.output, frame->expected_adu, frame->header, fits)
                          : image::write_fits(a.output, frame->image, frame->header, fits);
  }
  if (!written) return failure(ctx, written.error().brief());

  if (!a.truth.empty()) {
    std::ofstream csv(a.truth, std::ios::binary | std::ios::trunc);
    csv << sim::truth_to_csv(frame->truth);
    csv.close();
    if (!csv) return failure(ctx, "cannot write the truth table " + a.truth);
  }
  ctx.out << fmt::format("{}: {}{}\n", a.output, frame->brief(),
                         a.truth.empty() ? "" : ", truth in " + a.truth);
  return 0;
}

}  // namespace

void add_render_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Render a simulated LVM guide-camera frame of a pointing (stars from the catalog)");
  cmd->add_option("--ra", a->ra_deg, "ICRS RA of the frame centre, degrees")->required();
  cmd->add_option("--dec", a->dec_deg, "ICRS Dec of the frame centre, degrees")->required();
  cmd->add_option("--pa", a->pa_deg, "PA of the image +y axis, degrees east of north")
      ->capture_default_str();
  cmd->add_option("--parity", a->parity, "1: east left of north (sky view); -1: mirrored")
      ->capture_default_str();
  cmd->add_option("--exptime", a->exptime_s, "exposure time, s")->capture_default_str();
  cmd->add_option("--seeing", a->seeing_arcsec, "seeing FWHM, arcsec")->capture_default_str();
  cmd->add_option("--focus-offset", a->focus_offset_dt, "focuser offset from best focus, DT")
      ->capture_default_str();
  cmd->add_option("--sky", a->sky_mag_per_arcsec2, "sky brightness, mag/arcsec^2")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "noise seed (same seed, same frame)")->capture_default_str();
  cmd->add_flag("--noiseless", a->noiseless, "expected values as float: no noise, no hot pixels");
  cmd->add_option("--utc", a->utc, "observation start, ISO 8601 UTC (proper motion, DATE-OBS)");
  cmd->add_option("--camera", a->camera, "camera name (CAMNAME; seeds the hot-pixel map)")
      ->capture_default_str();
  cmd->add_option("--mag-limit", a->mag_limit, "faintest magnitude drawn")->capture_default_str();
  cmd->add_option("--world", a->world, world_option_help());
  cmd->add_option("--config", a->config, "observatory YAML whose sim: section sets the world");
  cmd->add_flag("--lvmcam", a->lvmcam, "write the lvmcam layout (RAW + PROC extensions)");
  cmd->add_option("-o,--output", a->output, "output FITS file")->required();
  cmd->add_option("--truth", a->truth, "write the truth table of the stars on the chip (CSV)");
  cmd->callback([a, &ctx] { ctx.exit_code = run_render(*a, ctx); });
}

}  // namespace lvmagp::app
