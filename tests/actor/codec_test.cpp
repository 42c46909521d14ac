// Tests of actor/codec.hpp against CLU's wire format (sdss/clu client.py _publish_message and
// AMQPReply, actor.py new_command and _write_internal; reference/lvm-software.md §1.2-1.3, 1.10).
#include "actor/codec.hpp"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace lvmagp::actor {
namespace {

Command sample_command() {
  Command c;
  c.command_id = "6f1c2a9e-4b7d-4c1e-9a57-0d3e2b1f8c44";
  c.commander_id = "lvm.sci.guider.lvm.sci.pwi";
  c.consumer_id = "lvm.sci.pwi";
  c.command_string = "gotoRaDecJ2000 10.5 -20.25";
  return c;
}

std::vector<std::string> header_names(const Envelope& e) {
  std::vector<std::string> names;
  for (const auto& f : e.headers.fields()) names.push_back(f.name);
  return names;
}

TEST(EncodeCommand, CluClientLayout) {
  const Envelope e = encode_command(sample_command(), "lvm.sci.guider");
  EXPECT_EQ(e.exchange, "sdss_exchange");
  EXPECT_EQ(e.routing_key, "command.lvm.sci.pwi");
  // The actor name is not in the body (§1.2).
  EXPECT_EQ(e.body, R"({"command_string": "gotoRaDecJ2000 10.5 -20.25"})");
  EXPECT_EQ(e.content_type, "text/json");
  EXPECT_EQ(e.correlation_id, sample_command().command_id);
  EXPECT_EQ(e.reply_to, "lvm.sci.guider_replies");
  EXPECT_EQ(header_names(e),
            (std::vector<std::string>{"command_id", "commander_id", "internal", "write_to_log"}));
  // Types: str -> long string, bool -> bool.
  ASSERT_NE(e.headers.find("command_id")->as_string(), nullptr);
  EXPECT_EQ(*e.headers.find("commander_id")->as_string(), "lvm.sci.guider.lvm.sci.pwi");
  ASSERT_NE(e.headers.find("internal")->as_bool(), nullptr);
  EXPECT_FALSE(*e.headers.find("internal")->as_bool());
  EXPECT_TRUE(*e.headers.find("write_to_log")->as_bool());
}

TEST(DecodeCommand, RoundTrip) {
  Command c = sample_command();
  c.internal = true;
  c.write_to_log = false;
  auto d = decode_command(encode_command(c, "client"), "lvm.sci.pwi");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->command_id, c.command_id);
  EXPECT_EQ(d->commander_id, c.commander_id);
  EXPECT_EQ(d->consumer_id, "lvm.sci.pwi");
  EXPECT_EQ(d->command_string, c.command_string);
  EXPECT_TRUE(d->internal);
  EXPECT_FALSE(d->write_to_log);
}

TEST(DecodeCommand, MissingFieldsTakeCluDefaults) {
  // new_command: headers.get("commander_id", None), .get("command_id", None),
  // .get("internal", False); body.get("command_string", "").
  Envelope e;
  e.routing_key = "command.echo";
  e.body = "{}";
  auto d = decode_command(e, "echo");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->command_id, "");
  EXPECT_EQ(d->commander_id, "");
  EXPECT_FALSE(d->internal);
  EXPECT_TRUE(d->write_to_log);
  EXPECT_EQ(d->command_string, "");  // the parser answers it with 'f'
}

TEST(DecodeCommand, AcceptsVoidAndIntegerHeaders) {
  // pamqp: None -> void 'V', int -> an integer type.
  Envelope e;
  e.body = R"({"command_string": "ping"})";
  e.headers.set("command_id", FieldValue{std::int64_t{42}});
  e.headers.set("commander_id", FieldValue{Void{}});
  e.headers.set("internal", FieldValue{1});
  auto d = decode_command(e, "echo");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->command_id, "42");
  EXPECT_EQ(d->commander_id, "");
  EXPECT_TRUE(d->internal);
}

TEST(DecodeCommand, BadInputIsAnError) {
  struct Case {
    std::string body;
    const char* header;
    FieldValue value;
    const char* expect;  // substring of the error
  };
  const Case cases[] = {
      {"not json", nullptr, {}, "invalid JSON"},
      {"[1, 2]", nullptr, {}, "expected an object"},
      {R"({"command_string": 5})", nullptr, {}, "command_string is a JSON number"},
      {R"({"command_string": "ping"})", "internal", FieldValue{"yes"},
       "header internal has type string"},
      {R"({"command_string": "ping"})", "command_id", FieldValue{true},
       "header command_id has type bool"},
      {R"({"command_string": "ping"})", "write_to_log", FieldValue{1.5}, "header write_to_log"},
  };
  for (const auto& c : cases) {
    Envelope e;
    e.body = c.body;
    if (c.header != nullptr) e.headers.set(c.header, c.value);
    auto d = decode_command(e, "echo");
    ASSERT_FALSE(d) << c.body;
    EXPECT_EQ(d.error().code, core::ErrorCode::kParse);
    EXPECT_NE(d.error().message.find(c.expect), std::string::npos) << d.error().message;
  }
}

