// actor/parser.hpp: CLU's command parser (parsers/click.py) with click 8.1 semantics, declared in
// C++ (reference/lvm-software.md §1.5-1.6).
//
// Commands are declared as values (CommandDef with Params built by argument()/option()/flag(),
// whose attributes mirror click's keyword arguments); a CommandParser owns the tree and turns a
// command string into either a ParsedCommand (the command plus click's ctx.params as a JSON
// object) or a UsageError (the `w` help lines and the `f` text CLU sends). It also renders click's
// help text and the get-command-model info dict from the same declarations. Tokenisation is
// Python's shlex.split (POSIX). A CommandParser is immutable after construction: parse() and the
// renderers are const and safe to call from many threads. Nothing throws.
//
// Notes (where we differ from CLU on purpose):
//   1. An empty command string is a UsageError (CLU never answers it; the client would hang).
//   2. A shlex error (unclosed quote, trailing backslash) is a UsageError (CLU raises outside its
//      handler and only the `>` is ever sent).
//   3. A group given no sub-command is the UsageError "Missing command." (CLU: "was aborted").
//   4. Only whole-word `help ...` bodies go to the help command (CLU also catches "helpful").
//   5. Command names are given explicitly; nothing is derived from C++ function names.
#pragma once

#include <any>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <tl/expected.hpp>

#include "actor/json.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// Python's shlex.split(text) (posix=True, comments=False): whitespace separates words; single
// quotes are literal; in double quotes a backslash escapes only `"` and `\`; outside quotes it
// escapes any character; `''` is an empty word. Errors (kParse): "No closing quotation",
// "No escaped character".
core::Result<std::vector<std::string>> shlex_split(std::string_view text);
// Python's shlex.quote(text): unchanged when it is not empty and holds only letters, digits and
// @%+=:,./-_, else in single quotes (a single quote inside written '"'"'); shlex_split gives the
// text back as one word.
std::string shlex_quote(std::string_view text);

// click's parameter types (click.types).
struct ParamType {
  enum class Kind { kString, kInt, kFloat, kBool, kChoice, kTuple };
  Kind kind = Kind::kString;
  std::vector<std::string> choices;  // kChoice, in declaration order
  bool case_sensitive = true;        // kChoice
  std::vector<ParamType> elements;   // kTuple

  static ParamType string_type() { return {}; }
  static ParamType int_type() { return {Kind::kInt, {}, true, {}}; }
  // FLOAT: Python's float(), so "nan", "inf", "-Infinity", "1_000.5" are accepted.
  static ParamType float_type() { return {Kind::kFloat, {}, true, {}}; }
  // BOOL: 1/0/true/false/t/f/yes/no/y/n/on/off in any case, surrounding spaces ignored.
  static ParamType bool_type() { return {Kind::kBool, {}, true, {}}; }
  static ParamType choice(std::vector<std::string> values, bool case_sensitive = true) {
    return {Kind::kChoice, std::move(values), case_sensitive, {}};
  }
  // click.Tuple([...]): a composite type; the parameter's nargs becomes its arity.
  static ParamType tuple(std::vector<ParamType> types) {
    return {Kind::kTuple, {}, true, std::move(types)};
  }

  // click's ParamType.name: "text", "integer", "float", "boolean", "choice", "<float float>".
  std::string name() const;
  // to_info_dict()["param_type"]: "String", "Int", "Float", "Bool", "Choice", "Tuple".
  std::string param_type() const;
};

enum class ParamKind { kArgument, kOption };

// click's keyword arguments of click.argument()/click.option(), to be written with designated
// initialisers: option({"--count", "-c"}, {.type = ParamType::int_type(), .default_value = 1}).
struct ParamAttrs {
  // Unset: guessed as click does, from flag_value or default_value (bool, int, float, string, or
  // a Tuple of those for an array default), else STRING.
  std::optional<ParamType> type{};
  // Unset: an argument is required unless it has a default or nargs == -1; an option is not.
  std::optional<bool> required{};
  // Values per occurrence; -1 (arguments only): variadic, collects every remaining argument.
  int nargs = 1;
  // Options only: may be repeated, the value is the list of occurrences.
  bool multiple = false;
  // The default (click's None = null). Converted by the type like a command-line value.
  Json default_value = nullptr;
  std::string help{};         // options: the help column; "" = none (null in the model)
  bool is_flag = false;       // options: takes no value (implied by secondary opts or flag_value)
  Json flag_value = nullptr;  // flags: the value stored when given (bool flags: not default)
  bool count = false;         // options: -v -v -v counts to 3
  bool hidden = false;        // options: left out of the help text (still in the model)
  std::string metavar{};      // "" = click's default metavar
};

