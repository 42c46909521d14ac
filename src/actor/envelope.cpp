#include "actor/envelope.hpp"

#include <algorithm>

namespace lvmagp::actor {

FieldTable::FieldTable(std::initializer_list<Field> fields) {
  fields_.reserve(fields.size());
  for (const Field& f : fields) set(f.name, f.value);
}

const FieldValue* FieldTable::find(std::string_view name) const {
  for (const Field& f : fields_) {
    if (f.name == name) return &f.value;
  }
  return nullptr;
}

void FieldTable::set(std::string name, FieldValue value) {
  for (Field& f : fields_) {
    if (f.name == name) {
      f.value = std::move(value);
      return;
    }
  }
  fields_.push_back(Field{std::move(name), std::move(value)});
}

void FieldTable::append(std::string name, FieldValue value) {
  fields_.push_back(Field{std::move(name), std::move(value)});
}

bool FieldTable::erase(std::string_view name) {
  auto it =
      std::find_if(fields_.begin(), fields_.end(), [&](const Field& f) { return f.name == name; });
  if (it == fields_.end()) return false;
  fields_.erase(it);
  return true;
}

bool operator==(const FieldTable& a, const FieldTable& b) {
  return a.fields_ == b.fields_;
}

std::string_view FieldValue::type_name() const {
  static constexpr std::string_view kNames[] = {"void",   "bool",  "int64", "double",
                                                "string", "array", "table"};
  return kNames[v_.index()];
}

std::string unroutable_message(std::string_view routing_key) {
  constexpr std::string_view kCommand = "command.";
  if (routing_key.substr(0, kCommand.size()) == kCommand) {
    return "Failed routing message to consumer '" +
           std::string(routing_key.substr(kCommand.size())) + "'.";
  }
  return "Failed routing message with routing key '" + std::string(routing_key) + "'.";
}

}  // namespace lvmagp::actor
