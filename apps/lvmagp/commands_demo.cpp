// lvmagp demo: the four LVM telescopes at LCO, at once, in one process (issue 7 §6).
//
//   lvmagp demo [--out DIR] [--json] [--seed N] [--guide-minutes M] [--amqp URL]
//
// On the in-process bus and a virtual clock: a simulated observatory (sim/), one TelescopeUnit
// and one guider actor lvm.<tel>.guider per telescope, and a client that sends each guider, all
// four concurrently: focus; acquire (sci a science field, skye/skyw sky fields, spec a standard
// star on fiber P1-1); guide for M minutes (default 15). It prints a table per telescope and,
// with --out, writes DIR/demo.json (the table), DIR/replies.log (every reply on the bus) and
// DIR/<tel>/lvm.<tel>.guider_<date>.csv (the guide log). --json prints the table as JSON on
// stdout. Only this report reads the simulator's truth (true best focus, true seeing, true
// pointing during guiding); the guiders see frames and device status. --amqp is not supported
// yet (exit 2). Exit status: 0 when every telescope finished its sequence, 1 otherwise.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/codec.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "actor/json.hpp"
#include "actor/message.hpp"
#include "agp/guider_actor.hpp"
#include "agp/telescope_unit.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/solver.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/observed.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "devices/sim_drivers.hpp"
#include "lvmagp/commands.hpp"
#include "sim/observatory.hpp"
#include "sim/renderer.hpp"
#include "sim/truth.hpp"

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // GCC 12 false positive (asio frames)
#endif

