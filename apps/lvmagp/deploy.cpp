#include "lvmagp/deploy.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "actor/amqp_transport.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::app::deploy {

core::Status RestartOptions::validate(std::string_view path) const {
  auto bad = [&](std::string_view field, double value, std::string_view rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("{}.{} {} must be {}", path, field, value, rule));
  };
  if (!(initial_s > 0.0) || !std::isfinite(initial_s)) return bad("initial_s", initial_s, "> 0");
  if (!(max_s >= initial_s) || !std::isfinite(max_s))
    return bad("max_s", max_s, fmt::format(">= initial_s ({})", initial_s));
  if (!(factor >= 1.0) || !std::isfinite(factor)) return bad("factor", factor, ">= 1");
  if (!(reset_after_s > 0.0) || !std::isfinite(reset_after_s))
    return bad("reset_after_s", reset_after_s, "> 0");
  if (give_up_after < 1) return bad("give_up_after", give_up_after, ">= 1");
  return core::ok();
}

double Backoff::next_delay(int failures) const {
  if (failures < 1) return 0.0;
  const double delay = options_.initial_s * std::pow(options_.factor, failures - 1);
  return std::min(delay, options_.max_s);
}

RestartDecision Backoff::on_exit(double ran_for_s, int status) {
  // A child that stayed up long enough was healthy: its death starts a new run of failures.
  if (ran_for_s >= options_.reset_after_s) failures_ = 0;
  ++failures_;
  // Status 1 (the actor's name is taken on the broker) and 2 (bad arguments) come back on every
  // restart; everything else (a crash, a signal, a lost broker) may heal.
  const bool fatal = status == 1 || status == 2;
  fatal_in_a_row_ = fatal ? fatal_in_a_row_ + 1 : 0;
  RestartDecision d;
  d.failures = failures_;
  d.fatal_in_a_row = fatal_in_a_row_;
  d.give_up = fatal_in_a_row_ >= options_.give_up_after;
  d.delay_s = d.give_up ? 0.0 : next_delay(failures_);
  return d;
}

// ADL-found by ConfigReader::read for the `restart:` map.
core::Status decode(const core::ConfigNode& node, RestartOptions& out) {
  if (!node.is_map() && !node.is_null())
    return tl::unexpected(node.error("expected a map, got " + node.describe()));
  core::ConfigReader r(node);
  r.read("initial_s", out.initial_s)
      .read("max_s", out.max_s)
      .read("factor", out.factor)
      .read("reset_after_s", out.reset_after_s)
      .read("give_up_after", out.give_up_after);
  return r.finish();
}

// ADL-found by ConfigReader::read for the `broker_control:` map: both commands, neither empty.
core::Status decode(const core::ConfigNode& node, BrokerControl& out) {
  if (!node.is_map())
    return tl::unexpected(
        node.error("expected a map {stop: [argv...], start: [argv...]}, got " + node.describe()));
  core::ConfigReader r(node);
  r.require("stop", out.stop).require("start", out.start);
  if (auto s = r.finish(); !s) return s;
  for (const auto* cmd : {&out.stop, &out.start})
    if (cmd->empty())
      return tl::unexpected(node.error(fmt::format("broker_control.{} is an empty command",
                                                   cmd == &out.stop ? "stop" : "start")));
  return core::ok();
}

