// lvmagp demo: the four LVM telescopes at LCO, at once, in one process (issue 7 §6).
//
//   lvmagp demo [--out DIR] [--json] [--seed N] [--guide-minutes M] [--telescopes LIST]
//               [--config FILE] [--world ideal|lco] [--amqp URL [--speed X] [--no-spawn]]
//               [--array N [--threads K]]
//
// On the in-process bus and a virtual clock: a simulated observatory (sim/), one TelescopeUnit
// and one guider actor lvm.<tel>.guider per telescope, and a client that sends each guider, all
// four concurrently: focus; acquire (sci a science field, skye/skyw sky fields, spec a standard
// star on fiber P1-1); guide for M minutes (default 15). It prints a table per telescope and,
// with --out, writes DIR/demo.json (the table), DIR/replies.log (every reply on the bus) and
// DIR/<tel>/lvm.<tel>.guider_<date>.csv (the guide log). --json prints the table as JSON on
// stdout. --config FILE is the observatory YAML (core::load_observatory_config; default LVM at
// LCO) of the simulator and the units, also passed to a spawned `lvmagp sim`; every telescope of
// --telescopes must be in it. --world NAME and the file's `sim:` section choose the simulated
// instrument as built (apps/lvmagp/world_cli.hpp, docs/simulation.md; default ideal); a bad one
// exits 2 before anything starts, and the report names the world (top level and per telescope,
// "world"). Only this report reads the simulator's truth (true best focus, true
// seeing, true pointing during guiding); the guiders see frames and device status. The guiders
// solve with the simulated sky as a survey lists it (sim/sky_export.hpp), read back from a
// Gaia-style FITS table (DIR/sky_export.fits with --out), or with the config's `catalogs:` when it
// names its own.
//
// --amqp URL runs the same units and guider actors in this process against the instrument
// actors of `lvmagp sim` on RabbitMQ, through the device proxies (devices/proxy_devices.hpp):
// - the demo spawns `lvmagp sim --amqp URL --telescopes LIST --speed X --start START --seed N
//   --catalog synthetic --truth-actor --data-dir W/frames [--config FILE] [--world NAME]`
//   (this executable, /proc/self/exe) as
//   a child process (W = DIR/sim with --out, else a temporary directory removed at the end;
//   its output in W/sim.log). It dies with the demo (PR_SET_PDEATHSIG) and is ended by
//   SIGTERM, then SIGKILL. --no-spawn attaches to a `lvmagp sim --truth-actor` already running
//   on the broker (default config, shared file system for the frames; its speed, catalog and
//   world are used).
// - Clock: both processes run a core::ScaledClock at speed X (default 10; at 10 the sim's seven
//   cameras and the four guiders use about one of two cores). The demo asks lvm.sim `clock` for
//   the simulated time and starts its own ScaledClock there (plus X times half the round trip),
//   so the two agree to X * (round-trip asymmetry), well under a millisecond of real time.
// - Truth: the sim process owns it; the report asks lvm.sim (`focus TEL`, `pointing TEL`,
//   apps/lvmagp/demo_truth.hpp). No unit, proxy or guider talks to lvm.sim.
// - Frames: the agcam actors write FITS files the camera proxies read; the demo deletes those
//   older than 20 s of real time (a 15-minute run would otherwise leave ~1300 frames).
// Table, demo.json and --json are as in-process ("transport": "amqp"; virtual_seconds is the
// simulated time). No broker URL or no broker: exit 4 (as `lvmagp send`); the sim child exiting
// early: its status and log tail, exit 1.
// --array N runs N telescopes of the sci kind instead (apps/lvmagp/demo_array.hpp), shared among
// --threads threads, each its own virtual clock, bus, simulator and guiders; the report adds an
// "array" block (CPU per telescope per guide frame, the telescopes that keeps at one frame per
// exposure, the true guide RMS per kind of field). In-process only, without --faults or --out.
// Exit status: 0 when every telescope finished its sequence, 1 otherwise, 2 bad arguments.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <time.h>
#include <unistd.h>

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
#include "astrometry/catalog_spec.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/solver.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/observed.hpp"
#include "core/percentile.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "devices/proxy_devices.hpp"
#include "lvmagp/actor_cli.hpp"
#include "lvmagp/child_process.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/demo_array.hpp"
#include "lvmagp/demo_truth.hpp"
#include "lvmagp/sky_catalog.hpp"
#include "lvmagp/web_host.hpp"
#include "lvmagp/world_cli.hpp"
#include "sim/observatory.hpp"
#include "sim/sky_export.hpp"
#include "sim/truth.hpp"
#include "sim_devices/faults.hpp"
#include "sim_devices/observatory_actors.hpp"
#include "sim_devices/sim_drivers.hpp"
#include "view/observatory_view.hpp"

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
  double speed = 10.0;  // --amqp: simulated seconds per real second
  bool no_spawn = false;
  std::vector<std::string> telescopes = {"sci", "skye", "skyw", "spec"};
  std::string config;  // observatory YAML; empty: core::default_observatory_config()
  std::string world;   // --world; empty: the config's sim.world, else ideal
  std::uint64_t seed = 1;
  double guide_minutes = 15.0;
  double guide_exptime_s = 5.0;
  double focus_exptime_s = 5.0;
  // Tighter than the paper's 1": a 5' first offset lands 0.3-0.8" off (the mount's offset
  // accuracy), which 1" would accept; 0.2" (issue 7's goal) is at the wind's floor for a 5 s
  // exposure, and spec's fiber P1-1, 0.4 deg from its one camera, missed it 5 times running.
  double acquire_tolerance_arcsec = 0.3;
  std::string start = "2026-12-13T04:00:00Z";
  std::string web;          // --web HOST:PORT: the operator's page, in-process at --speed
  std::string faults;       // --faults FILE (sim_devices/faults.hpp), in-process only
  int array = 0;            // --array N: N telescopes of the sci kind instead of LVM's four
  int threads = 0;          // --threads K (--array): 0 = one per core
  std::string write_array;  // --write-array DIR (--array): the array's config and targets only
};

// The in-process run's time limit, s: the guide and an hour for everything before it.
double demo_limit_s(const DemoOptions& o) {
  return o.guide_minutes * 60.0 + 3600.0;
}

core::Duration secs(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}
double seconds_between(core::TimePoint a, core::TimePoint b) {
  return std::chrono::duration<double>(b - a).count();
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
  std::string ifu_error;  // a failed IFU registration (the run goes on, on the believed pixel)
  Json focus = Json::object(), acquisition = Json::object(), guide = Json::object();
  // The true error (true - target, east/north arcsec) every 0.25 s from the acquisition to the
  // end of the guide, averaged afterwards over what an exposure saw.
  bool sampling = false;
  sim::TruthSamples truth_samples;
  bool guiding = false;  // while its `guide` command runs
};

struct Demo {
  std::unique_ptr<core::Clock> clock;  // VirtualClock in-process, ScaledClock with --amqp
  actor::Executor ex;
  actor::InProcessBus bus;
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;  // in-process only (else the truth is lvm.sim's)
  core::ObservatoryConfig config;
  std::string world;  // the simulated world's preset name (sim::world_preset), for the report
  std::unique_ptr<actor::Transport> client_transport;
  std::unique_ptr<actor::Client> client;
  std::vector<Telescope> tels;
  std::ofstream log;
  view::ObservatoryView view;  // every reply, for the PHD2 guide logs and plots under --out
  std::shared_ptr<sim_devices::FaultSchedule> faults;  // --faults
  std::map<std::string, bool> measured;  // per telescope: its guider's last frame was measured
  explicit Demo(std::unique_ptr<core::Clock> c) : clock(std::move(c)), ex(*clock) {}
  core::TimePoint now() const { return clock->now(); }
};