namespace lvmagp::app {
namespace {

using actor::Json;

struct DemoOptions {
  std::string out;
  bool json = false;
  std::string amqp;
  std::uint64_t seed = 1;
  double guide_minutes = 15.0;
  double guide_exptime_s = 5.0;
  double focus_exptime_s = 5.0;
  std::string start = "2026-12-13T04:00:00Z";
};

core::Duration secs(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}
double seconds_between(core::TimePoint a, core::TimePoint b) {
  return std::chrono::duration<double>(b - a).count();
}
Json finite_or_null(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

struct Telescope {
  std::string name;
  std::string role;  // "science field", ...
  core::SkyPosition target;
  std::string fiber;
  std::unique_ptr<agp::TelescopeUnit> unit;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<agp::GuiderActor> guider;
  bool done = false;
  std::string error;
  Json focus = Json::object(), acquisition = Json::object(), guide = Json::object();
  bool guiding = false;
  std::vector<std::array<double, 2>> true_errors;  // sampled while guiding, arcsec
};

struct Demo {
  core::VirtualClock clock;
  actor::Executor ex;
  actor::InProcessBus bus;
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<actor::Transport> client_transport;
  std::unique_ptr<actor::Client> client;
  std::vector<Telescope> tels;
  std::ofstream log;
  explicit Demo(core::TimePoint t0) : clock(t0), ex(clock) {}
};

core::Result<core::SkyPosition> icrs_at(double az_deg, double alt_deg, core::TimePoint when) {
  auto t = core::Time::from_time_point(when);
  if (!t) return tl::unexpected(t.error());
  const core::Site site = core::lco();
  return core::observed_to_icrs(
      core::AzAlt{core::Angle::from_deg(az_deg), core::Angle::from_deg(alt_deg)}, *t, site,
      core::ObservingConditions::for_site(site));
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

// True pointing error at the IFU centre (target - true), on-sky arcsec (east, north).
std::optional<std::array<double, 2>> true_error(Demo& d, Telescope& t) {
  auto* tel = *d.obs->telescope(t.name);
  auto m = sim::TruthAccess::mount(*tel->mount, d.clock.now());
  if (!m) return std::nullopt;
  const core::SkyPosition p = m->true_j2000;
  return std::array<double, 2>{(p.ra - t.target.ra).wrap_pm180().arcsec() * t.target.dec.cos(),
                               (p.dec - t.target.dec).arcsec()};
}

asio::awaitable<actor::CommandResult> send(Demo& d, const std::string& actor_name,
                                           const std::string& cmd) {
  if (d.log) d.log << "> " << actor_name << " " << cmd << "\n";
  auto op = d.client->send_command(actor_name, cmd);
  actor::CommandResult r = co_await std::move(op);
  co_return r;
}

// The true error averaged over successive 5 s windows (what a 5 s exposure of the science
// camera sees; instantaneous samples would add the wind jitter of ~0.3" rms on sub-second scales).
asio::awaitable<void> sample_truth(Demo& d, Telescope& t) {
  constexpr int kPerWindow = 20;  // every 0.25 s
  while (t.guiding) {
    if (!t.fiber.empty()) co_return;  // the fiber's true sky position is not the boresight's
    std::array<double, 2> sum{0.0, 0.0};
    int n = 0;
    for (int i = 0; i < kPerWindow && t.guiding; ++i) {
      if (auto e = true_error(d, t)) {
        sum[0] += (*e)[0];
        sum[1] += (*e)[1];
        ++n;
      }
      auto op = actor::sleep_for(d.ex, secs(5.0 / kPerWindow));
      if (!co_await std::move(op)) co_return;
    }
    if (n == kPerWindow) t.true_errors.push_back({sum[0] / n, sum[1] / n});
  }
}

asio::awaitable<void> run_telescope(Demo& d, Telescope& t, const DemoOptions& o) {
  const std::string guider = fmt::format("lvm.{}.guider", t.name);
  auto* tel = *d.obs->telescope(t.name);
  // Point at the field first (what gort does before focusing), derotating it.
  {
    auto g = t.unit->devices().mount->goto_ra_dec_j2000(t.target);
    if (auto st = co_await std::move(g); !st) {
      t.error = "slew: " + st.error().message;
      t.done = true;
      co_return;
    }
    if (t.unit->devices().kmirror) {
      auto k = t.unit->devices().kmirror->slew_start(t.target, 0.0);
      if (auto st = co_await std::move(k); !st) {
        t.error = "kmirror: " + st.error().message;
        t.done = true;
        co_return;
      }
    }
  }
  // 1. autofocus around where the focuser stands.
  const std::string fcmd = fmt::format("focus -t {}", o.focus_exptime_s);
  actor::CommandResult f = co_await send(d, guider, fcmd);
  const double bench = d.obs->weather_at(d.clock.now()).bench_temperature_degc;
  const double true_dt = sim::TruthAccess::focuser_true_best_focus_dt(*tel->focuser, bench);
  auto scene =
      sim::TruthAccess::camera_scene(*d.obs, t.name, tel->config.cameras.front(), d.clock.now());
  const double seeing = scene ? scene->seeing_fwhm_arcsec : std::nan("");
  t.focus["true_dt"] = true_dt;
  t.focus["fwhm_min_true_arcsec"] = finite_or_null(true_fwhm_arcsec(*d.obs, 0.0, seeing));
  if (const Json* best = f.keyword("best_focus"); f.ok() && best) {
    t.focus["best_dt"] = (*best)["focus"];
    t.focus["fwhm_at_best_arcsec"] = (*best)["fwhm"];
    t.focus["r2"] = (*best)["r2"];
    t.focus["sweeps"] = (*best)["sweeps"];
    auto defocus = sim::TruthAccess::defocus_dt(*d.obs, t.name, d.clock.now());
    if (defocus)
      t.focus["fwhm_true_at_final_arcsec"] =
          finite_or_null(true_fwhm_arcsec(*d.obs, *defocus, seeing));
  } else {
    t.focus["best_dt"] = nullptr;
    t.focus["fwhm_at_best_arcsec"] = nullptr;
    t.focus["error"] = f.error_text();
  }
  // 2. acquisition.
  std::string acmd = fmt::format("acquire {:.6f} {:.6f} 0 -t {}", t.target.ra.deg(),
                                 t.target.dec.deg(), o.guide_exptime_s);
  if (!t.fiber.empty()) acmd += " --fiber " + t.fiber;
  const core::TimePoint a0 = d.clock.now();
  actor::CommandResult a = co_await send(d, guider, acmd);
  const auto& last_acq = t.guider->last_acquisition();
  t.acquisition["seconds"] = seconds_between(a0, d.clock.now());
  if (last_acq) {
    t.acquisition["iterations"] = last_acq->corrections;
    t.acquisition["seconds"] = last_acq->seconds;
    t.acquisition["initial_error_arcsec"] =
        last_acq->steps.empty() ? Json(nullptr) : Json(last_acq->steps.front().error_arcsec);
    t.acquisition["final_error_arcsec"] = last_acq->final_error_arcsec;
    t.acquisition["final_pa_error_deg"] = last_acq->final_pa_error_deg;
    t.acquisition["converged"] = last_acq->converged;
  } else {
    t.acquisition["iterations"] = nullptr;
    t.acquisition["initial_error_arcsec"] = nullptr;
    t.acquisition["final_error_arcsec"] = nullptr;
  }
  if (!a.ok()) t.acquisition["error"] = a.error_text();
  if (t.fiber.empty()) {
    if (auto e = true_error(d, t))
      t.acquisition["true_final_error_arcsec"] = std::hypot((*e)[0], (*e)[1]);
  }
  // 3. guide the exposure.
  std::string gcmd =
      fmt::format("guide {:.6f} {:.6f} 0 --no-acquire --duration {} -t {}", t.target.ra.deg(),
                  t.target.dec.deg(), o.guide_minutes * 60.0, o.guide_exptime_s);
  if (!t.fiber.empty()) gcmd += " --fiber " + t.fiber;
  t.guiding = true;
  asio::co_spawn(d.ex.io(), sample_truth(d, t), [](std::exception_ptr) {});
  actor::CommandResult g = co_await send(d, guider, gcmd);
  t.guiding = false;
  if (const Json* s = g.keyword("guide_summary"); g.ok() && s) {
    t.guide["frames"] = (*s)["iterations"];
    t.guide["measured"] = (*s)["measured"];
    t.guide["reacquisitions"] = (*s)["reacquisitions"];
    t.guide["rms_ra_arcsec"] = (*s)["rms_ra"];
    t.guide["rms_dec_arcsec"] = (*s)["rms_dec"];
    t.guide["rms_pa_deg"] = (*s)["rms_pa"];
  } else {
    t.guide["frames"] = nullptr;
    t.guide["rms_ra_arcsec"] = nullptr;
    t.guide["rms_dec_arcsec"] = nullptr;
    t.guide["rms_pa_deg"] = nullptr;
    t.guide["error"] = g.error_text();
  }
  if (!t.true_errors.empty()) {
    double sx = 0.0, sy = 0.0;
    for (const auto& e : t.true_errors) {
      sx += e[0] * e[0];
      sy += e[1] * e[1];
    }
    const double n = static_cast<double>(t.true_errors.size());
    t.guide["true_rms_ra_arcsec"] = std::sqrt(sx / n);
    t.guide["true_rms_dec_arcsec"] = std::sqrt(sy / n);
  }
  if (!f.ok() || !a.ok() || !g.ok())
    t.error = !f.ok() ? "focus: " + f.error_text()
                      : (!a.ok() ? "acquire: " + a.error_text() : "guide: " + g.error_text());
  t.done = true;
}

std::string cell(const Json& v, int decimals) {
  if (v.is_number_float()) return fmt::format("{:.{}f}", v.get<double>(), decimals);
  if (v.is_number()) return fmt::format("{}", v.get<std::int64_t>());
  if (v.is_null()) return "-";
  return v.dump();
}
Json get(const Json& o, const char* key) {
  return o.contains(key) ? o[key] : Json(nullptr);
}

void print_table(std::ostream& out, const Json& report) {
  out << fmt::format("lvmagp demo: 4 telescopes at LCO, {:.1f} s wall, {:.0f} s virtual\n",
                     report["wall_seconds"].get<double>(), report["virtual_seconds"].get<double>());
  for (const auto& [name, t] : report["telescopes"].items()) {
    out << fmt::format("\n{} ({})\n", name, t["role"].get<std::string>());
    const Json& f = t["focus"];
    out << fmt::format(
        "  focus        best {} DT (true {} DT), FWHM fit {}\" (true min {}\", true at final "
        "{}\")\n",
        cell(get(f, "best_dt"), 3), cell(get(f, "true_dt"), 3),
        cell(get(f, "fwhm_at_best_arcsec"), 2), cell(get(f, "fwhm_min_true_arcsec"), 2),
        cell(get(f, "fwhm_true_at_final_arcsec"), 2));
    const Json& a = t["acquisition"];
    out << fmt::format("  acquisition  {} corrections in {} s, error {}\" -> {}\" (true {}\")\n",
                       cell(get(a, "iterations"), 0), cell(get(a, "seconds"), 1),
                       cell(get(a, "initial_error_arcsec"), 1),
                       cell(get(a, "final_error_arcsec"), 3),
                       cell(get(a, "true_final_error_arcsec"), 3));
    const Json& g = t["guide"];
    out << fmt::format(
        "  guide        {} frames, RMS RA {}\" Dec {}\" PA {} deg (true RMS RA {}\" Dec {}\")\n",
        cell(get(g, "frames"), 0), cell(get(g, "rms_ra_arcsec"), 3),
        cell(get(g, "rms_dec_arcsec"), 3), cell(get(g, "rms_pa_deg"), 4),
        cell(get(g, "true_rms_ra_arcsec"), 3), cell(get(g, "true_rms_dec_arcsec"), 3));
    if (t.contains("error")) out << "  error        " << t["error"].get<std::string>() << "\n";
  }
}

int run_demo(const DemoOptions& o, Context& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();  // the report's wall time (app layer)
  if (!o.amqp.empty()) {
    ctx.err << "lvmagp demo: --amqp is not supported yet (the demo runs on the in-process bus)\n";
    return 2;
  }
  if (!(o.guide_minutes > 0.0) || !(o.guide_exptime_s > 0.0) || !(o.focus_exptime_s > 0.0)) {
    ctx.err << "lvmagp demo: --guide-minutes and the exposure times must be > 0\n";
    return 2;
  }
  auto start = core::Time::from_iso(o.start);
  if (!start) {
    ctx.err << "lvmagp demo: --start: " << start.error().message << "\n";
    return 2;
  }
  auto t0 = start->to_time_point();
  if (!t0) {
    ctx.err << "lvmagp demo: --start: " << t0.error().message << "\n";
    return 2;
  }
  Demo d(*t0);
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) {
      ctx.err << "lvmagp demo: cannot create " << o.out << ": " << ec.message() << "\n";
      return 2;
    }
    d.log.open(std::filesystem::path(o.out) / "replies.log");
  }
  auto cat = astrometry::SyntheticCatalog::create({});
  if (!cat) {
    ctx.err << "lvmagp demo: catalog: " << cat.error().message << "\n";
    return 1;
  }
  d.catalog = *cat;
  sim::SimulatedObservatoryOptions so;
  so.seed = o.seed;
  auto obs =
      sim::SimulatedObservatory::create(core::default_observatory_config(), so, d.clock, d.catalog);
  if (!obs) {
    ctx.err << "lvmagp demo: observatory: " << obs.error().message << "\n";
    return 1;
  }
  d.obs = std::move(*obs);
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, d.catalog);
  if (!solver) {
    ctx.err << "lvmagp demo: solver: " << solver.error().message << "\n";
    return 1;
  }
  // Targets 30 s after the start: sci a science field, skye/skyw sky fields, spec the brightest
  // star (a "standard") near its pointing, on fiber P1-1.
  struct Plan {
    const char* name;
    const char* role;
    double az, alt;
  };
  const Plan plans[] = {{"sci", "science field", 150.0, 65.0},
                        {"skye", "sky field east", 80.0, 50.0},
                        {"skyw", "sky field west", 280.0, 50.0},
                        {"spec", "standard star on P1-1", 210.0, 60.0}};
  for (const Plan& p : plans) {
    Telescope t;
    t.name = p.name;
    t.role = p.role;
    auto target = icrs_at(p.az, p.alt, *t0 + secs(30));
    if (!target) {
      ctx.err << "lvmagp demo: target: " << target.error().message << "\n";
      return 1;
    }
    t.target = *target;
    if (t.name == "spec") {
      astrometry::ConeQuery q{target->ra.deg(), target->dec.deg(), 1.0, 9.0};
      auto stars = d.catalog->cone(q);
      if (stars && !stars->empty()) {
        auto best = std::min_element(stars->begin(), stars->end(),
                                     [](const auto& a, const auto& b) { return a.mag < b.mag; });
        t.target = core::SkyPosition{core::Angle::from_deg(best->ra_deg),
                                     core::Angle::from_deg(best->dec_deg)};
      }
      t.fiber = "P1-1";
    }
    auto devs = devices::make_sim_devices(*d.obs, d.ex, t.name);
    if (!devs) {
      ctx.err << "lvmagp demo: devices: " << devs.error().message << "\n";
      return 1;
    }
    auto unit =
        agp::TelescopeUnit::create(std::move(*devs), d.obs->config(), d.ex, *solver, d.catalog);
    if (!unit) {
      ctx.err << "lvmagp demo: " << t.name << ": " << unit.error().message << "\n";
      return 1;
    }
    t.unit = std::move(*unit);
    t.transport = d.bus.connect("lvm." + t.name + ".guider");
    agp::GuiderActorOptions go;
    if (!o.out.empty()) go.products_dir = (std::filesystem::path(o.out) / t.name).string();
    auto g = agp::GuiderActor::create(*t.unit, *t.transport, go);
    if (!g) {
      ctx.err << "lvmagp demo: " << t.name << ": " << g.error().message << "\n";
      return 1;
    }
    t.guider = std::move(*g);
    d.tels.push_back(std::move(t));
  }
  d.client_transport = d.bus.connect("lvmagp.demo");
  actor::ClientOptions co;
  co.name = "lvmagp.demo";
  co.seed = o.seed;
  auto client = actor::Client::create(co, *d.client_transport, d.ex);
  if (!client) {
    ctx.err << "lvmagp demo: client: " << client.error().message << "\n";
    return 1;
  }
  d.client = std::move(*client);
  if (d.log) {
    d.client->set_reply_listener([&d](const actor::Reply& r) {
      d.log << r.sender << " " << actor::to_char(r.code) << " " << actor::dump_json(r.keywords)
            << "\n";
    });
  }
  bool started = false;
  std::string start_error;
  asio::co_spawn(
      d.ex.io(),
      [&]() -> asio::awaitable<void> {
        for (auto& t : d.tels) {
          auto op = t.guider->start();
          if (auto st = co_await std::move(op); !st) {
            start_error = st.error().message;
            co_return;
          }
        }
        auto op = d.client->start();
        if (auto st = co_await std::move(op); !st) {
          start_error = st.error().message;
          co_return;
        }
        started = true;
        for (auto& t : d.tels)
          asio::co_spawn(d.ex.io(), run_telescope(d, t, o), [](std::exception_ptr) {});
      },
      [](std::exception_ptr) {});
  // Discrete-event time, a virtual second at a time (the K-mirror trajectories never end).
  const core::TimePoint limit = *t0 + secs(o.guide_minutes * 60.0 + 3600.0);
  auto all_done = [&] {
    for (const auto& t : d.tels)
      if (!t.done) return false;
    return true;
  };
  while (d.clock.now() < limit) {
    d.ex.run_virtual(d.clock, d.clock.now() + secs(1.0));
    if (!start_error.empty() || (started && all_done())) break;
  }
  if (!start_error.empty()) {
    ctx.err << "lvmagp demo: " << start_error << "\n";
    return 1;
  }
  Json report;
  report["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  report["virtual_seconds"] = seconds_between(*t0, d.clock.now());
  report["seed"] = o.seed;
  report["guide_minutes"] = o.guide_minutes;
  Json tels = Json::object();
  bool ok = true;
  for (auto& t : d.tels) {
    Json j{{"role", t.role},
           {"target", Json{{"ra", t.target.ra.deg()}, {"dec", t.target.dec.deg()}}},
           {"focus", t.focus},
           {"acquisition", t.acquisition},
           {"guide", t.guide}};
    if (!t.fiber.empty()) j["fiber"] = t.fiber;
    if (!t.done) t.error = "did not finish within the time limit";
    if (!t.error.empty()) {
      j["error"] = t.error;
      ok = false;
    }
    tels[t.name] = j;
  }
  report["telescopes"] = tels;
  if (o.json)
    ctx.out << report.dump(2) << "\n";
  else
    print_table(ctx.out, report);
  if (!o.out.empty()) {
    std::ofstream jf(std::filesystem::path(o.out) / "demo.json");
    jf << report.dump(2) << "\n";
  }
  return ok ? 0 : 1;
}

}  // namespace

void add_demo_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Autofocus, acquisition and guiding on the four simulated LVM telescopes at once");
  cmd->add_option("--out", o->out, "directory for demo.json, replies.log and guide logs");
  cmd->add_flag("--json", o->json, "print the table as JSON");
  cmd->add_option("--amqp", o->amqp, "run against RabbitMQ (not supported yet)");
  cmd->add_option("--seed", o->seed, "simulation seed")->capture_default_str();
  cmd->add_option("--guide-minutes", o->guide_minutes, "length of the guided exposure, min")
      ->capture_default_str();
  cmd->add_option("--guide-exptime", o->guide_exptime_s, "guide exposure, s")
      ->capture_default_str();
  cmd->add_option("--focus-exptime", o->focus_exptime_s, "focus sweep exposure, s")
      ->capture_default_str();
  cmd->add_option("--start", o->start, "UTC start of the simulated night (ISO)")
      ->capture_default_str();
  cmd->callback([o, &ctx] { ctx.exit_code = run_demo(*o, ctx); });
}

}  // namespace lvmagp::app
