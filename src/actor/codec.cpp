#include "actor/codec.hpp"

#include <algorithm>
#include <cstdint>

namespace lvmagp::actor {
namespace {

using core::ErrorCode;

// Reads a header that CLU treats as a string id (command_id, commander_id). Void and absent are
// "no id"; an integer (pamqp's encoding of a Python int) is its decimal text.
core::Result<std::optional<std::string>> id_header(const Envelope& wire, std::string_view name) {
  const FieldValue* v = wire.headers.find(name);
  if (v == nullptr || v->is_void()) return std::optional<std::string>{};
  if (const auto* s = v->as_string()) return std::optional<std::string>{*s};
  if (const auto* i = v->as_int()) {
    return std::optional<std::string>{std::to_string(*i)};
  }
  return core::fail(ErrorCode::kParse, "header " + std::string(name) + " has type " +
                                           std::string(v->type_name()) + ", expected string");
}

// Reads a boolean header with a default for absent/void; integers count as Python truthiness.
core::Result<bool> bool_header(const Envelope& wire, std::string_view name, bool fallback) {
  const FieldValue* v = wire.headers.find(name);
  if (v == nullptr || v->is_void()) return fallback;
  if (const auto* b = v->as_bool()) return *b;
  if (const auto* i = v->as_int()) return *i != 0;
  return core::fail(ErrorCode::kParse, "header " + std::string(name) + " has type " +
                                           std::string(v->type_name()) + ", expected bool");
}

// At most kQuotedBytes of `text` (cut at a UTF-8 character boundary), with a note of the full
// size when cut: an error reply quotes the command without echoing megabytes back.
constexpr std::size_t kQuotedBytes = 200;
std::string clipped(std::string_view text) {
  if (text.size() <= kQuotedBytes) return std::string(text);
  std::size_t n = kQuotedBytes;
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  return std::string(text.substr(0, n)) + "... (" + std::to_string(text.size()) + " bytes)";
}

FieldValue optional_string(const std::optional<std::string>& s) {
  if (s.has_value()) return FieldValue{*s};
  return FieldValue{Void{}};
}

// Printable ASCII without '"' and '\\': JSON string contents that need no unescaping.
bool plain_text(std::string_view text) {
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (u < 0x20 || u >= 0x7F || ch == '"' || ch == '\\') return false;
  }
  return true;
}

}  // namespace

std::string replies_queue_name(std::string_view client) {
  return std::string(client) + "_replies";
}
std::string commands_queue_name(std::string_view actor) {
  return std::string(actor) + "_commands";
}

Envelope encode_command(const Command& command, std::string_view client_name) {
  Envelope w;
  w.routing_key = command_routing_key(command.consumer_id);
  // {"command_string": <json string>}, as json.dumps writes it, without building a Json tree.
  w.body.reserve(command.command_string.size() + 22);
  w.body = "{\"command_string\": ";
  append_json_string(w.body, command.command_string);
  w.body += '}';
  w.correlation_id = command.command_id;
  w.reply_to = replies_queue_name(client_name);
  w.content_type = std::string(kCluContentType);
  // Distinct names in CLU's order: append, no look-ups.
  w.headers.reserve(4);
  w.headers.append("command_id", FieldValue{command.command_id});
  w.headers.append("commander_id", FieldValue{command.commander_id});
  w.headers.append("internal", FieldValue{command.internal});
  w.headers.append("write_to_log", FieldValue{command.write_to_log});
  return w;
}

// The body as CLU's client writes it, {"command_string": "<text>"}, with printable ASCII text
// that needs no unescaping: the text, read without a JSON tree. Anything else: std::nullopt
// (the caller parses the body in full, with the same result for these bodies).
std::optional<std::string_view> plain_command_string(std::string_view body) {
  constexpr std::string_view kHead = "{\"command_string\": \"";
  constexpr std::string_view kTail = "\"}";
  if (body.size() < kHead.size() + kTail.size() || body.substr(0, kHead.size()) != kHead ||
      body.substr(body.size() - kTail.size()) != kTail) {
    return std::nullopt;
  }
  const std::string_view text =
      body.substr(kHead.size(), body.size() - kHead.size() - kTail.size());
  if (!plain_text(text)) return std::nullopt;
  return text;
}