namespace {

constexpr std::string_view kKinds[] = {"sim", "guider", "pwi",   "foc",
                                       "km",  "fibsel", "agcam", "echo"};
constexpr std::string_view kInstrumentKinds[] = {"pwi", "foc", "km", "fibsel", "agcam"};

bool is_instrument(std::string_view kind) {
  return std::find(std::begin(kInstrumentKinds), std::end(kInstrumentKinds), kind) !=
         std::end(kInstrumentKinds);
}

std::string join(const std::vector<std::string>& words, std::string_view sep) {
  std::string out;
  for (const auto& w : words) {
    if (!out.empty()) out += sep;
    out += w;
  }
  return out;
}

core::Status fail_at(const core::ConfigNode& node, std::string_view what) {
  return tl::unexpected(node.error(what));
}

// The instrument actors `lvmagp sim` serves for telescope `tel`
// (sim_devices::ObservatoryActors: a focuser always, the rest as the telescope is built).
std::vector<std::string> sim_actors(const std::string& tel, const core::TelescopeConfig& t) {
  const std::string p = "lvm." + tel + ".";
  std::vector<std::string> out{p + "pwi", p + "foc"};
  if (t.has_kmirror) out.push_back(p + "km");
  if (t.has_fiber_selector) out.push_back(p + "fibsel");
  if (!t.cameras.empty()) out.push_back(p + "agcam");
  return out;
}

std::string known_telescopes(const core::ObservatoryConfig& config) {
  std::vector<std::string> names;
  for (const auto& [name, t] : config.telescopes) names.push_back(name);
  return join(names, ", ");
}

// A `telescope:` (or an item of `telescopes:`) the observatory has.
core::Status check_telescope(const core::ConfigNode& node, const std::string& tel,
                             const core::ObservatoryConfig& config) {
  if (config.telescopes.find(tel) == config.telescopes.end())
    return fail_at(
        node, fmt::format("unknown telescope '{}' (known: {})", tel, known_telescopes(config)));
  return core::ok();
}

// Whether telescope `t` has the device an actor of `kind` drives; empty when it has.
std::string missing_device(std::string_view kind, const core::TelescopeConfig& t) {
  if (kind == "km" && !t.has_kmirror) return "no K-mirror (has_kmirror: false)";
  if (kind == "fibsel" && !t.has_fiber_selector)
    return "no fiber selector (has_fiber_selector: false)";
  if (kind == "agcam" && t.cameras.empty()) return "no guide cameras (cameras: [])";
  return {};
}

// Reads one entry of `processes:` into argv options, checking its values as it goes.
class EntryReader {
 public:
  EntryReader(const core::ConfigNode& node, std::vector<std::string>& options)
      : reader_(node), options_(options) {}

  core::ConfigReader& reader() { return reader_; }

  // `key: VALUE` becomes `flag VALUE` when present; `check` (may be empty) vets the value.
  template <class T, class Check>
  EntryReader& flag(std::string_view key, std::string_view flag, Check check) {
    reader_.read_with(key, [&](const core::ConfigNode& n) -> core::Status {
      T value{};
      if (core::Status s = decode(n, value); !s) return s;
      if (std::string why = check(value); !why.empty()) return fail_at(n, why);
      options_.emplace_back(flag);
      options_.push_back(fmt::format("{}", value));
      return core::ok();
    });
    return *this;
  }
  template <class T>
  EntryReader& flag(std::string_view key, std::string_view flag) {
    return this->flag<T>(key, flag, [](const T&) { return std::string(); });
  }

  // The options `lvmagp sim` and `lvmagp actor KIND` share (commands_sim.cpp add_common).
  EntryReader& simulator_options() {
    flag<double>("speed", "--speed", [](double v) {
      return v > 0.0 && std::isfinite(v) ? std::string() : fmt::format("speed {} must be > 0", v);
    });
    flag<std::string>("world", "--world", [](const std::string& v) {
      auto p = sim::world_preset(v);
      return p ? std::string() : p.error().message;
    });
    flag<int>("seed", "--seed", [](int v) {
      return v >= 0 ? std::string() : fmt::format("seed {} must be >= 0", v);
    });
    flag<std::string>("start", "--start");
    flag<std::string>("catalog", "--catalog", [](const std::string& v) {
      return v == "default" || v == "synthetic"
                 ? std::string()
                 : fmt::format("catalog '{}' must be default or synthetic", v);
    });
    return flag<std::string>("data_dir", "--data-dir");
  }

