// Reading YAML input files (robot, plant and scene files) without trusting them.
// Internal to the library; yaml-cpp parses, this layer decides what the text means
// and words the errors as the file formats document them: "where: what, got VALUE".
//
// Scalars are read by the YAML 1.2 core schema plus the YAML 1.1 booleans
// yes/no/on/off (which earlier versions of ctrkit, reading with PyYAML, accepted).
// A quoted scalar is always a string; a number may also be given as a string
// ("150e-3"), as PyYAML users had to for exponents without a dot.
//
// Hostile input is bounded: the text is checked as UTF-8 without control
// characters, yaml-cpp limits the nesting depth, every walk over the document
// counts the values it visits (aliases share nodes, so a small file can stand for
// an exponential tree: an "alias bomb"), and error messages show at most 60
// characters of a value.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>

#include <yaml-cpp/yaml.h>

#include "reader_error.hpp"

namespace ctrkit::detail {

/// Input files of these kinds are at most this large (the built-in ones are a few KB).
inline constexpr std::size_t kMaxYamlFileBytes = std::size_t{1} << 20;
/// Values (nodes) one walk over a document may visit, aliases counted each time.
inline constexpr long kMaxYamlValues = 100000;

/// What a scalar means.
enum class ScalarKind { kNull, kBool, kInt, kFloat, kString };

/// Parses one YAML document. Throws ReaderError: "not UTF-8 text (byte N)",
/// "invalid YAML: line L, column C: ...", "the file is empty" (nothing but
/// comments), "expected a single document".
YAML::Node parse_yaml_document(const std::string& text);

/// A typed reader of one document: every access counts against kMaxYamlValues.
class YamlReader {
 public:
  /// Fails with "where: what" (just "what" when where is empty).
  [[noreturn]] static void fail(const std::string& where, const std::string& what);

  /// The value as Python's repr would show it, at most 60 characters.
  static std::string show(const YAML::Node& value);
  static ScalarKind kind(const YAML::Node& value);

  /// Counts one visited value; fails once the budget is spent.
  void visit();

  /// A mapping whose keys are all in `allowed` (each at most once).
  void require_keys(const YAML::Node& value, std::initializer_list<const char*> allowed,
                    const std::string& where);
  /// The member `key` of a mapping checked by require_keys; an undefined node when absent.
  YAML::Node member(const YAML::Node& mapping, const char* key);

  /// A number (or numeric string); NaN is refused, infinities unless allowed.
  double number(const YAML::Node& value, const std::string& where, bool allow_inf = false);
  /// A number > 0.
  double positive(const YAML::Node& value, const std::string& where);
  /// An integer literal within [lo, hi]; `range` words the refusal (e.g. "tube numbers run from 1 to 3").
  std::int64_t integer(const YAML::Node& value, const std::string& where, std::int64_t lo, std::int64_t hi,
                       const std::string& range);
  std::string string(const YAML::Node& value, const std::string& where);
  bool boolean(const YAML::Node& value, const std::string& where);
  /// True when the node is absent or null.
  static bool missing(const YAML::Node& value);

 private:
  long visited_ = 0;
};

}  // namespace ctrkit::detail