core::Result<core::SkyPosition> icrs_at(double az_deg, double alt_deg, core::TimePoint when) {
  auto t = core::Time::from_time_point(when);
  if (!t) return tl::unexpected(t.error());
  const core::Site site = core::lco();
  return core::observed_to_icrs(
      core::AzAlt{core::Angle::from_deg(az_deg), core::Angle::from_deg(alt_deg)}, *t, site,
      core::ObservingConditions::for_site(site));
}

// A truth query to lvm.sim (--amqp): the keyword `key` of its `:` reply, or nullopt.
asio::awaitable<std::optional<Json>> ask_truth(Demo& d, std::string cmd, const char* key) {
  actor::SendOptions so;
  so.time_limit_s = 30.0;
  auto op = d.client->send_command(demo_truth::kTruthActor, cmd, std::move(so));
  actor::CommandResult r = co_await std::move(op);
  const Json* k = r.keyword(key);
  if (!r.ok() || k == nullptr) co_return std::nullopt;
  co_return *k;
}

// The simulator's true focus now (demo_truth::focus's keys), in-process or from lvm.sim.
asio::awaitable<Json> focus_truth(Demo& d, const Telescope& t) {
  if (d.obs) {
    auto f = demo_truth::focus(*d.obs, t.name, d.now());
    co_return f ? *f : Json::object();
  }
  auto op = ask_truth(d, "focus " + t.name, "focus_truth");
  auto f = co_await std::move(op);
  co_return f ? *f : Json::object();
}

// True pointing error at the IFU centre (true - target), on-sky arcsec (east, north).
asio::awaitable<std::optional<std::array<double, 2>>> true_error(Demo& d, Telescope& t) {
  std::optional<core::SkyPosition> p;
  if (d.obs) {
    if (auto m = demo_truth::pointing(*d.obs, t.name, d.now())) p = *m;
  } else {
    auto op = ask_truth(d, "pointing " + t.name, "pointing");
    auto j = co_await std::move(op);
    if (j && (*j)["ra_deg"].is_number() && (*j)["dec_deg"].is_number())
      p = core::SkyPosition{core::Angle::from_deg((*j)["ra_deg"].get<double>()),
                            core::Angle::from_deg((*j)["dec_deg"].get<double>())};
  }
  if (!p) co_return std::nullopt;
  co_return sim::pointing_error_arcsec(*p, t.target);
}

Json get(const Json& o, const char* key) {
  return o.is_object() && o.contains(key) ? o[key] : Json(nullptr);
}

asio::awaitable<actor::CommandResult> send(Demo& d, const std::string& actor_name,
                                           const std::string& cmd) {
  if (d.log) d.log << "> " << actor_name << " " << cmd << "\n";
  auto op = d.client->send_command(actor_name, cmd);
  actor::CommandResult r = co_await std::move(op);
  co_return r;
}

constexpr double kTruthSampleS = 0.25;

// Samples the true error while t.sampling (the fiber's true sky position is not the boresight's:
// no truth on spec). Instantaneous samples carry the wind jitter, ~0.3" rms on sub-second
// scales, so they are only ever reported as means over an exposure.
asio::awaitable<void> sample_truth(Demo& d, Telescope& t) {
  if (!t.fiber.empty()) co_return;
  while (t.sampling) {
    const core::TimePoint now = d.now();
    auto te = true_error(d, t);
    if (auto e = co_await std::move(te)) t.truth_samples.emplace_back(now, *e);
    auto op = actor::sleep_for(d.ex, secs(kTruthSampleS));
    if (!co_await std::move(op)) co_return;
  }
}

// The mean true error over [t0, t0 + length_s], when its samples span the window to within 20 %
// at either end. Over RabbitMQ each lvm.sim query also costs its round trip, so the samples come
// less often than every kTruthSampleS (at speed 10 a count-based 80 % rule lost whole windows).
std::optional<std::array<double, 2>> mean_truth(const Telescope& t, core::TimePoint t0,
                                                double length_s) {
  const sim::WindowMean w = sim::window_mean(t.truth_samples, t0, length_s);
  const core::Duration slack = secs(0.2 * length_s);
  if (w.count < 3 || w.first - t0 > slack || t0 + secs(length_s) - w.last > slack)
    return std::nullopt;
  return w.mean;
}

asio::awaitable<void> run_telescope(Demo& d, Telescope& t, const DemoOptions& o) {
  const std::string guider = fmt::format("lvm.{}.guider", t.name);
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
  auto ftop = focus_truth(d, t);
  const Json truth = co_await std::move(ftop);
  t.focus["true_dt"] = get(truth, "true_dt");
  t.focus["fwhm_min_true_arcsec"] = get(truth, "fwhm_min_true_arcsec");
  if (const Json* best = f.keyword("best_focus"); f.ok() && best) {
    t.focus["best_dt"] = (*best)["focus"];
    t.focus["fwhm_at_best_arcsec"] = (*best)["fwhm"];
    t.focus["r2"] = (*best)["r2"];
    t.focus["sweeps"] = (*best)["sweeps"];
    if (!get(truth, "fwhm_true_at_final_arcsec").is_null())
      t.focus["fwhm_true_at_final_arcsec"] = truth["fwhm_true_at_final_arcsec"];
  } else {
    t.focus["best_dt"] = nullptr;
    t.focus["fwhm_at_best_arcsec"] = nullptr;
    t.focus["error"] = f.error_text();
  }
  // 1b. Where the instrument is not the believed one, the IFU is registered with its own light
  // on a bright star near the field (agp/ifu_calibration.hpp) before the target is put on it.
  if (d.world != "ideal" && t.unit->devices().spectrograph) {
    const std::string ccmd = fmt::format("calibrate-ifu {:.6f} {:.6f} -t {}", t.target.ra.deg(),
                                         t.target.dec.deg(), o.guide_exptime_s);
    actor::CommandResult cal = co_await send(d, guider, ccmd);
    if (const Json* k = cal.keyword("ifu_calibration"); cal.ok() && k) {
      t.acquisition["ifu_calibration"] = *k;
    } else {
      // The acquisition goes on, on the believed pixel, which may be arcseconds off: reported.
      t.acquisition["ifu_calibration"] = Json{{"error", cal.error_text()}};
      t.ifu_error = cal.error_text();
    }
  }
  // 2. acquisition.
  std::string acmd = fmt::format("acquire {:.6f} {:.6f} 0 -t {} --tolerance {}", t.target.ra.deg(),
                                 t.target.dec.deg(), o.guide_exptime_s, o.acquire_tolerance_arcsec);
  if (!t.fiber.empty()) acmd += " --fiber " + t.fiber;
  const core::TimePoint a0 = d.now();
  t.sampling = true;
  asio::co_spawn(d.ex.io(), sample_truth(d, t), [](std::exception_ptr) {});
  actor::CommandResult a = co_await send(d, guider, acmd);
  const auto& last_acq = t.guider->last_acquisition();
  t.acquisition["seconds"] = seconds_between(a0, d.now());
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
  // The truth over the last acquisition exposure (the one its final error was solved from).
  if (last_acq && !last_acq->steps.empty())
    if (auto e = mean_truth(t, last_acq->steps.back().field.time, o.guide_exptime_s))
      t.acquisition["true_final_error_arcsec"] = std::hypot((*e)[0], (*e)[1]);
  // 3. guide the exposure.
  std::string gcmd =
      fmt::format("guide {:.6f} {:.6f} 0 --no-acquire --duration {} -t {}", t.target.ra.deg(),
                  t.target.dec.deg(), o.guide_minutes * 60.0, o.guide_exptime_s);
  if (!t.fiber.empty()) gcmd += " --fiber " + t.fiber;
  const core::TimePoint g0 = d.now();
  t.guiding = true;
  actor::CommandResult g = co_await send(d, guider, gcmd);
  t.guiding = false;
  t.sampling = false;
  if (const Json* s = g.keyword("guide_summary"); g.ok() && s) {
    t.guide["frames"] = (*s)["iterations"];
    t.guide["measured"] = (*s)["measured"];
    t.guide["reacquisitions"] = (*s)["reacquisitions"];
    t.guide["rms_ra_arcsec"] = (*s)["rms_ra"];
    t.guide["rms_dec_arcsec"] = (*s)["rms_dec"];
    t.guide["rms_pa_deg"] = (*s)["rms_pa"];
    t.guide["uncorrected_seconds"] = (*s)["seconds_not_guiding"];
    t.guide["clouded_frames"] = s->value("clouded_frames", Json(0));
  } else {
    t.guide["frames"] = nullptr;
    t.guide["rms_ra_arcsec"] = nullptr;
    t.guide["rms_dec_arcsec"] = nullptr;
    t.guide["rms_pa_deg"] = nullptr;
    t.guide["error"] = g.error_text();
  }
  // The guide's truth: the mean over successive 5 s windows (what a 5 s exposure of the science
  // camera sees), their RMS.
  // Also the longest run of windows more than 2" off (lvmguider's revert threshold): how long the
  // telescope stayed lost before a re-acquisition or a reported failure.
  double sx = 0.0, sy = 0.0;
  int windows = 0, off_run = 0, longest_off = 0;
  for (core::TimePoint w = g0; w + secs(5.0) <= d.now(); w += secs(5.0))
    if (auto e = mean_truth(t, w, 5.0)) {
      sx += (*e)[0] * (*e)[0];
      sy += (*e)[1] * (*e)[1];
      ++windows;
      off_run = std::hypot((*e)[0], (*e)[1]) > 2.0 ? off_run + 1 : 0;
      longest_off = std::max(longest_off, off_run);
    }
  if (windows > 0) {
    t.guide["true_rms_ra_arcsec"] = std::sqrt(sx / windows);
    t.guide["true_rms_dec_arcsec"] = std::sqrt(sy / windows);
    t.guide["true_longest_over_2arcsec_s"] = 5.0 * longest_off;
  }
  if (!f.ok() || !a.ok() || !g.ok())
    t.error = !f.ok() ? "focus: " + f.error_text()
                      : (!a.ok() ? "acquire: " + a.error_text() : "guide: " + g.error_text());
  else if (!t.ifu_error.empty())
    t.error = "calibrate-ifu: " + t.ifu_error;
  t.done = true;
}

