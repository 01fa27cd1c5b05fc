#include "yaml_input.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <string_view>
#include <vector>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/parser.h>

#include "number_text.hpp"

namespace ctrkit::detail {
namespace {

constexpr size_t kShowLimit = 60;

// Offset of the first byte that is not part of valid UTF-8, or npos.
size_t first_invalid_utf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  size_t i = 0;
  while (i < n) {
    const unsigned c = p[i];
    size_t len;
    unsigned cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      len = 2;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4;
      cp = c & 0x07;
    } else {
      return i;
    }
    if (i + len > n) return i;
    for (size_t k = 1; k < len; ++k) {
      if ((p[i + k] & 0xC0) != 0x80) return i;
      cp = (cp << 6) | (p[i + k] & 0x3F);
    }
    // Overlong forms, surrogates and values beyond U+10FFFF are not UTF-8.
    if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
        (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF)
      return i;
    i += len;
  }
  return std::string::npos;
}

// The first character YAML does not allow in a stream (C0 and C1 controls other
// than tab, line feed, carriage return and NEL; DEL; U+FFFE, U+FFFF), as
// (byte offset, code point); npos when none. The text is valid UTF-8.
std::pair<size_t, unsigned> first_forbidden_character(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  for (size_t i = 0; i < s.size();) {
    unsigned cp = p[i];
    size_t len = 1;
    if (cp >= 0xF0) {
      len = 4;
      cp = ((cp & 0x07u) << 18) | ((p[i + 1] & 0x3Fu) << 12) | ((p[i + 2] & 0x3Fu) << 6) | (p[i + 3] & 0x3Fu);
    } else if (cp >= 0xE0) {
      len = 3;
      cp = ((cp & 0x0Fu) << 12) | ((p[i + 1] & 0x3Fu) << 6) | (p[i + 2] & 0x3Fu);
    } else if (cp >= 0xC0) {
      len = 2;
      cp = ((cp & 0x1Fu) << 6) | (p[i + 1] & 0x3Fu);
    }
    const bool allowed = cp == 0x09 || cp == 0x0A || cp == 0x0D || (cp >= 0x20 && cp <= 0x7E) || cp == 0x85 ||
                         (cp >= 0xA0 && cp != 0xFFFE && cp != 0xFFFF);
    if (!allowed) return {i, cp};
    i += len;
  }
  return {std::string::npos, 0};
}