TEST(DecodeCommand, FailureReplyKeepsIdsAndQuotesTheCommand) {
  Envelope e;
  e.body = "not json";
  e.headers.set("command_id", FieldValue{"abc"});
  e.headers.set("commander_id", FieldValue{"cli.echo"});
  auto d = decode_command(e, "echo");
  ASSERT_FALSE(d);
  const Reply r = command_decode_failure(e, "echo", d.error());
  EXPECT_EQ(r.code, MessageCode::kFailed);
  EXPECT_EQ(r.sender, "echo");
  EXPECT_EQ(r.command_id, "abc");
  EXPECT_EQ(r.routing_key(), "reply.cli.echo");
  const std::string error = r.keywords["error"].get<std::string>();
  EXPECT_EQ(error.rfind("Could not parse the following as a command: 'echo not json': ", 0), 0u)
      << error;
  // A huge body is not echoed back whole.
  Envelope big;
  big.body = std::string(10 * 1024 * 1024, 'x');
  auto bd = decode_command(big, "echo");
  ASSERT_FALSE(bd);
  EXPECT_LT(dump_json(command_decode_failure(big, "echo", bd.error()).keywords).size(), 1000u);
  // Nor is a 10 MB command string whose headers fail to decode: its first 200 bytes are quoted,
  // then its full size.
  Envelope huge;
  huge.body = R"({"command_string": ")" + std::string(10 * 1024 * 1024, 'y') + "\"}";
  huge.headers.set("command_id", FieldValue{"big"});
  huge.headers.set("internal", FieldValue{"yes"});
  auto hd = decode_command(huge, "echo");
  ASSERT_FALSE(hd);
  EXPECT_EQ(command_decode_failure(huge, "echo", hd.error()).keywords["error"],
            "Could not parse the following as a command: 'echo " + std::string(200, 'y') +
                "... (10485760 bytes)': header internal has type string, expected bool");
  // The cut never splits a UTF-8 character: 199 'a' then a 2-byte e-acute across byte 200 is
  // cut before the character.
  Envelope utf8;
  utf8.body = R"({"command_string": ")" + std::string(199, 'a') + "\u00e9zz\"}";
  utf8.headers.set("command_id", FieldValue{"u"});
  utf8.headers.set("internal", FieldValue{"yes"});
  auto ud = decode_command(utf8, "echo");
  ASSERT_FALSE(ud);
  EXPECT_EQ(command_decode_failure(utf8, "echo", ud.error()).keywords["error"],
            "Could not parse the following as a command: 'echo " + std::string(199, 'a') +
                "... (203 bytes)': header internal has type string, expected bool");
}

TEST(EncodeReply, CluActorLayout) {
  Command c = sample_command();
  Reply r = make_reply(c, "lvm.sci.pwi", MessageCode::kDone,
                       message_keywords(MessageCode::kDone, "Pong."));
  r.timestamp_s = 1765620000;
  const Envelope e = encode_reply(r);
  EXPECT_EQ(e.exchange, "sdss_exchange");
  EXPECT_EQ(e.routing_key, "reply.lvm.sci.guider.lvm.sci.pwi");
  EXPECT_EQ(e.body, R"({"text": "Pong."})");
  EXPECT_EQ(e.content_type, "text/json");
  EXPECT_EQ(e.correlation_id, c.command_id);
  EXPECT_EQ(e.timestamp_s, 1765620000u);
  EXPECT_FALSE(e.reply_to);
  EXPECT_EQ(header_names(e), (std::vector<std::string>{"message_code", "commander_id", "command_id",
                                                       "sender", "internal"}));
  EXPECT_EQ(*e.headers.find("message_code")->as_string(), ":");
  EXPECT_EQ(*e.headers.find("sender")->as_string(), "lvm.sci.pwi");
  EXPECT_FALSE(*e.headers.find("internal")->as_bool());
}

TEST(EncodeReply, BroadcastHasVoidIdsAndNoCorrelation) {
  Reply r;
  r.code = MessageCode::kInfo;
  r.sender = "lvm.sci.pwi";
  r.keywords["is_slewing"] = false;
  const Envelope e = encode_reply(r);
  EXPECT_EQ(e.routing_key, "reply.broadcast");
  EXPECT_FALSE(e.correlation_id);
  EXPECT_TRUE(e.headers.find("command_id")->is_void());
  EXPECT_TRUE(e.headers.find("commander_id")->is_void());
  EXPECT_EQ(e.body, R"({"is_slewing": false})");
}

