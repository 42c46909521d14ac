// The simulator's truth for the `lvmagp demo` report, and lvm.sim, the actor that serves it from
// `lvmagp sim --truth-actor` (apps/lvmagp/demo_truth.hpp). Only the report reads it.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "actor/actor.hpp"
#include "actor/command_context.hpp"
#include "actor/parser.hpp"
#include "lvmagp/demo_truth.hpp"
#include "sim/renderer.hpp"
#include "sim/truth.hpp"

namespace lvmagp::app::demo_truth {
namespace {

using actor::Json;

Json finite_or_null(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

// FWHM (arcsec) of the simulator's true PSF (Moffat seeing * defocus disc) at a defocus.
double true_fwhm_arcsec(const sim::SimulatedObservatory& obs, double defocus_dt,
                        double seeing_arcsec) {
  auto renderer = sim::Renderer::create(obs.options().camera.model);
  if (!renderer) return std::nan("");
  sim::RenderOptions ro;
  ro.seeing_fwhm_arcsec = seeing_arcsec;
  ro.moffat_beta = obs.options().camera.moffat_beta;
  ro.focus_offset_dt = defocus_dt;
  auto psf = renderer->psf_for(ro);
  if (!psf) return std::nan("");
  double peak = 0.0, last = 0.0;
  for (double r = 0.0; r < psf->radius_px(); r += 0.002) peak = std::max(peak, psf->profile(r));
  for (double r = 0.0; r < psf->radius_px(); r += 0.002)
    if (psf->profile(r) >= 0.5 * peak) last = r;
  return 2.0 * last * obs.options().camera.model.plate_scale_arcsec_per_px();
}

struct TruthState {
  sim::SimulatedObservatory* obs;
  actor::Executor* ex;
  double speed;
  std::string catalog;
};

}  // namespace

core::Result<Json> focus(sim::SimulatedObservatory& obs, std::string_view tel, core::TimePoint t) {
  auto ts = obs.telescope(tel);
  if (!ts) return tl::unexpected(ts.error());
  const double bench = obs.weather_at(t).bench_temperature_degc;
  const double true_dt = sim::TruthAccess::focuser_true_best_focus_dt(*(*ts)->focuser, bench);
  auto scene = sim::TruthAccess::camera_scene(obs, tel, (*ts)->config.cameras.front(), t);
  const double seeing = scene ? scene->seeing_fwhm_arcsec : std::nan("");
  auto defocus = sim::TruthAccess::defocus_dt(obs, tel, t);
  Json j{{"telescope", std::string(tel)},
         {"true_dt", true_dt},
         {"defocus_dt", defocus ? finite_or_null(*defocus) : Json(nullptr)},
         {"seeing_arcsec", finite_or_null(seeing)},
         {"fwhm_min_true_arcsec", finite_or_null(true_fwhm_arcsec(obs, 0.0, seeing))},
         {"fwhm_true_at_final_arcsec",
          defocus ? finite_or_null(true_fwhm_arcsec(obs, *defocus, seeing)) : Json(nullptr)}};
  return j;
}

core::Result<core::SkyPosition> pointing(sim::SimulatedObservatory& obs, std::string_view tel,
                                         core::TimePoint t) {
  return sim::TruthAccess::sky_pointing(obs, tel, t);
}

core::Result<std::unique_ptr<instruments::InstrumentActor>> make_truth_actor(
    sim::SimulatedObservatory& obs, double speed, std::string catalog, actor::Transport& transport,
    actor::Executor& executor) {
  auto s = std::make_shared<TruthState>(TruthState{&obs, &executor, speed, std::move(catalog)});
  std::vector<actor::CommandDef> cmds;
  cmds.push_back(actor::make_sync_command(
      "clock", "The simulated time (POSIX ns), the clock speed, the catalog and the world.", {},
      [s](actor::CommandContext& c) {
        const auto ns = s->ex->now().time_since_epoch().count();
        c.finish(Json{{"sim_clock",
                       {{"time_unix_ns", static_cast<std::int64_t>(ns)},
                        {"speed", s->speed},
                        {"pid", static_cast<std::int64_t>(getpid())},
                        {"catalog", s->catalog},
                        {"world", s->obs->options().world}}}});
      }));
  cmds.push_back(actor::make_sync_command(
      "pointing", "Where the beam of TELESCOPE really points (ICRS deg).",
      {actor::argument("TELESCOPE")}, [s](actor::CommandContext& c) {
        const std::string tel = c.param("telescope").get<std::string>();
        auto p = pointing(*s->obs, tel, s->ex->now());
        if (!p) {
          c.fail(p.error().message);
          return;
        }
        c.finish(Json{{"pointing",
                       {{"telescope", tel}, {"ra_deg", p->ra.deg()}, {"dec_deg", p->dec.deg()}}}});
      }));
  cmds.push_back(
      actor::make_sync_command("focus", "The true focus of TELESCOPE now (DT, arcsec).",
                               {actor::argument("TELESCOPE")}, [s](actor::CommandContext& c) {
                                 const std::string tel = c.param("telescope").get<std::string>();
                                 auto f = focus(*s->obs, tel, s->ex->now());
                                 if (!f) {
                                   c.fail(f.error().message);
                                   return;
                                 }
                                 c.finish(Json{{"focus_truth", *f}});
                               }));
  Json schema{{"$schema", "http://json-schema.org/draft-07/schema#"},
              {"type", "object"},
              {"properties",
               {{"sim_clock", {{"type", "object"}}},
                {"pointing", {{"type", "object"}}},
                {"focus_truth", {{"type", "object"}}}}},
              {"additionalProperties", true}};
  auto a = instruments::make_actor(kTruthActor, instruments::kInstrumentsVersion, std::move(schema),
                                   std::move(cmds), transport, executor);
  if (!a) return tl::unexpected(a.error());
  return std::make_unique<instruments::InstrumentActor>(std::move(*a), s);
}

}  // namespace lvmagp::app::demo_truth
