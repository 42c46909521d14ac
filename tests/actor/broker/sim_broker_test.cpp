// `lvmagp sim --amqp URL` end to end over a private RabbitMQ node: the simulated sci telescope's
// instrument actors run in a child process (the lvmagp binary, as a deployment runs it) and the
// `lvmagp send` CLI, another child process, drives them: lvm.sci.pwi status at home, a slew, a
// bad target that fails with exit status 1 and leaves the mount where it was, a focuser move
// beyond its travel likewise, a second `sim` of the same telescope on the same broker (exit 1),
// and a `sim` with no broker (exit 4). The same actors on the in-process bus:
// tests/sim_devices/observatory_actors_test.cpp. Every wait has a time limit; every child is
// killed (SIGTERM, then SIGKILL) when its test ends, and dies with this process
// (PR_SET_PDEATHSIG).
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../../support/broker_suite.hpp"
#include "actor/json.hpp"

namespace lvmagp::actor {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kCli = LVMAGP_CLI;
// LCO's geodetic latitude (Las Campanas, du Pont/LVM site; the observatory config's default).
constexpr double kLcoLatitudeDeg = -29.0146;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// One child process running `lvmagp ARGS...`, stdout and stderr into files of a private
// directory. The destructor ends it: SIGTERM, up to 10 s, then SIGKILL.
class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    char tmpl[] = "/tmp/lvmagp-sim-broker-XXXXXX";
    if (mkdtemp(tmpl) != nullptr) dir_ = tmpl;
    const std::string out = (dir_ / "stdout").string(), err = (dir_ / "stderr").string();
    std::vector<std::string> argv = {kCli};
    argv.insert(argv.end(), args.begin(), args.end());
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ == 0) {
      // The child: dies with the test process, never outlives it.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (o < 0 || e < 0) _exit(127);
      dup2(o, STDOUT_FILENO);
      dup2(e, STDERR_FILENO);
      std::vector<char*> cargv;
      for (auto& a : argv) cargv.push_back(a.data());
      cargv.push_back(nullptr);
      execv(cargv[0], cargv.data());
      _exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGTERM);
      if (wait(10s) < 0) {
        kill(pid_, SIGKILL);
        int st = 0;
        waitpid(pid_, &st, 0);
      }
    }
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }

  bool started() const { return pid_ > 0 && !dir_.empty(); }
  std::string out() const { return slurp(dir_ / "stdout"); }
  std::string err() const { return slurp(dir_ / "stderr"); }

  // Waits (at most `limit`) until stdout contains `text`; false if the child exits first.
  bool wait_for_output(const std::string& text, Clock::duration limit) {
    const auto end = Clock::now() + limit;
    while (Clock::now() < end) {
      if (out().find(text) != std::string::npos) return true;
      if (poll_exit()) return out().find(text) != std::string::npos;
      std::this_thread::sleep_for(50ms);  // test-only polling of the child's output file
    }
    return false;
  }
  // Waits (at most `limit`) for the child to exit: its exit status, 128 + signal number if a
  // signal ended it, -1 if it is still running.
  int wait(Clock::duration limit) {
    const auto end = Clock::now() + limit;
    while (!poll_exit()) {
      if (Clock::now() >= end) return -1;
      std::this_thread::sleep_for(20ms);  // test-only polling of waitpid
    }
    return status_;
  }

 private:
  bool poll_exit() {
    if (exited_) return true;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) != pid_) return false;
    exited_ = true;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return true;
  }

  std::filesystem::path dir_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

// `lvmagp ARGS...` to its end (killed after `limit`): exit status, stdout, stderr.
struct CliRun {
  int status = -1;
  std::string out, err;
};
CliRun run_cli(const std::vector<std::string>& args, Clock::duration limit = 60s) {
  Child c(args);
  CliRun r;
  if (!c.started()) return r;
  r.status = c.wait(limit);
  r.out = c.out();
  r.err = c.err();
  return r;
}

// The replies `lvmagp send --json` printed, one JSON object a line.
std::vector<Json> replies(const std::string& out) {
  std::vector<Json> v;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    Json j = Json::parse(line, nullptr, false);
    if (!j.is_discarded()) v.push_back(std::move(j));
  }
  return v;
}

// One broker for the suite (a node takes seconds to boot).
class SimBroker : public testing::BrokerSuite {
 protected:
  // `lvmagp send ACTOR COMMAND --amqp URL --json`, bounded by send's own --timeout and a kill.
  CliRun send(const std::string& actor, const std::string& command) {
    return run_cli({"send", actor, command, "--amqp", broker_->url(), "--json", "--timeout", "30"});
  }
  // The keywords of the last reply of `r` (null if there is none).
  static Json last_keywords(const CliRun& r) {
    auto v = replies(r.out);
    return v.empty() ? Json() : v.back()["keywords"];
  }
  static std::string last_code(const CliRun& r) {
    auto v = replies(r.out);
    return v.empty() ? std::string() : v.back()["code"].get<std::string>();
  }
  std::unique_ptr<Child> start_sim() {
    // The agcam frames go to the test's scratch space, not lvmcam's /data/agcam.
    auto c = std::make_unique<Child>(std::vector<std::string>{
        "sim", "--amqp", broker_->url(), "--telescopes", "sci", "--speed", "5", "--seed", "7",
        "--data-dir", ::testing::TempDir() + "lvmagp_sim_broker_frames"});
    EXPECT_TRUE(c->started());
    // The start-up line names every actor once all are consuming (the catalog loads first).
    EXPECT_TRUE(
        c->wait_for_output("lvmagp sim: 4 actors running on amqp at speed 5: lvm.sci.pwi "
                           "lvm.sci.foc lvm.sci.km lvm.sci.agcam",
                           90s))
        << "stdout: " << c->out() << "\nstderr: " << c->err();
    return c;
  }
};

