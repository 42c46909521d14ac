#include "actor/parser.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <utility>

namespace lvmagp::actor {
namespace {

// ---------------------------------------------------------------------------------------------
// Small Python look-alikes.

bool is_py_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

std::string_view py_strip(std::string_view s) {
  while (!s.empty() && is_py_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_py_space(s.back())) s.remove_suffix(1);
  return s;
}

std::string ascii_lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string ascii_upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::vector<std::string> split_ws(std::string_view s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_py_space(s[i])) ++i;
    std::size_t j = i;
    while (j < s.size() && !is_py_space(s[j])) ++j;
    if (j > i) out.emplace_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string join(const std::vector<std::string>& parts, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += sep;
    out += parts[i];
  }
  return out;
}

// Python truthiness of a JSON value (click uses `not default` for flag_value).
bool truthy(const Json& v) {
  switch (v.type()) {
    case Json::value_t::null:
      return false;
    case Json::value_t::boolean:
      return v.get<bool>();
    case Json::value_t::number_integer:
      return v.get<std::int64_t>() != 0;
    case Json::value_t::number_unsigned:
      return v.get<std::uint64_t>() != 0;
    case Json::value_t::number_float:
      return v.get<double>() != 0.0;
    case Json::value_t::string:
    case Json::value_t::array:
    case Json::value_t::object:
      return !v.empty();
    default:
      return false;
  }
}

// Python's str() of a JSON scalar, for STRING conversion and messages.
std::string py_str(const Json& v) {
  switch (v.type()) {
    case Json::value_t::null:
      return "None";
    case Json::value_t::boolean:
      return v.get<bool>() ? "True" : "False";
    case Json::value_t::number_integer:
      return std::to_string(v.get<std::int64_t>());
    case Json::value_t::number_unsigned:
      return std::to_string(v.get<std::uint64_t>());
    case Json::value_t::number_float:
      return python_float_repr(v.get<double>());
    case Json::value_t::string:
      return v.get<std::string>();
    default:
      return dump_json(v);
  }
}

// Python's repr() of a value as click's messages show it.
std::string py_repr(const Json& v) {
  return v.is_string() ? python_str_repr(v.get_ref<const std::string&>()) : py_str(v);
}

// Python's int(str): optional sign, decimal digits with single underscores between digits.
std::optional<std::int64_t> py_int(std::string_view text) {
  std::string_view s = py_strip(text);
  bool negative = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    negative = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s.empty() || s.front() == '_' || s.back() == '_') return std::nullopt;
  std::uint64_t magnitude = 0;
  const std::uint64_t limit = negative ? 9223372036854775808ULL : 9223372036854775807ULL;
  char prev = 0;
  for (const char c : s) {
    if (c == '_') {
      if (prev == '_') return std::nullopt;
    } else if (c >= '0' && c <= '9') {
      const auto d = static_cast<std::uint64_t>(c - '0');
      if (magnitude > (limit - d) / 10) return std::nullopt;  // beyond int64 (Python: no limit)
      magnitude = magnitude * 10 + d;
    } else {
      return std::nullopt;
    }
    prev = c;
  }
  if (negative) {
    return magnitude == 9223372036854775808ULL ? std::numeric_limits<std::int64_t>::min()
                                               : -static_cast<std::int64_t>(magnitude);
  }
  return static_cast<std::int64_t>(magnitude);
}

// Python's float(str): [sign] (digits[.digits][e[sign]digits] | nan | inf | infinity), any case
// for the words, single underscores between digits, surrounding whitespace.
std::optional<double> py_float(std::string_view text) {
  std::string_view s = py_strip(text);
  std::string clean;
  std::size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) clean += s[i++];
  const std::string word = ascii_lower(s.substr(i));
  if (word == "nan" || word == "inf" || word == "infinity") {
    const double v = word == "nan" ? std::numeric_limits<double>::quiet_NaN()
                                   : std::numeric_limits<double>::infinity();
    return (!clean.empty() && clean[0] == '-') ? -v : v;
  }
  // digits with underscores only between two digits
  auto digits = [&](bool& any) {
    any = false;
    while (i < s.size()) {
      const char c = s[i];
      if (c >= '0' && c <= '9') {
        clean += c;
        any = true;
        ++i;
      } else if (c == '_' && any && i + 1 < s.size() && s[i + 1] >= '0' && s[i + 1] <= '9') {
        ++i;
      } else {
        break;
      }
    }
  };
  bool int_digits = false, frac_digits = false;
  digits(int_digits);
  if (i < s.size() && s[i] == '.') {
    clean += s[i++];
    digits(frac_digits);
  }
  if (!int_digits && !frac_digits) return std::nullopt;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    clean += s[i++];
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) clean += s[i++];
    bool exp_digits = false;
    digits(exp_digits);
    if (!exp_digits) return std::nullopt;
  }
  if (i != s.size()) return std::nullopt;
  // strtod rounds correctly and gives +-HUGE_VAL on overflow, as Python does (inf).
  return std::strtod(clean.c_str(), nullptr);
}

// ---------------------------------------------------------------------------------------------
// click's exceptions, reduced to the class name and the message.

struct ClickError {
  std::string type;     // "UsageError", "BadParameter", "MissingParameter", "NoSuchOption", ...
  std::string message;  // format_message()
  std::vector<std::string> usage;  // the usage line(s) of the context that failed
};

// ---------------------------------------------------------------------------------------------
// Declarations.

ParamType guess_type(const Json& v) {
  switch (v.type()) {
    case Json::value_t::boolean:
      return ParamType::bool_type();
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
      return ParamType::int_type();
    case Json::value_t::number_float:
      return ParamType::float_type();
    case Json::value_t::array: {
      std::vector<ParamType> types;
      for (const auto& e : v) types.push_back(guess_type(e));
      return ParamType::tuple(std::move(types));
    }
    default:
      return ParamType::string_type();
  }
}