std::string location(const std::string& s, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset && i < s.size(); ++i) {
    if (s[i] == '\n') {
      ++line;
      column = 1;
    } else if ((static_cast<unsigned char>(s[i]) & 0xC0) != 0x80) {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

std::string hex_code_point(unsigned cp) {
  static const char* digits = "0123456789ABCDEF";
  std::string out = "U+";
  const int width = cp > 0xFFFF ? 6 : 4;
  for (int k = width - 1; k >= 0; --k) out += digits[(cp >> (4 * k)) & 0xF];
  return out;
}

bool one_of(std::string_view s, std::initializer_list<std::string_view> words) {
  return std::find(words.begin(), words.end(), s) != words.end();
}

// YAML 1.2 core float syntax (not the bare words inf/nan, which are strings there).
bool is_yaml_float(std::string_view s) {
  std::string_view t = s;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) t.remove_prefix(1);
  if (one_of(t, {".inf", ".Inf", ".INF"})) return true;
  if (one_of(s, {".nan", ".NaN", ".NAN"})) return true;
  for (char c : t)
    if (!((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')) return false;
  return parse_decimal(s).has_value();
}

ScalarKind resolve_plain(const std::string& s) {
  if (one_of(s, {"", "~", "null", "Null", "NULL"})) return ScalarKind::kNull;
  if (one_of(s, {"true", "True", "TRUE", "false", "False", "FALSE", "yes", "Yes", "YES", "no", "No", "NO",
                 "on", "On", "ON", "off", "Off", "OFF"}))
    return ScalarKind::kBool;
  if (is_integer_literal(s)) return ScalarKind::kInt;
  if (is_yaml_float(s)) return ScalarKind::kFloat;
  return ScalarKind::kString;
}

const std::string kCoreTag = "tag:yaml.org,2002:";

// Tags a file may use: the non-specific ones and the core schema's.
bool supported_tag(const std::string& tag) {
  if (tag.empty() || tag == "?" || tag == "!") return true;
  if (tag.compare(0, kCoreTag.size(), kCoreTag) != 0) return false;
  return one_of(std::string_view(tag).substr(kCoreTag.size()), {"str", "int", "float", "bool", "null", "seq", "map"});
}

void append_string_repr(const std::string& s, std::string& out) {
  const bool dq = s.find('\'') != std::string::npos && s.find('"') == std::string::npos;
  const char q = dq ? '"' : '\'';
  out += q;
  for (unsigned char c : s) {
    if (out.size() > kShowLimit) break;
    if (c == '\\' || c == static_cast<unsigned char>(q)) {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c == 0x7F) {
      static const char* digits = "0123456789abcdef";
      out += "\\x";
      out += digits[c >> 4];
      out += digits[c & 0xF];
    } else {
      out += static_cast<char>(c);
    }
  }
  out += q;
}

// Appends a short rendering; stops (returns false) once past the limit, so that
// neither a huge value nor an alias bomb is ever walked whole.
bool append_show(const YAML::Node& v, std::string& out) {
  if (out.size() > kShowLimit) return false;
  switch (v.Type()) {
    case YAML::NodeType::Undefined:
    case YAML::NodeType::Null:
      out += "null";
      break;
    case YAML::NodeType::Scalar:
      if (YamlReader::kind(v) == ScalarKind::kString)
        append_string_repr(v.Scalar(), out);
      else
        out += v.Scalar().substr(0, kShowLimit + 1);
      break;
    case YAML::NodeType::Sequence: {
      out += '[';
      bool first = true;
      for (const auto& item : v) {
        if (!first) out += ", ";
        first = false;
        if (!append_show(item, out)) return false;
      }
      out += ']';
      break;
    }
    case YAML::NodeType::Map: {
      out += '{';
      bool first = true;
      for (const auto& kv : v) {
        if (!first) out += ", ";
        first = false;
        if (!append_show(kv.first, out)) return false;
        out += ": ";
        if (!append_show(kv.second, out)) return false;
      }
      out += '}';
      break;
    }
  }
  return out.size() <= kShowLimit;
}

// Counts the events of a document and nothing else (no nodes are built).
class EventCounter : public YAML::EventHandler {
 public:
  long events = 0;
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override { ++events; }
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override { events += 2; }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override { events += 2; }
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    events += 2;
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    events += 2;
  }
  void OnMapEnd() override {}
};

constexpr int kDocumentsCounted = 4;

// The documents of the stream that hold anything. YAML::LoadAll is not used: in
// yaml-cpp 0.8 it loops forever, allocating, on a stray ',' (yaml-cpp issue 1040;
// found by the fuzz test), with a null "document" per turn. Empty documents are
// not counted and at most kDocumentsCounted + 1 turns are taken.
int count_documents(const std::string& text) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  int documents = 0;
  for (int turn = 0; turn <= kDocumentsCounted; ++turn) {
    EventCounter counter;
    if (!parser.HandleNextDocument(counter)) break;
    if (counter.events > 1) ++documents;
  }
  return documents;
}

}  // namespace

YAML::Node parse_yaml_document(const std::string& text) {
  const size_t bad = first_invalid_utf8(text);
  if (bad != std::string::npos) throw ReaderError("not UTF-8 text (byte " + std::to_string(bad) + ")");
  const auto [at, cp] = first_forbidden_character(text);
  if (at != std::string::npos)
    throw ReaderError("invalid YAML: " + location(text, at) + ": control character " + hex_code_point(cp) +
                     " is not allowed");
  YAML::Node doc;
  try {
    const int documents = count_documents(text);
    if (documents > 1)
      throw ReaderError("invalid YAML: expected a single document, found " +
                       std::string(documents > kDocumentsCounted ? "more" : std::to_string(documents)));
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string where;
    if (e.mark.line >= 0 && e.mark.column >= 0)
      where = "line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1) + ": ";
    throw ReaderError("invalid YAML: " + where + e.msg);
  }
  if (doc.IsNull()) throw ReaderError("the file is empty");
  return doc;
}

void YamlReader::fail(const std::string& where, const std::string& what) {
  throw ReaderError(where.empty() ? what : where + ": " + what);
}

ScalarKind YamlReader::kind(const YAML::Node& v) {
  if (!v.IsDefined() || v.IsNull()) return ScalarKind::kNull;
  if (!v.IsScalar()) return ScalarKind::kString;  // not asked for: callers test the node type first
  const std::string& tag = v.Tag();
  if (tag == "!" || tag == kCoreTag + "str") return ScalarKind::kString;
  return resolve_plain(v.Scalar());
}

std::string YamlReader::show(const YAML::Node& v) {
  std::string out;
  append_show(v, out);
  if (out.size() <= kShowLimit) return out;
  size_t cut = kShowLimit - 3;
  while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;  // whole characters
  return out.substr(0, cut) + "...";
}

void YamlReader::visit() {
  if (++visited_ > kMaxYamlValues)
    fail("", "more than " + std::to_string(kMaxYamlValues) +
                 " YAML values: the file is too large or its aliases expand too far");
}

static void check_tag(const YAML::Node& v, const std::string& where) {
  if (v.IsDefined() && !supported_tag(v.Tag()))
    YamlReader::fail(where, "unsupported YAML tag '" + v.Tag() + "'");
}

bool YamlReader::missing(const YAML::Node& v) { return !v.IsDefined() || v.IsNull(); }

void YamlReader::require_keys(const YAML::Node& v, std::initializer_list<const char*> allowed,
                              const std::string& where) {
  visit();
  check_tag(v, where);
  if (!v.IsMap()) fail(where, "must be a mapping of keys to values, got " + show(v));
  std::vector<std::string> names(allowed.begin(), allowed.end());
  std::sort(names.begin(), names.end());
  std::set<std::string> seen;
  for (const auto& kv : v) {
    visit();
    const bool known = kv.first.IsScalar() && kind(kv.first) == ScalarKind::kString &&
                       std::binary_search(names.begin(), names.end(), kv.first.Scalar());
    if (!known) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      fail(where, "unknown key " + show(kv.first) + " (allowed: " + list + ")");
    }
    if (!seen.insert(kv.first.Scalar()).second) fail(where, "key " + show(kv.first) + " is given twice");
  }
}

