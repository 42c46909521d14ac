// actor/envelope.hpp: the unit a transport moves, an AMQP 0-9-1 message as a plain value.
//
// An Envelope is what the broker sees: exchange, routing key, the basic properties CLU uses
// (content_type, correlation_id, reply_to, message_id, timestamp in UTC seconds) and the headers
// as an ordered AMQP field table, plus the body bytes. Transports never look inside the body; the
// codec (actor/codec.hpp) maps Command/Reply values to and from envelopes. An absent property is
// std::nullopt, which on the wire is different from an empty string. Plain values: a const
// Envelope may be shared between threads; nothing here fails or throws except std::bad_alloc.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace lvmagp::actor {

// The AMQP void field ('V'); Python's None. Every Void equals every other.
struct Void {
  friend bool operator==(Void, Void) { return true; }
};

struct Field;
class FieldValue;

// An AMQP field array ('A').
using FieldArray = std::vector<FieldValue>;

// An AMQP field table ('F'): ordered (insertion order is kept on the wire), names unique when
// built through set(). A table decoded from the wire keeps duplicates as they came; find() then
// returns the first.
class FieldTable {
 public:
  // The special members are defined below Field: std::vector<Field> needs the complete type
  // for them (clang instantiates them where FieldValue's variant first uses FieldTable).
  FieldTable();
  FieldTable(std::initializer_list<Field> fields);
  FieldTable(const FieldTable&);
  FieldTable(FieldTable&&) noexcept;
  FieldTable& operator=(const FieldTable&);
  FieldTable& operator=(FieldTable&&) noexcept;
  ~FieldTable();

  // The value of `name`, or nullptr.
  const FieldValue* find(std::string_view name) const;
  // Sets `name` (replacing its value in place if present, else appending).
  void set(std::string name, FieldValue value);
  // Appends without looking for duplicates (decoders use it to keep the wire order exactly).
  void append(std::string name, FieldValue value);
  bool erase(std::string_view name);
  // Room for `n` fields without reallocating (encoders know their header count). Defined below
  // Field, as size() is.
  void reserve(std::size_t n);

  const std::vector<Field>& fields() const { return fields_; }
  // Defined below Field: std::vector<Field>::size() needs the complete type (clang insists).
  std::size_t size() const;
  bool empty() const;

  friend bool operator==(const FieldTable& a, const FieldTable& b);

 private:
  std::vector<Field> fields_;
};

// One AMQP field value. The alternatives and their wire types, as AmqpTransport writes them:
//   Void -> 'V'; bool -> 't'; std::int64_t -> 'l'; double -> 'd'; std::string -> 'S' (long
//   string, bytes as given, CLU's str); FieldArray -> 'A'; FieldTable -> 'F'.
// On reading, every integer type (b B s u I i l L, and the timestamp T) becomes std::int64_t
// (an unsigned 64-bit value above INT64_MAX is clamped to INT64_MAX), f becomes double,
// x (byte array) becomes std::string, D (decimal) becomes double.
class FieldValue {
 public:
  using Variant =
      std::variant<Void, bool, std::int64_t, double, std::string, FieldArray, FieldTable>;

  FieldValue() = default;  // Void
  FieldValue(Void) {}
  FieldValue(bool b) : v_(b) {}
  FieldValue(int i) : v_(std::int64_t{i}) {}
  FieldValue(long i) : v_(static_cast<std::int64_t>(i)) {}
  FieldValue(long long i) : v_(static_cast<std::int64_t>(i)) {}
  FieldValue(double d) : v_(d) {}
  FieldValue(std::string s) : v_(std::move(s)) {}
  FieldValue(std::string_view s) : v_(std::string(s)) {}
  FieldValue(const char* s) : v_(std::string(s)) {}
  FieldValue(FieldArray a) : v_(std::move(a)) {}
  FieldValue(FieldTable t) : v_(std::move(t)) {}

  const Variant& variant() const { return v_; }
  Variant& variant() { return v_; }

  bool is_void() const { return std::holds_alternative<Void>(v_); }
  // Each returns nullptr unless the value holds exactly that alternative.
  const bool* as_bool() const { return std::get_if<bool>(&v_); }
  const std::int64_t* as_int() const { return std::get_if<std::int64_t>(&v_); }
  const double* as_double() const { return std::get_if<double>(&v_); }
  const std::string* as_string() const { return std::get_if<std::string>(&v_); }
  const FieldArray* as_array() const { return std::get_if<FieldArray>(&v_); }
  const FieldTable* as_table() const { return std::get_if<FieldTable>(&v_); }

  // "void", "bool", "int64", "double", "string", "array", "table": for error messages.
  std::string_view type_name() const;

  friend bool operator==(const FieldValue& a, const FieldValue& b) { return a.v_ == b.v_; }

 private:
  Variant v_;
};

struct Field {
  std::string name;  // AMQP short string: at most 255 bytes on the wire
  FieldValue value;

  friend bool operator==(const Field& a, const Field& b) {
    return a.name == b.name && a.value == b.value;
  }
};

inline FieldTable::FieldTable() = default;
inline FieldTable::FieldTable(const FieldTable&) = default;
inline FieldTable::FieldTable(FieldTable&&) noexcept = default;
inline FieldTable& FieldTable::operator=(const FieldTable&) = default;
inline FieldTable& FieldTable::operator=(FieldTable&&) noexcept = default;
inline FieldTable::~FieldTable() = default;
inline void FieldTable::reserve(std::size_t n) {
  fields_.reserve(n);
}
inline std::size_t FieldTable::size() const {
  return fields_.size();
}
inline bool FieldTable::empty() const {
  return fields_.empty();
}

// CLU's one exchange (reference/lvm-software.md §1.1).
inline constexpr std::string_view kCluExchange = "sdss_exchange";
// CLU's content type for command and reply bodies.
inline constexpr std::string_view kCluContentType = "text/json";

struct Envelope {
  std::string exchange = std::string(kCluExchange);
  std::string routing_key;                    // "command.lvm.sci.pwi", "reply.lvm.sci.guider..."
  std::optional<std::string> content_type;    // CLU: "text/json"
  std::optional<std::string> correlation_id;  // CLU: the command id (absent on broadcasts)
  std::optional<std::string> reply_to;        // CLU commands: "{client}_replies" (informational)
  std::optional<std::string> message_id;      // CLU leaves it unset
  std::optional<std::uint64_t> timestamp_s;   // AMQP timestamp: UTC seconds since 1970
  FieldTable headers;
  std::string body;  // bytes; for CLU a UTF-8 JSON object

  friend bool operator==(const Envelope&, const Envelope&) = default;
};

// Routing keys of the CLU protocol (§1.2-1.3).
inline std::string command_routing_key(std::string_view consumer) {
  return "command." + std::string(consumer);
}
inline std::string reply_routing_key(std::string_view commander_id) {
  return "reply." + std::string(commander_id);
}
inline constexpr std::string_view kBroadcastRoutingKey = "reply.broadcast";

// The text of CLU's failure when a mandatory message cannot be routed: for a routing key
// "command.<consumer>" it is exactly CLU's "Failed routing message to consumer '<consumer>'.";
// for any other key, "Failed routing message with routing key '<key>'.".
std::string unroutable_message(std::string_view routing_key);

}  // namespace lvmagp::actor