void apply_common(Param& p, const ParamAttrs& a) {
  p.nargs = a.nargs;
  p.multiple = a.multiple;
  p.default_value = a.default_value;
  p.help = a.help;
  p.hidden = a.hidden;
  p.metavar = a.metavar;
  if (p.type.kind == ParamType::Kind::kTuple) p.nargs = static_cast<int>(p.type.elements.size());
}

std::string metavar_of(const Param& p) {
  if (!p.metavar.empty()) return p.metavar;
  std::string var;
  if (p.type.kind == ParamType::Kind::kChoice) {
    const std::string choices = join(p.type.choices, "|");
    var =
        (p.required && p.kind == ParamKind::kArgument) ? "{" + choices + "}" : "[" + choices + "]";
  }
  if (p.kind == ParamKind::kArgument) {
    if (var.empty()) var = ascii_upper(p.name);
    if (!p.required) var = "[" + var + "]";
    if (p.nargs != 1) var += "...";
    return var;
  }
  if (var.empty()) var = ascii_upper(p.type.name());
  if (p.nargs != 1) var += "...";
  return var;
}

// Parameter.get_error_hint: an argument's metavar, or the options' opts, each quoted.
std::string error_hint(const Param& p) {
  if (p.kind == ParamKind::kArgument) return "'" + metavar_of(p) + "'";
  std::vector<std::string> quoted;
  for (const auto& o : p.opts) quoted.push_back("'" + o + "'");
  return join(quoted, " / ");
}

Param help_option() {
  Param p;
  p.kind = ParamKind::kOption;
  p.name = "help";
  p.opts = {"--help"};
  p.type = ParamType::bool_type();
  p.default_value = false;
  p.help = "Show this message and exit.";
  p.is_flag = true;
  p.is_bool_flag = true;
  p.flag_value = true;
  p.expose_value = false;
  return p;
}

// Command.get_params: the declared params plus --help.
std::vector<Param> params_of(const CommandDef& cmd) {
  std::vector<Param> out = cmd.params;
  out.push_back(help_option());
  return out;
}

// ---------------------------------------------------------------------------------------------
// Type conversion (ParamType.convert), errors as click's message without the "Invalid value"
// prefix.

tl::expected<Json, std::string> convert(const ParamType& t, const Json& v) {
  using K = ParamType::Kind;
  switch (t.kind) {
    case K::kString:
      return Json(py_str(v));
    case K::kInt: {
      if (v.is_boolean()) return Json(static_cast<std::int64_t>(v.get<bool>()));
      if (v.is_number_integer()) return v;
      if (v.is_number_float() && std::isfinite(v.get<double>())) {
        return Json(static_cast<std::int64_t>(std::trunc(v.get<double>())));
      }
      if (v.is_string()) {
        if (auto i = py_int(v.get_ref<const std::string&>())) return Json(*i);
      }
      return tl::unexpected(py_repr(v) + " is not a valid integer.");
    }
    case K::kFloat: {
      if (v.is_number()) return Json(v.get<double>());
      if (v.is_boolean()) return Json(v.get<bool>() ? 1.0 : 0.0);
      if (v.is_string()) {
        if (auto d = py_float(v.get_ref<const std::string&>())) return Json(*d);
      }
      return tl::unexpected(py_repr(v) + " is not a valid float.");
    }
    case K::kBool: {
      if (v.is_boolean()) return v;
      if (v.is_number_integer() && (v.get<std::int64_t>() == 0 || v.get<std::int64_t>() == 1)) {
        return Json(v.get<std::int64_t>() == 1);
      }
      const std::string norm = ascii_lower(py_strip(py_str(v)));
      if (norm == "1" || norm == "true" || norm == "t" || norm == "yes" || norm == "y" ||
          norm == "on") {
        return Json(true);
      }
      if (norm == "0" || norm == "false" || norm == "f" || norm == "no" || norm == "n" ||
          norm == "off") {
        return Json(false);
      }
      return tl::unexpected(py_repr(v) + " is not a valid boolean.");
    }
    case K::kChoice: {
      const std::string value = py_str(v);
      for (const auto& c : t.choices) {
        if (c == value || (!t.case_sensitive && ascii_lower(c) == ascii_lower(value))) {
          return Json(c);  // click returns the declared spelling
        }
      }
      std::vector<std::string> quoted;
      for (const auto& c : t.choices) quoted.push_back(python_str_repr(c));
      if (t.choices.size() == 1) return tl::unexpected(py_repr(v) + " is not " + quoted[0] + ".");
      return tl::unexpected(py_repr(v) + " is not one of " + join(quoted, ", ") + ".");
    }
    case K::kTuple: {
      if (!v.is_array() || v.size() != t.elements.size()) {
        return tl::unexpected("Value must be an iterable of length " +
                              std::to_string(t.elements.size()) + ".");
      }
      Json out = Json::array();
      for (std::size_t k = 0; k < t.elements.size(); ++k) {
        auto e = convert(t.elements[k], v[k]);
        if (!e) return e;
        out.push_back(std::move(*e));
      }
      return out;
    }
  }
  return tl::unexpected(std::string("unknown type"));
}

// Parameter.type_cast_value.
tl::expected<Json, std::string> type_cast(const Param& p, const Json& value) {
  if (value.is_null()) {
    if (p.multiple || p.nargs == -1) return Json::array();
    return Json(nullptr);
  }
  auto convert_one = [&](const Json& x) -> tl::expected<Json, std::string> {
    if (p.nargs == 1 || p.type.kind == ParamType::Kind::kTuple) return convert(p.type, x);
    Json items = x.is_array() ? x : Json::array({x});
    if (p.nargs > 1 && static_cast<int>(items.size()) != p.nargs) {
      return tl::unexpected("Takes " + std::to_string(p.nargs) + " values but " +
                            std::to_string(items.size()) +
                            (items.size() == 1 ? " was given." : " were given."));
    }
    Json out = Json::array();
    for (const auto& e : items) {
      auto c = convert(p.type, e);
      if (!c) return c;
      out.push_back(std::move(*c));
    }
    return out;
  };
  if (p.multiple) {
    Json items = value.is_array() ? value : Json::array({value});
    Json out = Json::array();
    for (const auto& e : items) {
      auto c = convert_one(e);
      if (!c) return c;
      out.push_back(std::move(*c));
    }
    return out;
  }
  return convert_one(value);
}