TEST_F(SimBroker, SendDrivesTheSimulatedMountOverRabbitMq) {
  auto sim = start_sim();
  if (HasFailure()) return;

  // Status at home: the mount starts at the zenith, so the declination of date it reports is
  // the site's latitude. 0.05 deg: the simulated servo and wind jitter (~0.01 deg) plus
  // nutation and aberration in the apparent place (~20").
  CliRun r = send("lvm.sci.pwi", "status");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  auto all = replies(r.out);
  ASSERT_GE(all.size(), 2u) << r.out;
  EXPECT_EQ(all.front()["code"], ">");
  EXPECT_EQ(all.back()["code"], ":");
  EXPECT_EQ(all.back()["sender"], "lvm.sci.pwi");
  Json k = last_keywords(r);
  EXPECT_TRUE(k["is_connected"].get<bool>());
  EXPECT_TRUE(k["is_enabled"].get<bool>());
  EXPECT_FALSE(k["is_slewing"].get<bool>());
  EXPECT_NEAR(k["altitude_degs"].get<double>(), 90.0, 0.05);
  EXPECT_NEAR(k["dec_apparent_degs"].get<double>(), kLcoLatitudeDeg, 0.05);
  const double ra_h = k["ra_j2000_hours"].get<double>();
  EXPECT_TRUE(ra_h >= 0.0 && ra_h < 24.0) << ra_h;
  EXPECT_TRUE(k["axis0"].is_object() && k["axis1"].is_object()) << dump_json(k);

  // A slew to alt 60, az 180 (due south): the declination there is the latitude minus 30 deg.
  // Same tolerances; azimuth 0.1 deg (jitter / cos(alt)).
  r = send("lvm.sci.pwi", "gotoAltAzJ2000 60 180");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_EQ(last_code(r), ":");
  k = last_keywords(r);
  EXPECT_FALSE(k["is_slewing"].get<bool>());
  EXPECT_NEAR(k["altitude_degs"].get<double>(), 60.0, 0.05);
  EXPECT_NEAR(k["azimuth_degs"].get<double>(), 180.0, 0.1);
  EXPECT_NEAR(k["dec_apparent_degs"].get<double>(), kLcoLatitudeDeg - 30.0, 0.05);

  // Bad input: Dec 95 fails (`f`, exit status 1) with the reason, and the mount stays put.
  r = send("lvm.sci.pwi", "gotoRaDecJ2000 1.0 95");
  EXPECT_EQ(r.status, 1) << r.out << r.err;
  EXPECT_EQ(last_code(r), "f") << r.out;
  EXPECT_NE(last_keywords(r).value("error", std::string()).find("Dec 95"), std::string::npos)
      << r.out;
  r = send("lvm.sci.pwi", "status");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  k = last_keywords(r);
  EXPECT_FALSE(k["is_slewing"].get<bool>());
  EXPECT_NEAR(k["altitude_degs"].get<double>(), 60.0, 0.05);
  EXPECT_NEAR(k["azimuth_degs"].get<double>(), 180.0, 0.1);

  // The telescope's other actors answer on the same broker.
  for (const char* a : {"lvm.sci.foc", "lvm.sci.km", "lvm.sci.agcam"}) {
    r = send(a, "ping");
    EXPECT_EQ(r.status, 0) << a << ": " << r.out << r.err;
    EXPECT_EQ(last_keywords(r).value("text", std::string()), "Pong.") << a << ": " << r.out;
  }
  // A focuser move beyond its travel fails and leaves the position.
  r = send("lvm.sci.foc", "getPosition");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  const Json before = last_keywords(r);
  r = send("lvm.sci.foc", "moveAbsolute 500 DT");
  EXPECT_EQ(r.status, 1) << r.out << r.err;
  EXPECT_EQ(last_code(r), "f") << r.out;
  r = send("lvm.sci.foc", "getPosition");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_EQ(last_keywords(r)["Position"], before["Position"]) << r.out;

  // A second `sim` of the same telescope on the same broker exits 1 (its actors' queues are
  // held), and the first serves on. (One test: every test of this binary boots a broker.)
  CliRun second = run_cli(
      {"sim", "--amqp", broker_->url(), "--telescopes", "sci", "--speed", "5", "--seed", "7"});
  EXPECT_EQ(second.status, 1) << second.out << second.err;
  EXPECT_NE(second.err.find("another instance of the same actor"), std::string::npos) << second.err;
  r = send("lvm.sci.pwi", "ping");
  EXPECT_EQ(r.status, 0) << r.out << r.err;
}

// No broker needed (so no node is booted for it).
TEST(SimCli, SimWithoutABrokerExitsFour) {
  // Port 1 on loopback: nothing listens, the connection is refused at once.
  CliRun r = run_cli({"sim", "--amqp", "amqp://guest:guest@127.0.0.1:1/", "--telescopes", "sci"});
  EXPECT_EQ(r.status, 4) << r.out << r.err;
  EXPECT_EQ(r.out.find("actors running"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace lvmagp::actor
