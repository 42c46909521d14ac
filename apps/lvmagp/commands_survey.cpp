// lvmagp survey: the demo over many seeds, its success rates and true-error percentiles.
//
//   lvmagp survey --seeds N [--first-seed S] [--telescopes LIST] [--config FILE]
//                 [--world ideal|lco] [--guide-minutes M] [--jobs J] [--json]
//
// Runs `lvmagp demo --json --seed S --telescopes LIST --guide-minutes M [--config FILE]
// [--world NAME]` for
// S = first seed .. first seed + N - 1 as child processes of this executable (/proc/self/exe),
// J at a time (default 2), each child's stdout and stderr in files of a temporary directory
// removed at the end. It prints the aggregate of survey_stats.hpp over every telescope run: a
// table, or with --json one object with the same numbers and "runs", one entry per telescope
// run. A progress line per finished child goes to stderr. The header line and the JSON name the
// world (--world, else the --config file's sim.world, else ideal; apps/lvmagp/world_cli.hpp), and
// each run its child's "world".
// Exit status: 0 when the survey ran (failed runs and children are its result, listed in it),
// 1 when it could not run (no temporary directory, this executable not found), 2 bad arguments
// (checked before anything runs: --seeds < 1, --jobs < 1, --guide-minutes <= 0, a telescope not
// in the observatory config, a --config file that does not load or whose `sim:` section is bad,
// an unknown --world).
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "core/config.hpp"
#include "lvmagp/child_process.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/survey_stats.hpp"
#include "lvmagp/world_cli.hpp"

namespace lvmagp::app {
namespace {

namespace fs = std::filesystem;

struct SurveyOptions {
  std::int64_t seeds = 0;
  std::uint64_t first_seed = 1;
  std::vector<std::string> telescopes;  // empty: every telescope of the observatory config
  std::string config;                   // observatory YAML; empty: LVM at LCO
  std::string world;                    // --world; empty: the config's sim.world, else ideal
  std::string world_name;               // the world the demos run in (set by validate())
  double guide_minutes = 15.0;
  int jobs = 2;
  bool json = false;
};

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ",") + n;
  return out;
}

// Checks `o` and fills in the default telescopes; the first problem's message, "" when none.
std::string validate(SurveyOptions& o) {
  if (o.seeds < 1) return fmt::format("--seeds {} must be at least 1", o.seeds);
  if (static_cast<std::uint64_t>(o.seeds - 1) >
      std::numeric_limits<std::uint64_t>::max() - o.first_seed)
    return "--first-seed + --seeds runs past the largest seed";
  if (o.jobs < 1) return fmt::format("--jobs {} must be at least 1", o.jobs);
  if (!(o.guide_minutes > 0.0))
    return fmt::format("--guide-minutes {} must be > 0", o.guide_minutes);
  auto loaded = core::load_observatory_config_or_default(o.config);
  if (!loaded) return "--config: " + loaded.error().message;
  const core::ObservatoryConfig& config = *loaded;
  const auto world = world_options(o.config, o.world);
  if (!world) return world.error().message;
  o.world_name = world->world;
  std::vector<std::string> known;
  for (const auto& [name, tc] : config.telescopes) known.push_back(name);
  if (o.telescopes.empty()) o.telescopes = known;
  for (const auto& t : o.telescopes)
    if (config.telescopes.find(t) == config.telescopes.end())
      return fmt::format("--telescopes: unknown telescope '{}' (known: {})", t, join(known));
  return "";
}

