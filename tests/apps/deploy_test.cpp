// apps/lvmagp/deploy.hpp: a deployment YAML becomes each child's argv, actors and log; every
// bad file is an error naming file:line:key; the restart backoff against a hand-derived
// sequence; and `lvmagp run --dry-run`, in-process, prints the argv and starts nothing.
#include "lvmagp/deploy.hpp"
#include "lvmagp/run_faults.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli_test_util.hpp"

namespace lvmagp::app::deploy {
namespace {

using Argv = std::vector<std::string>;

const std::string kUrl = "amqp://guest:guest@localhost:5672/";
const std::string kLvmYaml = std::string(LVMAGP_SOURCE_DIR) + "/etc/lvm.yaml";

DeployInputs inputs() {
  DeployInputs in;
  in.executable = "/opt/lvmagp";
  return in;
}

core::Result<Deployment> parse(const std::string& text, const DeployInputs& in = inputs()) {
  auto root = core::ConfigNode::parse(text, "deploy.yaml");
  if (!root) return tl::unexpected(root.error());
  return parse_deployment(*root, in);
}

// The error parsing `text` gives; the test fails if it parses.
std::string error_of(const std::string& text, const DeployInputs& in = inputs()) {
  auto d = parse(text, in);
  EXPECT_FALSE(d) << "parsed:\n" << text;
  return d ? std::string() : d.error().message;
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

TEST(Deploy, EveryKindBecomesItsArgvActorsAndLog) {
  const auto d = parse("broker: " + kUrl + "\nconfig: " + kLvmYaml +
                       "\nlog_dir: /var/log/lvmagp\n"
                       "processes:\n"
                       "  - {kind: sim, telescopes: [skyw], speed: 5, world: lco, seed: 7, "
                       "truth_actor: true}\n"
                       "  - {kind: guider, telescope: sci}\n"
                       "  - {kind: pwi, telescope: sci, speed: 2.5, catalog: synthetic}\n"
                       "  - {kind: foc, telescope: sci}\n"
                       "  - {kind: km, telescope: sci}\n"
                       "  - {kind: agcam, telescope: sci, data_dir: /tmp/frames}\n"
                       "  - {kind: fibsel, telescope: spec, start: '2026-12-13T03:00:00'}\n"
                       "  - {kind: echo, name: lvm.test.echo, version: 1.2.3, args: [--help]}\n");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->broker, kUrl);
  EXPECT_EQ(d->log_dir, "/var/log/lvmagp");
  ASSERT_EQ(d->children.size(), 8u);
  const auto& c = d->children;
  EXPECT_EQ(c[0].argv,
            (Argv{"/opt/lvmagp", "sim", "--amqp", kUrl, "--telescopes", "skyw", "--config",
                  kLvmYaml, "--speed", "5", "--world", "lco", "--seed", "7", "--truth-actor"}));
  EXPECT_EQ(c[0].name, "sim-skyw");
  EXPECT_EQ(c[0].actors,
            (Argv{"lvm.skyw.pwi", "lvm.skyw.foc", "lvm.skyw.km", "lvm.skyw.agcam", "lvm.sim"}));
  EXPECT_EQ(c[0].log_path, "/var/log/lvmagp/sim-skyw.log");
  EXPECT_EQ(c[1].argv, (Argv{"/opt/lvmagp", "actor", "guider", "--telescope", "sci", "--amqp", kUrl,
                             "--config", kLvmYaml}));
  EXPECT_EQ(c[1].name, "lvm.sci.guider");
  EXPECT_EQ(c[1].actors, Argv{"lvm.sci.guider"});
  EXPECT_EQ(c[1].log_path, "/var/log/lvmagp/lvm.sci.guider.log");
  EXPECT_EQ(c[2].argv, (Argv{"/opt/lvmagp", "actor", "pwi", "--telescope", "sci", "--amqp", kUrl,
                             "--config", kLvmYaml, "--speed", "2.5", "--catalog", "synthetic"}));
  EXPECT_EQ(c[3].argv, (Argv{"/opt/lvmagp", "actor", "foc", "--telescope", "sci", "--amqp", kUrl,
                             "--config", kLvmYaml}));
  EXPECT_EQ(c[4].name, "lvm.sci.km");
  EXPECT_EQ(c[5].argv, (Argv{"/opt/lvmagp", "actor", "agcam", "--telescope", "sci", "--amqp", kUrl,
                             "--config", kLvmYaml, "--data-dir", "/tmp/frames"}));
  EXPECT_EQ(c[6].argv, (Argv{"/opt/lvmagp", "actor", "fibsel", "--telescope", "spec", "--amqp",
                             kUrl, "--config", kLvmYaml, "--start", "2026-12-13T03:00:00"}));
  EXPECT_EQ(c[6].actors, Argv{"lvm.spec.fibsel"});
  // echo has no observatory: no --config; `args` come last, verbatim.
  EXPECT_EQ(c[7].argv, (Argv{"/opt/lvmagp", "actor", "echo", "--name", "lvm.test.echo", "--amqp",
                             kUrl, "--version", "1.2.3", "--help"}));
  EXPECT_EQ(c[7].log_path, "/var/log/lvmagp/lvm.test.echo.log");
  EXPECT_TRUE(starts_with(c[7].location, "deploy.yaml:12: processes[7]")) << c[7].location;
}

TEST(Deploy, DefaultsAndWhatTheCommandLineOverrides) {
  const std::string text = "processes:\n  - {kind: sim}\n";
  DeployInputs in = inputs();
  in.env_amqp = "amqp://env:env@envhost:5672/";
  auto d = parse(text, in);
  ASSERT_TRUE(d) << d.error().message;
  // Every telescope of LVM at LCO; lvm.spec has a fiber selector and no K-mirror.
  EXPECT_EQ(d->children[0].argv, (Argv{"/opt/lvmagp", "sim", "--amqp", in.env_amqp, "--telescopes",
                                       "sci,skye,skyw,spec"}));
  EXPECT_EQ(d->children[0].actors.size(), 4u * 4u);
  EXPECT_EQ(d->children[0].actors.back(), "lvm.spec.agcam");
  EXPECT_EQ(d->children[0].log_path, std::string(kDefaultLogDir) + "/sim-sci-skye-skyw-spec.log");
  const RestartOptions defaults;
  EXPECT_EQ(d->restart.initial_s, defaults.initial_s);
  EXPECT_EQ(d->restart.max_s, 60.0);
  EXPECT_EQ(d->restart.reset_after_s, 60.0);
  EXPECT_EQ(d->restart.give_up_after, 3);

  // The file's broker beats LVMAGP_AMQP_URL; --amqp beats both; --log-dir beats log_dir.
  d = parse("broker: " + kUrl + "\nlog_dir: logs\n" + text, in);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->broker, kUrl);
  EXPECT_EQ(d->children[0].log_path, "logs/sim-sci-skye-skyw-spec.log");
  in.amqp = "amqp://cli:cli@clihost:5672/";
  in.log_dir = "/tmp/run-logs";
  d = parse("broker: " + kUrl + "\nlog_dir: logs\n" + text, in);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->broker, in.amqp);
  EXPECT_EQ(d->children[0].argv[3], in.amqp);
  EXPECT_EQ(d->children[0].log_path, "/tmp/run-logs/sim-sci-skye-skyw-spec.log");

