#include "lvmagp/run_faults.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lvmagp::app::deploy {
namespace {

constexpr std::array<std::pair<std::string_view, ProcessFaultKind>, 3> kProcessKinds{{
    {"actor-crash", ProcessFaultKind::kActorCrash},
    {"guider-pause", ProcessFaultKind::kGuiderPause},
    {"broker-restart", ProcessFaultKind::kBrokerRestart},
}};

// Every kind a deployment takes: the supervisor's and the simulator's (but its in-process
// guider-pause, which the supervisor's replaces).
std::vector<std::string> known_kinds() {
  std::vector<std::string> kinds;
  for (const auto& [name, kind] : kProcessKinds) kinds.emplace_back(name);
  for (int k = 0;; ++k) {
    const auto name = sim_devices::to_string(static_cast<sim_devices::FaultKind>(k));
    if (name == "unknown") break;
    if (name != "guider-pause") kinds.emplace_back(name);
  }
  return kinds;
}

// The child serving `actor`, or -1.
int child_serving(const Deployment& d, std::string_view actor) {
  for (std::size_t i = 0; i < d.children.size(); ++i) {
    const auto& a = d.children[i].actors;
    if (std::find(a.begin(), a.end(), actor) != a.end()) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> all_actors(const Deployment& d) {
  std::vector<std::string> out;
  for (const auto& c : d.children) out.insert(out.end(), c.actors.begin(), c.actors.end());
  return out;
}

// The target's child and the actors to ask once the fault clears.
core::Status place_process_fault(const core::ConfigNode& node, const Deployment& d,
                                 ProcessFault& f) {
  switch (f.kind) {
    case ProcessFaultKind::kActorCrash:
      f.child = child_serving(d, f.target);
      if (f.child < 0)
        return tl::unexpected(node.error(
            fmt::format("actor-crash: no process of the deployment serves '{}' (actors: {})",
                        f.target, fmt::join(all_actors(d), ", "))));
      f.probe_actors = d.children[static_cast<std::size_t>(f.child)].actors;
      return core::ok();
    case ProcessFaultKind::kGuiderPause:
      f.child = child_serving(d, "lvm." + f.target + ".guider");
      if (f.child < 0 || d.children[static_cast<std::size_t>(f.child)].kind != "guider")
        return tl::unexpected(node.error(fmt::format(
            "guider-pause: the deployment has no guider process for telescope '{}' (lvm.{}.guider)",
            f.target, f.target)));
      f.probe_actors = {"lvm." + f.target + ".guider"};
      return core::ok();
    case ProcessFaultKind::kBrokerRestart:
      if (f.target != "broker")
        return tl::unexpected(
            node.error(fmt::format("broker-restart: target '{}' must be 'broker'", f.target)));
      if (d.broker_control.empty())
        return tl::unexpected(node.error(
            "broker-restart needs the deployment's `broker_control: {stop: [...], start: "
            "[...]}`, the commands that stop and start the broker"));
      f.probe_actors = all_actors(d);
      return core::ok();
  }
  return core::ok();
}

core::Result<ProcessFault> parse_process_fault(const core::ConfigNode& node, ProcessFaultKind kind,
                                               const Deployment& d) {
  ProcessFault f;
  f.kind = kind;
  f.location = node.location();
  std::string kind_text;
  core::ConfigReader r(node);
  r.require("at_s", f.at_s)
      .require("kind", kind_text)
      .require("target", f.target)
      .require("duration_s", f.duration_s);
  if (auto s = r.finish(); !s) return tl::unexpected(s.error());
  if (!(f.at_s >= 0.0 && std::isfinite(f.at_s)))
    return tl::unexpected(node.error(fmt::format("at_s {} must be finite and >= 0", f.at_s)));
  if (!(f.duration_s > 0.0 && std::isfinite(f.duration_s)))
    return tl::unexpected(
        node.error(fmt::format("duration_s {} must be finite and > 0", f.duration_s)));
  if (auto s = place_process_fault(node, d, f); !s) return tl::unexpected(s.error());
  return f;
}

// The sim children and the telescopes whose devices each simulates (it serves lvm.TEL.pwi).
std::map<std::string, int> sim_of_telescope(const Deployment& d,
                                            const core::ObservatoryConfig& observatory) {
  std::map<std::string, int> out;
  for (std::size_t i = 0; i < d.children.size(); ++i) {
    if (d.children[i].kind != "sim") continue;
    for (const auto& [tel, cfg] : observatory.telescopes)
      if (child_serving(d, "lvm." + tel + ".pwi") == static_cast<int>(i))
        out.emplace(tel, static_cast<int>(i));
  }
  return out;
}

core::Status add_device_fault(const core::ConfigNode& node, const Deployment& d,
                              const core::ObservatoryConfig& observatory, RunFaults& out) {
  const auto sims = sim_of_telescope(d, observatory);
  if (sims.empty())
    return tl::unexpected(
        node.error("device faults go to the deployment's `sim` processes, and it has none"));
  std::vector<std::string> tels;
  for (const auto& [tel, child] : sims) tels.push_back(tel);
  // The sim's own rule, with no end to the run: a sim serves until it is stopped.
  constexpr double kNoEnd = 1e12;
  auto f = sim_devices::parse_fault(node, sim_devices::fault_targets(observatory, tels), kNoEnd);
  if (!f) return tl::unexpected(f.error());
  if (f->kind == sim_devices::FaultKind::kClouds) {
    std::set<int> children;
    for (const auto& [tel, child] : sims) children.insert(child);
    for (int child : children) out.device[child].push_back(*f);
    return core::ok();
  }
  out.device[sims.at(f->target.substr(0, f->target.find('.')))].push_back(*f);
  return core::ok();
}

}  // namespace

std::string_view to_string(ProcessFaultKind kind) {
  for (const auto& [name, k] : kProcessKinds)
    if (k == kind) return name;
  return "unknown";
}

core::Result<RunFaults> parse_run_faults(const core::ConfigNode& root, const Deployment& d,
                                         const core::ObservatoryConfig& observatory) {
  RunFaults out;
  if (root.is_null()) return out;
  if (!root.is_sequence())
    return tl::unexpected(root.error(
        "a faults file is a list of {at_s, kind, target, duration_s}, not " + root.describe()));
  const std::vector<std::string> kinds = known_kinds();
  for (const core::ConfigNode& item : root.items()) {
    const auto kind = item.is_map() ? item.get("kind") : std::nullopt;
    if (!kind || !kind->is_scalar())
      return tl::unexpected(item.error("expected a map {at_s, kind, target, duration_s}"));
    if (std::find(kinds.begin(), kinds.end(), kind->text()) == kinds.end())
      return tl::unexpected(kind->error(fmt::format("unknown fault kind '{}' (kinds: {})",
                                                    kind->text(), fmt::join(kinds, ", "))));
    const auto p = std::find_if(kProcessKinds.begin(), kProcessKinds.end(),
                                [&](const auto& k) { return k.first == kind->text(); });
    if (p != kProcessKinds.end()) {
      auto f = parse_process_fault(item, p->second, d);
      if (!f) return tl::unexpected(f.error());
      out.process.push_back(std::move(*f));
    } else if (auto s = add_device_fault(item, d, observatory, out); !s) {
      return tl::unexpected(s.error());
    }
  }
  std::stable_sort(out.process.begin(), out.process.end(),
                   [](const ProcessFault& a, const ProcessFault& b) { return a.at_s < b.at_s; });
  return out;
}

core::Result<RunFaults> load_run_faults(const std::string& path, const Deployment& d) {
  auto root = core::ConfigNode::load(path);
  if (!root) return tl::unexpected(root.error());
  auto observatory = core::load_observatory_config_or_default(d.config);
  if (!observatory) return tl::unexpected(observatory.error());
  return parse_run_faults(*root, d, *observatory);
}

std::string faults_file_text(const std::vector<sim_devices::Fault>& faults) {
  std::string out = "# written by lvmagp run --faults for this sim process\n";
  for (const auto& f : faults) out += sim_devices::fault_yaml(f) + "\n";
  return out;
}

}  // namespace lvmagp::app::deploy
