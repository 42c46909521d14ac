// The command fuzzer against the real parser: well-formed commands it builds from a command
// model parse to the command they name, hostile ones are refused where they must be, skipped
// commands and file names stay out, and a seed gives the same commands again.
#include "actor/command_fuzz.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

#include "actor/parser.hpp"

namespace lvmagp::actor {
namespace {

CommandParser make_parser() {
  CommandDef root = CommandDef::group("command-parser");
  root.add({.name = "move",
            .params = {argument("POSITION", {.type = ParamType::float_type()}),
                       argument("UNITS", {.type = ParamType::choice({"DT", "STEPS"}),
                                          .default_value = "DT"}),
                       option({"--speed", "-s"}, {.type = ParamType::int_type()}),
                       flag({"--relative/--absolute"}, {})}});
  root.add(
      {.name = "expose",
       .params = {
           argument("CAMERAS", {.nargs = -1}),
           argument("EXPTIME", {.type = ParamType::float_type()}), option({"--filename", "-f"}, {}),
           option({"--pixel"},
                  {.type = ParamType::tuple({ParamType::float_type(), ParamType::float_type()})}),
           option({"--tag"}, {.multiple = true}), option({"--verbose", "-v"}, {.count = true})}});
  root.add({.name = "save", .params = {argument("PATH")}});
  CommandDef corr = CommandDef::group("corrections");
  corr.add({.name = "enable"});
  corr.add({.name = "disable"});
  root.add(std::move(corr));
  return CommandParser("lvm.test", std::move(root));
}

CommandFuzzer make_fuzzer(const CommandParser& p, CommandFuzzerOptions o) {
  auto model = p.command_model({});
  EXPECT_TRUE(model);
  auto f = CommandFuzzer::create(*model, std::move(o));
  EXPECT_TRUE(f) << (f ? "" : f.error().message);
  return std::move(*f);
}

TEST(CommandFuzzer, WellFormedCommandsParseToTheCommandTheyName) {
  const CommandParser parser = make_parser();
  const CommandFuzzer fuzzer = make_fuzzer(parser, {.skip = {"save"}, .valid_fraction = 1.0});
  std::mt19937_64 rng(11);
  std::map<std::string, int> seen;
  for (int i = 0; i < 2000; ++i) {
    const FuzzCommand c = fuzzer.next(rng);
    ASSERT_EQ(c.mutation, Mutation::kValid);
    const ParseResult r = parser.parse(c.text);
    ASSERT_TRUE(r) << c.text << ": " << r.error().message;
    EXPECT_EQ(r->path, c.path) << c.text;
    std::string joined;
    for (const auto& w : c.path) joined += (joined.empty() ? "" : " ") + w;
    ++seen[joined];
  }
  // Every command but the skipped one, the group's sub-commands included.
  EXPECT_EQ(seen.size(), 4u);
  EXPECT_FALSE(seen.contains("save"));
  EXPECT_GT(seen["corrections enable"], 0);
  EXPECT_EQ(fuzzer.commands().size(), 4u);
}

TEST(CommandFuzzer, HostileCommandsCoverEveryMutationAndTheParserRefusesTheBadNumbers) {
  const CommandParser parser = make_parser();
  const CommandFuzzer fuzzer =
      make_fuzzer(parser, {.long_string_bytes = 4096, .valid_fraction = 0.0});
  std::mt19937_64 rng(5);
  std::set<Mutation> kinds;
  int refused_numbers = 0, long_seen = 0, non_ascii = 0;
  for (int i = 0; i < 3000; ++i) {
    const FuzzCommand c = fuzzer.next(rng);
    EXPECT_NE(c.mutation, Mutation::kValid);
    kinds.insert(c.mutation);
    if (c.text.size() >= 4096) ++long_seen;
    for (unsigned char ch : c.text)
      if (ch >= 0x80) {
        ++non_ascii;
        break;
      }
    // `move` has a float argument and an int option only: a word there is never a number.
    if (c.mutation == Mutation::kWrongType && c.path == std::vector<std::string>{"move"}) {
      EXPECT_FALSE(parser.parse(c.text)) << c.text;
      ++refused_numbers;
    }
  }
  EXPECT_EQ(kinds.size(), static_cast<std::size_t>(kMutations - 1));
  EXPECT_GT(refused_numbers, 10);
  EXPECT_GT(long_seen, 50);
  EXPECT_GT(non_ascii, 50);
}

TEST(CommandFuzzer, FileNamesArePlainWordsAndASeedRepeats) {
  const CommandParser parser = make_parser();
  const CommandFuzzer fuzzer =
      make_fuzzer(parser, {.file_params = {"filename", "path"}, .valid_fraction = 1.0});
  std::mt19937_64 a(3), b(3);
  int files = 0;
  for (int i = 0; i < 1000; ++i) {
    const FuzzCommand c = fuzzer.next(a);
    EXPECT_EQ(c.text, fuzzer.next(b).text);
    const ParseResult r = parser.parse(c.text);
    ASSERT_TRUE(r) << c.text;
    for (const char* key : {"filename", "path"}) {
      if (!r->values.contains(key) || !r->values[key].is_string()) continue;
      const std::string v = r->values[key].get<std::string>();
      EXPECT_EQ(v.find('/'), std::string::npos) << v;
      EXPECT_EQ(v.find(".."), std::string::npos) << v;
      ++files;
    }
  }
  EXPECT_GT(files, 100);
}

TEST(CommandFuzzer, AModelThatIsNotAGroupOrHasNothingLeftIsAnError) {
  const CommandParser parser = make_parser();
  auto leaf = parser.command_model({"move"});
  ASSERT_TRUE(leaf);
  auto f = CommandFuzzer::create(*leaf);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("not a command group"), std::string::npos);
  auto root = parser.command_model({});
  ASSERT_TRUE(root);
  auto none = CommandFuzzer::create(
      *root, {.skip = {"move", "expose", "save", "corrections enable", "corrections disable"}});
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("no command"), std::string::npos);
  auto bad = CommandFuzzer::create(*root, {.valid_fraction = 2.0});
  EXPECT_FALSE(bad);
}

}  // namespace
}  // namespace lvmagp::actor