std::string cell(const Json& v, int decimals) {
  if (v.is_number_float()) return fmt::format("{:.{}f}", v.get<double>(), decimals);
  if (v.is_number()) return fmt::format("{}", v.get<std::int64_t>());
  if (v.is_null()) return "-";
  return v.dump();
}

void print_table(std::ostream& out, const Json& report) {
  out << fmt::format(
      "lvmagp demo: {} telescopes at LCO{}, world {}, {:.1f} s wall, {:.0f} s "
      "virtual\n",
      report["telescopes"].size(), report.value("transport", "") == "amqp" ? " over RabbitMQ" : "",
      report.value("world", ""), report["wall_seconds"].get<double>(),
      report["virtual_seconds"].get<double>());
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

// Targets 30 s after t0: sci a science field, skye/skyw sky fields, spec the brightest star (a
// "standard") near its pointing, on fiber P1-1.
struct Plan {
  const char* name;
  const char* role;
  double az, alt;
};
constexpr Plan kPlans[] = {{"sci", "science field", 150.0, 65.0},
                           {"skye", "sky field east", 80.0, 50.0},
                           {"skyw", "sky field west", 280.0, 50.0},
                           {"spec", "standard star on P1-1", 210.0, 60.0}};

// A telescope's part in the run and its field (ICRS).
struct TargetPlan {
  std::string name, role;
  core::SkyPosition target;
};

// The LVM telescopes of --telescopes, each at its plan's az/alt 30 s after t0 (spec's standard
// star is then the brightest star near it, from the guider's catalog).
core::Result<std::vector<TargetPlan>> lvm_plans(const DemoOptions& o, core::TimePoint t0) {
  std::vector<TargetPlan> out;
  for (const Plan& p : kPlans) {
    if (std::find(o.telescopes.begin(), o.telescopes.end(), p.name) == o.telescopes.end()) continue;
    auto target = icrs_at(p.az, p.alt, t0 + secs(30));
    if (!target) return tl::unexpected(target.error());
    out.push_back({p.name, p.role, *target});
  }
  return out;
}

using DevicesFor = std::function<core::Result<devices::TelescopeDevices>(const std::string& tel)>;
using ConnectFor =
    std::function<core::Result<std::unique_ptr<actor::Transport>>(const std::string& name)>;

core::Status fail_with(const std::string& what, const core::Error& e) {
  return core::fail(e.code, what + e.message);
}

// The demo's client, then per chosen telescope its target, unit (over `devices_for`) and guider
// actor (on a connection from `connect`); d.catalog and d.config are set.
core::Status setup_telescopes(Demo& d, const DemoOptions& o, const std::vector<TargetPlan>& plans,
                              const DevicesFor& devices_for, const ConnectFor& connect) {
  auto ct = connect("lvmagp.demo");
  if (!ct) return fail_with("client: ", ct.error());
  d.client_transport = std::move(*ct);
  actor::ClientOptions co;
  co.name = "lvmagp.demo";
  co.seed = o.seed;
  auto client = actor::Client::create(co, *d.client_transport, d.ex);
  if (!client) return fail_with("client: ", client.error());
  d.client = std::move(*client);
  if (!o.out.empty() || d.faults) {
    d.client->set_reply_listener([&d, keep = !o.out.empty()](const actor::Reply& r) {
      if (r.sender == demo_truth::kTruthActor) return;  // the report's own questions
      // A fault has been recovered from when its telescope's guider corrects a measured frame
      // again (not a feed-forward under clouds): measured_pointing comes before the correction.
      if (d.faults)
        if (auto who = view::split_actor(r.sender); who && who->second == "guider") {
          if (const auto mp = r.keywords.find("measured_pointing"); mp != r.keywords.end())
            d.measured[who->first] = mp->value("measured", false);
          if (r.keywords.contains("correction_applied") && d.measured[who->first])
            d.faults->guide_offset(who->first, d.now());
        }
      if (!keep) return;
      d.view.ingest(r);
      if (d.log)
        d.log << r.sender << " " << actor::to_char(r.code) << " " << actor::dump_json(r.keywords)
              << "\n";
    });
  }
  std::vector<astrometry::ConeQuery> cones;
  for (const TargetPlan& p : plans)
    cones.push_back({p.target.ra.deg(), p.target.dec.deg(), kSkyExportRadiusDeg, 17.0});
  auto catalogs = guider_catalogs(*d.catalog, cones, o.seed, o.out, d.config);
  if (!catalogs) return fail_with("catalog: ", catalogs.error());
  const std::shared_ptr<const astrometry::Catalog> catalog = catalogs->front();
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, *catalogs);
  if (!solver) return fail_with("solver: ", solver.error());
  for (const TargetPlan& p : plans) {
    Telescope t;
    t.name = p.name;
    t.role = p.role;
    t.target = p.target;
    if (t.name == "spec") {
      astrometry::ConeQuery q{p.target.ra.deg(), p.target.dec.deg(), 1.0, 9.0};
      auto stars = catalog->cone(q);
      if (stars && !stars->empty()) {
        auto best = std::min_element(stars->begin(), stars->end(),
                                     [](const auto& a, const auto& b) { return a.mag < b.mag; });
        t.target = core::SkyPosition{core::Angle::from_deg(best->ra_deg),
                                     core::Angle::from_deg(best->dec_deg)};
      }
      t.fiber = "P1-1";
    }
    auto devs = devices_for(t.name);
    if (!devs) return fail_with("devices: ", devs.error());
    auto unit = agp::TelescopeUnit::create(std::move(*devs), d.config, d.ex, *solver, catalog);
    if (!unit) return fail_with(t.name + ": ", unit.error());
    t.unit = std::move(*unit);
    auto gt = connect("lvm." + t.name + ".guider");
    if (!gt) return fail_with(t.name + ": ", gt.error());
    t.transport = std::move(*gt);
    agp::GuiderActorOptions go;
    if (!o.out.empty()) go.products_dir = (std::filesystem::path(o.out) / t.name).string();
    auto g = agp::GuiderActor::create(*t.unit, *t.transport, go);
    if (!g) return fail_with(t.name + ": ", g.error());
    t.guider = std::move(*g);
    d.tels.push_back(std::move(t));
  }
  if (d.tels.empty()) return core::fail(core::ErrorCode::kInvalidArgument, "--telescopes: none");
  return core::ok();
}