bool value_is_missing(const Param& p, const Json& v) {
  if (v.is_null()) return true;
  return (p.nargs != 1 || p.multiple) && v.is_array() && v.empty();
}

// ---------------------------------------------------------------------------------------------
// Help text (click.formatting.HelpFormatter with width 78, as in a non-terminal process).

constexpr std::size_t kHelpWidth = 78;

std::vector<std::string> wrap_words(const std::vector<std::string>& words, std::size_t width,
                                    const std::string& indent) {
  std::vector<std::string> lines;
  std::string line;
  for (const auto& w : words) {
    if (!line.empty() && indent.size() + line.size() + 1 + w.size() > width) {
      lines.push_back(indent + line);
      line.clear();
    }
    line += (line.empty() ? "" : " ") + w;
  }
  if (!line.empty()) lines.push_back(indent + line);
  return lines;
}

// click.formatting.wrap_text with preserve_paragraphs=True.
std::vector<std::string> wrap_text(std::string_view text, std::size_t width,
                                   const std::string& indent) {
  std::vector<std::string> out;
  std::vector<std::string> paragraph;
  auto flush = [&]() {
    if (paragraph.empty()) return;
    if (!out.empty()) out.emplace_back("");
    for (auto& l : wrap_words(paragraph, width, indent)) out.push_back(std::move(l));
    paragraph.clear();
  };
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const auto words = split_ws(text.substr(start, end - start));
    if (words.empty()) {
      flush();
    } else {
      paragraph.insert(paragraph.end(), words.begin(), words.end());
    }
    start = end + 1;
  }
  flush();
  return out;
}

// make_default_short_help: the first sentence, or words truncated to fit with "...".
std::string short_help_of(const CommandDef& cmd, std::size_t limit) {
  if (!cmd.short_help.empty()) return cmd.short_help;
  std::string_view help = cmd.help;
  if (const auto p = help.find("\n\n"); p != std::string_view::npos) help = help.substr(0, p);
  const auto words = split_ws(help);
  std::size_t total = 0;
  for (std::size_t i = 0; i < words.size(); ++i) {
    total += words[i].size() + (i > 0 ? 1 : 0);
    if (total > limit) break;
    if (words[i].back() == '.') {
      return join(std::vector<std::string>(words.begin(), words.begin() + static_cast<long>(i + 1)),
                  " ");
    }
    if (i + 1 == words.size()) return join(words, " ");
  }
  std::string out;
  for (const auto& w : words) {
    if (out.size() + (out.empty() ? 0 : 1) + w.size() + 3 > limit) break;
    out += (out.empty() ? "" : " ") + w;
  }
  return out + "...";
}

// HelpFormatter.write_dl with col_max=30, col_spacing=2, indent 2.
void write_dl(std::vector<std::string>& out,
              const std::vector<std::pair<std::string, std::string>>& rows) {
  std::size_t widest = 0;
  for (const auto& r : rows) widest = std::max(widest, r.first.size());
  const std::size_t first_col = std::min<std::size_t>(widest, 30) + 2;
  const std::string indent = "  ";
  for (const auto& [first, second] : rows) {
    if (second.empty()) {
      out.push_back(indent + first);
      continue;
    }
    const std::size_t text_width = std::max<std::size_t>(kHelpWidth - first_col - 2, 10);
    const auto lines = wrap_text(second, text_width, "");
    const std::string pad(first_col + indent.size(), ' ');
    std::size_t k = 0;
    if (first.size() <= first_col - 2) {
      out.push_back(indent + first + std::string(first_col - first.size(), ' ') +
                    (lines.empty() ? "" : lines[0]));
      k = 1;
    } else {
      out.push_back(indent + first);
    }
    for (; k < lines.size(); ++k) out.push_back(lines[k].empty() ? "" : pad + lines[k]);
  }
}

// Option.get_help_record.
std::pair<std::string, std::string> option_record(const Param& p) {
  auto write_opts = [&](std::vector<std::string> opts) {
    // click.formatting.join_options: shorter prefixes first ("-c, --count").
    std::stable_sort(opts.begin(), opts.end(), [](const std::string& a, const std::string& b) {
      const auto prefix = [](const std::string& o) { return o.size() > 1 && o[1] == o[0] ? 2 : 1; };
      return prefix(a) < prefix(b);
    });
    std::string s = join(opts, ", ");
    if (!p.is_flag && !p.count) s += " " + metavar_of(p);
    return s;
  };
  std::string first = write_opts(p.opts);
  if (!p.secondary_opts.empty()) first += " / " + write_opts(p.secondary_opts);
  std::string help = p.help;
  if (p.required) help += help.empty() ? "[required]" : "  [required]";
  return {first, help};
}

std::string usage_pieces(const CommandDef& cmd) {
  std::string pieces = "[OPTIONS]";
  for (const auto& p : cmd.params) {
    if (p.kind == ParamKind::kArgument) pieces += " " + metavar_of(p);
  }
  if (cmd.is_group) pieces += " COMMAND [ARGS]...";
  return pieces;
}

std::vector<std::string> usage_lines(const std::string& prog, const CommandDef& cmd) {
  return {"Usage: " + prog + " " + usage_pieces(cmd)};
}

