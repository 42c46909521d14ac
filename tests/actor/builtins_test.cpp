// The built-in commands every actor answers, with CLU's keyword names and formats
// (sdss/clu parsers/click.py; reference/lvm-software.md §1.6).
#include <gtest/gtest.h>

#include "actor/actor.hpp"
#include "runtime_fixture.hpp"

namespace lvmagp::actor {
namespace {

using testing::codes;
using testing::World;

ActorOptions with_schema() {
  ActorOptions o;
  o.name = "lvm.sci.km";
  o.version = "0.4.1";
  o.schema = Json::parse(R"({"type": "object", "properties": {
      "position": {"type": "number", "description": "K-mirror angle in degrees"}}})");
  return o;
}

CommandDef slew() {
  return make_sync_command(
      "slew", "Slews the K-mirror.",
      {argument("DEGREES", {.type = ParamType::float_type()}),
       option({"--speed"},
              {.type = ParamType::float_type(), .default_value = 1.0, .help = "Speed in deg/s."})},
      [](CommandContext& c) {
        c.finish(Json{{"position", c.param("degrees")}});
      });
}

TEST(Builtins, PingVersionAndCommands) {
  World w;
  auto a = w.actor(with_schema(), {slew()});
  auto c = w.client();
  EXPECT_EQ(*w.run(c->send_command("lvm.sci.km", "ping")).keyword("text"), "Pong.");
  EXPECT_EQ(*w.run(c->send_command("lvm.sci.km", "version")).keyword("version"), "0.4.1");
  CommandResult cmds = w.run(c->send_command("lvm.sci.km", "__commands"));
  ASSERT_TRUE(cmds.ok());
  // Sorted visible verbs not starting with "__" (what cluplus.Proxy discovers).
  EXPECT_EQ(*cmds.keyword("help"), Json({"get-command-model", "get_schema", "help", "keyword",
                                         "ping", "slew", "version"}));
  ActorOptions plain;
  plain.name = "lvm.plain";
  plain.version = "";
  auto p = w.actor(plain);
  EXPECT_EQ(*w.run(c->send_command("lvm.plain", "version")).keyword("version"), "?");
}

TEST(Builtins, HelpIsOneDoneReplyWithUsageNamingTheActor) {
  World w;
  auto a = w.actor(with_schema(), {slew()});
  auto c = w.client();
  for (const char* cmd : {"help slew", "slew --help"}) {
    CommandResult h = w.run(c->send_command("lvm.sci.km", cmd));
    ASSERT_EQ(codes(h), (std::vector<char>{'>', ':'})) << cmd;
    const Json& lines = *h.keyword("help");
    ASSERT_TRUE(lines.is_array());
    EXPECT_EQ(lines[0], "Usage: lvm.sci.km slew [OPTIONS] DEGREES") << cmd;
  }
  CommandResult all = w.run(c->send_command("lvm.sci.km", "help"));
  ASSERT_TRUE(all.ok());
  EXPECT_NE(dump_json(*all.keyword("help")).find("Slews the K-mirror."), std::string::npos);
  CommandResult missing = w.run(c->send_command("lvm.sci.km", "help fly"));
  EXPECT_EQ(missing.error_text(), "command fly not found.");
}

TEST(Builtins, GetSchemaIsAStringOfThePreparedSchema) {
  World w;
  auto a = w.actor(with_schema());
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.sci.km", "get_schema"));
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r.keyword("schema")->is_string());  // string-encoded, as CLU sends it
  auto schema = parse_json(r.keyword("schema")->get<std::string>());
  ASSERT_TRUE(schema);
  EXPECT_EQ((*schema)["additionalProperties"], false);  // CLU's default
  EXPECT_TRUE((*schema)["properties"].contains("position"));
  EXPECT_TRUE((*schema)["properties"].contains("text"));  // injected CLU keywords
  EXPECT_TRUE((*schema)["properties"].contains("command_model"));
  ActorOptions plain;
  plain.name = "lvm.plain";
  auto p = w.actor(plain);
  EXPECT_EQ(w.run(c->send_command("lvm.plain", "get_schema")).error_text(),
            "The actor does not know its own schema.");
  EXPECT_EQ(w.run(c->send_command("lvm.plain", "keyword text")).error_text(),
            "Actor does not have a data model.");
}

TEST(Builtins, GetCommandModelIsInternalAndClickShaped) {
  World w;
  auto a = w.actor(with_schema(), {slew()});
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.sci.km", "get-command-model slew"));
  ASSERT_TRUE(r.ok()) << r.error_text();
  for (const Reply& x : r.replies) EXPECT_TRUE(x.internal);  // declared internal=True in CLU
  const Json& m = *r.keyword("command_model");
  EXPECT_EQ(m["name"], "slew");
  ASSERT_EQ(m["params"].size(), 3u);  // DEGREES, --speed, --help
  EXPECT_EQ(m["params"][0]["param_type_name"], "argument");
  EXPECT_EQ(m["params"][0]["type"]["param_type"], "Float");
  EXPECT_EQ(m["params"][1]["opts"], Json({"--speed"}));
  EXPECT_EQ(m["params"][1]["default"], 1.0);
  CommandResult root = w.run(c->send_command("lvm.sci.km", "get-command-model"));
  ASSERT_TRUE(root.ok());
  EXPECT_TRUE((*root.keyword("command_model"))["commands"].contains("slew"));
  EXPECT_TRUE((*root.keyword("command_model"))["commands"].contains("ping"));
}

TEST(Builtins, KeywordPrintsTheSchemaLinesPaddedAsClu) {
  World w;
  auto a = w.actor(with_schema());
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.sci.km", "keyword position"));
  ASSERT_EQ(codes(r), (std::vector<char>{'>', 'i', 'i', 'i', 'i', ':'}));
  // json.dumps({"type": "number", "description": ...}, indent=2).splitlines()[1:], quotes
  // removed, every line (and the "position = {" header) padded to the longest.
  const std::string l1 = "  type: number,";
  const std::string l2 = "  description: K-mirror angle in degrees";
  const std::size_t width = l2.size();
  auto pad = [&](std::string s) { return s + std::string(width - s.size(), ' '); };
  EXPECT_EQ(r.replies[1].keywords["text"], pad("position = {"));
  EXPECT_EQ(r.replies[2].keywords["text"], pad(l1));
  EXPECT_EQ(r.replies[3].keywords["text"], l2);
  EXPECT_EQ(r.replies[4].keywords["text"], pad("}"));
  EXPECT_EQ(w.run(c->send_command("lvm.sci.km", "keyword nope")).error_text(),
            "Keyword 'nope' is not part of the data model.");
}

}  // namespace
}  // namespace lvmagp::actor
