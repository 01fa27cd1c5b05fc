// JSON for model-file headers and canonical robots, with nlohmann/json (used only
// inside the library: the public headers do not include it). Internal.
//
// Reading is strict: RFC 8259 (no comments, NaN or trailing commas), nesting at
// most kMaxJsonDepth, every field checked for its type and range with a message
// naming it. Writing gives exactly the text Python's
// json.dumps(value, sort_keys=True, separators=(",", ":")) gives, so that a hash
// of it is the same from either language.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "reader_error.hpp"

namespace ctrkit::detail {

using Json = nlohmann::json;

inline constexpr int kMaxJsonDepth = 64;

/// Parses one JSON document; throws ReaderError naming the position of a fault.
Json parse_json(const std::string& text);

/// The compact sorted text (as Python writes it, ASCII only); floats must be finite.
std::string python_json_text(const Json& value);

/// Typed access to parsed JSON; failures throw ReaderError "where: what, got VALUE".
struct JsonReader {
  [[noreturn]] static void fail(const std::string& where, const std::string& what);
  /// At most 60 characters of the value's JSON text.
  static std::string show(const Json& v);
  /// An object holding every key of `required`, and no key outside `required` and `optional`.
  static void require_keys(const Json& v, std::initializer_list<const char*> required,
                           std::initializer_list<const char*> optional, const std::string& where);
  /// The member of an object (nullptr when absent).
  static const Json* find(const Json& object, const char* key);
  static const Json& member(const Json& object, const char* key, const std::string& where);
  /// A finite number; with `allow_infinity` also the strings "inf" and "-inf".
  static double number(const Json& v, const std::string& where, bool allow_infinity = false);
  /// An integer (not 2.0, not 2.7) within [lo, hi].
  static std::int64_t integer(const Json& v, const std::string& where, std::int64_t lo, std::int64_t hi);
  static std::string string(const Json& v, const std::string& where);
  static bool boolean(const Json& v, const std::string& where);
  static const Json& array(const Json& v, const std::string& where);
};

}  // namespace ctrkit::detail
