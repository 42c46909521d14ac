// lvmagp fuzz: hostile commands from every actor's own command model over the in-process bus of
// the embedded observatory, and over a private RabbitMQ node (skipped without rabbitmq-server):
// each answered, nothing changed by a refusal, no mount below its limit, every actor alive
// after; and bad arguments exit 2 before anything runs.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "../support/broker_suite.hpp"
#include "../support/test_scale.hpp"
#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

TEST(Fuzz, EveryActorAnswersEveryHostileCommand) {
  // A fifth under the sanitizers (tests/support/test_scale.hpp); commands that run on (a guide,
  // an exposure loop) are stopped after two virtual minutes.
  const int n = testing::frames_for_build(400, 80);
  CliRun r = run_cli({"fuzz", "--commands", std::to_string(n), "--seconds", "600", "--deadline",
                      "120", "--telescopes", "sci,spec", "--seed", "3", "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["commands"], n);
  EXPECT_TRUE(j["defects"].empty()) << j["defects"].dump(2);
  // Both telescopes' instrument actors and guiders: lvm.sci.{agcam,foc,guider,km,pwi} and
  // lvm.spec.{agcam,fibsel,foc,guider,pwi}.
  ASSERT_EQ(j["by_actor"].size(), 10u) << j["by_actor"].dump();
  long sent = 0, done = 0, failed = 0;
  for (const auto& [name, c] : j["by_actor"].items()) {
    EXPECT_GT(c["sent"].get<long>(), n / 40) << name;
    EXPECT_EQ(c["unanswered"], 0) << name;
    sent += c["sent"].get<long>();
    done += c["done"].get<long>();
    failed += c["failed"].get<long>();
  }
  EXPECT_EQ(sent, n);
  EXPECT_EQ(done + failed, n);  // a final reply for each
  // Every mutation was sent; the well-formed ones mostly succeed, the garbage never does.
  EXPECT_EQ(j["by_mutation"].size(), 11u) << j["by_mutation"].dump();
  EXPECT_GT(j["by_mutation"]["valid"]["done"].get<long>(), n / 10);
  EXPECT_EQ(j["by_mutation"]["garbage"]["done"], 0);
  EXPECT_GT(j["by_mutation"]["long-string"]["sent"].get<long>(), n / 100);
}

// The same over RabbitMQ: every actor and the fuzzer on its own connection to the broker, the
// commands (1 MB strings, invalid UTF-8, random bytes among them) crossing it as bytes, on a
// clock 20 times faster than real time.
class FuzzBroker : public testing::BrokerSuite {};

TEST_F(FuzzBroker, EveryActorAnswersEveryHostileCommandOverRabbitMq) {
  const int n = testing::frames_for_build(150, 60);
  CliRun r = run_cli({"fuzz", "--amqp", broker_->url(), "--speed", "20", "--commands",
                      std::to_string(n), "--seconds", "600", "--deadline", "120", "--telescopes",
                      "sci", "--seed", "5", "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["transport"], "amqp");
  EXPECT_EQ(j["commands"], n);
  EXPECT_TRUE(j["defects"].empty()) << j["defects"].dump(2);
  ASSERT_EQ(j["by_actor"].size(), 5u) << j["by_actor"].dump();  // lvm.sci.{agcam,foc,guider,km,pwi}
  long done = 0, failed = 0;
  for (const auto& [name, c] : j["by_actor"].items()) {
    EXPECT_EQ(c["unanswered"], 0) << name;
    done += c["done"].get<long>();
    failed += c["failed"].get<long>();
  }
  EXPECT_EQ(done + failed, n);
  EXPECT_GT(j["by_mutation"]["long-string"]["sent"].get<long>(), 0);
  EXPECT_EQ(j["by_mutation"]["garbage"]["done"], 0);
}

TEST(Fuzz, NoBrokerExitsWith4) {
  CliRun r = run_cli({"fuzz", "--amqp", "amqp://guest:guest@127.0.0.1:1/", "--commands", "1"});
  EXPECT_EQ(r.code, 4) << r.out << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(Fuzz, BadArgumentsExitWith2) {
  CliRun r = run_cli({"fuzz", "--seconds", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--seconds"), std::string::npos) << r.err;
  r = run_cli({"fuzz", "--telescopes", "sci,skyn"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown telescope 'skyn'"), std::string::npos) << r.err;
  r = run_cli({"fuzz", "--speed", "0", "--amqp", "amqp://guest:guest@127.0.0.1:1/"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--speed"), std::string::npos) << r.err;
  r = run_cli({"fuzz", "--world", "mars"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--world"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

}  // namespace
}  // namespace lvmagp::app