// One parameter, as click.Parameter holds it after parsing its declarations.
struct Param {
  ParamKind kind = ParamKind::kOption;
  std::string name{};                         // the key in ParsedCommand::values
  std::vector<std::string> opts{};            // argument: {decl}; option: {"--count", "-c"}
  std::vector<std::string> secondary_opts{};  // "--shout/--no-shout" -> {"--no-shout"}
  ParamType type{};
  bool required = false;
  int nargs = 1;
  bool multiple = false;
  Json default_value = nullptr;
  std::string help{};
  bool is_flag = false;
  bool is_bool_flag = false;
  Json flag_value = nullptr;
  bool count = false;
  bool hidden = false;
  std::string metavar{};
  bool expose_value = true;  // false only for --help
};

// click.argument(decl, ...): decl "EXPTIME" or "PARSER-COMMAND" gives the name "exptime" or
// "parser_command" (lower case, "-" -> "_").
Param argument(std::string decl, ParamAttrs attrs = {});
// click.option(*decls, ...): "--count", "-c"; "--shout/--no-shout"; a bare identifier names the
// destination ("image_type"). Without one the name is the longest opt, stripped, "-" -> "_".
Param option(std::initializer_list<std::string> decls, ParamAttrs attrs = {});
// click.option(..., is_flag=True).
Param flag(std::initializer_list<std::string> decls, ParamAttrs attrs = {});

// A command or a group of commands (click.Command / click.Group with CLU's settings).
struct CommandDef {
  std::string name{};                  // exact, case-sensitive verb
  std::string help{};                  // docstring; its first sentence is the short help
  std::vector<Param> params{};         // arguments and options in declaration order
  std::vector<std::string> aliases{};  // ClickAliasedGroup aliases, resolved to `name`
  std::string short_help{};            // "" = derived from help
  std::string epilog{};
  bool hidden = false;  // left out of help listings
  bool deprecated = false;
  // CluCommand sets click's ignore_unknown_options=True so "-0.5" is an argument (CLU #40);
  // an unknown "--opt" then becomes an argument too.
  bool ignore_unknown_options = true;
  bool is_group = false;
  std::vector<CommandDef> commands{};  // sub-commands of a group
  // The runtime's handler (any copyable callable); the parser never looks at it.
  std::any handler{};

  static CommandDef group(std::string name, std::string help = {});
  CommandDef& add(CommandDef sub);
};

// A successful parse: which command, and its parameters after conversion (click's ctx.params),
// keyed by Param::name in declaration order. Values: string, int64, double, bool, array (nargs,
// tuples, variadic, multiple), or null (an optional parameter that was not given).
struct ParsedCommand {
  std::vector<std::string> path{};      // canonical names from the root, aliases resolved
  const CommandDef* command = nullptr;  // into the parser's tree; lives as long as the parser
  Json values = Json::object();
};

// A command string that cannot be parsed, as CLU reports it: `w` {"help": help} (skipped when
// help is empty) then `f` {"error": error}.
struct UsageError {
  std::vector<std::string> help{};  // usage line(s) then "<ClickException>: <message>" line(s)
  std::string error{};              // "Command '<body>' does not exist or cannot be parsed."
  std::string message{};            // click's message alone ("No such command 'foo'.")
};

using ParseResult = tl::expected<ParsedCommand, UsageError>;

class CommandParser {
 public:
  // `actor_name` is used in usage lines; `root` is the top group (CLU's command_parser, named
  // "command-parser"); it is marked a group whatever its is_group says.
  CommandParser(std::string actor_name, CommandDef root);

  // CLU's ClickParser.parse_command minus the `>`: the --help rewrite, shlex, click. A body
  // `help X Y` or `X Y --help` becomes the root's "help" command (when declared) with its first
  // argument set to the rest of the text ("X Y"), unsplit.
  ParseResult parse(std::string_view command_string) const;

  // click's get_help() for the command at `path` ({} = the root group), as lines, the Usage line
  // naming the actor. Error (kNotFound): "command X not found." as CLU's help command says.
  core::Result<std::vector<std::string>> help_lines(const std::vector<std::string>& path) const;

  // Context(cmd).to_info_dict()["command"] for the command at `path` ({} = the root group): the
  // get-command-model body that unclick/lvmgort read. Error (kNotFound) for an unknown path.
  core::Result<Json> command_model(const std::vector<std::string>& path) const;

  // The root's visible verbs not starting with "__", sorted (the `__commands` built-in).
  std::vector<std::string> verbs() const;

  const CommandDef& root() const { return root_; }
  const std::string& actor_name() const { return actor_name_; }

 private:
  std::string actor_name_;
  CommandDef root_;
};

// Splits the help command's argument as CLU's help_ does: strip '"' at both ends, split on
// whitespace. "dome open" -> {"dome", "open"}.
std::vector<std::string> help_path(std::string_view text);

}  // namespace lvmagp::actor
