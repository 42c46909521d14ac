#include "core/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

namespace lvmagp::core {

namespace detail {

struct ConfigValue {
  ConfigNode::Kind kind = ConfigNode::Kind::kNull;
  int line = 0;
  std::string text;
  bool quoted = false;
  std::vector<ConfigValue> items;                 // kSequence
  std::vector<ConfigValue> map_values;            // kMap values, parallel to the keys below
  std::vector<std::pair<std::string, int>> keys;  // kMap: key text and 1-based key line
};

struct ConfigDocument {
  std::string file;
  ConfigValue root;
};

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

namespace {

// yaml-cpp marks are 0-based; an implicit node has line -1.
int line_of(const YAML::Node& node) {
  return node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
}

std::string located(const std::string& file, int line, std::string_view path,
                    std::string_view what) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  if (!path.empty()) {
    out += path;
    out += ": ";
  }
  out += what;
  return out;
}

// Deep enough for any real config; stops alias tricks from recursing without end.
constexpr int kMaxDepth = 64;

Result<ConfigValue> convert(const YAML::Node& node, const std::string& file,
                            const std::string& path, int depth) {
  ConfigValue value;
  value.line = line_of(node);
  if (depth > kMaxDepth) {
    return fail(ErrorCode::kParse, located(file, value.line, path, "nested too deeply"));
  }
  switch (node.Type()) {
    case YAML::NodeType::Undefined:
    case YAML::NodeType::Null:
      value.kind = ConfigNode::Kind::kNull;
      return value;
    case YAML::NodeType::Scalar:
      value.kind = ConfigNode::Kind::kScalar;
      value.text = node.Scalar();
      // yaml-cpp tags plain scalars "?" and quoted ones "!".
      value.quoted = node.Tag() == "!";
      return value;
    case YAML::NodeType::Sequence: {
      value.kind = ConfigNode::Kind::kSequence;
      std::size_t i = 0;
      for (const auto& item : node) {
        auto child = convert(item, file, path + "[" + std::to_string(i++) + "]", depth + 1);
        if (!child) return tl::unexpected(child.error());
        value.items.push_back(std::move(*child));
      }
      return value;
    }
    case YAML::NodeType::Map: {
      value.kind = ConfigNode::Kind::kMap;
      for (const auto& kv : node) {
        const int key_line = line_of(kv.first);
        if (!kv.first.IsScalar()) {
          return fail(ErrorCode::kParse,
                      located(file, key_line, path, "a map key must be a plain name"));
        }
        const std::string key = kv.first.Scalar();
        const std::string child_path = path.empty() ? key : path + "." + key;
        for (const auto& [seen, seen_line] : value.keys) {
          if (seen == key) {
            return fail(ErrorCode::kParse,
                        located(file, key_line, child_path,
                                fmt::format("duplicate key (first set at line {})", seen_line)));
          }
        }
        auto child = convert(kv.second, file, child_path, depth + 1);
        if (!child) return tl::unexpected(child.error());
        // A null value (`key:` with nothing) is marked at the next token, often the next line;
        // it belongs to its key's line.
        if (child->line == 0 || child->kind == ConfigNode::Kind::kNull) child->line = key_line;
        value.keys.emplace_back(key, key_line);
        value.map_values.push_back(std::move(*child));
      }
      return value;
    }
  }
  return fail(ErrorCode::kInternal, located(file, value.line, path, "unknown YAML node type"));
}

}  // namespace
}  // namespace detail

// ---------------------------------------------------------------------------------------------
// ConfigNode

ConfigNode::ConfigNode(std::shared_ptr<const detail::ConfigDocument> doc,
                       const detail::ConfigValue* value, std::string path)
    : doc_(std::move(doc)), value_(value), path_(std::move(path)) {}