  d = parse("broker: " + kUrl +
            "\nrestart: {initial_s: 0.5, max_s: 8, factor: 3, reset_after_s: 30, "
            "give_up_after: 5}\n" +
            text);
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->restart.initial_s, 0.5);
  EXPECT_EQ(d->restart.max_s, 8.0);
  EXPECT_EQ(d->restart.factor, 3.0);
  EXPECT_EQ(d->restart.reset_after_s, 30.0);
  EXPECT_EQ(d->restart.give_up_after, 5);
}

TEST(Deploy, EveryBadFileNamesFileLineAndKey) {
  const std::string b = "broker: " + kUrl + "\n";  // line 1
  struct Case {
    std::string text, want;
  };
  const std::vector<Case> cases = {
      {b + "brokr: x\nprocesses: [{kind: sim}]\n", "deploy.yaml:2: brokr: unknown key"},
      {b + "processes:\n  - {kind: pwx, telescope: sci}\n",
       "deploy.yaml:3: processes[0].kind: unknown kind 'pwx' (kinds: sim, guider, pwi, foc, km, "
       "fibsel, agcam, echo)"},
      {b + "processes:\n  - {telescope: sci}\n",
       "deploy.yaml:3: processes[0]: missing required key 'kind'"},
      {b + "processes:\n  - {kind: guider, telscope: sci}\n",
       "deploy.yaml:3: processes[0].telscope: unknown key"},
      {b + "processes:\n  - {kind: guider}\n",
       "deploy.yaml:3: processes[0]: missing required key 'telescope'"},
      {b + "processes:\n  - {kind: pwi, telescope: skyn}\n",
       "deploy.yaml:3: processes[0].telescope: unknown telescope 'skyn' (known: sci, skye, skyw, "
       "spec)"},
      {b + "processes:\n  - {kind: km, telescope: spec}\n",
       "deploy.yaml:3: processes[0].telescope: telescope 'spec' has no K-mirror"},
      {b + "processes:\n  - {kind: fibsel, telescope: sci}\n",
       "deploy.yaml:3: processes[0].telescope: telescope 'sci' has no fiber selector"},
      {b + "processes:\n  - {kind: echo}\n",
       "deploy.yaml:3: processes[0]: missing required key 'name'"},
      {b + "processes:\n  - {kind: echo, name: a/b}\n",
       "deploy.yaml:3: processes[0].name: actor name 'a/b' must be"},
      {b + "processes:\n  - {kind: guider, telescope: sci, speed: 2}\n",
       "deploy.yaml:3: processes[0].speed: unknown key"},  // a guider is not a simulator
      {b + "processes:\n  - {kind: pwi, telescope: sci, speed: fast}\n",
       "deploy.yaml:3: processes[0].speed: expected a number, got 'fast'"},
      {b + "processes:\n  - {kind: pwi, telescope: sci,\n     speed: 0}\n",
       "deploy.yaml:4: processes[0].speed: speed 0 must be > 0"},
      {b + "processes:\n  - {kind: sim, world: mars}\n", "deploy.yaml:3: processes[0].world:"},
      {b + "processes:\n  - {kind: sim, seed: -1}\n",
       "deploy.yaml:3: processes[0].seed: seed -1 must be >= 0"},
      {b + "processes:\n  - {kind: sim, catalog: gaia}\n",
       "deploy.yaml:3: processes[0].catalog: catalog 'gaia' must be default or synthetic"},
      {b + "processes:\n  - {kind: sim, telescopes: [sci, skyn]}\n",
       "deploy.yaml:3: processes[0].telescopes[1]: unknown telescope 'skyn'"},
      {b + "processes:\n  - {kind: sim, telescopes: [sci, sci]}\n",
       "deploy.yaml:3: processes[0].telescopes[0]: telescope 'sci' is listed twice"},
      {b + "processes:\n  - {kind: sim, telescopes: []}\n",
       "deploy.yaml:3: processes[0].telescopes: expected at least one telescope"},
      {b + "processes:\n  - {kind: pwi, telescope: sci, args: --fast}\n",
       "deploy.yaml:3: processes[0].args: expected a list, got '--fast'"},
      // Two servers of one actor name: sim serves every instrument actor of its telescopes.
      {b + "processes:\n  - {kind: sim, telescopes: [sci]}\n  - {kind: pwi, telescope: sci}\n",
       "deploy.yaml:4: processes[1]: lvm.sci.pwi would be served twice: by processes[0] (line 3, "
       "kind sim) and by this pwi"},
      {b + "processes:\n  - {kind: guider, telescope: sci}\n  - {kind: guider, telescope: sci}\n",
       "deploy.yaml:4: processes[1]: lvm.sci.guider would be served twice"},
      {b + "processes:\n  - {kind: echo, name: lvm.test.e}\n  - {kind: echo, name: lvm.test.e}\n",
       "deploy.yaml:4: processes[1]: lvm.test.e would be served twice"},
      // A guider renamed by its args serves that name (skye's guider as sci's).
      {b + "processes:\n  - {kind: guider, telescope: sci}\n"
           "  - {kind: guider, telescope: skye, args: [--name, lvm.sci.guider]}\n",
       "deploy.yaml:4: processes[1]: lvm.sci.guider would be served twice"},
      {b + "processes:\n  - {kind: guider, telescope: sci}\n"
           "  - {kind: guider, telescope: skye, args: ['--name=lvm.sci.guider']}\n",
       "deploy.yaml:4: processes[1]: lvm.sci.guider would be served twice"},
      {b + "processes:\n  - {kind: guider, telescope: sci, args: [--name, a/b]}\n",
       "deploy.yaml:3: processes[0].args: actor name 'a/b' must be"},
      {b + "processes: []\n", "deploy.yaml:2: processes: expected `processes:`"},
      {b, "deploy.yaml:1: expected `processes:`"},
      {b + "processes:\n  - guider\n", "deploy.yaml:3: processes[0]: expected a map {kind: ...}"},
      {b + "restart: {initial_s: 2, max_s: 1}\nprocesses: [{kind: sim}]\n",
       "deploy.yaml:2: restart.max_s: restart.max_s 1 must be >= initial_s (2)"},
      {b + "restart: {initial_s: 0}\nprocesses: [{kind: sim}]\n",
       "deploy.yaml:2: restart.initial_s: restart.initial_s 0 must be > 0"},
      {b + "restart: {give_up_after: 0}\nprocesses: [{kind: sim}]\n",
       "deploy.yaml:2: restart.give_up_after: restart.give_up_after 0 must be >= 1"},
      {b + "restart: {intial_s: 1}\nprocesses: [{kind: sim}]\n",
       "deploy.yaml:2: restart.intial_s: unknown key"},
      {b + "config: /nonexistent/observatory.yaml\nprocesses: [{kind: sim}]\n",
       "deploy.yaml:2: config: /nonexistent/observatory.yaml: cannot open"},
      {"broker: http://localhost/\nprocesses: [{kind: sim}]\n", "deploy.yaml:1: broker: "},
      {b + "processes: [{kind: sim}\n", "deploy.yaml:3: not valid YAML"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_TRUE(starts_with(e, c.want)) << "file:\n"
                                        << c.text << "want: " << c.want << "\ngot:  " << e;
  }
}

TEST(Deploy, NoBrokerIsUnavailableAndABadOverrideIsNamed) {
  auto d = parse("processes: [{kind: sim}]\n");
  ASSERT_FALSE(d);
  EXPECT_EQ(d.error().code, core::ErrorCode::kUnavailable);
  EXPECT_TRUE(starts_with(d.error().message, "deploy.yaml: no broker:")) << d.error().message;
  EXPECT_NE(d.error().message.find("--amqp"), std::string::npos);
  EXPECT_NE(d.error().message.find("LVMAGP_AMQP_URL"), std::string::npos);
  DeployInputs in = inputs();
  in.amqp = "amqps://secure/";
  EXPECT_TRUE(starts_with(error_of("processes: [{kind: sim}]\n", in), "--amqp: "))
      << error_of("processes: [{kind: sim}]\n", in);
  in.amqp.clear();
  in.env_amqp = "amqps://secure/";
  EXPECT_TRUE(starts_with(error_of("processes: [{kind: sim}]\n", in), "LVMAGP_AMQP_URL: "));
  auto missing = load_deployment("/nonexistent/deploy.yaml", inputs());
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, core::ErrorCode::kNotFound);
}

