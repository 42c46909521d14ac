// Tests of actor/parser.hpp against click 8.1 as CLU uses it (CluGroup/CluCommand with
// ignore_unknown_options=True, ClickParser.parse_command, unclick.command_to_json). Each test
// states what click does; shlex expectations were produced by CPython 3.11 shlex.split.
#include "actor/parser.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace lvmagp::actor {
namespace {

using T = ParamType;

// A test actor with the shapes LVM actors use (lvmpwi, basecam, lvmguider, lvmecp).
CommandParser make_parser() {
  CommandDef root = CommandDef::group("command-parser");
  CommandDef ping{.name = "ping", .help = "Pings the actor."};
  ping.handler = std::function<int()>([] { return 7; });
  root.add(ping);
  root.add({.name = "help",
            .help = "Shows the help.",
            .params = {argument("PARSER-COMMAND", {.type = T::string_type(), .required = false})}});
  root.add({.name = "__commands", .help = "Lists commands.", .hidden = true});
  root.add({.name = "expose",
            .help = "Exposes the camera. Takes one or more frames.",
            .params = {
                argument("EXPTIME", {.type = T::float_type()}),
                option({"--count", "-c"},
                       {.type = T::int_type(), .default_value = 1, .help = "Number of exposures."}),
                flag({"--flat/--no-flat"}, {.help = "Flat-field."}),
                option({"--object", "image_type"}, {.default_value = true, .flag_value = "object"}),
                option({"--dark", "image_type"}, {.flag_value = "dark"}),
                option({"--binning"}, {.type = T::choice({"1x1", "2x2"}), .default_value = "1x1"}),
                option({"--filter"}, {.type = T::choice({"Red", "Blue"}, false)}),
                option({"--reference-pixel"}, {.type = T::float_type(), .nargs = 2}),
                option({"--enable"}, {.type = T::bool_type()}),
                option({"--tag", "-t"}, {.multiple = true}),
                option({"-v", "--verbose"}, {.count = true}),
            }});
  root.add({.name = "offset",
            .help = "Offsets the telescope.",
            .params = {option({"--ra_arcsec"},
                              {.type = T::float_type(),
                               .default_value = std::numeric_limits<double>::quiet_NaN()}),
                       option({"--ref"}, {.type = T::tuple({T::float_type(), T::float_type()})})}});
  root.add({.name = "set-pixel",
            .help = "Sets the guide pixel.",
            .params = {argument("X", {.type = T::float_type()}),
                       argument("Y", {.type = T::float_type()})}});
  root.add({.name = "echo", .help = "Echoes words.", .params = {argument("WORDS", {.nargs = -1})}});
  root.add({.name = "copy",
            .params = {argument("SRC"), argument("DSTS", {.nargs = -1}), argument("LAST")}});
  root.add({.name = "select",
            .params = {argument("FIBRE", {.type = T::choice({"P1-1", "P1-2"})}),
                       option({"--name"}, {.required = true})}});
  CommandDef dome = CommandDef::group("dome", "Controls the dome.");
  dome.aliases = {"enclosure"};
  dome.add({.name = "open", .help = "Opens the dome.", .aliases = {"op"}});
  dome.add({.name = "close", .help = "Closes the dome."});
  root.add(dome);
  return CommandParser("lvm.test", root);
}

const CommandParser& parser() {
  static const CommandParser p = make_parser();
  return p;
}

ParsedCommand ok(std::string_view body) {
  auto r = parser().parse(body);
  EXPECT_TRUE(r) << body << ": " << (r ? "" : r.error().help.back());
  return r ? *r : ParsedCommand{};
}

UsageError bad(std::string_view body) {
  auto r = parser().parse(body);
  EXPECT_FALSE(r) << body << " parsed";
  return r ? UsageError{} : r.error();
}

// --- shlex ----------------------------------------------------------------------------------

TEST(ShlexSplit, MatchesPythonShlexSplit) {
  struct Case {
    const char* text;
    std::vector<std::string> python;
  };
  const Case cases[] = {
      {"a 'b c' d", {"a", "b c", "d"}},
      {R"(a "b \" c" d)", {"a", "b \" c", "d"}},
      {R"(a\ b)", {"a b"}},
      {"''", {""}},
      {"a''b", {"ab"}},
      {R"(x "a\xb")", {"x", R"(a\xb)"}},
      {"-0.5 --x=1", {"-0.5", "--x=1"}},
      {R"(a"b c"d)", {"ab cd"}},
      {"\t a \n b ", {"a", "b"}},
      {R"(a "\\" b)", {"a", "\\", "b"}},
      {R"(it's\'s)", {R"(its\s)"}},
      {"", {}},
      {"#x", {"#x"}},  // shlex.split has comments=False
  };
  for (const auto& c : cases) {
    auto r = shlex_split(c.text);
    ASSERT_TRUE(r) << c.text;
    EXPECT_EQ(*r, c.python) << c.text;
  }
}

