// actor/schema.hpp: the keyword schema of an actor (draft-07 JSON Schema, the subset CLU actors
// use) and validation of reply bodies against it (reference/lvm-software.md §1.7).
//
// Supported keywords (everything else is ignored, as draft-07 says of unknown keywords):
//   type (a name or an array of names: object, array, string, number, integer, boolean, null;
//   "integer" also accepts floats with no fraction, as jsonschema does), enum, const,
//   properties, patternProperties (ECMA regex via std::regex, search semantics),
//   additionalProperties (bool or schema), required, items (a schema, or an array of schemas for
//   tuples, with additionalItems), minItems, maxItems, minimum, maximum, exclusiveMinimum,
//   exclusiveMaximum, minLength, maxLength, oneOf, anyOf, allOf, not, and local "$ref" of the form
//   "#/definitions/NAME" or "#/$defs/NAME" (or "#" for the root).
// Not supported: remote $ref, format, dependencies, if/then/else, propertyNames, contains,
// uniqueItems, multipleOf. A Schema is immutable once built; validate() is const and thread-safe.
// Failures are core::Result values (kInvalidArgument for a bad schema; kInvalidArgument with the
// JSON path, e.g. "$.temperature: 'x' is not of type 'number'", for an instance that fails).
#pragma once

#include <string>
#include <string_view>

#include "actor/json.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

class Schema {
 public:
  // Checks that `schema` is an object (or a boolean) and that every supported keyword has the
  // right form (type names, regexes that compile, $refs that resolve).
  static core::Result<Schema> create(Json schema);

  // ok, or the first failure with its JSON path.
  core::Status validate(const Json& instance) const;

  const Json& json() const { return schema_; }

 private:
  explicit Schema(Json schema) : schema_(std::move(schema)) {}
  Json schema_;
};

// The keywords CLU injects into every actor schema (text, schema, version, help, error,
// exception, exception_info, yourUserID, UserInfo, num_users, command_model).
const Json& clu_default_properties();

// What CLU's Model does to an actor's schema (model.py): the root must be an object schema with
// "properties" (kInvalidArgument otherwise); the CLU default keywords are added where the schema
// does not define them; the root "required" is deleted; "additionalProperties" is set to
// `additional_properties` unless the schema sets it.
core::Result<Json> make_actor_schema(Json schema, bool additional_properties = false);

// Python's json.dumps(value, indent=2) (used by the `keyword` built-in).
std::string dump_json_indented(const Json& value, int indent = 2);

}  // namespace lvmagp::actor
