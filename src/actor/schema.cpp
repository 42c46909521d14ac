#include "actor/schema.hpp"

#include <cmath>
#include <regex>
#include <set>
#include <utility>

namespace lvmagp::actor {

namespace {

using core::ErrorCode;

const std::set<std::string>& type_names() {
  static const std::set<std::string> names = {"object",  "array",   "string", "number",
                                              "integer", "boolean", "null"};
  return names;
}

bool is_type(const Json& v, const std::string& t) {
  if (t == "object") return v.is_object();
  if (t == "array") return v.is_array();
  if (t == "string") return v.is_string();
  if (t == "boolean") return v.is_boolean();
  if (t == "null") return v.is_null();
  if (t == "number") return v.is_number();
  if (t == "integer") {
    if (v.is_number_integer()) return true;
    if (v.is_number_float()) {
      double d = v.get<double>();
      return std::isfinite(d) && std::floor(d) == d;
    }
    return false;
  }
  return false;
}

std::string brief(const Json& v) {
  std::string s = dump_json(v);
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// JSON equality with numbers compared by value (1 == 1.0), as Python does.
bool json_equal(const Json& a, const Json& b) {
  if (a.is_number() && b.is_number()) {
    if (a.is_number_integer() && b.is_number_integer()) {
      if (a.is_number_unsigned() || b.is_number_unsigned()) return a == b;
      return a.get<std::int64_t>() == b.get<std::int64_t>();
    }
    return a.get<double>() == b.get<double>();
  }
  if (a.type() != b.type()) return false;
  if (a.is_array()) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!json_equal(a[i], b[i])) return false;
    }
    return true;
  }
  if (a.is_object()) {
    if (a.size() != b.size()) return false;
    for (auto it = a.begin(); it != a.end(); ++it) {
      auto jt = b.find(it.key());
      if (jt == b.end() || !json_equal(*it, *jt)) return false;
    }
    return true;
  }
  return a == b;
}

core::Status invalid(const std::string& path, const std::string& what) {
  return core::fail(ErrorCode::kInvalidArgument, path + ": " + what);
}

const Json* resolve_ref(const Json& root, const std::string& ref) {
  if (ref == "#") return &root;
  for (const char* prefix : {"#/definitions/", "#/$defs/"}) {
    std::string p(prefix);
    if (ref.rfind(p, 0) == 0) {
      std::string name = ref.substr(p.size());
      std::string section = p.substr(2, p.size() - 3);
      auto s = root.find(section);
      if (s == root.end() || !s->is_object()) return nullptr;
      auto d = s->find(name);
      return d == s->end() ? nullptr : &*d;
    }
  }
  return nullptr;
}

class Validator {
 public:
  explicit Validator(const Json& root) : root_(root) {}

