// Envelope and FieldTable: value semantics, order, the CLU routing-key helpers and texts.
#include "actor/envelope.hpp"

#include <gtest/gtest.h>

namespace lvmagp::actor {
namespace {

TEST(FieldValue, ConstructorsPickTheAmqpAlternative) {
  // A string literal must become a string, not a bool (the classic variant trap).
  EXPECT_NE(FieldValue("abc").as_string(), nullptr);
  EXPECT_EQ(*FieldValue("abc").as_string(), "abc");
  EXPECT_EQ(*FieldValue(7).as_int(), 7);
  EXPECT_EQ(*FieldValue(true).as_bool(), true);
  EXPECT_EQ(*FieldValue(1.5).as_double(), 1.5);
  EXPECT_TRUE(FieldValue().is_void());
  EXPECT_TRUE(FieldValue(Void{}).is_void());
  EXPECT_EQ(FieldValue(7).as_double(), nullptr);  // no silent int -> double
  EXPECT_EQ(FieldValue("x").type_name(), "string");
  EXPECT_EQ(FieldValue().type_name(), "void");
  EXPECT_EQ(FieldValue(FieldTable{}).type_name(), "table");
  EXPECT_EQ(FieldValue(FieldArray{}).type_name(), "array");
}

TEST(FieldTable, SetKeepsOrderAndReplacesInPlace) {
  FieldTable t;
  t.set("message_code", ">");
  t.set("commander_id", Void{});
  t.set("internal", true);
  t.set("commander_id", "client.lvm.x");  // replaces, stays second
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t.fields()[0].name, "message_code");
  EXPECT_EQ(t.fields()[1].name, "commander_id");
  EXPECT_EQ(*t.fields()[1].value.as_string(), "client.lvm.x");
  EXPECT_EQ(t.fields()[2].name, "internal");
  EXPECT_EQ(t.find("nope"), nullptr);
  EXPECT_TRUE(t.erase("commander_id"));
  EXPECT_FALSE(t.erase("commander_id"));
  EXPECT_EQ(t.size(), 2u);
}

TEST(FieldTable, AppendKeepsDuplicatesAndFindReturnsTheFirst) {
  FieldTable t;
  t.append("k", 1);
  t.append("k", 2);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(*t.find("k")->as_int(), 1);
}

TEST(FieldTable, DeepEqualityOfNestedValues) {
  FieldTable a{{"n", FieldTable{{"x", 1}, {"y", FieldArray{"a", Void{}, 2.5}}}}};
  FieldTable b{{"n", FieldTable{{"x", 1}, {"y", FieldArray{"a", Void{}, 2.5}}}}};
  EXPECT_EQ(a, b);
  FieldTable c{{"n", FieldTable{{"x", 1}, {"y", FieldArray{"a", Void{}, 2.25}}}}};
  EXPECT_NE(a, c);
  // Order is part of a table's value (it is on the wire).
  FieldTable d{{"a", 1}, {"b", 2}};
  FieldTable e{{"b", 2}, {"a", 1}};
  EXPECT_NE(d, e);
  // int64 7 and double 7.0 are different AMQP values.
  EXPECT_NE(FieldValue(7), FieldValue(7.0));
}

TEST(Envelope, DefaultsAndEquality) {
  Envelope e;
  EXPECT_EQ(e.exchange, "sdss_exchange");
  EXPECT_FALSE(e.correlation_id.has_value());
  Envelope f = e;
  f.correlation_id = "";  // present-but-empty differs from absent
  EXPECT_NE(e, f);
}

TEST(Envelope, CluRoutingKeysAndUnroutableText) {
  EXPECT_EQ(command_routing_key("lvm.sci.pwi"), "command.lvm.sci.pwi");
  EXPECT_EQ(reply_routing_key(".lvm.sci.pwi"), "reply..lvm.sci.pwi");
  EXPECT_EQ(kBroadcastRoutingKey, "reply.broadcast");
  // CLU client.py: f"Failed routing message to consumer {consumer!r}."
  EXPECT_EQ(unroutable_message("command.lvm.sci.pwi"),
            "Failed routing message to consumer 'lvm.sci.pwi'.");
  EXPECT_EQ(unroutable_message("reply.x"), "Failed routing message with routing key 'reply.x'.");
}

}  // namespace
}  // namespace lvmagp::actor