// Python's shlex.quote of each text, and shlex_split gives the text back as one word.
TEST(ShlexQuote, MatchesPythonShlexQuoteAndRoundTrips) {
  const std::pair<const char*, const char*> cases[] = {
      {"sci.model", "sci.model"},
      {"/data/models/a-b_c@1%+=:,", "/data/models/a-b_c@1%+=:,"},
      {"", "''"},
      {"a b", "'a b'"},
      {"it's", R"('it'"'"'s')"},
      {R"(x"y\z)", R"('x"y\z')"},
  };
  for (const auto& [text, python] : cases) {
    EXPECT_EQ(shlex_quote(text), python) << text;
    auto back = shlex_split(shlex_quote(text));
    ASSERT_TRUE(back) << text;
    EXPECT_EQ(*back, std::vector<std::string>{text}) << text;
  }
}

TEST(ShlexSplit, ErrorsAsPython) {
  EXPECT_EQ(shlex_split("'abc").error().message, "No closing quotation");
  EXPECT_EQ(shlex_split("\"abc").error().message, "No closing quotation");
  EXPECT_EQ(shlex_split("abc\\").error().message, "No escaped character");
  EXPECT_EQ(shlex_split("\"abc\\").error().message, "No escaped character");
}

// --- options and arguments ----------------------------------------------------------------

TEST(Parse, DefaultsFillEveryParameter) {
  // click: every param lands in ctx.params; unset optional values are None, multiple -> (),
  // count -> 0, bool flags -> False, shared-destination flags -> the flag_value of the one with
  // default=True.
  const auto p = ok("expose 5");
  ASSERT_NE(p.command, nullptr);
  EXPECT_EQ(p.command->name, "expose");
  EXPECT_EQ(p.path, std::vector<std::string>{"expose"});
  EXPECT_EQ(p.values["exptime"], 5.0);
  EXPECT_TRUE(p.values["exptime"].is_number_float());
  EXPECT_EQ(p.values["count"], 1);
  EXPECT_EQ(p.values["flat"], false);
  EXPECT_EQ(p.values["image_type"], "object");
  EXPECT_EQ(p.values["binning"], "1x1");
  EXPECT_TRUE(p.values["filter"].is_null());
  EXPECT_TRUE(p.values["reference_pixel"].is_null());
  EXPECT_TRUE(p.values["enable"].is_null());
  EXPECT_EQ(p.values["tag"], Json::array());
  EXPECT_EQ(p.values["verbose"], 0);
  EXPECT_FALSE(p.values.contains("help"));  // --help has expose_value=False
}

TEST(Parse, OptionSpellingsAreEquivalent) {
  // click: `--count 3`, `--count=3`, `-c 3` and `-c3` all store 3.
  for (const char* body : {"expose 5 --count 3", "expose 5 --count=3", "expose 5 -c 3",
                           "expose 5 -c3", "expose --count 3 5", "expose -c3 5"}) {
    EXPECT_EQ(ok(body).values["count"], 3) << body;
  }
  // The last occurrence wins for a non-multiple option.
  EXPECT_EQ(ok("expose 5 -c 1 --count 9").values["count"], 9);
}

TEST(Parse, OptionsInterspersedWithArguments) {
  // click commands allow interspersed args: options before, between and after arguments.
  const auto p = ok("set-pixel --help-not-an-option 1 2");  // contains "--help": see HelpRewrite
  (void)p;
  const auto q = ok("expose -c 2 7.5 --flat");
  EXPECT_EQ(q.values["exptime"], 7.5);
  EXPECT_EQ(q.values["count"], 2);
  EXPECT_EQ(q.values["flat"], true);
}

TEST(Parse, BooleanFlagPairs) {
  // click: `--flat/--no-flat` stores True / False; absent -> default False.
  EXPECT_EQ(ok("expose 5 --flat").values["flat"], true);
  EXPECT_EQ(ok("expose 5 --flat --no-flat").values["flat"], false);
  // A flag takes no value: BadOptionUsage "Option '--flat' does not take a value."
  const auto e = bad("expose 5 --flat=1");
  EXPECT_EQ(e.message, "Option '--flat' does not take a value.");
  EXPECT_EQ(e.help.back(), "BadOptionUsage: Option '--flat' does not take a value.");
}

TEST(Parse, SharedDestinationFlagValues) {
  // basecam --object/--flat/--dark/--bias -> image_type.
  EXPECT_EQ(ok("expose 5 --dark").values["image_type"], "dark");
  EXPECT_EQ(ok("expose 5 --dark --object").values["image_type"], "object");
}

TEST(Parse, Choices) {
  EXPECT_EQ(ok("expose 5 --binning 2x2").values["binning"], "2x2");
  // case_sensitive=False matches in any case and returns the declared spelling.
  EXPECT_EQ(ok("expose 5 --filter rED").values["filter"], "Red");
  const auto e = bad("expose 5 --binning 3x3");
  EXPECT_EQ(e.message, "Invalid value for '--binning': '3x3' is not one of '1x1', '2x2'.");
  // Choice is case-sensitive by default.
  EXPECT_FALSE(parser().parse("expose 5 --binning 2X2"));
}

TEST(Parse, NargsTwoOptionAndTuple) {
  // --reference-pixel 2500 1000 -> (2500.0, 1000.0); one value short -> BadOptionUsage.
  EXPECT_EQ(ok("expose 5 --reference-pixel 2500 1000").values["reference_pixel"],
            Json::array({2500.0, 1000.0}));
  EXPECT_EQ(bad("expose 5 --reference-pixel 2500").message,
            "Option '--reference-pixel' requires 2 arguments.");
  EXPECT_EQ(ok("offset --ref -1.5 2").values["ref"], Json::array({-1.5, 2.0}));
  EXPECT_EQ(bad("offset --ref 1 x").message,
            "Invalid value for '--ref': 'x' is not a valid float.");
}

TEST(Parse, NegativeNumbersAreArguments) {
  // ignore_unknown_options=True (CLU #40): "-0.5" matches no short option, so it is re-joined
  // and kept as an argument. After "--" everything is an argument anyway.
  const auto p = ok("set-pixel -0.5 -3");
  EXPECT_EQ(p.values["x"], -0.5);
  EXPECT_EQ(p.values["y"], -3.0);
  const auto q = ok("set-pixel -- -1e3 -2");
  EXPECT_EQ(q.values["x"], -1000.0);
  // An option value is taken verbatim even if it starts with '-'.
  EXPECT_EQ(ok("expose 5 --count -3").values["count"], -3);
}

TEST(Parse, UnknownOptionBecomesAnExtraArgument) {
  // Side effect of ignore_unknown_options: `--bogus` is appended to the arguments, and click
  // then reports it as an unexpected extra argument.
  const auto e = bad("ping --bogus");
  EXPECT_EQ(e.message, "Got unexpected extra argument (--bogus)");
  EXPECT_EQ(e.help.front(), "Usage: lvm.test ping [OPTIONS]");
  EXPECT_EQ(e.help.back(), "UsageError: Got unexpected extra argument (--bogus)");
  EXPECT_EQ(bad("ping a b").message, "Got unexpected extra arguments (a b)");
}

TEST(Parse, FloatAcceptsNanAndInfinity) {
  // click FLOAT is Python float(): nan, inf, -inf, Infinity, underscores, spaces.
  EXPECT_TRUE(std::isnan(ok("expose nan").values["exptime"].get<double>()));
  EXPECT_EQ(ok("expose inf").values["exptime"], std::numeric_limits<double>::infinity());
  EXPECT_EQ(ok("set-pixel -inf -Infinity").values["y"], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(ok("expose 1_0.5").values["exptime"], 10.5);
  EXPECT_EQ(ok("expose +.5e-3").values["exptime"], 0.0005);
  EXPECT_EQ(ok("expose 1e500").values["exptime"], std::numeric_limits<double>::infinity());
  for (const char* v : {"1e", "0x10", "inf1", "1_e5", "abc", "1__0"}) {
    const auto e = bad(std::string("expose ") + v);
    EXPECT_EQ(e.message,
              std::string("Invalid value for 'EXPTIME': '") + v + "' is not a valid float.");
  }
}

TEST(Parse, IntAsPythonInt) {
  // click INT is Python int(): "+3", "0003", "1_000" are fine; "2.5" is not.
  EXPECT_EQ(ok("expose 5 -c +3").values["count"], 3);
  EXPECT_EQ(ok("expose 5 -c 0003").values["count"], 3);
  EXPECT_EQ(ok("expose 5 -c 1_000").values["count"], 1000);
  EXPECT_EQ(bad("expose 5 -c 2.5").message,
            "Invalid value for '--count' / '-c': '2.5' is not a valid integer.");
}

TEST(Parse, BoolWords) {
  // click BOOL: 1/true/t/yes/y/on and 0/false/f/no/n/off, any case.
  for (const char* w : {"1", "true", "T", "Yes", "y", "ON"}) {
    EXPECT_EQ(ok(std::string("expose 5 --enable ") + w).values["enable"], true) << w;
  }
  for (const char* w : {"0", "False", "f", "NO", "n", "off"}) {
    EXPECT_EQ(ok(std::string("expose 5 --enable ") + w).values["enable"], false) << w;
  }
  EXPECT_EQ(bad("expose 5 --enable maybe").message,
            "Invalid value for '--enable': 'maybe' is not a valid boolean.");
}

TEST(Parse, MultipleAndCount) {
  EXPECT_EQ(ok("expose 5 --tag a -t b").values["tag"], Json::array({"a", "b"}));
  // -vvv: three short flags in one token; count=True counts them.
  EXPECT_EQ(ok("expose 5 -vvv").values["verbose"], 3);
  EXPECT_EQ(ok("expose 5 -v --verbose").values["verbose"], 2);
}

TEST(Parse, MissingValues) {
  EXPECT_EQ(bad("expose").message, "Missing argument 'EXPTIME'.");
  EXPECT_EQ(bad("expose 5 --count").message, "Option '--count' requires an argument.");
  // Required option; Choice adds click's "Choose from" lines.
  EXPECT_EQ(bad("select P1-1").message, "Missing option '--name'.");
  const auto e = bad("select --name x");
  EXPECT_EQ(e.message, "Missing argument '{P1-1|P1-2}'. Choose from:\n\tP1-1,\n\tP1-2");
  ASSERT_GE(e.help.size(), 3u);
  EXPECT_EQ(e.help[e.help.size() - 3],
            "MissingParameter: Missing argument '{P1-1|P1-2}'. Choose from:");
  EXPECT_EQ(e.help.back(), "\tP1-2");
}

TEST(Parse, VariadicArguments) {
  // nargs=-1 collects the rest (not required: empty is fine); with arguments after it, click
  // fills those from the end.
  EXPECT_EQ(ok("echo a b c").values["words"], Json::array({"a", "b", "c"}));
  EXPECT_EQ(ok("echo").values["words"], Json::array());
  EXPECT_EQ(ok(R"(echo "hello world" 'x y' -1)").values["words"],
            Json::array({"hello world", "x y", "-1"}));
  const auto p = ok("copy a b c d");
  EXPECT_EQ(p.values["src"], "a");
  EXPECT_EQ(p.values["dsts"], Json::array({"b", "c"}));
  EXPECT_EQ(p.values["last"], "d");
  EXPECT_EQ(bad("copy a").message, "Missing argument 'LAST'.");
}

TEST(Parse, ProcessingOrderDecidesWhichErrorIsReported) {
  // click processes parameters given on the command line first (in order), then the others:
  // here the bad --count is reported before the missing argument.
  EXPECT_EQ(bad("expose --count x").message,
            "Invalid value for '--count' / '-c': 'x' is not a valid integer.");
  // Conversion errors come before the extra-argument check.
  EXPECT_EQ(bad("set-pixel 1 x 3").message, "Invalid value for 'Y': 'x' is not a valid float.");
}

// --- groups, aliases, unknown commands ----------------------------------------------------

TEST(Parse, GroupsAndAliases) {
  EXPECT_EQ(ok("dome open").path, (std::vector<std::string>{"dome", "open"}));
  // ClickAliasedGroup: aliases resolve to the canonical command.
  EXPECT_EQ(ok("dome op").path, (std::vector<std::string>{"dome", "open"}));
  EXPECT_EQ(ok("enclosure close").path, (std::vector<std::string>{"dome", "close"}));
  EXPECT_EQ(ok("dome open").command->name, "open");
  // Verb matching is exact and case-sensitive.
  EXPECT_EQ(bad("Ping").message, "No such command 'Ping'.");
  EXPECT_EQ(bad("dome nope").message, "No such command 'nope'.");
  EXPECT_EQ(bad("dome nope").help.front(), "Usage: lvm.test dome [OPTIONS] COMMAND [ARGS]...");
  EXPECT_EQ(bad("dome").message, "Missing command.");
  // Groups do not ignore unknown options.
  EXPECT_EQ(bad("-x ping").message, "No such option: -x");
  EXPECT_EQ(bad("--verbose=2 ping").message, "No such option: --verbose");
}

TEST(Parse, CluErrorTexts) {
  // _handle_command_exception: w {"help": [..., "UsageError: ..."]} then f with this text, which
  // lvmgort matches on.
  const auto e = bad("foo 1 2");
  EXPECT_EQ(e.error, "Command 'foo 1 2' does not exist or cannot be parsed.");
  EXPECT_EQ(e.help.front(), "Usage: lvm.test [OPTIONS] COMMAND [ARGS]...");
  EXPECT_EQ(e.help.back(), "UsageError: No such command 'foo'.");
  // The body is quoted with Python's repr().
  EXPECT_EQ(bad("foo 'bar'").error, "Command \"foo 'bar'\" does not exist or cannot be parsed.");
  // Empty body: only the f (CLU sends nothing at all).
  const auto empty = bad("");
  EXPECT_TRUE(empty.help.empty());
  EXPECT_EQ(empty.error, "Command '' does not exist or cannot be parsed.");
  // A shlex error is a usage error too.
  const auto q = bad("echo 'unclosed");
  EXPECT_EQ(q.help.back(), "ValueError: No closing quotation");
  EXPECT_EQ(q.error, "Command \"echo 'unclosed\" does not exist or cannot be parsed.");
}

TEST(Parse, HandlerIsCarriedThrough) {
  const auto p = ok("ping");
  const auto* h = std::any_cast<std::function<int()>>(&p.command->handler);
  ASSERT_NE(h, nullptr);
  EXPECT_EQ((*h)(), 7);
}

// --- help -----------------------------------------------------------------------------------

TEST(HelpRewrite, AsClickParserParseCommand) {
  // "X --help" -> "help X"; "--help" -> help ""; "help X Y" -> help "X Y" (one argument).
  auto p = ok("expose --help");
  EXPECT_EQ(p.path, std::vector<std::string>{"help"});
  EXPECT_EQ(p.values["parser_command"], "expose");
  EXPECT_EQ(ok("--help").values["parser_command"], "");
  EXPECT_EQ(ok("help").values["parser_command"], "");
  EXPECT_EQ(ok("help dome open").values["parser_command"], "dome open");
  EXPECT_EQ(ok("dome open --help").values["parser_command"], "dome open");
  EXPECT_EQ(help_path("\"dome open\""), (std::vector<std::string>{"dome", "open"}));
  // The rewrite is a substring replace, as in CLU: any token containing "--help".
  EXPECT_EQ(ok("set-pixel --help-not-an-option 1 2").values["parser_command"],
            "set-pixel-not-an-option 1 2");
}

TEST(HelpLines, ClickFormatForACommand) {
  auto lines = parser().help_lines({"set-pixel"});
  ASSERT_TRUE(lines);
  const std::vector<std::string> expected = {
      "Usage: lvm.test set-pixel [OPTIONS] X Y", "", "  Sets the guide pixel.", "", "Options:",
      "  --help  Show this message and exit.",
  };
  EXPECT_EQ(*lines, expected);
  auto expose = parser().help_lines({"expose"});
  ASSERT_TRUE(expose);
  // Option rows: "opts METAVAR" padded to the widest first column (at most 30) + 2; here the
  // widest is "--reference-pixel FLOAT..." (26), so the help column starts at 2 + 28. Short
  // options come first (click join_options).
  EXPECT_NE(std::find(expose->begin(), expose->end(),
                      "  -c, --count INTEGER" + std::string(9, ' ') + "Number of exposures."),
            expose->end());
  EXPECT_NE(std::find(expose->begin(), expose->end(),
                      "  --flat / --no-flat" + std::string(10, ' ') + "Flat-field."),
            expose->end());
  EXPECT_NE(std::find(expose->begin(), expose->end(), "  --binning [1x1|2x2]"), expose->end());
  EXPECT_NE(std::find(expose->begin(), expose->end(), "  --reference-pixel FLOAT..."),
            expose->end());
  EXPECT_FALSE(parser().help_lines({"nope"}));
  EXPECT_EQ(parser().help_lines({"nope"}).error().message, "command nope not found.");
}

TEST(HelpLines, GroupListsSortedVisibleCommandsWithAliases) {
  auto lines = parser().help_lines({});
  ASSERT_TRUE(lines);
  EXPECT_EQ(lines->front(), "Usage: lvm.test [OPTIONS] COMMAND [ARGS]...");
  const auto commands = std::find(lines->begin(), lines->end(), "Commands:");
  ASSERT_NE(commands, lines->end());
  std::vector<std::string> names;
  for (auto it = commands + 1; it != lines->end(); ++it)
    names.push_back(it->substr(2, it->find(' ', 2) - 2));
  EXPECT_EQ(names, (std::vector<std::string>{"copy", "dome", "echo", "expose", "help", "offset",
                                             "ping", "select", "set-pixel"}));
  // Short help is the first sentence.
  EXPECT_NE(std::find_if(lines->begin(), lines->end(),
                         [](const std::string& l) {
                           return l.rfind("  expose", 0) == 0 &&
                                  l.find("Exposes the camera.") != std::string::npos &&
                                  l.find("Takes") == std::string::npos;
                         }),
            lines->end());
  auto dome = parser().help_lines({"dome"});
  ASSERT_TRUE(dome);
  EXPECT_NE(std::find_if(dome->begin(), dome->end(),
                         [](const std::string& l) { return l.rfind("  open (op)", 0) == 0; }),
            dome->end());
}

TEST(Verbs, VisibleAndNotDunder) {
  EXPECT_EQ(parser().verbs(), (std::vector<std::string>{"copy", "dome", "echo", "expose", "help",
                                                        "offset", "ping", "select", "set-pixel"}));
}

// --- get-command-model ------------------------------------------------------------------------

TEST(CommandModel, ClickInfoDictOfACommand) {
  auto m = parser().command_model({"expose"});
  ASSERT_TRUE(m);
  // Command.to_info_dict key order: name, params, help, epilog, short_help, hidden, deprecated.
  std::vector<std::string> keys;
  for (const auto& [k, v] : m->items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"name", "params", "help", "epilog", "short_help",
                                            "hidden", "deprecated"}));
  EXPECT_EQ((*m)["name"], "expose");
  EXPECT_EQ((*m)["help"], "Exposes the camera. Takes one or more frames.");
  EXPECT_TRUE((*m)["epilog"].is_null());
  const Json& params = (*m)["params"];
  // Argument: click's Argument.to_info_dict has no help/prompt/flag keys.
  EXPECT_EQ(dump_json(params[0]),
            R"({"name": "exptime", "param_type_name": "argument", "opts": ["EXPTIME"], )"
            R"("secondary_opts": [], "type": {"param_type": "Float", "name": "float"}, )"
            R"("required": true, "nargs": 1, "multiple": false, "default": null, "envvar": null})");
  // Option with a default: flag_value is `not default` (False for 1), as click computes it.
  EXPECT_EQ(dump_json(params[1]),
            R"({"name": "count", "param_type_name": "option", "opts": ["--count", "-c"], )"
            R"("secondary_opts": [], "type": {"param_type": "Int", "name": "integer"}, )"
            R"("required": false, "nargs": 1, "multiple": false, "default": 1, "envvar": null, )"
            R"("help": "Number of exposures.", "prompt": null, "is_flag": false, )"
            R"("flag_value": false, "count": false, "hidden": false})");
  // Boolean flag pair.
  EXPECT_EQ(params[2]["secondary_opts"], Json::array({"--no-flat"}));
  EXPECT_EQ(params[2]["is_flag"], true);
  EXPECT_EQ(params[2]["default"], false);
  EXPECT_EQ(params[2]["flag_value"], true);
  EXPECT_EQ(params[2]["type"]["param_type"], "Bool");
  // Shared-destination string flag: type guessed from flag_value.
  EXPECT_EQ(params[3]["name"], "image_type");
  EXPECT_EQ(params[3]["type"]["param_type"], "String");
  EXPECT_EQ(params[3]["flag_value"], "object");
  EXPECT_EQ(params[3]["default"], true);
  // Choice and nargs=2.
  EXPECT_EQ(dump_json(params[5]["type"]),
            R"({"param_type": "Choice", "name": "choice", "choices": ["1x1", "2x2"], )"
            R"("case_sensitive": true})");
  EXPECT_EQ(params[7]["nargs"], 2);
  EXPECT_EQ(params[9]["multiple"], true);
  // Every command ends with click's --help option.
  EXPECT_EQ(dump_json(params.back()),
            R"({"name": "help", "param_type_name": "option", "opts": ["--help"], )"
            R"("secondary_opts": [], "type": {"param_type": "Bool", "name": "boolean"}, )"
            R"("required": false, "nargs": 1, "multiple": false, "default": false, )"
            R"("envvar": null, "help": "Show this message and exit.", "prompt": null, )"
            R"("is_flag": true, "flag_value": true, "count": false, "hidden": false})");
}