Result<ConfigNode> ConfigNode::parse(std::string_view text, std::string file) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    return fail(ErrorCode::kParse, detail::located(file, line, "", "not valid YAML: " + e.msg));
  } catch (const std::exception& e) {
    return fail(ErrorCode::kParse,
                detail::located(file, 0, "", std::string("not valid YAML: ") + e.what()));
  }
  auto doc = std::make_shared<detail::ConfigDocument>();
  doc->file = std::move(file);
  try {
    auto value = detail::convert(root, doc->file, "", 0);
    if (!value) return tl::unexpected(value.error());
    doc->root = std::move(*value);
  } catch (const std::exception& e) {
    return fail(ErrorCode::kInternal, detail::located(doc->file, 0, "", e.what()));
  }
  const detail::ConfigValue* root_value = &doc->root;
  return ConfigNode(std::move(doc), root_value, "");
}

Result<ConfigNode> ConfigNode::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    const bool missing = err == ENOENT;
    return fail(missing ? ErrorCode::kNotFound : ErrorCode::kIo,
                path + ": cannot open (" + std::strerror(err) + ")");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return fail(ErrorCode::kIo, path + ": read failed");
  return parse(text.str(), path);
}

ConfigNode::Kind ConfigNode::kind() const {
  return value_->kind;
}
const std::string& ConfigNode::file() const {
  return doc_->file;
}
int ConfigNode::line() const {
  return value_->line;
}
const std::string& ConfigNode::text() const {
  return value_->text;
}
bool ConfigNode::quoted() const {
  return value_->quoted;
}

std::string ConfigNode::location() const {
  std::string out = doc_->file;
  if (value_->line > 0) out += ":" + std::to_string(value_->line);
  if (!path_.empty()) out += ": " + path_;
  return out;
}

Error ConfigNode::error(std::string_view what) const {
  return Error{ErrorCode::kParse, detail::located(doc_->file, value_->line, path_, what)};
}

std::string ConfigNode::describe() const {
  switch (value_->kind) {
    case Kind::kNull:
      return "nothing";
    case Kind::kScalar:
      return "'" + value_->text + "'";
    case Kind::kSequence:
      return "a list";
    case Kind::kMap:
      return "a map";
  }
  return "?";
}

std::size_t ConfigNode::size() const {
  return value_->kind == Kind::kMap ? value_->keys.size() : value_->items.size();
}

std::optional<ConfigNode> ConfigNode::get(std::string_view key) const {
  if (value_->kind != Kind::kMap) return std::nullopt;
  for (std::size_t i = 0; i < value_->keys.size(); ++i) {
    if (value_->keys[i].first == key) {
      std::string child = path_.empty() ? std::string(key) : path_ + "." + std::string(key);
      return ConfigNode(doc_, &value_->map_values[i], std::move(child));
    }
  }
  return std::nullopt;
}

std::vector<ConfigEntry> ConfigNode::entries() const {
  std::vector<ConfigEntry> out;
  if (value_->kind != Kind::kMap) return out;
  out.reserve(value_->keys.size());
  for (std::size_t i = 0; i < value_->keys.size(); ++i) {
    const auto& [key, key_line] = value_->keys[i];
    std::string child = path_.empty() ? key : path_ + "." + key;
    out.push_back(ConfigEntry{key, key_line, ConfigNode(doc_, &value_->map_values[i], child)});
  }
  return out;
}

std::vector<ConfigNode> ConfigNode::items() const {
  std::vector<ConfigNode> out;
  if (value_->kind != Kind::kSequence) return out;
  out.reserve(value_->items.size());
  for (std::size_t i = 0; i < value_->items.size(); ++i) {
    out.push_back(ConfigNode(doc_, &value_->items[i], path_ + "[" + std::to_string(i) + "]"));
  }
  return out;
}

Error ConfigEntry::key_error(std::string_view what) const {
  return Error{ErrorCode::kParse, detail::located(value.file(), key_line, value.path(), what)};
}

// ---------------------------------------------------------------------------------------------
// decode() for scalars