// The LVM telescopes of --telescopes (lvm_plans).
core::Status setup_telescopes(Demo& d, const DemoOptions& o, core::TimePoint t0,
                              const DevicesFor& devices_for, const ConnectFor& connect) {
  auto plans = lvm_plans(o, t0);
  if (!plans) return fail_with("target: ", plans.error());
  return setup_telescopes(d, o, *plans, devices_for, connect);
}

// Starts the guiders and the client, then every telescope's sequence.
asio::awaitable<void> start_all(Demo& d, const DemoOptions& o, bool& started,
                                std::string& start_error) {
  for (auto& t : d.tels) {
    auto op = t.guider->start();
    if (auto st = co_await std::move(op); !st) {
      start_error = t.name + " guider: " + st.error().message;
      co_return;
    }
  }
  auto op = d.client->start();
  if (auto st = co_await std::move(op); !st) {
    start_error = "client: " + st.error().message;
    co_return;
  }
  started = true;
  for (auto& t : d.tels)
    asio::co_spawn(d.ex.io(), run_telescope(d, t, o), [](std::exception_ptr) {});
}

bool all_done(const Demo& d) {
  for (const auto& t : d.tels)
    if (!t.done) return false;
  return true;
}

// What each injected fault did: its times, the frames it cost, and the commands of its telescope
// (all of them for the site's) left without a final reply at the end.
Json faults_report(const Demo& d) {
  Json out = Json::array();
  for (const sim_devices::FaultRecord& r : d.faults->records()) {
    auto opt = [](const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); };
    int unanswered = 0;
    for (const auto& t : d.tels)
      if (r.concerns(t.name) && !t.done) ++unanswered;
    out.push_back(Json{{"kind", std::string(sim_devices::to_string(r.fault.kind))},
                       {"target", r.fault.target},
                       {"at_s", r.fault.at_s},
                       {"duration_s", r.fault.duration_s},
                       {"detected_after_s", opt(r.detected_after_s)},
                       {"recovered_after_s", opt(r.recovered_after_s)},
                       {"frames_lost", r.frames_lost},
                       {"commands_unanswered", unanswered},
                       {"mount_limit_violations", r.mount_limit_violations}});
  }
  return out;
}

// The report (table or JSON on ctx.out, DIR/demo.json); the exit status.
// One telescope's part of the report; a failure says where it happened ("focus: ...",
// "guide: ...") and sets one flag.
Json telescope_report(const Demo& d, Telescope& t) {
  Json j{
      {"role", t.role},   {"target", Json{{"ra", t.target.ra.deg()}, {"dec", t.target.dec.deg()}}},
      {"focus", t.focus}, {"acquisition", t.acquisition},
      {"guide", t.guide}, {"world", d.world}};
  if (!t.fiber.empty()) j["fiber"] = t.fiber;
  if (!t.done && t.error.empty()) t.error = "did not finish within the time limit";
  j["failed"] = !t.error.empty();
  if (!t.error.empty()) j["error"] = t.error;
  return j;
}

int report(Demo& d, const DemoOptions& o, Context& ctx, std::chrono::steady_clock::time_point wall0,
           core::TimePoint t0) {
  Json report;
  report["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  report["virtual_seconds"] = seconds_between(t0, d.now());
  report["seed"] = o.seed;
  report["world"] = d.world;
  report["guide_minutes"] = o.guide_minutes;
  report["transport"] = o.amqp.empty() ? "in-process" : "amqp";
  if (!o.amqp.empty()) report["speed"] = o.speed;
  Json tels = Json::object();
  bool ok = true;
  for (auto& t : d.tels) {
    tels[t.name] = telescope_report(d, t);
    ok = ok && !tels[t.name]["failed"].get<bool>();
  }
  report["telescopes"] = tels;
  if (d.faults) report["faults"] = faults_report(d);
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

// Under --out, per telescope: the PHD2 guide log and the SVG plots of what the replies said.
void write_products(const Demo& d, const DemoOptions& o, Context& ctx) {
  if (o.out.empty()) return;
  ViewProductOptions po;
  for (const auto& t : d.tels)
    po.scale_arcsec_per_px[t.name] = t.unit->telescope_config().plate_scale_arcsec_per_px;
  po.exposure_s = o.guide_exptime_s;
  write_view_products(d.view, o.out, po, ctx.err);
}

// --- --amqp: the same units and guiders against `lvmagp sim` on RabbitMQ -------------------

// The observatory of --config (LVM at LCO without one), or nullopt after saying why on `err`.
std::optional<core::ObservatoryConfig> demo_config(const DemoOptions& o, std::ostream& err) {
  auto c = core::load_observatory_config_or_default(o.config);
  if (!c) {
    err << "lvmagp demo: --config: " << c.error().message << "\n";
    return std::nullopt;
  }
  return *c;
}

// True when every name has a plan here and is a telescope of `config`; else says which on `err`.
bool known_telescopes(const std::vector<std::string>& names, const core::ObservatoryConfig& config,
                      std::ostream& err) {
  for (const std::string& name : names) {
    if (std::none_of(std::begin(kPlans), std::end(kPlans),
                     [&](const Plan& p) { return name == p.name; })) {
      err << "lvmagp demo: --telescopes: unknown telescope '" << name
          << "' (sci, skye, skyw, spec)\n";
      return false;
    }
    if (config.telescopes.find(name) == config.telescopes.end()) {
      err << "lvmagp demo: --telescopes: '" << name << "' is not in the observatory config\n";
      return false;
    }
  }
  return !names.empty();
}

std::string log_tail(const std::filesystem::path& p, std::size_t lines) {
  std::ifstream in(p);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i)
    out += "  " + all[i] + "\n";
  return out;
}

// What lvm.sim's `clock` said, and when (steady time, half-way through the round trip).
struct SimClock {
  core::TimePoint sim_time;
  std::chrono::steady_clock::time_point at;
  double speed = 1.0;
  std::string catalog;
  std::string world;     // the sim's world preset ("" from a sim that does not say)
  std::int64_t pid = 0;  // of the sim process that answered
  // The simulated time now, extrapolated at `speed`.
  core::TimePoint now() const {
    return sim_time +
           secs(speed *
                std::chrono::duration<double>(std::chrono::steady_clock::now() - at).count());
  }
};

// Asks lvm.sim for its clock over `transport` (on a real-time executor), every 0.5 s until it
// answers, `limit_s` passes, or `dead()` returns a reason (the sim child ended).
core::Result<SimClock> query_sim_clock(core::Clock& real, actor::Transport& transport,
                                       double limit_s, const std::function<std::string()>& dead) {
  actor::Executor ex(real);
  actor::ClientOptions co;
  co.name = "lvmagp.demo.clock";
  co.track_models = false;
  auto client = actor::Client::create(co, transport, ex);
  if (!client) return tl::unexpected(client.error());
  core::Result<SimClock> result =
      core::fail(core::ErrorCode::kTimeout,
                 fmt::format("no answer from {} within {} s", demo_truth::kTruthActor, limit_s));
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        auto sop = (*client)->start(10.0);
        if (auto st = co_await std::move(sop); !st) {
          result = tl::unexpected(st.error());
          ex.stop();
          co_return;
        }
        const auto end = std::chrono::steady_clock::now() + secs(limit_s);
        while (std::chrono::steady_clock::now() < end) {
          if (std::string why = dead(); !why.empty()) {
            result = core::fail(core::ErrorCode::kUnavailable, why);
            break;
          }
          actor::SendOptions so;
          so.time_limit_s = 2.0;
          const auto t1 = std::chrono::steady_clock::now();
          auto op = (*client)->send_command(demo_truth::kTruthActor, "clock", std::move(so));
          actor::CommandResult r = co_await std::move(op);
          const auto t2 = std::chrono::steady_clock::now();
          const Json* k = r.keyword("sim_clock");
          if (r.ok() && k != nullptr && (*k)["time_unix_ns"].is_number_integer() &&
              (*k)["speed"].is_number()) {
            SimClock c;
            c.sim_time =
                core::TimePoint(std::chrono::nanoseconds((*k)["time_unix_ns"].get<std::int64_t>()));
            c.at = t1 + (t2 - t1) / 2;
            c.speed = (*k)["speed"].get<double>();
            c.catalog = k->value("catalog", "default");
            c.world = k->value("world", "");
            c.pid = k->value("pid", std::int64_t{0});
            result = c;
            break;
          }
          auto wait = actor::sleep_for(ex, secs(0.5));
          co_await std::move(wait);
        }
        ex.stop();
      },
      [](std::exception_ptr) {});
  ex.run();
  return result;
}