namespace {

// A body with one string keyword as json.dumps writes it, {"<key>": "<value>"}, both plain
// text: the key and the value, read without a JSON tree. Anything else: std::nullopt (the
// caller parses the body in full, with the same result for these bodies).
std::optional<std::pair<std::string_view, std::string_view>> plain_string_keyword(
    std::string_view body) {
  if (body.size() < 8 || body.substr(0, 2) != "{\"" || body.substr(body.size() - 2) != "\"}") {
    return std::nullopt;
  }
  const std::string_view inner = body.substr(2, body.size() - 4);  // key": "value
  const std::size_t sep = inner.find("\": \"");
  if (sep == std::string_view::npos) return std::nullopt;
  const std::string_view key = inner.substr(0, sep);
  const std::string_view value = inner.substr(sep + 4);
  if (!plain_text(key) || !plain_text(value)) return std::nullopt;
  return std::pair{key, value};
}

}  // namespace

core::Result<Command> decode_command(const Envelope& wire, std::string_view actor_name) {
  Command c;
  if (const auto plain = plain_command_string(wire.body)) {
    c.command_string = std::string(*plain);
  } else {
    auto body = parse_json(wire.body);
    if (!body) return tl::unexpected(body.error());
    if (!body->is_object()) {
      return core::fail(ErrorCode::kParse, "the body is a JSON " + std::string(body->type_name()) +
                                               ", expected an object");
    }
    if (const auto it = body->find("command_string"); it != body->end()) {
      if (!it->is_string()) {
        return core::fail(
            ErrorCode::kParse,
            "command_string is a JSON " + std::string(it->type_name()) + ", expected a string");
      }
      c.command_string = it->get<std::string>();
    }
  }
  c.consumer_id = std::string(actor_name);
  auto command_id = id_header(wire, "command_id");
  if (!command_id) return tl::unexpected(command_id.error());
  auto commander_id = id_header(wire, "commander_id");
  if (!commander_id) return tl::unexpected(commander_id.error());
  auto internal = bool_header(wire, "internal", false);
  if (!internal) return tl::unexpected(internal.error());
  auto write_to_log = bool_header(wire, "write_to_log", true);
  if (!write_to_log) return tl::unexpected(write_to_log.error());
  c.command_id = command_id->value_or("");
  c.commander_id = commander_id->value_or("");
  c.internal = *internal;
  c.write_to_log = *write_to_log;
  return c;
}

Reply command_decode_failure(const Envelope& wire, std::string_view actor_name,
                             const core::Error& error) {
  Reply r;
  r.code = MessageCode::kFailed;
  r.sender = std::string(actor_name);
  // Keep whichever ids are readable so the sender's client can match the failure.
  if (auto id = id_header(wire, "command_id"); id && id->has_value()) r.command_id = **id;
  if (auto id = id_header(wire, "commander_id"); id && id->has_value()) r.commander_id = **id;
  // CLU quotes the full command string (actor name and body text) with repr(); we quote at most
  // kQuotedBytes of it, so a 10 MB command or garbage body is not echoed back whole.
  std::string text = std::string(actor_name) + " ";
  if (auto body = parse_json(wire.body); body && body->is_object() &&
                                         body->contains("command_string") &&
                                         (*body)["command_string"].is_string()) {
    text += clipped((*body)["command_string"].get_ref<const std::string&>());
  } else {
    text += clipped(wire.body);
  }
  r.keywords = Json::object();
  r.keywords["error"] =
      "Could not parse the following as a command: " + python_str_repr(text) + ": " + error.message;
  return r;
}