  core::Status check_schema(const Json& s, const std::string& where, int depth) const {
    if (depth > 64) return invalid(where, "schema nested too deeply (or a $ref cycle)");
    if (s.is_boolean()) return core::ok();
    if (!s.is_object()) return invalid(where, "a schema must be an object or a boolean");
    if (auto t = s.find("type"); t != s.end()) {
      std::vector<Json> names = t->is_array() ? t->get<std::vector<Json>>() : std::vector<Json>{*t};
      for (const Json& n : names) {
        if (!n.is_string() || type_names().count(n.get<std::string>()) == 0) {
          return invalid(where + ".type", "unknown type " + brief(n));
        }
      }
    }
    if (auto r = s.find("$ref"); r != s.end()) {
      if (!r->is_string() || resolve_ref(root_, r->get<std::string>()) == nullptr) {
        return invalid(where + ".$ref",
                       "cannot resolve " + brief(*r) + " (only #, #/definitions/X and #/$defs/X)");
      }
    }
    if (auto e = s.find("enum"); e != s.end() && !e->is_array()) {
      return invalid(where + ".enum", "must be an array");
    }
    if (auto r = s.find("required"); r != s.end()) {
      if (!r->is_array()) return invalid(where + ".required", "must be an array of strings");
      for (const Json& n : *r) {
        if (!n.is_string()) return invalid(where + ".required", "must be an array of strings");
      }
    }
    for (const char* key : {"properties", "patternProperties", "definitions", "$defs"}) {
      if (auto p = s.find(key); p != s.end()) {
        if (!p->is_object()) return invalid(where + "." + key, "must be an object");
        for (auto it = p->begin(); it != p->end(); ++it) {
          if (std::string(key) == "patternProperties") {
            try {
              std::regex re(it.key(), std::regex::ECMAScript);
            } catch (const std::regex_error&) {
              return invalid(where + ".patternProperties", "bad regex " + brief(it.key()));
            }
          }
          if (auto st = check_schema(*it, where + "." + key + "." + it.key(), depth + 1); !st) {
            return st;
          }
        }
      }
    }
    for (const char* key : {"additionalProperties", "additionalItems", "not"}) {
      if (auto p = s.find(key); p != s.end()) {
        if (auto st = check_schema(*p, where + "." + key, depth + 1); !st) return st;
      }
    }
    if (auto p = s.find("items"); p != s.end()) {
      if (p->is_array()) {
        for (std::size_t i = 0; i < p->size(); ++i) {
          if (auto st =
                  check_schema((*p)[i], where + ".items[" + std::to_string(i) + "]", depth + 1);
              !st) {
            return st;
          }
        }
      } else if (auto st = check_schema(*p, where + ".items", depth + 1); !st) {
        return st;
      }
    }
    for (const char* key : {"oneOf", "anyOf", "allOf"}) {
      if (auto p = s.find(key); p != s.end()) {
        if (!p->is_array() || p->empty()) {
          return invalid(where + "." + key, "must be a non-empty array of schemas");
        }
        for (std::size_t i = 0; i < p->size(); ++i) {
          if (auto st = check_schema((*p)[i], where + "." + key + "[" + std::to_string(i) + "]",
                                     depth + 1);
              !st) {
            return st;
          }
        }
      }
    }
    return core::ok();
  }

  core::Status validate(const Json& s, const Json& v, const std::string& path, int depth) const {
    if (depth > 256) return invalid(path, "schema recursion too deep");
    if (s.is_boolean()) {
      if (s.get<bool>()) return core::ok();
      return invalid(path, brief(v) + " is not allowed");
    }
    if (auto r = s.find("$ref"); r != s.end()) {
      // draft-07: $ref overrides every sibling keyword.
      return validate(*resolve_ref(root_, r->get<std::string>()), v, path, depth + 1);
    }
    if (auto t = s.find("type"); t != s.end()) {
      bool ok = false;
      if (t->is_array()) {
        for (const Json& n : *t) ok = ok || is_type(v, n.get<std::string>());
      } else {
        ok = is_type(v, t->get<std::string>());
      }
      if (!ok) return invalid(path, brief(v) + " is not of type " + brief(*t));
    }
    if (auto e = s.find("enum"); e != s.end()) {
      bool found = false;
      for (const Json& x : *e) found = found || json_equal(x, v);
      if (!found) return invalid(path, brief(v) + " is not one of " + brief(*e));
    }
    if (auto c = s.find("const"); c != s.end() && !json_equal(*c, v)) {
      return invalid(path, brief(*c) + " was expected, got " + brief(v));
    }
    if (v.is_number()) {
      double d = v.get<double>();
      if (auto m = s.find("minimum"); m != s.end() && m->is_number() && d < m->get<double>()) {
        return invalid(path, brief(v) + " is less than the minimum of " + brief(*m));
      }
      if (auto m = s.find("maximum"); m != s.end() && m->is_number() && d > m->get<double>()) {
        return invalid(path, brief(v) + " is greater than the maximum of " + brief(*m));
      }
      if (auto m = s.find("exclusiveMinimum");
          m != s.end() && m->is_number() && d <= m->get<double>()) {
        return invalid(path, brief(v) + " is not greater than " + brief(*m));
      }
      if (auto m = s.find("exclusiveMaximum");
          m != s.end() && m->is_number() && d >= m->get<double>()) {
        return invalid(path, brief(v) + " is not less than " + brief(*m));
      }
    }
    if (v.is_string()) {
      // Lengths in code points, as Python counts them.
      std::size_t n = 0;
      for (unsigned char ch : v.get_ref<const std::string&>()) n += (ch & 0xC0) != 0x80;
      if (auto m = s.find("minLength"); m != s.end() && m->is_number() && n < m->get<double>()) {
        return invalid(path, brief(v) + " is too short");
      }
      if (auto m = s.find("maxLength"); m != s.end() && m->is_number() && n > m->get<double>()) {
        return invalid(path, brief(v) + " is too long");
      }
    }
    if (v.is_object()) {
      if (auto st = validate_object(s, v, path, depth); !st) return st;
    }
    if (v.is_array()) {
      if (auto st = validate_array(s, v, path, depth); !st) return st;
    }
    if (auto p = s.find("allOf"); p != s.end()) {
      for (const Json& sub : *p) {
        if (auto st = validate(sub, v, path, depth + 1); !st) return st;
      }
    }
    if (auto p = s.find("anyOf"); p != s.end()) {
      bool any = false;
      for (const Json& sub : *p) any = any || validate(sub, v, path, depth + 1).has_value();
      if (!any) return invalid(path, brief(v) + " is not valid under any of the given schemas");
    }
    if (auto p = s.find("oneOf"); p != s.end()) {
      int matches = 0;
      for (const Json& sub : *p) matches += validate(sub, v, path, depth + 1).has_value() ? 1 : 0;
      if (matches == 0) {
        return invalid(path, brief(v) + " is not valid under any of the given schemas");
      }
      if (matches > 1) return invalid(path, brief(v) + " is valid under each of several schemas");
    }
    if (auto p = s.find("not"); p != s.end() && validate(*p, v, path, depth + 1)) {
      return invalid(path, brief(v) + " should not be valid under " + brief(*p));
    }
    return core::ok();
  }