// Deletes the agcam frames under `dir` written more than 20 s (real time) ago: the proxies read
// each frame as soon as its expose finishes.
void prune_frames(const std::filesystem::path& dir) {
  std::error_code ec;
  const auto cutoff = std::filesystem::file_time_type::clock::now() - std::chrono::seconds(20);
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file(ec) || it->path().extension() != ".fits") continue;
    if (it->last_write_time(ec) < cutoff) std::filesystem::remove(it->path(), ec);
  }
}

// Once a second of real time (`--speed` of the clock's): done? the time limit? `dead` (a child
// that exited: why, or "" while it runs) into `fatal`; the frames under `prune` kept to the last
// 20 s. Then the executor stops.
asio::awaitable<void> run_watchdog(Demo& d, const DemoOptions& o, core::TimePoint t0,
                                   std::optional<std::filesystem::path> prune,
                                   std::function<std::string()> dead, bool& started,
                                   std::string& start_error, std::string& fatal) {
  const core::TimePoint limit = t0 + secs(o.guide_minutes * 60.0 + 3600.0);
  for (int tick = 0;; ++tick) {
    auto op = actor::sleep_for(d.ex, secs(o.speed));
    co_await std::move(op);
    if (dead) {
      if (std::string why = dead(); !why.empty()) fatal = why;
    }
    if (!fatal.empty() || !start_error.empty() || (started && all_done(d)) || d.now() > limit)
      break;
    if (prune && tick % 5 == 4) prune_frames(*prune);
  }
  d.ex.stop();
}

int run_demo_amqp(const DemoOptions& opts, const core::ObservatoryConfig& config,
                  const std::string& world, Context& ctx,
                  std::chrono::steady_clock::time_point wall0) {
  DemoOptions o = opts;
  const std::string url = o.no_spawn ? actor_cli::broker_url(o.amqp) : o.amqp;
  if (url.empty()) {
    ctx.err << actor_cli::no_broker_message("demo") << "\n";
    return actor_cli::kExitCannotConnect;
  }
  // The broker first (exit 4 without one, before anything is spawned).
  core::RealClock real;
  std::string error;
  auto probe = actor_cli::connect(real, url, "lvmagp.demo.clock", 10.0, &error);
  if (!probe) {
    ctx.err << "lvmagp demo: " << error << "\n";
    return actor_cli::kExitCannotConnect;
  }
  // The sim child's directory: its log and the agcam frames.
  std::filesystem::path work;
  bool remove_work = false;
  if (!o.out.empty()) {
    work = std::filesystem::path(o.out) / "sim";
  } else {
    std::string tmpl = (std::filesystem::temp_directory_path() / "lvmagp-demo-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) {
      ctx.err << "lvmagp demo: mkdtemp failed\n";
      return 1;
    }
    work = tmpl;
    remove_work = true;
  }
  struct RemoveWork {
    std::filesystem::path dir;
    bool whole;
    ~RemoveWork() {
      std::error_code ec;
      std::filesystem::remove_all(whole ? dir : dir / "frames", ec);
    }
  } cleanup{work, remove_work};
  const std::filesystem::path frames = work / "frames", sim_log = work / "sim.log";
  std::unique_ptr<ChildProcess> child;
  if (!o.no_spawn) {
    std::error_code ec;
    std::filesystem::create_directories(frames, ec);
    const std::optional<std::string> self = self_executable();
    if (ec || !self) {
      ctx.err << "lvmagp demo: cannot prepare " << work.string() << " or find this executable\n";
      return 1;
    }
    std::string tels;
    for (const auto& t : o.telescopes) tels += (tels.empty() ? "" : ",") + t;
    std::vector<std::string> argv = {
        *self,          "sim",       "--amqp",        url,
        "--telescopes", tels,        "--speed",       fmt::format("{}", o.speed),
        "--start",      o.start,     "--seed",        std::to_string(o.seed),
        "--catalog",    "synthetic", "--truth-actor", "--data-dir",
        frames.string()};
    if (!o.config.empty()) argv.insert(argv.end(), {"--config", o.config});
    if (!o.world.empty()) argv.insert(argv.end(), {"--world", o.world});
    auto c = ChildProcess::spawn(std::move(argv), sim_log.string());
    if (!c) {
      ctx.err << "lvmagp demo: cannot start lvmagp sim: " << c.error().message << "\n";
      return 1;
    }
    child = std::move(*c);
  }
  auto child_dead = [&]() -> std::string {
    if (!child) return "";
    auto st = child->exit_status();
    if (!st) return "";
    return fmt::format("lvmagp sim (pid {}) exited with status {}; {} ends:\n{}", child->pid(), *st,
                       sim_log.string(), log_tail(sim_log, 20));
  };
  // Agree on the simulated time: ask lvm.sim (the sim starts it after every instrument actor).
  auto sc = query_sim_clock(real, *probe, o.no_spawn ? 30.0 : 120.0, child_dead);
  probe.reset();
  if (!sc) {
    ctx.err << "lvmagp demo: " << sc.error().message
            << (o.no_spawn ? " (is `lvmagp sim --amqp URL --truth-actor` running?)" : "") << "\n";
    return 1;
  }
  if (child && sc->pid != child->pid()) {
    ctx.err << "lvmagp demo: another lvmagp sim (pid " << sc->pid << ") serves "
            << demo_truth::kTruthActor
            << " on this broker; stop it, or attach to it with --no-spawn\n";
    return 1;
  }
  o.speed = sc->speed;
  const core::TimePoint now = sc->now();
  Demo d(std::make_unique<core::ScaledClock>(now, sc->speed));
  const core::TimePoint t0 = d.now();
  if (!o.out.empty()) d.log.open(std::filesystem::path(o.out) / "replies.log");
  if (auto cat = simulated_sky_named(sc->catalog == "synthetic" ? "synthetic" : "default", nullptr))
    d.catalog = *cat;
  if (!d.catalog) {
    ctx.err << "lvmagp demo: catalog " << sc->catalog << " did not load\n";
    return 1;
  }
  d.config = config;
  d.world = sc->world.empty() ? world : sc->world;
  auto st = setup_telescopes(
      d, o, t0,
      [&d](const std::string& tel) {
        return devices::make_proxy_devices(*d.client, d.ex, d.config, tel);
      },
      [&d, &url](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
        std::string why;
        auto t = actor_cli::connect(*d.clock, url, name, 10.0, &why);
        if (!t) return core::fail(core::ErrorCode::kUnavailable, why);
        return std::unique_ptr<actor::Transport>(std::move(t));
      });
  if (!st) {
    ctx.err << "lvmagp demo: " << st.error().message << "\n";
    return 1;
  }
  bool started = false;
  std::string start_error, fatal;
  asio::co_spawn(d.ex.io(), start_all(d, o, started, start_error), [](std::exception_ptr) {});
  asio::co_spawn(d.ex.io(),
                 run_watchdog(d, o, t0, child ? std::optional(frames) : std::nullopt, child_dead,
                              started, start_error, fatal),
                 [](std::exception_ptr) {});
  d.ex.run();
  if (!start_error.empty() || !fatal.empty()) {
    ctx.err << "lvmagp demo: " << (fatal.empty() ? start_error : fatal) << "\n";
    if (!fatal.empty()) {
      for (auto& t : d.tels)
        if (!t.done) t.error = "lvmagp sim exited";
      report(d, o, ctx, wall0, t0);
    }
    return 1;
  }
  const int rc = report(d, o, ctx, wall0, t0);
  write_products(d, o, ctx);
  return rc;
}