std::vector<std::string> sorted_visible(const CommandDef& group, bool include_hidden) {
  std::vector<std::string> names;
  for (const auto& c : group.commands) {
    if (include_hidden || !c.hidden) names.push_back(c.name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

const CommandDef* find_sub(const CommandDef& group, std::string_view name) {
  for (const auto& c : group.commands) {
    if (c.name == name) return &c;
  }
  for (const auto& c : group.commands) {
    for (const auto& a : c.aliases) {
      if (a == name) return &c;
    }
  }
  return nullptr;
}

std::vector<std::string> format_help(const std::string& prog, const CommandDef& cmd) {
  std::vector<std::string> out = usage_lines(prog, cmd);
  if (!cmd.help.empty()) {
    out.emplace_back("");
    for (auto& l : wrap_text(cmd.help, kHelpWidth, "  ")) out.push_back(std::move(l));
  }
  std::vector<std::pair<std::string, std::string>> rows;
  for (const auto& p : params_of(cmd)) {
    if (p.kind == ParamKind::kOption && !p.hidden) rows.push_back(option_record(p));
  }
  if (!rows.empty()) {
    out.emplace_back("");
    out.emplace_back("Options:");
    write_dl(out, rows);
  }
  if (cmd.is_group) {
    const auto names = sorted_visible(cmd, false);
    if (!names.empty()) {
      std::size_t widest = 0;
      for (const auto& n : names) widest = std::max(widest, n.size());
      const std::size_t limit = kHelpWidth - 6 - widest;
      std::vector<std::pair<std::string, std::string>> cmd_rows;
      for (const auto& n : names) {
        const CommandDef* c = find_sub(cmd, n);
        std::string label = n;
        if (!c->aliases.empty()) {
          auto aliases = c->aliases;
          std::sort(aliases.begin(), aliases.end());
          label += " (" + join(aliases, ",") + ")";
        }
        cmd_rows.emplace_back(label, short_help_of(*c, limit));
      }
      out.emplace_back("");
      out.emplace_back("Commands:");
      write_dl(out, cmd_rows);
    }
  }
  if (!cmd.epilog.empty()) {
    out.emplace_back("");
    for (auto& l : wrap_text(cmd.epilog, kHelpWidth, "  ")) out.push_back(std::move(l));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The option parser (click.parser.OptionParser) and Command.parse_args.

struct ParseState {
  std::deque<std::string> rargs;
  std::vector<std::string> largs;
  std::map<std::string, Json> opts;  // by destination name
  std::vector<std::size_t> order;    // param indices in processing order (may repeat)
};

struct OptionRef {
  std::size_t index;  // into the params vector
  bool secondary;
};

// params_of(cmd) without copying: the command's own parameters, then click's --help option (one
// immutable instance, built on first use).
class ParamList {
 public:
  explicit ParamList(const std::vector<Param>& own) : own_(&own) {}
  std::size_t size() const { return own_->size() + 1; }
  const Param& operator[](std::size_t i) const { return i < own_->size() ? (*own_)[i] : help(); }

  class iterator {
   public:
    iterator(const ParamList* list, std::size_t i) : list_(list), i_(i) {}
    const Param& operator*() const { return (*list_)[i_]; }
    iterator& operator++() {
      ++i_;
      return *this;
    }
    bool operator!=(const iterator& o) const { return i_ != o.i_; }

   private:
    const ParamList* list_;
    std::size_t i_;
  };
  iterator begin() const { return iterator(this, 0); }
  iterator end() const { return iterator(this, size()); }

 private:
  static const Param& help() {
    static const Param p = help_option();
    return p;
  }
  const std::vector<Param>* own_;
};

class CommandArgsParser {
 public:
  CommandArgsParser(const CommandDef& cmd, std::string prog)
      : cmd_(cmd), params_(cmd.params), prog_(std::move(prog)) {
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const Param& p = params_[i];
      if (p.kind != ParamKind::kOption) continue;
      auto reg = [&](const std::string& opt, bool secondary) {
        if (opt.size() == 2 && opt[0] != opt[1]) {
          short_[opt] = {i, secondary};
        } else {
          long_[opt] = {i, secondary};
        }
        // click.parser.split_opt: the prefix is "--" for "--count", "-" for "-c".
        prefixes_.insert(opt.size() > 1 && opt[1] == opt[0] ? opt.substr(0, 2) : opt.substr(0, 1));
      };
      for (const auto& o : p.opts) reg(o, false);
      for (const auto& o : p.secondary_opts) reg(o, true);
    }
    prefixes_.insert("-");
    prefixes_.insert("--");
  }

  tl::expected<Json, ClickError> parse(std::vector<std::string> tokens) {
    ParseState st;
    st.rargs.assign(std::make_move_iterator(tokens.begin()), std::make_move_iterator(tokens.end()));
    if (auto r = process_options(st); !r) return tl::unexpected(r.error());
    // The remaining positionals: largs + rargs, distributed over the arguments.
    std::vector<std::string> positional = st.largs;
    positional.insert(positional.end(), st.rargs.begin(), st.rargs.end());
    std::vector<std::string> extra;
    if (auto r = process_arguments(st, positional, extra); !r) return tl::unexpected(r.error());
    Json values = Json::object();
    if (auto r = process_values(st, values); !r) return tl::unexpected(r.error());
    if (!extra.empty()) {
      return tl::unexpected(error("UsageError", std::string("Got unexpected extra argument") +
                                                    (extra.size() == 1 ? "" : "s") + " (" +
                                                    join(extra, " ") + ")"));
    }
    return values;
  }

 private:
  ClickError error(std::string type, std::string message) const {
    return ClickError{std::move(type), std::move(message), usage_lines(prog_, cmd_)};
  }

  bool is_prefix(std::string_view arg) const {
    return !arg.empty() && prefixes_.count(std::string(1, arg[0])) > 0;
  }

  tl::expected<void, ClickError> process_options(ParseState& st) {
    while (!st.rargs.empty()) {
      std::string arg = st.rargs.front();
      st.rargs.pop_front();
      if (arg == "--") return {};
      if (is_prefix(arg) && arg.size() > 1) {
        if (auto r = process_opts(arg, st); !r) return r;
      } else {
        st.largs.push_back(arg);  // commands allow interspersed arguments
      }
    }
    return {};
  }

  tl::expected<void, ClickError> process_opts(const std::string& arg, ParseState& st) {
    std::string long_opt = arg;
    std::optional<std::string> explicit_value;
    if (const auto eq = arg.find('='); eq != std::string::npos) {
      long_opt = arg.substr(0, eq);
      explicit_value = arg.substr(eq + 1);
    }
    if (const auto it = long_.find(long_opt); it != long_.end()) {
      return match_opt(long_opt, it->second, explicit_value, st);
    }
    // Not a long option: "-abc" (single prefix) may be short options.
    if (prefixes_.count(arg.substr(0, 2)) == 0) return match_short(arg, st);
    if (!cmd_.ignore_unknown_options) return tl::unexpected(no_such_option(long_opt));
    st.largs.push_back(arg);
    return {};
  }

  ClickError no_such_option(const std::string& opt) const {
    return error("NoSuchOption", "No such option: " + opt);
  }

  // _get_value_from_state.
  tl::expected<Json, ClickError> take_value(const std::string& opt, const Param& p,
                                            ParseState& st) {
    const int nargs = p.nargs < 1 ? 1 : p.nargs;
    if (static_cast<int>(st.rargs.size()) < nargs) {
      if (nargs == 1) {
        return tl::unexpected(
            error("BadOptionUsage", "Option " + python_str_repr(opt) + " requires an argument."));
      }
      return tl::unexpected(error(
          "BadOptionUsage",
          "Option " + python_str_repr(opt) + " requires " + std::to_string(nargs) + " arguments."));
    }
    if (nargs == 1) {
      Json v = st.rargs.front();
      st.rargs.pop_front();
      return v;
    }
    Json v = Json::array();
    for (int k = 0; k < nargs; ++k) {
      v.push_back(st.rargs.front());
      st.rargs.pop_front();
    }
    return v;
  }

  // Option.process: store / store_const / append / append_const / count.
  void store(const OptionRef& ref, Json value, ParseState& st) {
    const Param& p = params_[ref.index];
    Json& slot = st.opts[p.name];
    if (p.count) {
      slot = (slot.is_number_integer() ? slot.get<std::int64_t>() : 0) + 1;
    } else {
      if (p.is_flag) value = ref.secondary ? Json(false) : p.flag_value;
      if (p.multiple) {
        if (!slot.is_array()) slot = Json::array();
        slot.push_back(std::move(value));
      } else {
        slot = std::move(value);
      }
    }
    st.order.push_back(ref.index);
  }

  tl::expected<void, ClickError> match_opt(const std::string& opt, const OptionRef& ref,
                                           const std::optional<std::string>& explicit_value,
                                           ParseState& st) {
    const Param& p = params_[ref.index];
    const bool takes_value = !p.is_flag && !p.count;
    Json value = nullptr;
    if (takes_value) {
      if (explicit_value) st.rargs.push_front(*explicit_value);
      auto v = take_value(opt, p, st);
      if (!v) return tl::unexpected(v.error());
      value = std::move(*v);
    } else if (explicit_value) {
      return tl::unexpected(
          error("BadOptionUsage", "Option " + python_str_repr(opt) + " does not take a value."));
    }
    store(ref, std::move(value), st);
    return {};
  }

  // _match_short_opt: each character of "-abc" is a short option; with ignore_unknown_options
  // the unknown ones are re-joined ("-0.5" stays "-0.5") and kept as an argument.
  tl::expected<void, ClickError> match_short(const std::string& arg, ParseState& st) {
    const char prefix = arg[0];
    std::string unknown;
    for (std::size_t i = 1; i < arg.size(); ++i) {
      const std::string opt{prefix, arg[i]};
      const auto it = short_.find(opt);
      if (it == short_.end()) {
        if (cmd_.ignore_unknown_options) {
          unknown += arg[i];
          continue;
        }
        return tl::unexpected(no_such_option(opt));
      }
      const Param& p = params_[it->second.index];
      Json value = nullptr;
      bool stop = false;
      if (!p.is_flag && !p.count) {
        if (i + 1 < arg.size()) {
          st.rargs.push_front(arg.substr(i + 1));  // "-n3": the rest is the value
          stop = true;
        }
        auto v = take_value(opt, p, st);
        if (!v) return tl::unexpected(v.error());
        value = std::move(*v);
      }
      store(it->second, std::move(value), st);
      if (stop) break;
    }
    if (cmd_.ignore_unknown_options && !unknown.empty()) {
      st.largs.push_back(std::string(1, prefix) + unknown);
    }
    return {};
  }

  // _unpack_args + Argument.process.
  tl::expected<void, ClickError> process_arguments(ParseState& st,
                                                   const std::vector<std::string>& positional,
                                                   std::vector<std::string>& extra) {
    std::vector<std::size_t> args;
    for (std::size_t i = 0; i < params_.size(); ++i) {
      if (params_[i].kind == ParamKind::kArgument) args.push_back(i);
    }
    std::deque<std::string> rest(positional.begin(), positional.end());
    std::vector<Json> slots(args.size(), nullptr);
    // Fill from the front up to a variadic argument, then from the back (click's spos logic).
    std::size_t front = 0;
    for (; front < args.size(); ++front) {
      const Param& p = params_[args[front]];
      if (p.nargs < 0) break;
      slots[front] = take_positional(p, rest, true);
    }
    if (front < args.size()) {
      for (std::size_t back = args.size(); back-- > front + 1;) {
        slots[back] = take_positional(params_[args[back]], rest, false);
      }
      Json all = Json::array();
      for (auto& r : rest) all.push_back(r);
      rest.clear();
      slots[front] = std::move(all);
    }
    for (std::size_t k = 0; k < args.size(); ++k) {
      const Param& p = params_[args[k]];
      Json& v = slots[k];
      if (p.nargs > 1 && v.is_array()) {
        std::size_t holes = 0;
        for (const auto& e : v) holes += e.is_null() ? 1 : 0;
        if (holes == v.size()) {
          v = nullptr;
        } else if (holes != 0) {
          return tl::unexpected(error("BadArgumentUsage", "Argument " + python_str_repr(p.name) +
                                                              " takes " + std::to_string(p.nargs) +
                                                              " values."));
        }
      }
      if (!v.is_null()) st.opts[p.name] = v;
      st.order.push_back(args[k]);
    }
    extra.assign(rest.begin(), rest.end());
    return {};
  }

  static Json take_positional(const Param& p, std::deque<std::string>& rest, bool from_front) {
    auto fetch = [&]() -> Json {
      if (rest.empty()) return nullptr;
      std::string v = from_front ? rest.front() : rest.back();
      if (from_front) {
        rest.pop_front();
      } else {
        rest.pop_back();
      }
      return v;
    };
    if (p.nargs == 1) return fetch();
    Json out = Json::array();
    for (int k = 0; k < p.nargs; ++k) out.push_back(fetch());
    if (!from_front) std::reverse(out.begin(), out.end());
    return out;
  }

  // Option.get_default: non-bool flags sharing a destination take the flag_value of the one
  // declared with a truthy default.
  Json default_of(const Param& p) const {
    if (p.is_flag && !p.is_bool_flag) {
      for (const auto& q : params_) {
        if (q.name == p.name && truthy(q.default_value)) return q.flag_value;
      }
      return nullptr;
    }
    return p.default_value;
  }

  // iter_params_for_processing + handle_parse_result for each parameter.
  tl::expected<void, ClickError> process_values(const ParseState& st, Json& values) {
    std::vector<std::size_t> sequence;
    std::vector<bool> seen(params_.size(), false);
    for (const std::size_t i : st.order) {
      if (!seen[i]) sequence.push_back(i);
      seen[i] = true;
    }
    for (std::size_t i = 0; i < params_.size(); ++i) {
      if (!seen[i]) sequence.push_back(i);
    }
    std::map<std::string, Json> converted;
    for (const std::size_t i : sequence) {
      const Param& p = params_[i];
      Json raw = nullptr;
      if (const auto it = st.opts.find(p.name); it != st.opts.end()) raw = it->second;
      if (raw.is_null()) raw = default_of(p);
      if (p.nargs == -1 && raw.is_array() && raw.empty() && !p.default_value.is_null()) {
        raw = p.default_value;  // click ignores a variadic default; we honour it (more useful)
      }
      auto v = type_cast(p, raw);
      if (!v) {
        return tl::unexpected(
            error("BadParameter", "Invalid value for " + error_hint(p) + ": " + v.error()));
      }
      if (p.required && value_is_missing(p, *v)) {
        std::string msg = std::string("Missing ") +
                          (p.kind == ParamKind::kArgument ? "argument " : "option ") +
                          error_hint(p) + ".";
        if (p.type.kind == ParamType::Kind::kChoice) {
          msg += " Choose from:\n\t" + join(p.type.choices, ",\n\t");
        }
        return tl::unexpected(error("MissingParameter", msg));
      }
      if (p.expose_value) converted[p.name] = std::move(*v);
    }
    for (const auto& p : params_) {
      if (p.expose_value && !values.contains(p.name)) values[p.name] = converted[p.name];
    }
    return {};
  }

  const CommandDef& cmd_;
  ParamList params_;
  std::string prog_;
  std::map<std::string, OptionRef> long_;
  std::map<std::string, OptionRef> short_;
  std::set<std::string> prefixes_;
};

// ---------------------------------------------------------------------------------------------
// Model (to_info_dict).

Json type_info(const ParamType& t) {
  Json j = Json::object();
  j["param_type"] = t.param_type();
  j["name"] = t.name();
  if (t.kind == ParamType::Kind::kChoice) {
    j["choices"] = t.choices;
    j["case_sensitive"] = t.case_sensitive;
  }
  if (t.kind == ParamType::Kind::kTuple) {
    j["types"] = Json::array();
    for (const auto& e : t.elements) j["types"].push_back(type_info(e));
  }
  return j;
}

Json param_info(const Param& p) {
  Json j = Json::object();
  j["name"] = p.name;
  j["param_type_name"] = p.kind == ParamKind::kArgument ? "argument" : "option";
  j["opts"] = p.opts;
  j["secondary_opts"] = p.secondary_opts;
  if (p.count) {
    // count=True makes the type IntRange(min=0).
    j["type"] = Json{
        {"param_type", "IntRange"}, {"name", "integer range"}, {"min", 0},     {"max", nullptr},
        {"min_open", false},        {"max_open", false},       {"clamp", true}};
  } else {
    j["type"] = type_info(p.type);
  }
  j["required"] = p.required;
  j["nargs"] = p.nargs;
  j["multiple"] = p.multiple;
  j["default"] = p.default_value;
  j["envvar"] = nullptr;
  if (p.kind == ParamKind::kOption) {
    j["help"] = p.help.empty() ? Json(nullptr) : Json(p.help);
    j["prompt"] = nullptr;
    j["is_flag"] = p.is_flag;
    j["flag_value"] = p.flag_value;
    j["count"] = p.count;
    j["hidden"] = p.hidden;
  }
  return j;
}

Json command_info(const CommandDef& cmd) {
  Json j = Json::object();
  j["name"] = cmd.name;
  j["params"] = Json::array();
  for (const auto& p : params_of(cmd)) j["params"].push_back(param_info(p));
  j["help"] = cmd.help.empty() ? Json(nullptr) : Json(cmd.help);
  j["epilog"] = cmd.epilog.empty() ? Json(nullptr) : Json(cmd.epilog);
  j["short_help"] = cmd.short_help.empty() ? Json(nullptr) : Json(cmd.short_help);
  j["hidden"] = cmd.hidden;
  j["deprecated"] = cmd.deprecated;
  if (cmd.is_group) {
    j["commands"] = Json::object();
    for (const auto& name : sorted_visible(cmd, true)) {
      j["commands"][name] = command_info(*find_sub(cmd, name));
    }
    j["chain"] = false;
  }
  return j;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string shlex_quote(std::string_view text) {
  const bool safe = !text.empty() && std::all_of(text.begin(), text.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) != 0 ||
           std::string_view("@%+=:,./-_").find(ch) != std::string_view::npos;
  });
  if (safe) return std::string(text);
  std::string out = "'";
  for (char ch : text) out += ch == '\'' ? std::string("'\"'\"'") : std::string(1, ch);
  return out + "'";
}

core::Result<std::vector<std::string>> shlex_split(std::string_view text) {
  std::vector<std::string> out;
  std::string token;
  bool in_token = false;  // a token has started (possibly empty, from quotes)
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (is_py_space(c) && c != '\v' && c != '\f') {
      if (in_token) out.push_back(std::move(token));
      token.clear();
      in_token = false;
      ++i;
    } else if (c == '\\') {
      if (i + 1 >= text.size()) return core::fail(core::ErrorCode::kParse, "No escaped character");
      token += text[i + 1];
      in_token = true;
      i += 2;
    } else if (c == '\'') {
      const std::size_t end = text.find('\'', i + 1);
      if (end == std::string_view::npos) {
        return core::fail(core::ErrorCode::kParse, "No closing quotation");
      }
      token.append(text.substr(i + 1, end - i - 1));
      in_token = true;
      i = end + 1;
    } else if (c == '"') {
      ++i;
      bool closed = false;
      while (i < text.size()) {
        const char d = text[i];
        if (d == '"') {
          closed = true;
          ++i;
          break;
        }
        if (d == '\\' && i + 1 < text.size() && (text[i + 1] == '"' || text[i + 1] == '\\')) {
          token += text[i + 1];
          i += 2;
          continue;
        }
        if (d == '\\' && i + 1 >= text.size()) {
          return core::fail(core::ErrorCode::kParse, "No escaped character");
        }
        token += d;
        ++i;
      }
      if (!closed) return core::fail(core::ErrorCode::kParse, "No closing quotation");
      in_token = true;
    } else {
      token += c;
      in_token = true;
      ++i;
    }
  }
  if (in_token) out.push_back(std::move(token));
  return out;
}

std::string ParamType::name() const {
  switch (kind) {
    case Kind::kString:
      return "text";
    case Kind::kInt:
      return "integer";
    case Kind::kFloat:
      return "float";
    case Kind::kBool:
      return "boolean";
    case Kind::kChoice:
      return "choice";
    case Kind::kTuple: {
      std::vector<std::string> names;
      for (const auto& e : elements) names.push_back(e.name());
      return "<" + join(names, " ") + ">";
    }
  }
  return "text";
}

std::string ParamType::param_type() const {
  switch (kind) {
    case Kind::kString:
      return "String";
    case Kind::kInt:
      return "Int";
    case Kind::kFloat:
      return "Float";
    case Kind::kBool:
      return "Bool";
    case Kind::kChoice:
      return "Choice";
    case Kind::kTuple:
      return "Tuple";
  }
  return "String";
}

Param argument(std::string decl, ParamAttrs attrs) {
  Param p;
  p.kind = ParamKind::kArgument;
  p.name = ascii_lower(decl);
  std::replace(p.name.begin(), p.name.end(), '-', '_');
  p.opts = {decl};
  p.type = attrs.type.value_or(guess_type(attrs.default_value));
  apply_common(p, attrs);
  p.multiple = false;
  p.required = attrs.required.value_or(attrs.default_value.is_null() && p.nargs > 0);
  return p;
}

namespace {
bool is_identifier(std::string_view s) {
  if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}
}  // namespace

Param option(std::initializer_list<std::string> decls, ParamAttrs attrs) {
  Param p;
  p.kind = ParamKind::kOption;
  std::vector<std::pair<std::size_t, std::string>> possible;  // (prefix length, name)
  for (const auto& d : decls) {
    if (is_identifier(d)) {
      p.name = d;
      continue;
    }
    std::string first = d;
    if (const auto slash = d.find('/'); slash != std::string::npos) {
      first = std::string(py_strip(d.substr(0, slash)));
      p.secondary_opts.emplace_back(py_strip(d.substr(slash + 1)));
    }
    std::size_t prefix = 0;
    while (prefix < first.size() && !std::isalnum(static_cast<unsigned char>(first[prefix]))) {
      ++prefix;
    }
    possible.emplace_back(prefix, first.substr(prefix));
    p.opts.push_back(first);
  }
  if (p.name.empty() && !possible.empty()) {
    // click: sort by prefix length, longest first ("--count" before "-c").
    std::stable_sort(possible.begin(), possible.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    p.name = ascii_lower(possible.front().second);
    std::replace(p.name.begin(), p.name.end(), '-', '_');
  }
  p.is_flag = attrs.is_flag || !p.secondary_opts.empty() || !attrs.flag_value.is_null();
  p.count = attrs.count;
  if (p.is_flag && attrs.default_value.is_null() && !attrs.required.value_or(false)) {
    attrs.default_value = attrs.multiple ? Json::array() : Json(false);
  }
  if (p.count && attrs.default_value.is_null()) attrs.default_value = 0;
  p.flag_value = attrs.flag_value.is_null() ? Json(!truthy(attrs.default_value)) : attrs.flag_value;
  if (attrs.type) {
    p.type = *attrs.type;
  } else if (p.is_flag) {
    p.type = guess_type(p.flag_value);
  } else {
    p.type = guess_type(attrs.default_value);
  }
  if (p.count) p.type = ParamType::int_type();
  p.is_bool_flag = p.is_flag && p.type.kind == ParamType::Kind::kBool;
  apply_common(p, attrs);
  p.required = attrs.required.value_or(false);
  return p;
}

Param flag(std::initializer_list<std::string> decls, ParamAttrs attrs) {
  attrs.is_flag = true;
  return option(decls, std::move(attrs));
}

CommandDef CommandDef::group(std::string name, std::string help) {
  CommandDef g;
  g.name = std::move(name);
  g.help = std::move(help);
  g.is_group = true;
  g.ignore_unknown_options = false;
  return g;
}

CommandDef& CommandDef::add(CommandDef sub) {
  commands.push_back(std::move(sub));
  return *this;
}

CommandParser::CommandParser(std::string actor_name, CommandDef root)
    : actor_name_(std::move(actor_name)), root_(std::move(root)) {
  root_.is_group = true;
}

namespace {

UsageError make_usage_error(const std::string& body, const ClickError& e) {
  UsageError u;
  u.help = e.usage;
  std::size_t start = 0;
  const std::string text = e.type + ": " + e.message;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    u.help.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  u.error = "Command " + python_str_repr(body) + " does not exist or cannot be parsed.";
  u.message = e.message;
  return u;
}

std::string replace_all(std::string s, std::string_view from, std::string_view to) {
  std::size_t pos = 0;
  while ((pos = s.find(from, pos)) != std::string::npos) {
    s.replace(pos, from.size(), to);
    pos += to.size();
  }
  return s;
}

}  // namespace

ParseResult CommandParser::parse(std::string_view command_string) const {
  if (command_string.empty()) {
    UsageError u;
    u.error = "Command '' does not exist or cannot be parsed.";
    u.message = "Empty command string.";
    return tl::unexpected(u);
  }
  // The text parsed: the command string itself unless the --help rewrite below changes it (then
  // it lives in `rewritten`).
  std::string rewritten;
  std::string_view body = command_string;
  const CommandDef* help_cmd = find_sub(root_, "help");
  std::vector<std::string> tokens;
  if (help_cmd != nullptr) {
    // ClickParser.parse_command: "X --help" becomes "help X", "--help" the root's help.
    if (body.find("--help") != std::string_view::npos && body != "--help") {
      rewritten = replace_all("help " + std::string(body), " --help", "");
      body = rewritten;
    }
    if (body == "--help") {
      tokens = {"help", ""};
    } else if (body == "help" || body.substr(0, 5) == "help ") {
      tokens = {"help", body.size() > 5 ? std::string(body.substr(5)) : std::string()};
    }
  }
  if (tokens.empty()) {
    auto split = shlex_split(body);
    if (!split) {
      return tl::unexpected(make_usage_error(
          std::string(body),
          ClickError{"ValueError", split.error().message, usage_lines(actor_name_, root_)}));
    }
    tokens = std::move(*split);
  }

  // Group.parse_args / resolve_command down the tree (groups do not intersperse options).
  const CommandDef* node = &root_;
  ParsedCommand parsed;
  // The usage line's program name, "<actor> <path...>": only error texts need it.
  auto prog = [&] {
    std::string out = actor_name_;
    for (const std::string& p : parsed.path) {
      out += ' ';
      out += p;
    }
    return out;
  };
  std::size_t k = 0;
  while (node->is_group) {
    if (k < tokens.size() && tokens[k] == "--") ++k;
    if (k >= tokens.size()) {
      return tl::unexpected(make_usage_error(
          std::string(body),
          ClickError{"UsageError", "Missing command.", usage_lines(prog(), *node)}));
    }
    const std::string& name = tokens[k];
    if (name.size() > 1 && name[0] == '-') {
      // Groups know only --help: "--x=1" reports "--x", "-xy" reports its first letter "-x".
      const std::string opt = name[1] == '-' ? name.substr(0, name.find('=')) : name.substr(0, 2);
      return tl::unexpected(make_usage_error(
          std::string(body),
          ClickError{"NoSuchOption", "No such option: " + opt, usage_lines(prog(), *node)}));
    }
    const CommandDef* sub = find_sub(*node, name);
    if (sub == nullptr) {
      return tl::unexpected(make_usage_error(
          std::string(body),
          ClickError{"UsageError", "No such command " + python_str_repr(name) + ".",
                     usage_lines(prog(), *node)}));
    }
    parsed.path.push_back(sub->name);
    node = sub;
    ++k;
  }
  parsed.command = node;
  // A command without parameters and nothing after its name: click's ctx.params is {} (what the
  // full parse below gives too), without building its option tables.
  if (node->params.empty() && k == tokens.size()) return parsed;
  CommandArgsParser args_parser(*node, prog());
  tokens.erase(tokens.begin(), tokens.begin() + static_cast<long>(k));
  auto values = args_parser.parse(std::move(tokens));
  if (!values) return tl::unexpected(make_usage_error(std::string(body), values.error()));
  parsed.values = std::move(*values);
  return parsed;
}

namespace {
core::Result<const CommandDef*> resolve_path(const CommandDef& root,
                                             const std::vector<std::string>& path) {
  const CommandDef* node = &root;
  for (const auto& name : path) {
    const CommandDef* sub = node->is_group ? find_sub(*node, name) : nullptr;
    if (sub == nullptr)
      return core::fail(core::ErrorCode::kNotFound, "command " + name + " not found.");
    node = sub;
  }
  return node;
}
}  // namespace

core::Result<std::vector<std::string>> CommandParser::help_lines(
    const std::vector<std::string>& path) const {
  auto node = resolve_path(root_, path);
  if (!node) return tl::unexpected(node.error());
  std::string prog = actor_name_;
  for (const auto& name : path) prog += " " + name;
  return format_help(prog, **node);
}

core::Result<Json> CommandParser::command_model(const std::vector<std::string>& path) const {
  auto node = resolve_path(root_, path);
  if (!node) return tl::unexpected(node.error());
  return command_info(**node);
}

std::vector<std::string> CommandParser::verbs() const {
  std::vector<std::string> out;
  for (const auto& name : sorted_visible(root_, false)) {
    if (name.rfind("__", 0) != 0) out.push_back(name);
  }
  return out;
}

std::vector<std::string> help_path(std::string_view text) {
  while (!text.empty() && text.front() == '"') text.remove_prefix(1);
  while (!text.empty() && text.back() == '"') text.remove_suffix(1);
  return split_ws(text);
}

}  // namespace lvmagp::actor
