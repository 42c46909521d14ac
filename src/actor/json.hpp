// actor/json.hpp: JSON as CLU puts it on the wire, i.e. as Python's json module reads and writes
// it.
//
// Values are nlohmann::ordered_json (key order kept, as Python dicts keep it; convert to
// nlohmann::json with one constructor call). parse_json() accepts standard JSON plus the bare
// tokens NaN, Infinity and -Infinity that Python's json.dumps writes (RapidJSON,
// kParseNanAndInfFlag); dump_json() writes exactly what Python's json.dumps(value) writes with its
// defaults (", " and ": " separators, ensure_ascii, shortest round-trip floats, NaN/Infinity
// tokens). Pure functions, thread-safe. Failures come back as core::Result (kParse), never thrown.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/result.hpp"

namespace lvmagp::actor {

// A JSON value whose objects keep their insertion order (Python dict semantics).
using Json = nlohmann::ordered_json;

// Deepest nesting parse_json() accepts; deeper documents fail with kParse. Python's json gives up
// near its recursion limit (1000); 512 keeps every consumer's recursion shallow.
inline constexpr std::size_t kMaxJsonDepth = 512;

// Parses one JSON document (surrounding whitespace allowed) as Python's json.loads does:
// strict UTF-8, NaN/Infinity/-Infinity as doubles, integers as int64/uint64 (larger ones as
// double), a repeated object key keeps its first position and its last value.
// Notes: 1. RapidJSON also accepts "Inf" and "-NaN", which Python rejects (a harmless superset).
//        2. Unlike Python, lone UTF-16 surrogates in \u escapes are rejected.
core::Result<Json> parse_json(std::string_view text);

// Serialises like Python's json.dumps(value) with default arguments, byte for byte: ASCII only
// (non-ASCII as \uXXXX, invalid UTF-8 bytes as \ufffd), floats as Python's repr ("1.0", "1e-05",
// "1e+16"), non-finite floats as NaN / Infinity / -Infinity. Never fails.
std::string dump_json(const Json& value);

// Appends `text` as json.dumps writes a str (quoted, ASCII only, escapes as dump_json) to `out`:
// for encoders that lay out a fixed object around one string without building a Json tree.
void append_json_string(std::string& out, std::string_view text);

// Python's repr(float): shortest round-trip digits, fixed notation for decimal exponents in
// [-4, 16), otherwise "d.ddde+XX"; "nan", "inf", "-inf" for the non-finite values.
std::string python_float_repr(double value);

// Python's repr(str) of a UTF-8 string: single quotes unless the text holds a single quote and no
// double quote; backslash, the quote and control characters escaped. Used in CLU's error texts
// ("Command 'foo' does not exist or cannot be parsed.").
std::string python_str_repr(std::string_view text);

}  // namespace lvmagp::actor
