#include "yaml_input.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <string>

using namespace ctrkit::detail;

namespace {

YAML::Node value_of(const std::string& text) { return parse_yaml_document("v: " + text)["v"]; }

}  // namespace

TEST(YamlInput, ScalarsFollowTheCoreSchemaAndYaml11Booleans) {
  EXPECT_EQ(YamlReader::kind(value_of("1")), ScalarKind::kInt);
  EXPECT_EQ(YamlReader::kind(value_of("-1.5e-3")), ScalarKind::kFloat);
  EXPECT_EQ(YamlReader::kind(value_of("1e-3")), ScalarKind::kFloat);  // YAML 1.1 (PyYAML) made this a string
  EXPECT_EQ(YamlReader::kind(value_of(".inf")), ScalarKind::kFloat);
  EXPECT_EQ(YamlReader::kind(value_of("inf")), ScalarKind::kString);
  EXPECT_EQ(YamlReader::kind(value_of("yes")), ScalarKind::kBool);
  EXPECT_EQ(YamlReader::kind(value_of("'yes'")), ScalarKind::kString);
  EXPECT_EQ(YamlReader::kind(value_of("\"1\"")), ScalarKind::kString);
  EXPECT_EQ(YamlReader::kind(value_of("!!str 1")), ScalarKind::kString);
  EXPECT_EQ(YamlReader::kind(value_of("~")), ScalarKind::kNull);
  EXPECT_EQ(YamlReader::kind(value_of("")), ScalarKind::kNull);
  EXPECT_EQ(YamlReader::kind(value_of("abc")), ScalarKind::kString);
}

TEST(YamlInput, ReadsTypedValues) {
  YamlReader y;
  EXPECT_EQ(y.number(value_of("'150e-3'"), "v"), 0.15);
  EXPECT_EQ(y.number(value_of(" .inf"), "v", true), std::numeric_limits<double>::infinity());
  EXPECT_THROW(y.number(value_of(".inf"), "v"), ReaderError);
  EXPECT_THROW(y.number(value_of("true"), "v"), ReaderError);
  EXPECT_TRUE(y.boolean(value_of("On"), "v"));
  EXPECT_FALSE(y.boolean(value_of("no"), "v"));
  EXPECT_EQ(y.integer(value_of("3"), "v", 1, 3, "in range"), 3);
  EXPECT_THROW(y.integer(value_of("3.0"), "v", 1, 3, "in range"), ReaderError);
  EXPECT_EQ(y.string(value_of("'a b'"), "v"), "a b");
}

TEST(YamlInput, ShowIsShortAndPythonLike) {
  EXPECT_EQ(YamlReader::show(value_of("[1, 'a', {b: ~}]")), "[1, 'a', {'b': null}]");
  EXPECT_EQ(YamlReader::show(value_of("\"it's\"")), "\"it's\"");
  EXPECT_EQ(YamlReader::show(value_of(std::string(100, 'x'))), "'" + std::string(56, 'x') + "...");
  const std::string s = YamlReader::show(value_of("[" + std::string(100, '[') + std::string(100, ']') + "]"));
  EXPECT_EQ(s.size(), 60u);
}

TEST(YamlInput, TheValueBudgetStopsAliasExpansion) {
  // 10^8 leaves through 8 levels of aliases; a walk visiting them all would never end.
  std::string text = "v: [&a [1,1,1,1,1,1,1,1,1,1]";
  char prev = 'a';
  for (char c = 'b'; c <= 'h'; ++c) {
    text += std::string(", &") + c + " [";
    for (int k = 0; k < 10; ++k) text += std::string(k ? "," : "") + "*" + prev;
    text += "]";
    prev = c;
  }
  text += "]";
  const YAML::Node v = parse_yaml_document(text)["v"];
  YamlReader y;
  std::function<void(const YAML::Node&)> walk = [&](const YAML::Node& n) {
    y.visit();
    if (n.IsSequence())
      for (const auto& item : n) walk(item);
  };
  try {
    walk(v);
    FAIL();
  } catch (const ReaderError& e) {
    EXPECT_EQ(std::string(e.what()), "more than 100000 YAML values: the file is too large or its aliases expand too far");
  }
}
