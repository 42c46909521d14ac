// actor/command_fuzz.hpp: random command strings for an actor, built from its own command model
// (the get-command-model body, CommandParser::command_model): well-formed commands with values
// of each parameter's type, and hostile ones (wrong types, huge numbers, NaN and infinities,
// unknown options, unicode and invalid UTF-8, 1 MB strings, missing and extra words, bad
// quoting, random bytes). The bus fuzzer of `lvmagp fuzz` sends them; a parser or actor must
// answer each with a final reply and leave its devices alone when it refuses one.
//
// Deterministic for a given rng state. A CommandFuzzer is immutable after create(): next() is
// const and safe from many threads with one rng each. Errors: core::Result from create() (a
// model that is not a command group, or one with no command left to send).
#pragma once

#include <cstddef>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "actor/json.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

enum class Mutation {
  kValid,          // every parameter given a value of its type
  kWrongType,      // a number or choice given a word
  kHugeNumber,     // a number beyond double or int64 range, or denormal
  kNonFinite,      // nan, inf, -Infinity
  kUnknownOption,  // an option the command does not declare
  kUnicode,        // a value in non-ASCII text, some of it invalid UTF-8
  kLongString,     // a value of long_string_bytes
  kMissing,        // the last words dropped
  kExtra,          // words appended
  kBadQuoting,     // an unclosed quote or a trailing backslash
  kGarbage,        // the whole body random bytes
};
inline constexpr int kMutations = 11;
std::string_view to_string(Mutation m);

struct CommandFuzzerOptions {
  // Command paths never sent, space-separated ("modelSave", "corrections enable"), for commands
  // that write or read a file at the path they are given. Default none.
  std::vector<std::string> skip{};
  // Parameters (Param::name) that name a file: their values are plain words (no '/', no ".."),
  // so a fuzzed command never writes outside the actor's own directory. Default none.
  std::vector<std::string> file_params{};
  // The size of a kLongString value, bytes (> 0). Default 1 MiB.
  std::size_t long_string_bytes = std::size_t{1} << 20;
  // The share of kValid commands, [0, 1]; the rest are spread evenly over the other mutations.
  // Default 0.4.
  double valid_fraction = 0.4;
};

struct FuzzCommand {
  std::vector<std::string> path;  // the command's canonical words from the root
  std::string text;               // the command body to send
  Mutation mutation = Mutation::kValid;
};

class CommandFuzzer {
 public:
  // `model`: the root group's command model. kInvalidArgument when it is not a group with
  // commands, or when `skip` leaves none; unknown skip paths are ignored.
  static core::Result<CommandFuzzer> create(const Json& model, CommandFuzzerOptions options = {});

  FuzzCommand next(std::mt19937_64& rng) const;
  // The commands it draws from, as their space-separated paths.
  std::vector<std::string> commands() const;

 private:
  struct Leaf {
    std::vector<std::string> path;
    Json params;  // the model's "params"
  };
  CommandFuzzer(std::vector<Leaf> leaves, CommandFuzzerOptions options)
      : leaves_(std::move(leaves)), options_(std::move(options)) {}
  std::vector<Leaf> leaves_;
  CommandFuzzerOptions options_;
};

}  // namespace lvmagp::actor