// The in-process observatory of the demo's clock, rendering the synthetic sky.
core::Status make_observatory(Demo& d, const core::ObservatoryConfig& config,
                              const sim::SimulatedObservatoryOptions& so) {
  auto cat = astrometry::SyntheticCatalog::create({});
  if (!cat) return fail_with("catalog: ", cat.error());
  d.catalog = *cat;
  auto obs = sim::SimulatedObservatory::create(config, so, *d.clock, d.catalog);
  if (!obs) return fail_with("observatory: ", obs.error());
  d.obs = std::move(*obs);
  d.config = d.obs->config();
  d.world = d.obs->options().world;
  return core::ok();
}

// The instrument actors first: the units' proxies command them from the start.
asio::awaitable<void> start_web_run(Demo& d, const DemoOptions& o,
                                    sim_devices::ObservatoryActors& actors, bool& started,
                                    std::string& start_error) {
  core::Status st = co_await actors.start(10.0);
  if (!st) {
    start_error = "instrument actors: " + st.error().message;
    co_return;
  }
  co_await start_all(d, o, started, start_error);
}

// --web: the in-process observatory as it would be distributed, at --speed: the instrument actors
// (lvmpwi, lvmtan, lvmcam shaped, frames written to files) on the in-process bus, the units
// driving them through proxy devices, and the page observing every reply. After the run the
// page stays up until Ctrl-C.
int run_demo_web(const DemoOptions& o, const core::ObservatoryConfig& config,
                 const sim::SimulatedObservatoryOptions& so, core::TimePoint t0, Context& ctx,
                 std::chrono::steady_clock::time_point wall0) {
  Demo d(std::make_unique<core::ScaledClock>(t0, o.speed));
  if (!o.out.empty()) d.log.open(std::filesystem::path(o.out) / "replies.log");
  if (auto st = make_observatory(d, config, so); !st) {
    ctx.err << "lvmagp demo: " << st.error().message << "\n";
    return 1;
  }
  const std::filesystem::path frames =
      o.out.empty()
          ? std::filesystem::temp_directory_path() / fmt::format("lvmagp-demo-web-{}", ::getpid())
          : std::filesystem::path(o.out) / "frames";
  auto connect = [&d](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
    return d.bus.connect(name);
  };
  sim_devices::ObservatoryActorsOptions ao;
  ao.telescopes = o.telescopes;
  ao.data_dir = frames.string();
  auto actors = sim_devices::ObservatoryActors::create(*d.obs, d.ex, connect, ao);
  if (!actors) {
    ctx.err << "lvmagp demo: " << actors.error().message << "\n";
    return 1;
  }
  auto web = start_web_host(o.web, d.bus.connect("lvmagp.web"), "lvmagp.web");
  if (!web) {
    ctx.err << "lvmagp demo: --web " << o.web << ": " << web.error().message << "\n";
    return 2;
  }
  ctx.out << "lvmagp demo: the page is http://" << web->server->address() << "/" << std::endl;
  auto st = setup_telescopes(
      d, o, t0,
      [&d](const std::string& tel) {
        return devices::make_proxy_devices(*d.client, d.ex, d.config, tel);
      },
      connect);
  if (!st) {
    ctx.err << "lvmagp demo: " << st.error().message << "\n";
    return 1;
  }
  bool started = false;
  std::string start_error;
  asio::co_spawn(d.ex.io(), start_web_run(d, o, **actors, started, start_error),
                 [](std::exception_ptr) {});
  std::string fatal;  // no child to die
  asio::co_spawn(d.ex.io(), run_watchdog(d, o, t0, frames, {}, started, start_error, fatal),
                 [](std::exception_ptr) {});
  d.ex.run();
  if (!start_error.empty()) {
    ctx.err << "lvmagp demo: " << start_error << "\n";
    return 1;
  }
  const int rc = report(d, o, ctx, wall0, t0);
  write_products(d, o, ctx);
  ctx.out << "lvmagp demo: done; the page stays at http://" << web->server->address()
          << "/ until Ctrl-C" << std::endl;
  wait_for_interrupt();
  return rc;
}

// --faults: the schedule, checked against the chosen telescopes and the run's time limit, armed
// on the observatory.
core::Status load_demo_faults(Demo& d, const DemoOptions& o, core::TimePoint t0) {
  if (o.faults.empty()) return core::ok();
  auto faults = sim_devices::load_faults(
      o.faults, sim_devices::fault_targets(d.config, o.telescopes), demo_limit_s(o));
  if (!faults) return tl::unexpected(faults.error());
  d.faults = std::make_shared<sim_devices::FaultSchedule>(std::move(*faults), t0);
  return sim_devices::arm_faults(*d.obs, *d.faults, d.ex);
}

// --- in-process: the simulator's drivers on the in-process bus, on a virtual clock ------------

// The telescopes of `plans` on the simulator's drivers (wrapped in --faults when there are any)
// and the in-process bus.
core::Status setup_in_process(Demo& d, const DemoOptions& o, const std::vector<TargetPlan>& plans) {
  return setup_telescopes(
      d, o, plans,
      [&d](const std::string& tel) -> core::Result<devices::TelescopeDevices> {
        auto devs = sim_devices::make_sim_devices(*d.obs, d.ex, tel);
        if (!devs || !d.faults) return devs;
        return sim_devices::with_faults(std::move(*devs), d.faults, d.ex);
      },
      [&d](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
        return d.bus.connect(name);
      });
}

// Starts the guiders, the client and every telescope's sequence, then runs discrete-event time a
// virtual second at a time (the K-mirror trajectories never end), calling `each_second` after
// each, until every telescope is done, the start fails or the run's limit. The start's error, or
// empty.
std::string run_virtual(Demo& d, const DemoOptions& o, core::TimePoint t0,
                        const std::function<void()>& each_second = {}) {
  bool started = false;
  std::string start_error;
  asio::co_spawn(d.ex.io(), start_all(d, o, started, start_error), [](std::exception_ptr) {});
  auto& vclock = static_cast<core::VirtualClock&>(*d.clock);
  const core::TimePoint limit = t0 + secs(demo_limit_s(o));
  while (vclock.now() < limit) {
    d.ex.run_virtual(vclock, vclock.now() + secs(1.0));
    if (each_second) each_second();
    if (!start_error.empty() || (started && all_done(d))) break;
  }
  return start_error;
}

// --- --array N: N telescopes of the sci kind, shared among threads ----------------------------

// One thread's share of the array: its own virtual clock, bus, simulated observatory (of its
// telescopes only) and guiders, and its thread's CPU while all its telescopes guided.
struct Shard {
  std::vector<TargetPlan> plans;
  core::ObservatoryConfig config;
  Json telescopes = Json::object();
  ShardLoad load;
  double virtual_s = 0.0;
  std::string error;
};