TEST(CommandModel, TupleAndNanDefault) {
  auto m = parser().command_model({"offset"});
  ASSERT_TRUE(m);
  // lvmpwi's offset has NaN defaults; json.dumps writes them as NaN.
  EXPECT_NE(dump_json(*m).find(R"("default": NaN)"), std::string::npos);
  EXPECT_EQ(dump_json((*m)["params"][1]["type"]),
            R"({"param_type": "Tuple", "name": "<float float>", "types": [{"param_type": )"
            R"("Float", "name": "float"}, {"param_type": "Float", "name": "float"}]})");
  EXPECT_EQ((*m)["params"][1]["nargs"], 2);
}

TEST(CommandModel, GroupHasSortedCommandsAndChain) {
  auto m = parser().command_model({});
  ASSERT_TRUE(m);
  EXPECT_EQ((*m)["name"], "command-parser");
  EXPECT_EQ((*m)["chain"], false);
  std::vector<std::string> names;
  for (const auto& [k, v] : (*m)["commands"].items()) names.push_back(k);
  // list_commands is sorted and includes hidden commands (to_info_dict does not filter them).
  EXPECT_EQ(names.front(), "__commands");
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_EQ((*m)["commands"]["dome"]["commands"]["open"]["name"], "open");
  EXPECT_EQ((*m)["commands"]["__commands"]["hidden"], true);
  EXPECT_FALSE(parser().command_model({"dome", "nope"}));
}

}  // namespace
}  // namespace lvmagp::actor