TEST(Deploy, TheExampleDeploymentIsValid) {
  // Its config: is relative to the working directory, as for the children.
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(LVMAGP_SOURCE_DIR);
  auto d = load_deployment("etc/deploy-sim.yaml", inputs());
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(d) << d.error().message;
  ASSERT_EQ(d->children.size(), 5u);
  EXPECT_EQ(d->children[0].kind, "sim");
  for (std::size_t i = 1; i < 5; ++i) EXPECT_EQ(d->children[i].kind, "guider");
  EXPECT_EQ(d->children[4].name, "lvm.spec.guider");
}

// `lvmagp run --faults`: the supervisor's kinds find their process, the simulator's go to the
// sim serving their telescope (clouds to every sim), and what a sim is given reads back, through
// the simulator's own parser, to the same faults.
TEST(RunFaults, EachFaultFindsItsProcessAndTheSimsReadTheirsBack) {
  auto d = parse("broker: " + kUrl + "\nconfig: " + kLvmYaml +
                 "\nbroker_control: {stop: [systemctl, stop, rabbitmq-server], start: [systemctl, "
                 "start, rabbitmq-server]}\n"
                 "processes:\n"
                 "  - {kind: sim, telescopes: [sci, skye]}\n"
                 "  - {kind: sim, telescopes: [spec]}\n"
                 "  - {kind: guider, telescope: sci}\n"
                 "  - {kind: echo, name: lvm.test.echo}\n");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->broker_control.stop, (Argv{"systemctl", "stop", "rabbitmq-server"}));
  auto root = core::ConfigNode::parse(
      "- {at_s: 90, kind: broker-restart, target: broker, duration_s: 5}\n"
      "- {at_s: 10, kind: guider-pause, target: sci, duration_s: 30}\n"
      "- {at_s: 20, kind: actor-crash, target: lvm.skye.agcam, duration_s: 3}\n"
      "- {at_s: 30, kind: disk-full, target: spec, duration_s: 60}\n"
      "- {at_s: 40, kind: camera-hang, target: skye.west, duration_s: 12.5}\n"
      "- {at_s: 50, kind: clouds, target: site, duration_s: 100}\n",
      "faults.yaml");
  ASSERT_TRUE(root);
  auto f = parse_run_faults(*root, *d, *core::load_observatory_config_or_default(kLvmYaml));
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_EQ(f->process.size(), 3u);
  EXPECT_EQ(f->process[0].kind, ProcessFaultKind::kGuiderPause);  // by time
  EXPECT_EQ(d->children.at(f->process[0].child).name, "lvm.sci.guider");
  EXPECT_EQ(f->process[0].probe_actors, (Argv{"lvm.sci.guider"}));
  EXPECT_EQ(f->process[1].kind, ProcessFaultKind::kActorCrash);
  EXPECT_EQ(f->process[1].child, 0);  // the sim of sci and skye serves lvm.skye.agcam
  EXPECT_EQ(f->process[1].probe_actors.size(), 8u);  // pwi, foc, km, agcam of both
  EXPECT_EQ(f->process[2].kind, ProcessFaultKind::kBrokerRestart);
  EXPECT_EQ(f->process[2].probe_actors.size(), 8u + 4u + 1u + 1u);
  EXPECT_EQ(f->process[2].location, "faults.yaml:1: [0]");
  ASSERT_EQ(f->device.size(), 2u);
  const auto& sci_skye = f->device.at(0);
  const auto& spec = f->device.at(1);
  ASSERT_EQ(sci_skye.size(), 2u);  // the camera hang and the clouds
  ASSERT_EQ(spec.size(), 2u);      // the disk and the clouds
  EXPECT_EQ(spec[0].kind, sim_devices::FaultKind::kDiskFull);
  EXPECT_EQ(sci_skye[1].kind, sim_devices::FaultKind::kClouds);
  // What the sim reads: the same faults.
  const auto text = faults_file_text(sci_skye);
  auto back_root = core::ConfigNode::parse(text, "sim.faults.yaml");
  ASSERT_TRUE(back_root) << text;
  auto back = sim_devices::parse_faults(
      *back_root,
      sim_devices::fault_targets(*core::load_observatory_config_or_default(kLvmYaml),
                                 {"sci", "skye"}),
      1e9);
  ASSERT_TRUE(back) << back.error().message << "\n" << text;
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ((*back)[0].target, "skye.west");
  EXPECT_DOUBLE_EQ((*back)[0].at_s, 40.0);
  EXPECT_DOUBLE_EQ((*back)[0].duration_s, 12.5);
  EXPECT_EQ((*back)[1].target, "site");
}