// The rvalue overload moves the strings but must lay out the same message.
TEST(EncodeReply, MovingOverloadGivesTheSameEnvelope) {
  Reply r = make_reply(sample_command(), "lvm.sci.pwi-with-a-long-name", MessageCode::kInfo,
                       Json{{"ra", 10.5}, {"text", "slewing"}});
  r.timestamp_s = 1765620000;
  Reply b;
  b.sender = "lvm.sci.pwi";
  b.keywords = Json::object();
  for (const Reply& reply : {r, b}) {
    const Envelope copied = encode_reply(reply);
    Reply moved = reply;
    EXPECT_EQ(encode_reply(std::move(moved)), copied);
  }
}

// Bodies of one plain string keyword are read without the JSON parser; these cases sit on and
// just off that path, each against the value written out by hand.
TEST(DecodeReply, OneStringKeywordBodiesOnAndOffTheFastPath) {
  const std::vector<std::pair<std::string, Json>> cases = {
      {R"({"text": "Pong."})", Json{{"text", "Pong."}}},
      {R"({"": ""})", Json{{"", ""}}},
      {R"({"text": "a\"b"})", Json{{"text", "a\"b"}}},              // escaped quote
      {R"({"text": "caf\u00e9"})", Json{{"text", "caf\xc3\xa9"}}},  // \u escape -> UTF-8
      {R"({"a": "b", "c": "d"})", Json{{"a", "b"}, {"c", "d"}}},    // two keywords, in order
      {R"({"text":"x"})", Json{{"text", "x"}}},                     // no space after the colon
      {R"({"n": "1"} )", Json{{"n", "1"}}},                         // trailing whitespace
  };
  Command c = sample_command();
  for (const auto& [body, want] : cases) {
    Envelope e = encode_reply(make_reply(c, "lvm.sci.pwi", MessageCode::kInfo));
    e.body = body;
    auto d = decode_reply(e);
    ASSERT_TRUE(d) << body << ": " << d.error().message;
    EXPECT_EQ(d->keywords, want) << body;
  }
  // Looks like one keyword at both ends, but is not JSON: still an error.
  Envelope bad = encode_reply(make_reply(c, "lvm.sci.pwi", MessageCode::kInfo));
  bad.body = R"({"a": "b"}"})";
  EXPECT_FALSE(decode_reply(bad));
}

TEST(DecodeReply, RoundTripWithNonFinite) {
  Reply r = make_reply(sample_command(), "lvm.sci.foc", MessageCode::kError);
  r.keywords["position"] = std::numeric_limits<double>::quiet_NaN();
  r.internal = true;
  r.timestamp_s = 7;
  const Envelope e = encode_reply(r);
  EXPECT_EQ(e.body, R"({"position": NaN})");
  auto d = decode_reply(e);
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->code, MessageCode::kError);
  EXPECT_EQ(d->sender, "lvm.sci.foc");
  EXPECT_EQ(d->command_id, sample_command().command_id);
  EXPECT_EQ(d->commander_id, sample_command().commander_id);
  EXPECT_TRUE(d->internal);
  EXPECT_EQ(d->timestamp_s, 7);
  EXPECT_TRUE(std::isnan(d->keywords["position"].get<double>()));
}

TEST(DecodeReply, InvalidMessagesAsAMQPReply) {
  const Envelope good = encode_reply(make_reply(sample_command(), "a", MessageCode::kInfo));
  {  // no message_code: dropped
    Envelope e = good;
    e.headers.erase("message_code");
    EXPECT_FALSE(decode_reply(e));
  }
  {  // unknown code
    Envelope e = good;
    e.headers.set("message_code", FieldValue{"x"});
    EXPECT_FALSE(decode_reply(e));
  }
  {  // command_id header disagrees with correlation_id
    Envelope e = good;
    e.correlation_id = "other";
    auto d = decode_reply(e);
    ASSERT_FALSE(d);
    EXPECT_NE(d.error().message.find("differs"), std::string::npos);
  }
  {  // command_id header but no correlation_id: also a mismatch for CLU
    Envelope e = good;
    e.correlation_id.reset();
    EXPECT_FALSE(decode_reply(e));
  }
  {  // empty or void command_id header: fine, the correlation id rules
    Envelope e = good;
    e.headers.set("command_id", FieldValue{""});
    auto d = decode_reply(e);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->command_id, good.correlation_id);
  }
  {  // body not JSON / not an object
    Envelope e = good;
    e.body = "{";
    EXPECT_FALSE(decode_reply(e));
    e.body = "[]";
    EXPECT_FALSE(decode_reply(e));
  }
  {  // missing sender is tolerated (CLU only logs a warning)
    Envelope e = good;
    e.headers.erase("sender");
    auto d = decode_reply(e);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->sender, "");
  }
}

TEST(QueueNames, CluNames) {
  EXPECT_EQ(replies_queue_name("lvm.sci.guider"), "lvm.sci.guider_replies");
  EXPECT_EQ(commands_queue_name("lvm.sci.guider"), "lvm.sci.guider_commands");
}

}  // namespace
}  // namespace lvmagp::actor