 private:
  core::ConfigReader reader_;
  std::vector<std::string>& options_;
};

struct Top {
  std::string broker;
  std::string config;
  std::string log_dir;
  RestartOptions restart;
  BrokerControl broker_control;
  std::optional<core::ConfigNode> processes, config_node, restart_node;
};

core::Result<Top> read_top(const core::ConfigNode& root) {
  if (!root.is_map() && !root.is_null())
    return tl::unexpected(
        root.error("expected a map of broker, config, log_dir, restart, broker_control and "
                   "processes, got " +
                   root.describe()));
  Top top;
  core::ConfigReader r(root);
  r.read("broker", top.broker)
      .read("config", top.config)
      .read("log_dir", top.log_dir)
      .read("restart", top.restart)
      .read("broker_control", top.broker_control)
      .read_with("processes", [&](const core::ConfigNode& n) {
        top.processes = n;
        return core::ok();
      });
  if (core::Status s = r.finish(); !s) return tl::unexpected(s.error());
  top.config_node = root.get("config");
  top.restart_node = root.get("restart");
  if (top.restart_node) {
    if (core::Status s = top.restart.validate("restart"); !s) {
      // At the key the rule names, else at `restart:`.
      core::ConfigNode at = *top.restart_node;
      for (const core::ConfigEntry& e : top.restart_node->entries())
        if (s.error().message.find("restart." + e.key + " ") != std::string::npos) at = e.value;
      return tl::unexpected(at.error(s.error().message));
    }
  }
  if (!top.processes || top.processes->size() == 0 || !top.processes->is_sequence())
    return tl::unexpected(
        (top.processes ? *top.processes : root)
            .error("expected `processes:`, a list of at least one {kind: ...} entry (kinds: " +
                   join({std::begin(kKinds), std::end(kKinds)}, ", ") + ")"));
  return top;
}

// One entry of `processes:`: its ChildSpec (log_path not yet set). `url` and `config` go into
// argv; `observatory` is what `config` describes.
core::Result<ChildSpec> read_entry(const core::ConfigNode& node, const DeployInputs& in,
                                   const std::string& url, const std::string& config,
                                   const core::ObservatoryConfig& observatory) {
  if (!node.is_map())
    return tl::unexpected(node.error("expected a map {kind: ...}, got " + node.describe()));
  ChildSpec spec;
  spec.location = node.location();
  const auto kind_node = node.get("kind");
  if (!kind_node) return tl::unexpected(node.error("missing required key 'kind'"));
  const std::vector<std::string> kinds(std::begin(kKinds), std::end(kKinds));
  if (!kind_node->is_scalar() ||
      std::find(kinds.begin(), kinds.end(), kind_node->text()) == kinds.end())
    return tl::unexpected(kind_node->error(
        fmt::format("unknown kind {} (kinds: {})", kind_node->describe(), join(kinds, ", "))));
  spec.kind = kind_node->text();

  // Every key is read (and typed) first, so a misspelt key is reported before what it meant.
  std::vector<std::string> options, extra;
  EntryReader entry(node, options);
  core::ConfigReader& r = entry.reader();
  r.read_with("kind", [](const core::ConfigNode&) { return core::ok(); }).read("args", extra);
  std::vector<std::string> tels;
  for (const auto& [name, t] : observatory.telescopes) tels.push_back(name);
  bool truth = false;
  std::string tel, name, version;
  if (spec.kind == "sim") {
    r.read("telescopes", tels).read("truth_actor", truth);
    entry.simulator_options();
  } else if (spec.kind == "echo") {
    r.read("name", name).read("version", version);
  } else {
    r.read("telescope", tel);
    if (is_instrument(spec.kind)) entry.simulator_options();
  }
  if (core::Status s = r.finish(); !s) return tl::unexpected(s.error());
  const char* required = spec.kind == "sim" ? nullptr : spec.kind == "echo" ? "name" : "telescope";
  if (required != nullptr && !node.get(required))
    return tl::unexpected(node.error(fmt::format("missing required key '{}'", required)));

  std::vector<std::string>& argv = spec.argv;
  argv.push_back(in.executable);
  if (spec.kind == "sim") {
    if (const auto n = node.get("telescopes")) {
      if (tels.empty()) return tl::unexpected(n->error("expected at least one telescope"));
      const auto items = n->items();
      for (std::size_t i = 0; i < tels.size(); ++i) {
        if (core::Status s = check_telescope(items[i], tels[i], observatory); !s)
          return tl::unexpected(s.error());
        if (std::count(tels.begin(), tels.end(), tels[i]) > 1)
          return tl::unexpected(
              items[i].error(fmt::format("telescope '{}' is listed twice", tels[i])));
      }
    }
    argv.insert(argv.end(), {"sim", "--amqp", url, "--telescopes", join(tels, ",")});
    spec.name = "sim-" + join(tels, "-");
    for (const auto& t : tels) {
      const auto served = sim_actors(t, observatory.telescopes.find(t)->second);
      spec.actors.insert(spec.actors.end(), served.begin(), served.end());
    }
    if (truth) {
      options.emplace_back("--truth-actor");
      spec.actors.emplace_back("lvm.sim");  // the simulator's truth (apps/lvmagp/demo_truth.hpp)
    }
  } else if (spec.kind == "echo") {
    if (name.empty() || name.find_first_of(" \t/") != std::string::npos)
      return tl::unexpected(node.get("name")->error(
          fmt::format("actor name {} must be a non-empty word without '/' (it also names the "
                      "log file)",
                      node.get("name")->describe())));
    argv.insert(argv.end(), {"actor", "echo", "--name", name, "--amqp", url});
    if (!version.empty()) argv.insert(argv.end(), {"--version", version});
    spec.name = name;
  } else {
    // guider and the instrument kinds: one actor of one telescope.
    const core::ConfigNode tel_node = *node.get("telescope");
    if (core::Status s = check_telescope(tel_node, tel, observatory); !s)
      return tl::unexpected(s.error());
    if (std::string why = missing_device(spec.kind, observatory.telescopes.find(tel)->second);
        !why.empty())
      return tl::unexpected(tel_node.error(
          fmt::format("telescope '{}' has {}, so no lvm.{}.{}", tel, why, tel, spec.kind)));
    argv.insert(argv.end(), {"actor", spec.kind, "--telescope", tel, "--amqp", url});
    spec.name = "lvm." + tel + "." + spec.kind;
    // `lvmagp actor guider --name N` serves N instead: the duplicate check must see N.
    for (std::size_t i = 0; spec.kind == "guider" && i < extra.size(); ++i) {
      std::string renamed;
      if (extra[i] == "--name" && i + 1 < extra.size())
        renamed = extra[i + 1];
      else if (extra[i].starts_with("--name="))
        renamed = extra[i].substr(7);
      if (renamed.empty()) continue;
      if (renamed.find_first_of(" \t/") != std::string::npos)
        return tl::unexpected(node.get("args")->error(fmt::format(
            "actor name '{}' must be a word without '/' (it also names the log file)", renamed)));
      spec.name = renamed;
    }
  }
  if (spec.actors.empty()) spec.actors.push_back(spec.name);
  // `lvmagp actor echo` has no observatory to configure.
  if (!config.empty() && spec.kind != "echo") argv.insert(argv.end(), {"--config", config});
  argv.insert(argv.end(), options.begin(), options.end());
  argv.insert(argv.end(), extra.begin(), extra.end());
  return spec;
}

}  // namespace