TEST(RunFaults, BadFaultsNameFileLineAndWhy) {
  auto d = parse("broker: " + kUrl + "\nconfig: " + kLvmYaml +
                 "\nprocesses:\n"
                 "  - {kind: guider, telescope: sci}\n"
                 "  - {kind: echo, name: lvm.test.echo}\n");
  ASSERT_TRUE(d) << d.error().message;
  const auto observatory = *core::load_observatory_config_or_default(kLvmYaml);
  auto error = [&](const std::string& text) {
    auto root = core::ConfigNode::parse(text, "faults.yaml");
    EXPECT_TRUE(root);
    auto f = parse_run_faults(*root, *d, observatory);
    EXPECT_FALSE(f) << text;
    return f ? std::string() : f.error().message;
  };
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string e = error("- {at_s: 1, kind: actor-crush, target: lvm.sci.guider, duration_s: 1}\n");
  EXPECT_TRUE(has(e, "faults.yaml:1") && has(e, "unknown fault kind 'actor-crush'") &&
              has(e, "actor-crash, guider-pause, broker-restart, camera-hang"))
      << e;
  e = error("- {at_s: 1, kind: actor-crash, target: lvm.sci.pwi, duration_s: 1}\n");
  EXPECT_TRUE(has(e, "no process of the deployment serves 'lvm.sci.pwi'") &&
              has(e, "lvm.sci.guider, lvm.test.echo"))
      << e;
  e = error("- {at_s: 1, kind: guider-pause, target: skye, duration_s: 1}\n");
  EXPECT_TRUE(has(e, "no guider process for telescope 'skye'")) << e;
  e = error("- {at_s: 1, kind: broker-restart, target: broker, duration_s: 1}\n");
  EXPECT_TRUE(has(e, "needs the deployment's `broker_control:")) << e;
  e = error("- {at_s: -1, kind: guider-pause, target: sci, duration_s: 1}\n");
  EXPECT_TRUE(has(e, "at_s -1 must be finite and >= 0")) << e;
  e = error("- {at_s: 1, kind: guider-pause, target: sci, duration_s: 0}\n");
  EXPECT_TRUE(has(e, "duration_s 0 must be finite and > 0")) << e;
  e = error("- {at_s: 1, kind: guider-pause, target: sci}\n");
  EXPECT_TRUE(has(e, "duration_s")) << e;
  e = error("- {at_s: 1, kind: disk-full, target: sci, duration_s: 5}\n");
  EXPECT_TRUE(has(e, "device faults go to the deployment's `sim` processes, and it has none")) << e;
  EXPECT_TRUE(has(error("broker: x\n"), "a faults file is a list"));
}

