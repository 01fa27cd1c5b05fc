// A small strict JSON reader (RFC 8259) for model-file headers and robot
// descriptions, so that C++ programs load them without Python. Errors throw
// JsonError with the byte offset; nesting is limited so hostile input cannot
// exhaust the stack.
#pragma once

#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace ctrkit::json {

class JsonError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Value {
 public:
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };

  Value() = default;
  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::kNull; }
  bool is_number() const { return type_ == Type::kNumber; }
  bool is_string() const { return type_ == Type::kString; }
  bool is_array() const { return type_ == Type::kArray; }
  bool is_object() const { return type_ == Type::kObject; }

  /// Typed access; throws JsonError naming `what` when the type differs.
  double number(const std::string& what) const;
  bool boolean(const std::string& what) const;
  const std::string& string(const std::string& what) const;
  const std::vector<Value>& array(const std::string& what) const;
  /// Member of an object; throws when absent.
  const Value& at(const std::string& key, const std::string& what) const;
  /// Member or nullptr.
  const Value* find(const std::string& key) const;

  static Value make_null() { return Value(); }
  static Value make_bool(bool b);
  static Value make_number(double v);
  static Value make_string(std::string s);
  static Value make_array(std::vector<Value> items);
  static Value make_object(std::map<std::string, Value> members);

 private:
  Type type_ = Type::kNull;
  bool bool_ = false;
  double number_ = 0.0;
  std::string string_;
  std::vector<Value> array_;
  std::map<std::string, Value> object_;
};

/// Parses a complete JSON document. Numbers "inf", "-inf" given as strings stay strings.
Value parse(const std::string& text);

/// A number that may be written as the strings "inf" / "-inf" (JSON has no infinity).
double number_or_infinity(const Value& v, const std::string& what);

}  // namespace ctrkit::json