core::Result<Deployment> parse_deployment(const core::ConfigNode& root, const DeployInputs& in) {
  auto top = read_top(root);
  if (!top) return tl::unexpected(top.error());
  Deployment d;
  d.restart = top->restart;
  d.broker_control = top->broker_control;
  d.config = top->config;
  d.broker = !in.amqp.empty() ? in.amqp : !top->broker.empty() ? top->broker : in.env_amqp;
  d.log_dir = !in.log_dir.empty()     ? in.log_dir
              : !top->log_dir.empty() ? top->log_dir
                                      : std::string(kDefaultLogDir);
  // Relative to the working directory, which the children share.
  auto loaded = core::load_observatory_config_or_default(top->config);
  if (!loaded) return tl::unexpected(top->config_node->error(loaded.error().message));
  const core::ObservatoryConfig& observatory = *loaded;
  // Who serves each actor name (the entry's node and kind): one server per name.
  std::map<std::string, std::pair<core::ConfigNode, std::string>> served;
  for (const core::ConfigNode& item : top->processes->items()) {
    auto spec = read_entry(item, in, d.broker, top->config, observatory);
    if (!spec) return tl::unexpected(spec.error());
    for (const auto& actor : spec->actors) {
      auto [it, fresh] = served.try_emplace(actor, item, spec->kind);
      const auto& [first, first_kind] = it->second;
      if (!fresh)
        return tl::unexpected(item.error(
            fmt::format("{} would be served twice: by {} (line {}, kind {}) and by this {}", actor,
                        first.path(), first.line(), first_kind, spec->kind)));
    }
    spec->log_path = (std::filesystem::path(d.log_dir) / (spec->name + ".log")).string();
    d.children.push_back(std::move(*spec));
  }
  if (!d.broker.empty()) {
    if (auto url = actor::parse_amqp_url(d.broker); !url) {
      const std::string where = !in.amqp.empty()       ? std::string("--amqp")
                                : !top->broker.empty() ? root.get("broker")->location()
                                                       : std::string("LVMAGP_AMQP_URL");
      return core::fail(core::ErrorCode::kParse, where + ": " + url.error().message);
    }
  }
  if (d.broker.empty())
    return core::fail(core::ErrorCode::kUnavailable,
                      root.file() +
                          ": no broker: set `broker: amqp://user:password@host:port/vhost` in "
                          "the file, pass --amqp URL or set LVMAGP_AMQP_URL");
  return d;
}

core::Result<Deployment> load_deployment(const std::string& path, const DeployInputs& in) {
  auto root = core::ConfigNode::load(path);
  if (!root) return tl::unexpected(root.error());
  return parse_deployment(*root, in);
}

std::string shell_line(const std::vector<std::string>& argv) {
  std::string out;
  for (const auto& a : argv) {
    if (!out.empty()) out += ' ';
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyz"
                                         "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                         "0123456789_./:@%+=,-") == std::string::npos;
    if (plain) {
      out += a;
      continue;
    }
    out += '\'';
    for (char c : a) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    out += '\'';
  }
  return out;
}

}  // namespace lvmagp::app::deploy
