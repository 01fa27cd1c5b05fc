#include "json_input.hpp"

#include <cmath>
#include <limits>

#include "number_text.hpp"

namespace ctrkit::detail {
namespace {

// nlohmann's messages start with "[json.exception.parse_error.101] ": drop that.
std::string plain_message(const char* what) {
  std::string s = what;
  if (!s.empty() && s[0] == '[') {
    const size_t end = s.find("] ");
    if (end != std::string::npos) s.erase(0, end + 2);
  }
  return s;
}

void append_escaped(const std::string& s, std::string& out) {
  static const char* hex = "0123456789abcdef";
  auto u_escape = [&](unsigned cp) {
    out += "\\u";
    for (int shift = 12; shift >= 0; shift -= 4) out += hex[(cp >> shift) & 0xF];
  };
  out += '"';
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  for (size_t i = 0; i < s.size();) {
    unsigned cp = p[i];
    size_t len = 1;
    if (cp >= 0xF0 && i + 3 < s.size()) {
      len = 4;
      cp = ((cp & 0x07u) << 18) | ((p[i + 1] & 0x3Fu) << 12) | ((p[i + 2] & 0x3Fu) << 6) | (p[i + 3] & 0x3Fu);
    } else if (cp >= 0xE0 && i + 2 < s.size()) {
      len = 3;
      cp = ((cp & 0x0Fu) << 12) | ((p[i + 1] & 0x3Fu) << 6) | (p[i + 2] & 0x3Fu);
    } else if (cp >= 0xC0 && i + 1 < s.size()) {
      len = 2;
      cp = ((cp & 0x1Fu) << 6) | (p[i + 1] & 0x3Fu);
    }
    i += len;
    switch (cp) {
      case '"': out += "\\\""; continue;
      case '\\': out += "\\\\"; continue;
      case '\n': out += "\\n"; continue;
      case '\r': out += "\\r"; continue;
      case '\t': out += "\\t"; continue;
      case '\b': out += "\\b"; continue;
      case '\f': out += "\\f"; continue;
      default: break;
    }
    if (cp >= 0x20 && cp < 0x7F) {
      out += static_cast<char>(cp);
    } else if (cp > 0xFFFF) {  // a surrogate pair, as Python writes it
      const unsigned v = cp - 0x10000;
      u_escape(0xD800 + (v >> 10));
      u_escape(0xDC00 + (v & 0x3FF));
    } else {
      u_escape(cp);
    }
  }
  out += '"';
}

void append_json(const Json& v, std::string& out) {
  switch (v.type()) {
    case Json::value_t::null: out += "null"; break;
    case Json::value_t::boolean: out += v.get<bool>() ? "true" : "false"; break;
    case Json::value_t::number_integer: out += std::to_string(v.get<std::int64_t>()); break;
    case Json::value_t::number_unsigned: out += std::to_string(v.get<std::uint64_t>()); break;
    case Json::value_t::number_float: {
      const double x = v.get<double>();
      if (!std::isfinite(x)) throw ReaderError("canonical JSON cannot hold " + python_repr(x));
      out += python_repr(x);
      break;
    }
    case Json::value_t::string: append_escaped(v.get_ref<const std::string&>(), out); break;
    case Json::value_t::array: {
      out += '[';
      bool first = true;
      for (const Json& item : v) {
        if (!first) out += ',';
        first = false;
        append_json(item, out);
      }
      out += ']';
      break;
    }
    case Json::value_t::object: {  // std::map: keys in byte order, as Python sorts them
      out += '{';
      bool first = true;
      for (auto it = v.begin(); it != v.end(); ++it) {
        if (!first) out += ',';
        first = false;
        append_escaped(it.key(), out);
        out += ':';
        append_json(it.value(), out);
      }
      out += '}';
      break;
    }
    default: throw ReaderError("canonical JSON cannot hold this value");
  }
}

}  // namespace

Json parse_json(const std::string& text) {
  // Refuse deep nesting while parsing, before any of it is built.
  const Json::parser_callback_t limit_depth = [](int depth, Json::parse_event_t, Json&) {
    if (depth >= kMaxJsonDepth)  // depth counts from 0 at the outermost value
      throw ReaderError("nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return true;
  };
  try {
    return Json::parse(text, limit_depth, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::exception& e) {
    throw ReaderError(plain_message(e.what()));
  }
}

std::string python_json_text(const Json& value) {
  std::string out;
  append_json(value, out);
  return out;
}

void JsonReader::fail(const std::string& where, const std::string& what) {
  throw ReaderError(where.empty() ? what : where + ": " + what);
}

std::string JsonReader::show(const Json& v) {
  std::string s;
  try {
    s = v.dump(-1, ' ', true, Json::error_handler_t::replace);
  } catch (const Json::exception&) {
    s = "?";
  }
  return s.size() <= 60 ? s : s.substr(0, 57) + "...";
}

void JsonReader::require_keys(const Json& v, std::initializer_list<const char*> required,
                              std::initializer_list<const char*> optional, const std::string& where) {
  if (!v.is_object()) fail(where, "must be an object, got " + show(v));
  for (const char* k : required)
    if (!v.contains(k)) fail(where, std::string("missing key '") + k + "'");
  for (auto it = v.begin(); it != v.end(); ++it) {
    bool known = false;
    for (const char* k : required) known = known || it.key() == k;
    for (const char* k : optional) known = known || it.key() == k;
    if (!known) fail(where, "unknown key " + show(Json(it.key())));
  }
}

const Json* JsonReader::find(const Json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const Json& JsonReader::member(const Json& object, const char* key, const std::string& where) {
  if (!object.is_object()) fail(where, "must be an object, got " + show(object));
  const Json* m = find(object, key);
  if (m == nullptr) fail(where, std::string("missing key '") + key + "'");
  return *m;
}

double JsonReader::number(const Json& v, const std::string& where, bool allow_infinity) {
  if (allow_infinity && v.is_string()) {
    const auto& s = v.get_ref<const std::string&>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
  }
  if (!v.is_number()) fail(where, std::string("must be a number") + (allow_infinity ? " or \"inf\"/\"-inf\"" : "") +
                                      ", got " + show(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(where, "must be a finite number, got " + show(v));
  return x;
}

std::int64_t JsonReader::integer(const Json& v, const std::string& where, std::int64_t lo, std::int64_t hi) {
  auto refuse = [&] {
    fail(where, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + show(v));
  };
  if (v.is_number_unsigned()) {
    const std::uint64_t u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(hi) || hi < 0) refuse();
    const auto x = static_cast<std::int64_t>(u);
    if (x < lo) refuse();
    return x;
  }
  if (!v.is_number_integer()) refuse();  // floats, even 2.0, are refused: the writer writes integers
  const std::int64_t x = v.get<std::int64_t>();
  if (x < lo || x > hi) refuse();
  return x;
}

std::string JsonReader::string(const Json& v, const std::string& where) {
  if (!v.is_string()) fail(where, "must be a string, got " + show(v));
  return v.get<std::string>();
}

bool JsonReader::boolean(const Json& v, const std::string& where) {
  if (!v.is_boolean()) fail(where, "must be true or false, got " + show(v));
  return v.get<bool>();
}

const Json& JsonReader::array(const Json& v, const std::string& where) {
  if (!v.is_array()) fail(where, "must be a list, got " + show(v));
  return v;
}

}  // namespace ctrkit::detail
