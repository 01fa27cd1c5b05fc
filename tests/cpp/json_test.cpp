#include "ctrkit/json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace ctrkit::json;

namespace {
std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const JsonError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Json, ParsesDocuments) {
  const Value v = parse(R"( {"a": [1, -2.5e3, true, false, null], "b": {"c": "x\"y\u00e9\n"}, "d": 0} )");
  const auto& a = v.at("a", "doc").array("a");
  ASSERT_EQ(a.size(), 5u);
  EXPECT_EQ(a[0].number("n"), 1.0);
  EXPECT_EQ(a[1].number("n"), -2500.0);
  EXPECT_TRUE(a[2].boolean("b"));
  EXPECT_TRUE(a[4].is_null());
  EXPECT_EQ(v.at("b", "doc").at("c", "b").string("c"), "x\"y\xc3\xa9\n");
  EXPECT_EQ(v.find("zz"), nullptr);
  EXPECT_EQ(parse("\"\\ud83d\\ude00\"").string("s"), "\xf0\x9f\x98\x80");
  EXPECT_EQ(parse("0.1").number("n"), 0.1);  // strtod round trip
  EXPECT_TRUE(std::isinf(number_or_infinity(parse("\"-inf\""), "x")));
}

TEST(Json, RejectsMalformedInputWithItsPosition) {
  EXPECT_NE(error_of("[1, 2,]").find("byte 6"), std::string::npos);
  EXPECT_NE(error_of("{\"a\" 1}").find("expected ':'"), std::string::npos);
  EXPECT_NE(error_of("\"abc").find("unterminated string"), std::string::npos);
  EXPECT_NE(error_of("01").find("unexpected text"), std::string::npos);
  EXPECT_NE(error_of("1e999").find("out of range"), std::string::npos);
  EXPECT_NE(error_of("{\"a\":1,\"a\":2}").find("duplicate key"), std::string::npos);
  EXPECT_NE(error_of("\"\\x\"").find("bad escape"), std::string::npos);
  EXPECT_NE(error_of("\"\\ud800\"").find("surrogate"), std::string::npos);
  EXPECT_NE(error_of(std::string("\"a\x01\"")).find("control character"), std::string::npos);
  EXPECT_NE(error_of(std::string(100, '[')).find("nested too deeply"), std::string::npos);
  EXPECT_NE(error_of("").find("end of input"), std::string::npos);
  EXPECT_NE(error_of("nul").find("unexpected character"), std::string::npos);
  EXPECT_NE(error_of("-").find("bad number"), std::string::npos);
  EXPECT_NE(error_of("1.").find("bad number"), std::string::npos);
}

TEST(Json, TypedAccessNamesWhatWasWrong) {
  const Value v = parse("{\"a\": \"text\"}");
  try {
    v.at("a", "doc").number("the field a");
    FAIL();
  } catch (const JsonError& e) {
    EXPECT_STREQ(e.what(), "the field a must be a number, got a string");
  }
  EXPECT_THROW(v.at("b", "doc"), JsonError);
}

// Random bytes never crash the parser: they parse or throw JsonError naming a
// byte offset inside the text; a document that parses also parses with
// surrounding whitespace (a complete document), and both outcomes occur.
TEST(Json, FuzzRandomBytes) {
  unsigned state = 12345;
  const std::string alphabet = "{}[]\",:0123456789.eE+-truefalsnl\\u \n";
  int accepted = 0, rejected = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::string s;
    const int len = trial % 40;
    for (int k = 0; k < len; ++k) {
      state = state * 1103515245u + 12345u;
      s += alphabet[(state >> 16) % alphabet.size()];
    }
    try {
      parse(s);
      ++accepted;
      EXPECT_NO_THROW(parse(" \n" + s + "\t ")) << s;
    } catch (const JsonError& e) {
      ++rejected;
      const std::string msg = e.what();
      const std::string prefix = "invalid JSON at byte ";
      ASSERT_EQ(msg.rfind(prefix, 0), 0u) << msg;
      EXPECT_LE(std::stoul(msg.substr(prefix.size())), s.size()) << msg;
    }
  }
  EXPECT_GT(accepted, 100);
  EXPECT_GT(rejected, 10000);
}