namespace {

// The body of a reply: json.dumps(keywords), "{}" for an empty (or non-object) body without the
// serialiser.
std::string reply_body(const Json& keywords) {
  if (!keywords.is_object() || keywords.empty()) return "{}";
  return dump_json(keywords);
}

// encode_reply for both overloads: with `movable`, the strings of `reply` are moved into the
// envelope instead of copied (the reply is left valid but unspecified).
Envelope encode_reply_impl(Reply& reply, bool movable) {
  auto take = [movable](std::string& s) { return movable ? std::move(s) : s; };
  Envelope w;
  w.routing_key = reply.routing_key();
  w.body = reply_body(reply.keywords);
  if (reply.timestamp_s.has_value() && *reply.timestamp_s >= 0) {
    w.timestamp_s = static_cast<std::uint64_t>(*reply.timestamp_s);
  }
  w.content_type = std::string(kCluContentType);
  w.headers.reserve(5);
  w.headers.append("message_code", FieldValue{std::string(1, to_char(reply.code))});
  w.headers.append("commander_id",
                   reply.commander_id ? FieldValue{take(*reply.commander_id)} : FieldValue{Void{}});
  w.headers.append("command_id", optional_string(reply.command_id));
  w.headers.append("sender", FieldValue{take(reply.sender)});
  w.headers.append("internal", FieldValue{reply.internal});
  if (reply.command_id) w.correlation_id = take(*reply.command_id);
  return w;
}

}  // namespace

Envelope encode_reply(const Reply& reply) {
  return encode_reply_impl(const_cast<Reply&>(reply), false);
}

Envelope encode_reply(Reply&& reply) {
  return encode_reply_impl(reply, true);
}

core::Result<Reply> decode_reply(const Envelope& wire) {
  // keywords null until the body is read (no empty object built first).
  Reply r{.code = MessageCode::kInfo,
          .keywords = Json(),
          .sender = {},
          .command_id = std::nullopt,
          .commander_id = std::nullopt,
          .internal = false,
          .broadcast = false,
          .timestamp_s = std::nullopt};
  const FieldValue* code = wire.headers.find("message_code");
  if (code == nullptr || code->is_void()) {
    return core::fail(ErrorCode::kParse, "reply without a message_code header");
  }
  const std::string* code_text = code->as_string();
  if (code_text == nullptr) {
    return core::fail(ErrorCode::kParse, "header message_code has type " +
                                             std::string(code->type_name()) + ", expected string");
  }
  const auto parsed_code = message_code_from_string(*code_text);
  if (!parsed_code) {
    return core::fail(ErrorCode::kParse, "unknown message code " + python_str_repr(*code_text));
  }
  r.code = *parsed_code;

  if (const FieldValue* s = wire.headers.find("sender"); s != nullptr) {
    if (const std::string* text = s->as_string()) r.sender = *text;
  }
  auto internal = bool_header(wire, "internal", false);
  if (!internal) return tl::unexpected(internal.error());
  r.internal = *internal;

  auto command_id = id_header(wire, "command_id");
  if (!command_id) return tl::unexpected(command_id.error());
  auto commander_id = id_header(wire, "commander_id");
  if (!commander_id) return tl::unexpected(commander_id.error());
  // AMQPReply: the correlation id is the command id; a non-empty command_id header must agree
  // with it (an absent correlation id counts as a mismatch).
  if (command_id->has_value() && !(*command_id)->empty() &&
      (!wire.correlation_id.has_value() || **command_id != *wire.correlation_id)) {
    return core::fail(ErrorCode::kParse,
                      "command_id header " + python_str_repr(**command_id) +
                          " differs from correlation_id " +
                          (wire.correlation_id ? python_str_repr(*wire.correlation_id) : "None"));
  }
  r.command_id = wire.correlation_id;
  r.commander_id = *commander_id;
  if (wire.timestamp_s.has_value()) {
    r.timestamp_s =
        static_cast<std::int64_t>(std::min<std::uint64_t>(*wire.timestamp_s, INT64_MAX));
  }

  if (wire.body == "{}") {
    r.keywords = Json::object();  // `>` and bare `:` replies: no parser needed
  } else if (const auto one = plain_string_keyword(wire.body)) {
    r.keywords = Json::object();  // {"text": "Pong."} and the like: no parser needed
    r.keywords[std::string(one->first)] = std::string(one->second);
  } else {
    auto body = parse_json(wire.body);
    if (!body) return tl::unexpected(body.error());
    if (!body->is_object()) {
      return core::fail(
          ErrorCode::kParse,
          "the reply body is a JSON " + std::string(body->type_name()) + ", expected an object");
    }
    r.keywords = std::move(*body);
  }
  r.broadcast = wire.routing_key == kBroadcastRoutingKey;
  return r;
}

}  // namespace lvmagp::actor
