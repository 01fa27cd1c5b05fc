#include "json_input.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include "error_message.hpp"

using namespace ctrkit::detail;

namespace {

std::string error_of(void (*f)()) {
  return ctrkit::testing::message_of<ReaderError>([&] { f(); });
}

}  // namespace

// The text Python's json.dumps(sort_keys=True, separators=(",", ":")) writes.
TEST(JsonInput, PythonCompatibleText) {
  const Json v = parse_json(R"({"b": [1, 2.0, -0.0, 1e-05, 1e16, true, null], "a": "\u00e9\n\"\\\u007f\ud83d\ude00", "A": {}})");
  EXPECT_EQ(python_json_text(v),
            R"({"A":{},"a":"\u00e9\n\"\\\u007f\ud83d\ude00","b":[1,2.0,-0.0,1e-05,1e+16,true,null]})");
}

TEST(JsonInput, StrictParsing) {
  EXPECT_NE(error_of([] { parse_json("{\"a\": NaN}"); }).find("parse error"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("{\"a\": 1,}"); }).find("parse error"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("// c\n{}"); }).find("parse error"), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("{\"a\": 1e400}"); }).find("1e400"), std::string::npos);
  EXPECT_EQ(error_of([] { parse_json(std::string(65, '[') + std::string(65, ']')); }), "nested deeper than 64 levels");
  EXPECT_EQ(error_of([] { parse_json(std::string(64, '[') + std::string(64, ']')); }), "(no error)");
  EXPECT_NE(error_of([] { parse_json("\"\xff\""); }).find("UTF-8"), std::string::npos);
}

TEST(JsonInput, TypedAccess) {
  const Json v = parse_json(R"({"i": 3, "f": 2.7, "g": 2.0, "big": 18446744073709551615, "neg": -5,
                                "s": "x", "inf": "inf", "b": true})");
  EXPECT_EQ(JsonReader::integer(v["i"], "i", 0, 64), 3);
  EXPECT_EQ(JsonReader::integer(v["neg"], "neg", -10, 0), -5);
  EXPECT_EQ(error_of([] {
              const Json w = parse_json(R"({"f": 2.7})");
              JsonReader::integer(w["f"], "f", 0, 64);
            }),
            "f: must be an integer in [0, 64], got 2.7");
  EXPECT_THROW(JsonReader::integer(v["g"], "g", 0, 64), ReaderError);
  EXPECT_THROW(JsonReader::integer(v["big"], "big", 0, 64), ReaderError);
  EXPECT_THROW(JsonReader::integer(v["neg"], "neg", 0, 64), ReaderError);
  EXPECT_EQ(JsonReader::number(v["i"], "i"), 3.0);
  EXPECT_EQ(JsonReader::number(v["inf"], "inf", true), std::numeric_limits<double>::infinity());
  EXPECT_THROW(JsonReader::number(v["inf"], "inf"), ReaderError);
  EXPECT_THROW(JsonReader::string(v["i"], "i"), ReaderError);
  EXPECT_TRUE(JsonReader::boolean(v["b"], "b"));
  EXPECT_EQ(error_of([] { JsonReader::require_keys(parse_json(R"({"a": 1, "z": 2})"), {"a"}, {"b"}, "w"); }),
            "w: unknown key \"z\"");
  EXPECT_EQ(error_of([] { JsonReader::require_keys(parse_json(R"({"b": 1})"), {"a"}, {"b"}, "w"); }),
            "w: missing key 'a'");
}