TEST(Backoff, DefaultsAreValid) {
  EXPECT_TRUE(RestartOptions{}.validate("restart"));
}

TEST(Backoff, DoublesFromOneSecondUpToSixty) {
  const Backoff b;
  // 1 * 2^(n-1), capped at 60: 1, 2, 4, 8, 16, 32, then 64 -> 60.
  const std::vector<double> want = {1, 2, 4, 8, 16, 32, 60, 60, 60};
  for (std::size_t i = 0; i < want.size(); ++i)
    EXPECT_EQ(b.next_delay(static_cast<int>(i) + 1), want[i]) << "failure " << i + 1;
  EXPECT_EQ(b.next_delay(0), 0.0);
  EXPECT_EQ(b.next_delay(10000), 60.0);  // no overflow past the cap
  Backoff other({.initial_s = 0.5, .max_s = 10, .factor = 3});
  EXPECT_EQ(other.next_delay(1), 0.5);
  EXPECT_EQ(other.next_delay(3), 4.5);   // 0.5 * 3^2
  EXPECT_EQ(other.next_delay(4), 10.0);  // 13.5, capped
}

TEST(Backoff, CrashesBackOffAndALongRunResets) {
  Backoff b;
  // A crash (SIGSEGV, 139) and two SIGKILLs (137) a few seconds apart: 1, 2, 4 s.
  for (double want : {1.0, 2.0, 4.0}) {
    const RestartDecision d = b.on_exit(3.0, want == 1.0 ? 139 : 137);
    EXPECT_FALSE(d.give_up);
    EXPECT_EQ(d.delay_s, want);
  }
  EXPECT_EQ(b.failures(), 3);
  // 59.9 s up is not yet healthy: the fourth failure waits 8 s.
  EXPECT_EQ(b.on_exit(59.9, 137).delay_s, 8.0);
  // 60 s up was: the next death is the first of a new run.
  RestartDecision d = b.on_exit(60.0, 137);
  EXPECT_EQ(d.delay_s, 1.0);
  EXPECT_EQ(d.failures, 1);
  EXPECT_EQ(b.on_exit(0.1, 0).delay_s, 2.0);  // a clean exit is restarted too
}

