// AmqpTransport without a broker: URLs, options, backoff, a refused connection. The cases against
// a private RabbitMQ node are in broker/amqp_broker_test.cpp (label "broker").
#include "actor/amqp_transport.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <set>

#include <nlohmann/json.hpp>
#include <thread>

#include "inbox.hpp"

namespace lvmagp::actor {
namespace {

using namespace std::chrono_literals;

using test::await_status;
using test::Inbox;

// ---------------------------------------------------------------------------------------------
// No broker needed

TEST(AmqpUrl, CluDefaultsAndDeploymentForm) {
  AmqpUrl d;
  EXPECT_EQ(d.user, "guest");
  EXPECT_EQ(d.password, "guest");
  EXPECT_EQ(d.host, "localhost");
  EXPECT_EQ(d.port, 5672);
  EXPECT_EQ(d.vhost, "/");
  auto lco = parse_amqp_url("amqp://guest:guest@10.8.38.21:5672/");
  ASSERT_TRUE(lco);
  EXPECT_EQ(lco->host, "10.8.38.21");
  EXPECT_EQ(lco->vhost, "/");  // aio-pika reads the empty path as "/"
  auto bare = parse_amqp_url("amqp://broker");
  ASSERT_TRUE(bare);
  EXPECT_EQ(bare->host, "broker");
  EXPECT_EQ(bare->port, 5672);
  EXPECT_EQ(bare->user, "guest");
}

TEST(AmqpUrl, EscapesIpv6AndRedaction) {
  auto u = parse_amqp_url("amqp://lvm%40obs:p%3Ass%2Fw@[::1]:15672/lvm%2Fdev");
  ASSERT_TRUE(u);
  EXPECT_EQ(u->user, "lvm@obs");
  EXPECT_EQ(u->password, "p:ss/w");
  EXPECT_EQ(u->host, "::1");
  EXPECT_EQ(u->port, 15672);
  EXPECT_EQ(u->vhost, "lvm/dev");
  EXPECT_EQ(parse_amqp_url("amqp://h/%2F")->vhost, "/");
  EXPECT_EQ(u->redacted().find("p:ss"), std::string::npos);
  EXPECT_EQ(parse_amqp_url("amqp://a:secret@h:1/")->redacted(), "amqp://a:***@h:1/");
}

TEST(AmqpUrl, BadUrlsNameTheProblem) {
  for (const char* bad : {"http://h/", "amqps://h/", "amqp://h:0/", "amqp://h:70000/",
                          "amqp://h:12x/", "amqp://h/%zz", "amqp://h/%2", "amqp://h/?x=1"}) {
    auto r = parse_amqp_url(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument) << bad;
  }
  EXPECT_NE(parse_amqp_url("amqps://h/").error().message.find("TLS"), std::string::npos);
  EXPECT_NE(parse_amqp_url("amqp://h:70000/").error().message.find("70000"), std::string::npos);
}

TEST(AmqpUrl, ParameterThenEnvironmentThenDefaults) {
  const char* saved = std::getenv("LVMAGP_AMQP_URL");
  const std::string keep = saved ? saved : "";
  setenv("LVMAGP_AMQP_URL", "amqp://env:pw@envhost:1234/v", 1);
  EXPECT_EQ(resolve_amqp_url("amqp://p@paramhost/")->host, "paramhost");
  EXPECT_EQ(resolve_amqp_url("")->host, "envhost");
  EXPECT_EQ(resolve_amqp_url("")->vhost, "v");
  setenv("LVMAGP_AMQP_URL", "junk", 1);
  auto bad = resolve_amqp_url("");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("LVMAGP_AMQP_URL"), std::string::npos);
  unsetenv("LVMAGP_AMQP_URL");
  EXPECT_EQ(resolve_amqp_url("")->host, "localhost");
  if (saved) setenv("LVMAGP_AMQP_URL", keep.c_str(), 1);
}

TEST(AmqpOptions, ValidateNamesFieldValueAndRule) {
  core::VirtualClock clock(core::TimePoint{});
  AmqpOptions o;
  ASSERT_FALSE(o.validate());
  EXPECT_NE(o.validate().error().message.find("AmqpOptions.clock"), std::string::npos);
  o.clock = &clock;
  EXPECT_TRUE(o.validate());
  o.heartbeat_s = -1;
  EXPECT_NE(o.validate().error().message.find("heartbeat_s = -1"), std::string::npos);
  o.heartbeat_s = 10;
  o.connect_timeout_s = 0;
  EXPECT_NE(o.validate().error().message.find("connect_timeout_s"), std::string::npos);
  o.connect_timeout_s = 5;
  o.frame_max = 100;
  EXPECT_NE(o.validate().error().message.find("frame_max = 100"), std::string::npos);
  o.frame_max = 131072;
  o.url = "ftp://x";
  EXPECT_FALSE(AmqpTransport::create(o));
}

TEST(AmqpBackoff, DefaultDoublesFromATenthToFiveSeconds) {
  EXPECT_DOUBLE_EQ(default_backoff_s(1), 0.1);
  EXPECT_DOUBLE_EQ(default_backoff_s(2), 0.2);
  EXPECT_DOUBLE_EQ(default_backoff_s(3), 0.4);
  EXPECT_DOUBLE_EQ(default_backoff_s(6), 3.2);
  EXPECT_DOUBLE_EQ(default_backoff_s(7), 5.0);
  EXPECT_DOUBLE_EQ(default_backoff_s(1000), 5.0);
}

TEST(AmqpBackoff, RetriesOnlyWhenTheInjectedClockSaysSo) {
  // Nothing listens on this port: every attempt is refused at once. With a VirtualClock that
  // nobody advances, the transport must not retry by itself.
  const int port = [] {
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(a);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);  // closed, not listening: connect is refused
    return static_cast<int>(ntohs(a.sin_port));
  }();
  core::VirtualClock clock(core::TimePoint{});
  Inbox<ConnectionState> states;
  AmqpOptions o;
  o.clock = &clock;
  o.url = "amqp://guest:guest@127.0.0.1:" + std::to_string(port) + "/";
  o.backoff = [](int attempt) { return 1.0 * attempt; };  // 1 s, 2 s, 3 s, ...
  o.on_state = [&](ConnectionState s, const std::string&) { states.push(s); };
  auto t = AmqpTransport::create(o);
  ASSERT_TRUE(t);
  ASSERT_TRUE(states.wait(1));
  EXPECT_EQ(states.items()[0], ConnectionState::kDisconnected);
  // Attempt n has failed once its retry timer is pending on the clock.
  auto attempts_reach = [&](std::uint64_t n) {
    for (int i = 0; i < 1000; ++i) {
      if ((*t)->connection_attempts() == n && clock.pending() == 1) return true;
      std::this_thread::sleep_for(10ms);
    }
    return false;
  };
  ASSERT_TRUE(attempts_reach(1));
  clock.advance_by(std::chrono::milliseconds(990));
  std::this_thread::sleep_for(200ms);  // room for a wrong, clock-less retry to happen
  EXPECT_EQ((*t)->connection_attempts(), 1u);
  clock.advance_by(std::chrono::milliseconds(20));  // 1.01 s: the first retry is due
  ASSERT_TRUE(attempts_reach(2));
  clock.advance_by(std::chrono::milliseconds(1900));  // the second backoff is 2 s
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ((*t)->connection_attempts(), 2u);
  clock.advance_by(std::chrono::milliseconds(200));
  ASSERT_TRUE(attempts_reach(3));
  EXPECT_EQ((*t)->connections(), 0u);
  // Publishing while disconnected fails at once instead of hanging.
  core::Status s = await_status([&](StatusHandler h) {
    Envelope e;
    e.routing_key = "command.x";
    (*t)->publish(e, h);
  });
  EXPECT_EQ(s.error().code, core::ErrorCode::kUnavailable);
  (*t)->close();
  EXPECT_EQ((*t)->state(), ConnectionState::kClosed);
}

}  // namespace
}  // namespace lvmagp::actor
