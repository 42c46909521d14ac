// libFuzzer target for actor/parser.hpp: any command string against a parser with every kind of
// parameter must give a ParsedCommand or a UsageError whose error text is CLU's.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "actor/parser.hpp"

namespace {

lvmagp::actor::CommandParser make_parser() {
  using namespace lvmagp::actor;
  using T = ParamType;
  CommandDef root = CommandDef::group("command-parser");
  root.add({.name = "help", .params = {argument("PARSER-COMMAND", {.required = false})}});
  root.add({.name = "ping"});
  root.add({.name = "expose",
            .params = {
                argument("EXPTIME", {.type = T::float_type()}),
                option({"--count", "-c"}, {.type = T::int_type(), .default_value = 1}),
                flag({"--flat/--no-flat"}),
                option({"--object", "image_type"}, {.default_value = true, .flag_value = "object"}),
                option({"--dark", "image_type"}, {.flag_value = "dark"}),
                option({"--binning"}, {.type = T::choice({"1x1", "2x2"}, false)}),
                option({"--ref"}, {.type = T::tuple({T::float_type(), T::int_type()})}),
                option({"--pix"}, {.type = T::float_type(), .nargs = 2}),
                option({"--on"}, {.type = T::bool_type()}),
                option({"--tag", "-t"}, {.multiple = true}), option({"-v"}, {.count = true})}});
  root.add({.name = "copy",
            .params = {argument("SRC"), argument("DSTS", {.nargs = -1}),
                       argument("PAIR", {.type = T::int_type(), .nargs = 2})}});
  CommandDef dome = CommandDef::group("dome");
  dome.add({.name = "open", .aliases = {"op"}});
  root.add(dome);
  return CommandParser("fuzz", root);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lvmagp::actor::CommandParser parser = make_parser();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto result = parser.parse(text);
  if (!result) {
    if (result.error().error.find("does not exist or cannot be parsed.") == std::string::npos) {
      std::abort();
    }
  } else if (result->command == nullptr) {
    std::abort();
  }
  (void)lvmagp::actor::shlex_split(text);
  return 0;
}
