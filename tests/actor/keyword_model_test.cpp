// Keyword models as CLU's Model keeps them (model.py): shallow merge of object values, keys
// outside the schema flagged, callbacks on every update; and a client keeping models from
// every reply, broadcasts included.
#include "actor/keyword_model.hpp"

#include <gtest/gtest.h>

#include "runtime_fixture.hpp"

namespace lvmagp::actor {
namespace {

using testing::kT0;
using testing::World;

TEST(KeywordModel, ShallowMergeSchemaFlagAndCallbacksOnEveryUpdate) {
  KeywordModel m("lvm.sci.pwi");
  m.set_schema(
      Json::parse(R"({"type": "object", "properties": {"status": {}, "ra_j2000_hours": {}}})"));
  ASSERT_NE(m.get("status"), nullptr);
  EXPECT_TRUE(m.get("status")->value.is_null());
  EXPECT_TRUE(m.get("status")->in_schema);
  int all = 0, only_status = 0;
  m.add_callback([&](const KeywordModel&, const KeywordValue&) { ++all; });
  std::size_t id =
      m.add_callback([&](const KeywordModel&, const KeywordValue&) { ++only_status; }, "status");
  m.update(Json::parse(R"({"status": {"is_slewing": true, "is_tracking": false}})"), kT0);
  m.update(Json::parse(R"({"status": {"is_slewing": false}})"), kT0 + std::chrono::seconds(1));
  // {"is_slewing": false} merged into the stored object; "is_tracking" kept.
  EXPECT_EQ(m.get("status")->value, Json::parse(R"({"is_slewing": false, "is_tracking": false})"));
  EXPECT_EQ(m.get("status")->last_seen, kT0 + std::chrono::seconds(1));
  m.update(Json::parse(R"({"status": 3})"), kT0);  // a non-object replaces
  EXPECT_EQ(m.get("status")->value, 3);
  m.update(Json::parse(R"({"status": 3})"), kT0);  // unchanged: callbacks still fire
  EXPECT_EQ(only_status, 4);
  m.update(Json::parse(R"({"seeing": 1.1})"), kT0);
  EXPECT_FALSE(m.get("seeing")->in_schema);
  EXPECT_EQ(all, 5);
  EXPECT_TRUE(m.remove_callback(id));
  EXPECT_FALSE(m.remove_callback(id));
  EXPECT_EQ(m.flatten(), Json::parse(R"({"status": 3, "ra_j2000_hours": null, "seeing": 1.1})"));
  EXPECT_EQ(m.update(Json::array({1}), kT0), 0u);  // not an object: ignored
}

TEST(ModelSet, TracksListedActorsOrEverySender) {
  ModelSet only({"lvm.a"});
  Reply r;
  r.sender = "lvm.b";
  r.keywords = {{"x", 1}};
  EXPECT_FALSE(only.update(r, kT0));
  EXPECT_EQ(only.find("lvm.b"), nullptr);
  r.sender = "lvm.a";
  EXPECT_TRUE(only.update(r, kT0));
  EXPECT_EQ(only.find("lvm.a")->get("x")->value, 1);
  ModelSet every;
  r.sender = "lvm.z";
  EXPECT_TRUE(every.update(r, kT0));
  EXPECT_EQ(every.actors(), std::vector<std::string>{"lvm.z"});
}

TEST(ClientModels, UpdatedFromBroadcastsAndOtherClientsRepliesWithSchemaLoaded) {
  World w;
  ActorOptions o;
  o.name = "lvm.sci.foc";
  o.schema = Json::parse(R"({"type": "object", "properties": {"position": {"type": "number"}}})");
  auto a =
      w.actor(o, {make_sync_command("move", "", {argument("TO", {.type = ParamType::float_type()})},
                                    [](CommandContext& c) {
                                      c.finish(Json{{"position", c.param("to")}});
                                    })});
  auto watcher = w.client("watcher");
  auto other = w.client("other");
  ASSERT_TRUE(w.run(watcher->load_schema("lvm.sci.foc")));
  const KeywordModel* m = watcher->models().find("lvm.sci.foc");
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->has_schema());
  std::vector<double> positions;
  watcher->models()
      .model("lvm.sci.foc")
      ->add_callback([&](const KeywordModel&,
                         const KeywordValue& v) { positions.push_back(v.value.get<double>()); },
                     "position");
  EXPECT_TRUE(w.run(other->send_command("lvm.sci.foc", "move 41.5")).ok());  // not watcher's
  a->broadcast(MessageCode::kInfo, Json{{"position", 42.0}});
  w.settle();
  EXPECT_EQ(positions, (std::vector<double>{41.5, 42.0}));
  EXPECT_EQ(m->get("position")->value, 42.0);
  EXPECT_TRUE(m->get("position")->in_schema);
}

}  // namespace
}  // namespace lvmagp::actor
