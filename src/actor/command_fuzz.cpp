#include "actor/command_fuzz.hpp"

#include <algorithm>
#include <array>
#include <utility>

#include <fmt/format.h>

#include "actor/parser.hpp"

namespace lvmagp::actor {
namespace {

using Rng = std::mt19937_64;

int pick(Rng& rng, int n) {
  return std::uniform_int_distribution<int>(0, n - 1)(rng);
}
bool chance(Rng& rng, double p) {
  return std::uniform_real_distribution<double>(0, 1)(rng) < p;
}
template <std::size_t N>
std::string pick_of(Rng& rng, const std::array<const char*, N>& values) {
  return values[static_cast<std::size_t>(pick(rng, static_cast<int>(N)))];
}

// One word of the command line; values remember their parameter's type.
struct Slot {
  std::string text;
  bool value = false;
  std::string type;  // the model's param_type for values
};

Slot word(std::string text) {
  return {std::move(text), false, {}};
}

bool numeric(const std::string& type) {
  return type == "Int" || type == "Float" || type == "IntRange";
}
bool typed(const std::string& type) {
  return numeric(type) || type == "Bool" || type == "Choice";
}

std::string plain_word(Rng& rng) {
  static constexpr std::string_view kChars = "abcdefghijklmnopqrstuvwxyz0123456789_-";
  std::string w = "fuzz";
  const int n = 1 + pick(rng, 8);
  for (int i = 0; i < n; ++i) w += kChars[static_cast<std::size_t>(pick(rng, kChars.size()))];
  return w;
}

std::string valid_value(const Json& type, Rng& rng, bool file) {
  const std::string kind = type.value("param_type", "String");
  if (kind == "Int" || kind == "IntRange")
    return std::to_string(chance(rng, 0.7) ? pick(rng, 11) : pick(rng, 2001) - 1000);
  if (kind == "Float") {
    const double hi = chance(rng, 0.5) ? 10.0 : 90.0;
    return fmt::format("{:.3f}", std::uniform_real_distribution<double>(-hi, hi)(rng));
  }
  if (kind == "Bool") {
    static constexpr std::array<const char*, 6> kBools{"true", "false", "yes", "0", "1", "off"};
    return pick_of(rng, kBools);
  }
  if (kind == "Choice" && type.contains("choices") && !type["choices"].empty()) {
    const Json& c = type["choices"];
    return c[static_cast<std::size_t>(pick(rng, static_cast<int>(c.size())))].get<std::string>();
  }
  if (file) return plain_word(rng) + ".fits";
  static constexpr std::array<const char*, 8> kWords{"sci", "east", "west", "P1-1",
                                                     "deg", "DT",   "abc",  "lvm.sci.guider"};
  return chance(rng, 0.7) ? pick_of(rng, kWords) : plain_word(rng);
}

// The values of one occurrence of a parameter: a tuple gives one word per element.
void add_values(std::vector<Slot>& out, const Json& param, int count, Rng& rng, bool file) {
  const Json& type = param["type"];
  const bool tuple = type.value("param_type", "") == "Tuple" && type.contains("types");
  for (int i = 0; i < count; ++i) {
    const Json& t =
        tuple ? type["types"][static_cast<std::size_t>(i) % type["types"].size()] : type;
    out.push_back({valid_value(t, rng, file), true, t.value("param_type", "String")});
  }
}

int arity(const Json& param, Rng& rng) {
  const int nargs = param.value("nargs", 1);
  if (nargs == -1) return pick(rng, 4);
  return std::max(nargs, 1);
}

void add_param(std::vector<Slot>& out, const Json& param, Rng& rng, bool file) {
  const bool required = param.value("required", false);
  if (param.value("param_type_name", "") == "argument") {
    if (!required && chance(rng, 0.3)) return;
    add_values(out, param, arity(param, rng), rng, file);
    return;
  }
  const Json& opts = param["opts"];
  if (opts.empty() || (!required && chance(rng, 0.5))) return;
  auto opt = [&] {
    return opts[static_cast<std::size_t>(pick(rng, static_cast<int>(opts.size())))]
        .get<std::string>();
  };
  if (param.value("count", false)) {
    for (int i = pick(rng, 4); i > 0; --i) out.push_back(word(opt()));
    return;
  }
  if (param.value("is_flag", false)) {
    const Json& secondary = param["secondary_opts"];
    out.push_back(
        word(!secondary.empty() && chance(rng, 0.5) ? secondary[0].get<std::string>() : opt()));
    return;
  }
  const int times = param.value("multiple", false) ? 1 + pick(rng, 2) : 1;
  for (int k = 0; k < times; ++k) {
    out.push_back(word(opt()));
    add_values(out, param, arity(param, rng), rng, file);
  }
}

// The index of a value slot whose type passes `want`, or -1.
template <typename Pred>
int value_slot(const std::vector<Slot>& s, Rng& rng, Pred want) {
  std::vector<int> idx;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s[i].value && want(s[i].type)) idx.push_back(static_cast<int>(i));
  return idx.empty() ? -1 : idx[static_cast<std::size_t>(pick(rng, static_cast<int>(idx.size())))];
}

// Replaces a value slot chosen by `want` with `text`, or appends `text` when there is none.
template <typename Pred>
void replace_value(std::vector<Slot>& s, std::size_t first, Rng& rng, Pred want, std::string text) {
  const int i = value_slot(s, rng, want);
  if (i >= static_cast<int>(first))
    s[static_cast<std::size_t>(i)].text = std::move(text);
  else
    s.push_back({std::move(text), true, "String"});
}

std::string unicode_text(Rng& rng) {
  static constexpr std::array<const char*, 12> kTexts{
      "\xc3\xa9t\xc3\xa9",                     // été
      "\xe6\x97\xa5\xe6\x9c\xac\xe8\xaa\x9e",  // 日本語
      "\xf0\x9f\x94\xad\xe2\x9c\xa8",          // telescope, sparkles
      "\xe2\x80\xae"
      "evil",          // right-to-left override
      "a\xcc\x81",     // combining accent
      "\xe2\x80\x8b",  // zero-width space
      "\xef\xbb\xbf"
      "1.5",               // BOM before a number
      "\xff\xfe",          // invalid bytes
      "\xc3\x28",          // broken sequence
      "\xed\xa0\x80",      // a UTF-16 surrogate
      "\xf4\x90\x80\x80",  // beyond U+10FFFF
      "\xc0\xaf"};         // overlong '/'
  return pick_of(rng, kTexts);
}

std::string random_bytes(Rng& rng, std::size_t n) {
  std::string s(n, ' ');
  for (char& c : s) c = static_cast<char>(pick(rng, 256));
  return s;
}

// "corrections enable": the form of CommandFuzzerOptions::skip and commands().
std::string spaced(const std::vector<std::string>& path) {
  std::string out;
  for (const auto& w : path) out += (out.empty() ? "" : " ") + w;
  return out;
}

std::string join(const std::vector<Slot>& slots) {
  std::string text;
  for (const Slot& s : slots) {
    if (!text.empty()) text += ' ';
    text += shlex_quote(s.text);
  }
  return text;
}

// Applies `m` to the words of a well-formed command; words before `first` are the path.
std::string mutate(std::vector<Slot> s, std::size_t first, Mutation m, Rng& rng,
                   const CommandFuzzerOptions& o) {
  switch (m) {
    case Mutation::kValid:
      break;
    case Mutation::kWrongType: {
      static constexpr std::array<const char*, 6> kWords{"abc", "1.2.3",  "0x1F",
                                                         "1e",  "twelve", "1,5"};
      replace_value(s, first, rng, typed, pick_of(rng, kWords));
      break;
    }
    case Mutation::kHugeNumber: {
      static constexpr std::array<const char*, 8> kHuge{"1e308",
                                                        "-1e308",
                                                        "1e400",
                                                        "9223372036854775807",
                                                        "-9223372036854775809",
                                                        "99999999999999999999999999",
                                                        "4.9e-324",
                                                        "2147483648"};
      replace_value(s, first, rng, numeric, pick_of(rng, kHuge));
      break;
    }
    case Mutation::kNonFinite: {
      static constexpr std::array<const char*, 5> kNan{"nan", "inf", "-inf", "NaN", "-Infinity"};
      replace_value(
          s, first, rng, [](const std::string&) { return true; }, pick_of(rng, kNan));
      break;
    }
    case Mutation::kUnknownOption: {
      const auto at =
          s.begin() +
          static_cast<std::ptrdiff_t>(
              first + static_cast<std::size_t>(pick(rng, static_cast<int>(s.size() - first) + 1)));
      s.insert(at, word("--" + plain_word(rng)));
      break;
    }
    case Mutation::kUnicode:
      replace_value(
          s, first, rng, [](const std::string&) { return true; }, unicode_text(rng));
      break;
    case Mutation::kLongString:
      replace_value(
          s, first, rng, [](const std::string&) { return true; },
          std::string(o.long_string_bytes, static_cast<char>('a' + pick(rng, 26))));
      break;
    case Mutation::kMissing:
      for (int n = 1 + pick(rng, 2); n > 0 && s.size() > first; --n) s.pop_back();
      break;
    case Mutation::kExtra:
      for (int n = 1 + pick(rng, 3); n > 0; --n) s.push_back(word(plain_word(rng)));
      break;
    case Mutation::kBadQuoting: {
      static constexpr std::array<const char*, 4> kTails{" 'unclosed", " \"unclosed", " \\",
                                                         " a\"b'c"};
      return join(s) + pick_of(rng, kTails);
    }
    case Mutation::kGarbage:
      return random_bytes(rng, 1 + static_cast<std::size_t>(pick(rng, 256)));
  }
  return join(s);
}

void collect(const Json& model, std::vector<std::string>& path, const CommandFuzzerOptions& o,
             std::vector<std::pair<std::vector<std::string>, Json>>& out) {
  if (model.contains("commands") && model["commands"].is_object()) {
    for (const auto& [name, sub] : model["commands"].items()) {
      path.push_back(name);
      collect(sub, path, o, out);
      path.pop_back();
    }
    return;
  }
  if (std::find(o.skip.begin(), o.skip.end(), spaced(path)) != o.skip.end()) return;
  out.emplace_back(path, model.value("params", Json::array()));
}

}  // namespace