 private:
  core::Status validate_object(const Json& s, const Json& v, const std::string& path,
                               int depth) const {
    if (auto r = s.find("required"); r != s.end()) {
      for (const Json& n : *r) {
        if (!v.contains(n.get<std::string>())) {
          return invalid(path, brief(n) + " is a required property");
        }
      }
    }
    auto props = s.find("properties");
    auto patterns = s.find("patternProperties");
    auto additional = s.find("additionalProperties");
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string child = path + "." + it.key();
      bool matched = false;
      if (props != s.end()) {
        if (auto p = props->find(it.key()); p != props->end()) {
          matched = true;
          if (auto st = validate(*p, *it, child, depth + 1); !st) return st;
        }
      }
      if (patterns != s.end()) {
        for (auto pt = patterns->begin(); pt != patterns->end(); ++pt) {
          std::regex re(pt.key(), std::regex::ECMAScript);
          if (std::regex_search(it.key(), re)) {
            matched = true;
            if (auto st = validate(*pt, *it, child, depth + 1); !st) return st;
          }
        }
      }
      if (!matched && additional != s.end()) {
        if (additional->is_boolean() && !additional->get<bool>()) {
          return invalid(path, "additional property " + brief(it.key()) + " is not allowed");
        }
        if (auto st = validate(*additional, *it, child, depth + 1); !st) return st;
      }
    }
    return core::ok();
  }

  core::Status validate_array(const Json& s, const Json& v, const std::string& path,
                              int depth) const {
    if (auto m = s.find("minItems");
        m != s.end() && m->is_number() && v.size() < m->get<double>()) {
      return invalid(path, brief(v) + " is too short");
    }
    if (auto m = s.find("maxItems");
        m != s.end() && m->is_number() && v.size() > m->get<double>()) {
      return invalid(path, brief(v) + " is too long");
    }
    auto items = s.find("items");
    if (items == s.end()) return core::ok();
    if (items->is_array()) {
      auto extra = s.find("additionalItems");
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string child = path + "[" + std::to_string(i) + "]";
        if (i < items->size()) {
          if (auto st = validate((*items)[i], v[i], child, depth + 1); !st) return st;
        } else if (extra != s.end()) {
          if (extra->is_boolean() && !extra->get<bool>()) {
            return invalid(path, "additional items are not allowed");
          }
          if (auto st = validate(*extra, v[i], child, depth + 1); !st) return st;
        }
      }
      return core::ok();
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (auto st = validate(*items, v[i], path + "[" + std::to_string(i) + "]", depth + 1); !st) {
        return st;
      }
    }
    return core::ok();
  }

  const Json& root_;
};