namespace {

tl::unexpected<Error> type_error(const ConfigNode& node, std::string_view expected) {
  return tl::unexpected(node.error(fmt::format("expected {}, got {}", expected, node.describe())));
}

// The unquoted scalar text with one leading '+' removed (from_chars does not take it).
std::optional<std::string_view> number_text(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted()) return std::nullopt;
  std::string_view text = node.text();
  if (text.size() > 1 && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::nullopt;
  return text;
}

}  // namespace

Status decode(const ConfigNode& node, double& out) {
  auto text = number_text(node);
  if (!text) return type_error(node, "a number");
  double value = 0;
  const char* end = text->data() + text->size();
  auto [ptr, ec] = std::from_chars(text->data(), end, value);
  if (ec != std::errc() || ptr != end) return type_error(node, "a number");
  if (!std::isfinite(value)) return type_error(node, "a finite number");
  out = value;
  return ok();
}

Status decode(const ConfigNode& node, int& out) {
  auto text = number_text(node);
  if (!text) return type_error(node, "an integer");
  long long value = 0;
  const char* end = text->data() + text->size();
  auto [ptr, ec] = std::from_chars(text->data(), end, value);
  if (ec == std::errc::result_out_of_range ||
      (ec == std::errc() && ptr == end && (value < INT_MIN || value > INT_MAX))) {
    return type_error(node, "an integer in the range of int");
  }
  if (ec != std::errc() || ptr != end) return type_error(node, "an integer");
  out = static_cast<int>(value);
  return ok();
}

Status decode(const ConfigNode& node, bool& out) {
  // YAML 1.2 core schema booleans only: "yes", "on", "y" are not booleans (the Norway problem).
  if (node.is_scalar() && !node.quoted()) {
    const std::string& t = node.text();
    if (t == "true" || t == "True" || t == "TRUE") {
      out = true;
      return ok();
    }
    if (t == "false" || t == "False" || t == "FALSE") {
      out = false;
      return ok();
    }
  }
  return type_error(node, "a boolean (true or false)");
}

Status decode(const ConfigNode& node, std::string& out) {
  if (!node.is_scalar()) return type_error(node, "a string");
  out = node.text();
  return ok();
}

Status decode(const ConfigNode& node, Angle& out) {
  double deg = 0;
  if (!decode(node, deg)) return type_error(node, "an angle in degrees");
  out = Angle::from_deg(deg);
  return ok();
}

Status decode(const ConfigNode& node, Site& out) {
  if (node.is_scalar()) {
    auto site = site_by_name(node.text());
    if (!site) return tl::unexpected(node.error(site.error().message));
    out = *site;
    return ok();
  }
  if (!node.is_map()) {
    return type_error(node, "a site preset name or a map of site keys");
  }
  ConfigReader r(node);
  r.read_with("preset", [&out](const ConfigNode& n) -> Status {
    if (!n.is_scalar()) return type_error(n, "a site preset name");
    auto site = site_by_name(n.text());
    if (!site) return tl::unexpected(n.error(site.error().message));
    out = *site;
    return ok();
  });
  r.read("name", out.name)
      .read("latitude_deg", out.latitude)
      .read("longitude_deg", out.longitude)
      .read("height_m", out.height_m);
  return r.finish();
}

// ---------------------------------------------------------------------------------------------
// ConfigReader

ConfigReader::ConfigReader(ConfigNode node) : node_(std::move(node)) {
  if (!node_.is_map() && !node_.is_null()) {
    error_ = node_.error("expected a map of keys, got " + node_.describe());
  }
}

Status ConfigReader::finish() const {
  if (error_) return tl::unexpected(*error_);
  for (const ConfigEntry& entry : node_.entries()) {
    if (std::find(known_.begin(), known_.end(), entry.key) == known_.end()) {
      return tl::unexpected(
          entry.key_error("unknown key (known keys: " + detail::join_names(known_) + ")"));
    }
  }
  return ok();
}

}  // namespace lvmagp::core