std::string_view to_string(Mutation m) {
  static constexpr std::array<const char*, kMutations> kNames{
      "valid",       "wrong-type", "huge-number", "non-finite",  "unknown-option", "unicode",
      "long-string", "missing",    "extra",       "bad-quoting", "garbage"};
  return kNames[static_cast<std::size_t>(m)];
}

core::Result<CommandFuzzer> CommandFuzzer::create(const Json& model, CommandFuzzerOptions options) {
  if (!model.is_object() || !model.contains("commands") || !model["commands"].is_object())
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "command fuzzer: the model is not a command group");
  if (options.long_string_bytes == 0 || !(options.valid_fraction >= 0.0) ||
      !(options.valid_fraction <= 1.0))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "command fuzzer: long_string_bytes must be > 0 and valid_fraction in [0, 1]");
  std::vector<std::pair<std::vector<std::string>, Json>> found;
  std::vector<std::string> path;
  collect(model, path, options, found);
  if (found.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "command fuzzer: no command to send");
  std::vector<Leaf> leaves;
  for (auto& [p, params] : found) leaves.push_back({std::move(p), std::move(params)});
  return CommandFuzzer(std::move(leaves), std::move(options));
}

FuzzCommand CommandFuzzer::next(std::mt19937_64& rng) const {
  const Leaf& leaf = leaves_[static_cast<std::size_t>(pick(rng, static_cast<int>(leaves_.size())))];
  std::vector<Slot> slots;
  for (const auto& w : leaf.path) slots.push_back(word(w));
  const std::size_t first = slots.size();
  for (const Json& p : leaf.params) {
    const std::string name = p.value("name", "");
    if (name == "help") continue;  // --help asks for the help text, not the command
    const bool file = std::find(options_.file_params.begin(), options_.file_params.end(), name) !=
                      options_.file_params.end();
    add_param(slots, p, rng, file);
  }
  Mutation m = Mutation::kValid;
  if (!chance(rng, options_.valid_fraction))
    m = static_cast<Mutation>(1 + pick(rng, kMutations - 1));
  return {leaf.path, mutate(std::move(slots), first, m, rng, options_), m};
}

std::vector<std::string> CommandFuzzer::commands() const {
  std::vector<std::string> out;
  for (const Leaf& l : leaves_) out.push_back(spaced(l.path));
  return out;
}

}  // namespace lvmagp::actor