Json exception_schema() {
  return Json::parse(R"({"type": "object", "properties": {
      "message": {"type": "string"}, "module": {"type": "string"}, "type": {"type": "string"},
      "filename": {"type": ["string", "null"]}, "lineno": {"type": ["integer", "null"]},
      "traceback": {"type": ["array", "null"], "items": {"type": "string"}}}})");
}

void indent_dump(const Json& v, int indent, int level, std::string& out) {
  const std::string pad(static_cast<std::size_t>(indent * (level + 1)), ' ');
  const std::string close(static_cast<std::size_t>(indent * level), ' ');
  if (v.is_object() && !v.empty()) {
    out += "{\n";
    bool first = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (!first) out += ",\n";
      first = false;
      out += pad + dump_json(Json(it.key())) + ": ";
      indent_dump(*it, indent, level + 1, out);
    }
    out += "\n" + close + "}";
  } else if (v.is_array() && !v.empty()) {
    out += "[\n";
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (i > 0) out += ",\n";
      out += pad;
      indent_dump(v[i], indent, level + 1, out);
    }
    out += "\n" + close + "]";
  } else {
    out += dump_json(v);
  }
}

}  // namespace

core::Result<Schema> Schema::create(Json schema) {
  Validator check(schema);
  if (auto st = check.check_schema(schema, "$", 0); !st) {
    return core::fail(ErrorCode::kInvalidArgument, "invalid schema: " + st.error().message);
  }
  return Schema(std::move(schema));
}

core::Status Schema::validate(const Json& instance) const {
  return Validator(schema_).validate(schema_, instance, "$", 0);
}

const Json& clu_default_properties() {
  static const Json props = [] {
    Json p = Json::object();
    p["text"] = {{"type", "string"}};
    p["schema"] = {{"type", "string"}};
    p["version"] = {{"type", "string"}};
    p["help"] = {{"oneOf", Json::array({{{"type", "array"}, {"items", {{"type", "string"}}}},
                                        {{"type", "string"}}})}};
    p["error"] = {{"oneOf", Json::array({{{"type", "array"}, {"items", {{"type", "string"}}}},
                                         {{"type", "string"}},
                                         exception_schema()})}};
    p["exception"] = exception_schema();
    p["exception_info"] = exception_schema();
    p["yourUserID"] = {{"type", "integer"}};
    p["UserInfo"] = {{"type", "array"},
                     {"items", Json::array({{{"type", "integer"}}, {{"type", "string"}}})}};
    p["num_users"] = {{"type", "integer"}};
    p["command_model"] = {{"oneOf", Json::array({{{"type", "array"}}, {{"type", "object"}}})}};
    return p;
  }();
  return props;
}

core::Result<Json> make_actor_schema(Json schema, bool additional_properties) {
  if (!schema.is_object() || !schema.contains("type") || schema["type"] != "object" ||
      !schema.contains("properties") || !schema["properties"].is_object()) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        "actor schema: the root must be {\"type\": \"object\", \"properties\": {...}}");
  }
  Json& props = schema["properties"];
  for (auto it = clu_default_properties().begin(); it != clu_default_properties().end(); ++it) {
    if (!props.contains(it.key())) props[it.key()] = *it;
  }
  schema.erase("required");
  if (!schema.contains("additionalProperties")) {
    schema["additionalProperties"] = additional_properties;
  }
  if (auto s = Schema::create(schema); !s) return tl::unexpected(s.error());
  return schema;
}

std::string dump_json_indented(const Json& value, int indent) {
  std::string out;
  indent_dump(value, indent, 0, out);
  return out;
}

}  // namespace lvmagp::actor