std::vector<std::string> demo_argv(const std::string& self, const SurveyOptions& o,
                                   std::uint64_t seed) {
  std::vector<std::string> argv = {self, "demo", "--json", "--seed", std::to_string(seed)};
  argv.insert(argv.end(), {"--telescopes", join(o.telescopes), "--guide-minutes",
                           fmt::format("{}", o.guide_minutes)});
  if (!o.config.empty()) argv.insert(argv.end(), {"--config", o.config});
  if (!o.world.empty()) argv.insert(argv.end(), {"--world", o.world});
  return argv;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A temporary directory, removed with everything in it when this goes.
struct WorkDir {
  fs::path dir;
  WorkDir() {
    std::string tmpl = (fs::temp_directory_path() / "lvmagp-survey-XXXXXX").string();
    if (mkdtemp(tmpl.data()) != nullptr) dir = tmpl;
  }
  ~WorkDir() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
  WorkDir(const WorkDir&) = delete;
  WorkDir& operator=(const WorkDir&) = delete;
};

struct Running {
  std::size_t index;  // into the outputs
  std::unique_ptr<ChildProcess> child;
};

// Starts the demo of seed `seed`; a child that cannot start is an output of exit code 127.
std::optional<Running> start_child(const std::string& self, const SurveyOptions& o,
                                   std::uint64_t seed, std::size_t index, const fs::path& work,
                                   std::vector<survey::ChildOutput>& outputs) {
  outputs[index].seed = seed;
  const fs::path base = work / fmt::format("seed-{}", seed);
  auto c =
      ChildProcess::spawn(demo_argv(self, o, seed), base.string() + ".out", base.string() + ".err");
  if (!c) {
    outputs[index].exit_code = 127;
    outputs[index].err = "cannot start lvmagp demo: " + c.error().message;
    return std::nullopt;
  }
  return Running{index, std::move(*c)};
}

// Runs every seed's demo, o.jobs at a time; their outputs in seed order.
std::vector<survey::ChildOutput> run_children(const std::string& self, const SurveyOptions& o,
                                              const fs::path& work, std::ostream& progress) {
  const auto n = static_cast<std::size_t>(o.seeds);
  std::vector<survey::ChildOutput> outputs(n);
  std::map<pid_t, Running> running;
  std::size_t next = 0, finished = 0;
  while (next < n || !running.empty()) {
    for (; next < n && running.size() < static_cast<std::size_t>(o.jobs); ++next)
      if (auto r = start_child(self, o, o.first_seed + next, next, work, outputs)) {
        const pid_t pid = r->child->pid();
        running.emplace(pid, std::move(*r));
      } else {
        ++finished;
      }
    if (running.empty()) continue;
    const std::optional<pid_t> pid = wait_for_any_child();
    if (!pid) break;
    auto it = running.find(*pid);
    if (it == running.end()) {
      waitpid(*pid, nullptr, 0);  // not a demo of this survey: reap it and wait on
      continue;
    }
    survey::ChildOutput& out = outputs[it->second.index];
    out.exit_code = it->second.child->exit_status().value_or(-1);
    const fs::path base = work / fmt::format("seed-{}", out.seed);
    out.out = read_text(base.string() + ".out");
    out.err = read_text(base.string() + ".err");
    running.erase(it);
    progress << fmt::format("lvmagp survey: seed {} done (exit {}), {}/{}\n", out.seed,
                            out.exit_code, ++finished, n);
  }
  return outputs;
}

void print_report(const SurveyOptions& o, const survey::SurveyStats& stats,
                  const std::vector<survey::TelescopeRun>& runs, double wall_s, std::ostream& out) {
  const std::uint64_t last = o.first_seed + static_cast<std::uint64_t>(o.seeds) - 1;
  if (!o.json) {
    out << fmt::format(
        "lvmagp survey: seeds {}..{} ({}), telescopes {}, world {}, {} min guiding: {} telescope "
        "runs, {} jobs, {:.1f} s wall\n",
        o.first_seed, last, o.seeds, join(o.telescopes), o.world_name, o.guide_minutes, stats.runs,
        o.jobs, wall_s);
    out << survey::survey_table(stats);
    return;
  }
  survey::Json j{{"seeds", o.seeds},
                 {"first_seed", o.first_seed},
                 {"telescopes", o.telescopes},
                 {"guide_minutes", o.guide_minutes},
                 {"config", o.config.empty() ? survey::Json(nullptr) : survey::Json(o.config)},
                 {"world", o.world_name},
                 {"jobs", o.jobs},
                 {"wall_seconds", wall_s}};
  j.update(survey::survey_json(stats));
  j["runs"] = survey::Json::array();
  for (const auto& r : runs) j["runs"].push_back(survey::run_json(r));
  out << j.dump(2) << "\n";
}

int run_survey(SurveyOptions o, Context& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();  // the report's wall time (app layer)
  if (std::string why = validate(o); !why.empty()) {
    ctx.err << "lvmagp survey: " << why << "\n";
    return 2;
  }
  const std::optional<std::string> self = self_executable();
  const WorkDir work;
  if (!self || work.dir.empty()) {
    ctx.err << "lvmagp survey: cannot find this executable or make a temporary directory\n";
    return 1;
  }
  std::vector<survey::TelescopeRun> runs;
  std::vector<survey::ChildFailure> failed;
  for (const survey::ChildOutput& c : run_children(*self, o, work.dir, ctx.err)) {
    survey::ChildResult r = survey::read_child(c);
    runs.insert(runs.end(), r.runs.begin(), r.runs.end());
    if (r.failure) failed.push_back(*r.failure);
  }
  const survey::SurveyStats stats = survey::summarize(runs, std::move(failed));
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  print_report(o, stats, runs, wall_s, ctx.out);
  return 0;
}

}  // namespace

void add_survey_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<SurveyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "survey", "The demo over many seeds: success rates and true-error percentiles per sequence");
  cmd->add_option("--seeds", o->seeds, "number of seeds (demo runs)")->required();
  cmd->add_option("--first-seed", o->first_seed, "first seed")->capture_default_str();
  cmd->add_option("--telescopes", o->telescopes,
                  "comma-separated telescopes (default: every one of the config)")
      ->delimiter(',');
  cmd->add_option("--config", o->config, "observatory YAML (default: LVM at LCO)");
  cmd->add_option("--world", o->world, world_option_help());
  cmd->add_option("--guide-minutes", o->guide_minutes, "length of each guided exposure, min")
      ->capture_default_str();
  cmd->add_option("--jobs", o->jobs, "demo runs at a time")->capture_default_str();
  cmd->add_flag("--json", o->json, "print the survey as JSON");
  cmd->callback([o, &ctx] { ctx.exit_code = run_survey(*o, ctx); });
}

}  // namespace lvmagp::app