YAML::Node YamlReader::member(const YAML::Node& mapping, const char* key) {
  for (const auto& kv : mapping)
    if (kv.first.IsScalar() && kv.first.Scalar() == key) return kv.second;
  return YAML::Node(YAML::NodeType::Undefined);
}

double YamlReader::number(const YAML::Node& v, const std::string& where, bool allow_inf) {
  visit();
  check_tag(v, where);
  std::optional<double> value;
  if (v.IsScalar()) {
    const ScalarKind k = kind(v);
    if (k == ScalarKind::kInt || k == ScalarKind::kFloat) {
      value = parse_decimal(v.Scalar());
    } else if (k == ScalarKind::kString) {
      std::string_view s = v.Scalar();
      while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
      while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
      value = parse_decimal(s);
    }
  }
  if (!value) fail(where, "must be a number, got " + show(v));
  if (std::isnan(*value) || (std::isinf(*value) && !allow_inf))
    fail(where, "must be a finite number, got " + show(v));
  return *value;
}

double YamlReader::positive(const YAML::Node& v, const std::string& where) {
  const double x = number(v, where);
  if (!(x > 0.0)) fail(where, "must be > 0, got " + show(v));
  return x;
}

std::int64_t YamlReader::integer(const YAML::Node& v, const std::string& where, std::int64_t lo, std::int64_t hi,
                                 const std::string& range) {
  visit();
  check_tag(v, where);
  std::optional<std::int64_t> x;
  if (v.IsScalar() && kind(v) == ScalarKind::kInt) x = parse_integer(v.Scalar());
  if (!x || *x < lo || *x > hi) fail(where, range + ", got " + show(v));
  return *x;
}

std::string YamlReader::string(const YAML::Node& v, const std::string& where) {
  visit();
  check_tag(v, where);
  if (!v.IsScalar() || kind(v) != ScalarKind::kString) fail(where, "must be a string, got " + show(v));
  return v.Scalar();
}

bool YamlReader::boolean(const YAML::Node& v, const std::string& where) {
  visit();
  check_tag(v, where);
  if (!v.IsScalar() || kind(v) != ScalarKind::kBool) fail(where, "must be true or false, got " + show(v));
  return one_of(v.Scalar(), {"true", "True", "TRUE", "yes", "Yes", "YES", "on", "On", "ON"});
}

}  // namespace ctrkit::detail