TEST(Backoff, GivesUpOnStatusOneOrTwoThreeTimesInARow) {
  Backoff b;
  RestartDecision d = b.on_exit(0.5, 1);
  EXPECT_FALSE(d.give_up);
  EXPECT_EQ(d.fatal_in_a_row, 1);
  EXPECT_EQ(d.delay_s, 1.0);
  d = b.on_exit(0.5, 2);
  EXPECT_FALSE(d.give_up);
  EXPECT_EQ(d.fatal_in_a_row, 2);
  EXPECT_EQ(d.delay_s, 2.0);
  // A crash in between breaks the row.
  d = b.on_exit(0.5, 137);
  EXPECT_EQ(d.fatal_in_a_row, 0);
  EXPECT_EQ(d.delay_s, 4.0);
  EXPECT_FALSE(b.on_exit(0.5, 1).give_up);
  EXPECT_FALSE(b.on_exit(0.5, 1).give_up);
  d = b.on_exit(0.5, 1);
  EXPECT_TRUE(d.give_up);
  EXPECT_EQ(d.fatal_in_a_row, 3);

  Backoff once({.give_up_after = 1});
  EXPECT_TRUE(once.on_exit(100.0, 2).give_up);
}

TEST(RunCommand, DryRunPrintsEachChildAndStartsNothing) {
  const auto dir = std::filesystem::path(LVMAGP_BINARY_DIR) / "deploy_test_dry_run";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "deploy.yaml").string();
  std::ofstream(file) << "processes:\n"
                         "  - {kind: guider, telescope: sci}\n"
                         "  - {kind: echo, name: lvm.test.echo, args: ['two words']}\n";
  const std::string logs = (dir / "logs").string();
  const CliRun r = run_cli({"run", file, "--dry-run", "--amqp", kUrl, "--log-dir", logs});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("2 processes from " + file + " on amqp://guest:***@localhost:5672/"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("lvm.sci.guider: "), std::string::npos) << r.out;
  // The children get the password; the printout shows it redacted.
  const std::string shown = "'amqp://guest:***@localhost:5672/'";  // quoted for the '*'
  EXPECT_NE(r.out.find(" actor guider --telescope sci --amqp " + shown + "\n  log: " + logs +
                       "/lvm.sci.guider.log\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(" actor echo --name lvm.test.echo --amqp " + shown +
                       " 'two words'\n  log: " + logs + "/lvm.test.echo.log\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find(":guest@"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(logs)) << "a dry run created the log directory";
  std::filesystem::remove_all(dir);
}

TEST(RunCommand, ABadFileExits2AndNoBrokerExits4) {
  const auto dir = std::filesystem::path(LVMAGP_BINARY_DIR) / "deploy_test_bad";
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "deploy.yaml").string();
  std::ofstream(file) << "processes:\n  - {kind: guider}\n";
  CliRun r = run_cli({"run", file, "--amqp", kUrl});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(file + ":2: processes[0]: missing required key 'telescope'"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_EQ(run_cli({"run", (dir / "missing.yaml").string(), "--amqp", kUrl}).code, 2);

  std::ofstream(file) << "processes:\n  - {kind: guider, telescope: sci}\n";
  const char* env = std::getenv("LVMAGP_AMQP_URL");
  const std::string saved = env != nullptr ? env : "";
  unsetenv("LVMAGP_AMQP_URL");
  r = run_cli({"run", file, "--dry-run"});
  if (!saved.empty()) setenv("LVMAGP_AMQP_URL", saved.c_str(), 1);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("no broker"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lvmagp::app::deploy