// This thread's CPU time, s (the figure of the report, app layer).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The CPU window: opens when every telescope of the shard guides, closes when one stops.
struct CpuWindow {
  bool open = false, closed = false;
  double cpu0 = 0.0, frames = 0.0;
  core::TimePoint t0{};
  void step(const Demo& d, ShardLoad& load) {
    const bool all =
        std::all_of(d.tels.begin(), d.tels.end(), [](const Telescope& t) { return t.guiding; });
    if (!open && all) {
      open = true;
      cpu0 = thread_cpu_s();
      t0 = d.now();
      frames = 0;
    } else if (open && !closed && !all) {
      close(d, load);
    }
  }
  void close(const Demo& d, ShardLoad& load) {
    closed = true;
    load.cpu_s = thread_cpu_s() - cpu0;
    load.frames = frames;
    load.virtual_s = seconds_between(t0, d.now());
  }
};

void run_shard(const DemoOptions& o, const sim::SimulatedObservatoryOptions& so, core::TimePoint t0,
               Shard& shard) {
  Demo d(std::make_unique<core::VirtualClock>(t0));
  if (auto st = make_observatory(d, shard.config, so); !st) {
    shard.error = st.error().message;
    return;
  }
  if (auto st = setup_in_process(d, o, shard.plans); !st) {
    shard.error = st.error().message;
    return;
  }
  CpuWindow window;
  d.client->set_reply_listener([&window](const actor::Reply& r) {
    if (window.open && !window.closed && r.keywords.contains("frame")) ++window.frames;
  });
  shard.error = run_virtual(d, o, t0, [&] { window.step(d, shard.load); });
  if (window.open && !window.closed) window.close(d, shard.load);
  shard.virtual_s = seconds_between(t0, d.now());
  for (auto& t : d.tels) shard.telescopes[t.name] = telescope_report(d, t);
}

// Median and 90th percentile of `v` (nulls when empty).
Json spread(std::vector<double> v) {
  if (v.empty()) return Json{{"median", nullptr}, {"p90", nullptr}, {"n", 0}};
  std::sort(v.begin(), v.end());
  return Json{{"median", core::percentile_sorted(v, 0.5)},
              {"p90", core::percentile_sorted(v, 0.9)},
              {"n", v.size()}};
}

// The array's figures: CPU per telescope per guide frame, how many telescopes that keeps at one
// frame per exposure time, and the true guide RMS per kind of field.
Json array_summary(const DemoOptions& o, const std::vector<Shard>& shards, int cores) {
  std::vector<ShardLoad> loads;
  for (const Shard& s : shards) loads.push_back(s.load);
  const ArrayLoad load = array_load(loads, o.guide_exptime_s, cores);
  Json j{{"telescopes", o.array},
         {"threads", shards.size()},
         {"cores", cores},
         {"cadence_s", o.guide_exptime_s},
         {"cpu_s_per_telescope_frame",
          std::isfinite(load.cpu_s_per_frame) ? Json(load.cpu_s_per_frame) : Json(nullptr)},
         {"telescopes_per_core", load.telescopes_per_core},
         {"telescopes_on_cores", load.telescopes_on_cores}};
  Json windows = Json::array();
  for (const ShardLoad& l : loads)
    windows.push_back({{"cpu_s", l.cpu_s},
                       {"frames", l.frames},
                       {"virtual_s", l.virtual_s},
                       {"galactic_plane", l.galactic_plane}});
  j["windows"] = windows;
  std::map<std::string, std::array<std::vector<double>, 2>> rms;
  int failed = 0;
  for (const Shard& s : shards)
    for (const auto& [name, t] : s.telescopes.items()) {
      if (t["failed"].get<bool>()) ++failed;
      const Json& g = t["guide"];
      if (!g.contains("true_rms_ra_arcsec")) continue;
      rms[t["role"].get<std::string>()][0].push_back(g["true_rms_ra_arcsec"].get<double>());
      rms[t["role"].get<std::string>()][1].push_back(g["true_rms_dec_arcsec"].get<double>());
    }
  j["failed"] = failed;
  Json by_role = Json::object();
  for (const auto& [role, v] : rms)
    by_role[role] = {{"true_rms_ra_arcsec", spread(v[0])}, {"true_rms_dec_arcsec", spread(v[1])}};
  j["true_guide_rms"] = by_role;
  return j;
}

void print_array_table(std::ostream& out, const Json& report) {
  const Json& a = report["array"];
  out << fmt::format("lvmagp demo --array {}: {} threads, {} s virtual, {:.0f} s wall\n",
                     a["telescopes"].get<int>(), a["threads"].get<int>(),
                     cell(report["virtual_seconds"], 0), report["wall_seconds"].get<double>());
  out << fmt::format(
      "  CPU per telescope per guide frame {} s (simulator and guider); {} "
      "telescopes per core, {} on {} cores, at one frame per {} s\n",
      cell(a["cpu_s_per_telescope_frame"], 3), a["telescopes_per_core"].dump(),
      a["telescopes_on_cores"].dump(), a["cores"].dump(), cell(a["cadence_s"], 1));
  for (const auto& [role, r] : a["true_guide_rms"].items())
    out << fmt::format(
        "  {:<15} true guide RMS RA {}\" (p90 {}), Dec {}\" (p90 {}), {} telescopes\n", role,
        cell(r["true_rms_ra_arcsec"]["median"], 2), cell(r["true_rms_ra_arcsec"]["p90"], 2),
        cell(r["true_rms_dec_arcsec"]["median"], 2), cell(r["true_rms_dec_arcsec"]["p90"], 2),
        r["true_rms_ra_arcsec"]["n"].dump());
  for (const auto& [name, t] : report["telescopes"].items())
    if (t["failed"].get<bool>())
      out << "  " << name << " failed: " << t["error"].get<std::string>() << "\n";
}

// The array's config and shards: each thread's telescopes, targets and observatory config.
core::Result<std::vector<Shard>> make_shards(const DemoOptions& o,
                                             const core::ObservatoryConfig& base,
                                             core::TimePoint t0, int threads) {
  auto config = array_config(base, o.array);
  if (!config) return tl::unexpected(config.error());
  auto targets = array_targets(o.array, t0 + secs(30), o.seed);
  if (!targets) return tl::unexpected(targets.error());
  std::vector<Shard> shards;
  for (const std::vector<int>& members : array_shards(o.array, threads)) {
    Shard s;
    s.config = *config;
    s.config.telescopes.clear();
    for (int i : members) {
      const ArrayTarget& a = (*targets)[i];
      s.plans.push_back({a.name, a.role, a.target});
      if (a.galactic_plane) ++s.load.galactic_plane;
      s.config.telescopes.emplace(a.name, config->telescopes.at(a.name));
    }
    shards.push_back(std::move(s));
  }
  return shards;
}

// --write-array DIR: the array's observatory YAML (array.yaml) and its targets at --start + 30 s
// (targets.json: name, role, ra, dec), for a deployment of the same array over RabbitMQ
// (bench/array_rabbitmq.sh); nothing runs.
int write_demo_array(const DemoOptions& o, const core::ObservatoryConfig& base, core::TimePoint t0,
                     Context& ctx) {
  auto config = array_config(base, o.array);
  auto targets = config ? array_targets(o.array, t0 + secs(30), o.seed)
                        : core::Result<std::vector<ArrayTarget>>(tl::unexpected(config.error()));
  if (!targets) {
    ctx.err << "lvmagp demo: --write-array: " << targets.error().message << "\n";
    return 2;
  }
  const std::filesystem::path dir(o.write_array);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  Json list = Json::array();
  for (const ArrayTarget& a : *targets)
    list.push_back({{"name", a.name},
                    {"role", a.role},
                    {"ra", a.target.ra.deg()},
                    {"dec", a.target.dec.deg()}});
  std::ofstream yaml(dir / "array.yaml"), json(dir / "targets.json");
  yaml << core::to_yaml(*config);
  json << list.dump(1) << "\n";
  if (!yaml.flush() || !json.flush()) {
    ctx.err << "lvmagp demo: --write-array: cannot write " << (dir / "array.yaml").string()
            << " or targets.json\n";
    return 2;
  }
  ctx.out << "wrote " << (dir / "array.yaml").string() << " and " << (dir / "targets.json").string()
          << ": " << o.array << " telescopes\n";
  return 0;
}

int run_demo_array(const DemoOptions& o, const core::ObservatoryConfig& base,
                   const sim::SimulatedObservatoryOptions& so, core::TimePoint t0, Context& ctx,
                   std::chrono::steady_clock::time_point wall0) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = o.threads > 0 ? o.threads : cores;
  auto shards = make_shards(o, base, t0, threads);
  if (!shards) {
    ctx.err << "lvmagp demo: " << shards.error().message << "\n";
    return 2;
  }
  {
    std::vector<std::jthread> workers;
    for (Shard& s : *shards) workers.emplace_back([&o, &so, t0, &s] { run_shard(o, so, t0, s); });
  }
  Json report;
  report["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  double virtual_s = 0.0;
  Json tels = Json::object();
  for (const Shard& s : *shards) {
    if (!s.error.empty()) {
      ctx.err << "lvmagp demo: " << s.error << "\n";
      return 1;
    }
    virtual_s = std::max(virtual_s, s.virtual_s);
    for (const auto& [name, t] : s.telescopes.items()) tels[name] = t;
  }
  report["virtual_seconds"] = virtual_s;
  report["seed"] = o.seed;
  report["world"] = so.world;
  report["guide_minutes"] = o.guide_minutes;
  report["transport"] = "in-process";
  report["array"] = array_summary(o, *shards, cores);
  report["telescopes"] = tels;
  if (o.json)
    ctx.out << report.dump(2) << "\n";
  else
    print_array_table(ctx.out, report);
  return report["array"]["failed"].get<int>() == 0 ? 0 : 1;
}

int run_demo(const DemoOptions& o, Context& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();  // the report's wall time (app layer)
  if (!(o.guide_minutes > 0.0) || !(o.guide_exptime_s > 0.0) || !(o.focus_exptime_s > 0.0) ||
      !(o.acquire_tolerance_arcsec > 0.0)) {
    ctx.err << "lvmagp demo: --guide-minutes, the exposure times and --acquire-tolerance must be "
               "> 0\n";
    return 2;
  }
  if (!(o.speed > 0.0)) {
    ctx.err << "lvmagp demo: --speed " << o.speed << " must be > 0\n";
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
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) {
      ctx.err << "lvmagp demo: cannot create " << o.out << ": " << ec.message() << "\n";
      return 2;
    }
  }
  const std::optional<core::ObservatoryConfig> config = demo_config(o, ctx.err);
  if (!config || !known_telescopes(o.telescopes, *config, ctx.err)) return 2;
  auto so = world_options(o.config, o.world);
  if (!so) {
    ctx.err << "lvmagp demo: " << so.error().message << "\n";
    return 2;
  }
  so->seed = o.seed;
  if (!o.faults.empty() && (!o.amqp.empty() || o.no_spawn || !o.web.empty())) {
    ctx.err << "lvmagp demo: --faults runs on the in-process observatory only (not with --amqp, "
               "--no-spawn or --web)\n";
    return 2;
  }
  if (o.array < 0 || o.threads < 0) {
    ctx.err << "lvmagp demo: --array " << o.array << " and --threads " << o.threads
            << " must be >= 0\n";
    return 2;
  }
  if (o.array > 0) {
    if (!o.amqp.empty() || o.no_spawn || !o.web.empty() || !o.faults.empty() || !o.out.empty()) {
      ctx.err << "lvmagp demo: --array runs in-process and alone (not with --amqp, --no-spawn, "
                 "--web, --faults or --out)\n";
      return 2;
    }
    if (!o.write_array.empty()) return write_demo_array(o, *config, *t0, ctx);
    return run_demo_array(o, *config, *so, *t0, ctx, wall0);
  }
  if (!o.write_array.empty()) {
    ctx.err << "lvmagp demo: --write-array needs --array N\n";
    return 2;
  }
  if (!o.amqp.empty() || o.no_spawn) return run_demo_amqp(o, *config, so->world, ctx, wall0);
  if (!o.web.empty()) return run_demo_web(o, *config, *so, *t0, ctx, wall0);
  Demo d(std::make_unique<core::VirtualClock>(*t0));
  if (!o.out.empty()) d.log.open(std::filesystem::path(o.out) / "replies.log");
  if (auto st = make_observatory(d, *config, *so); !st) {
    ctx.err << "lvmagp demo: " << st.error().message << "\n";
    return 1;
  }
  if (auto fs = load_demo_faults(d, o, *t0); !fs) {
    ctx.err << "lvmagp demo: --faults " << o.faults << ": " << fs.error().message << "\n";
    return 2;
  }
  auto plans = lvm_plans(o, *t0);
  core::Status st = plans ? setup_in_process(d, o, *plans) : fail_with("target: ", plans.error());
  if (!st) {
    ctx.err << "lvmagp demo: " << st.error().message << "\n";
    return 1;
  }
  const std::string start_error = run_virtual(d, o, *t0);
  if (!start_error.empty()) {
    ctx.err << "lvmagp demo: " << start_error << "\n";
    return 1;
  }
  const int rc = report(d, o, ctx, wall0, *t0);
  write_products(d, o, ctx);
  return rc;
}

}  // namespace

void add_demo_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Autofocus, acquisition and guiding on the four simulated LVM telescopes at once");
  cmd->add_option("--out", o->out, "directory for demo.json, replies.log and guide logs");
  cmd->add_flag("--json", o->json, "print the table as JSON");
  cmd->add_option("--amqp", o->amqp,
                  "run against `lvmagp sim` on RabbitMQ (amqp://user:password@host:port/vhost; "
                  "with --no-spawn also LVMAGP_AMQP_URL)");
  cmd->add_option("--speed", o->speed, "--amqp and --web: simulated seconds per real second")
      ->capture_default_str();
  cmd->add_flag("--no-spawn", o->no_spawn,
                "--amqp: attach to a running `lvmagp sim --amqp URL --truth-actor` instead of "
                "starting one");
  cmd->add_option("--telescopes", o->telescopes, "comma-separated telescopes to run")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--config", o->config, "observatory YAML (default: LVM at LCO)");
  cmd->add_option("--array", o->array,
                  "N telescopes of the sci kind (sci01..), half on Galactic-plane fields, "
                  "shared among --threads; reports the CPU per guide frame");
  cmd->add_option("--threads", o->threads, "--array: threads (default one per core)");
  cmd->add_option("--write-array", o->write_array,
                  "--array: write DIR/array.yaml (the observatory) and DIR/targets.json (the "
                  "targets at --start + 30 s) and run nothing");
  cmd->add_option("--world", o->world, world_option_help());
  cmd->add_option("--seed", o->seed, "simulation seed")->capture_default_str();
  cmd->add_option("--guide-minutes", o->guide_minutes, "length of the guided exposure, min")
      ->capture_default_str();
  cmd->add_option("--guide-exptime", o->guide_exptime_s, "guide exposure, s")
      ->capture_default_str();
  cmd->add_option("--focus-exptime", o->focus_exptime_s, "focus sweep exposure, s")
      ->capture_default_str();
  cmd->add_option("--acquire-tolerance", o->acquire_tolerance_arcsec,
                  "acquisition tolerance, arcsec")
      ->capture_default_str();
  cmd->add_option("--start", o->start, "UTC start of the simulated night (ISO)")
      ->capture_default_str();
  cmd->add_option(
      "--faults", o->faults,
      "YAML list of faults to inject, {at_s, kind, target, duration_s} (docs/faults.md); "
      "in-process only");
  cmd->add_option("--web", o->web,
                  "serve the operator's page on HOST:PORT (e.g. 127.0.0.1:8080) and run at "
                  "--speed with the instrument actors in-process; the page stays up until Ctrl-C");
  cmd->callback([o, &ctx] { ctx.exit_code = run_demo(*o, ctx); });
}

}  // namespace lvmagp::app
