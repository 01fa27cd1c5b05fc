#include "number_text.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <cstring>
#include <random>

#include "comma_locale.hpp"

using namespace ctrkit::detail;

TEST(NumberText, ParsesDecimalsAsYamlAndJsonWriteThem) {
  EXPECT_EQ(parse_decimal("0.1234"), 0.1234);
  EXPECT_EQ(parse_decimal("-1.5e-3"), -1.5e-3);
  EXPECT_EQ(parse_decimal("+2"), 2.0);
  EXPECT_EQ(parse_decimal(".5"), 0.5);
  EXPECT_EQ(parse_decimal("5."), 5.0);
  EXPECT_EQ(parse_decimal("150e-3"), 0.15);
  EXPECT_EQ(parse_decimal(".inf"), std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal("-.Inf"), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal("-infinity"), -std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(*parse_decimal(".nan")));
  for (const char* bad : {"", "-", ".", "e5", "1e", "1.2.3", "0x10", "1_000", "1,5", " 1", "1 ", "abc", "--1"})
    EXPECT_FALSE(parse_decimal(bad).has_value()) << bad;
}

TEST(NumberText, OutOfRangeReadsAsInfinityOrZero) {
  EXPECT_EQ(parse_decimal("1e400"), std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal("-1e400"), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal(std::string(400, '9')), std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal("1e-400"), 0.0);
  EXPECT_EQ(parse_decimal("0.000" + std::string(400, '0') + "1"), 0.0);
  EXPECT_EQ(parse_decimal("1e99999999999999999999"), std::numeric_limits<double>::infinity());
  EXPECT_EQ(parse_decimal("1.7976931348623157e308"), std::numeric_limits<double>::max());
  EXPECT_EQ(parse_decimal("5e-324"), std::numeric_limits<double>::denorm_min());
}

TEST(NumberText, Integers) {
  EXPECT_EQ(parse_integer("42"), 42);
  EXPECT_EQ(parse_integer("-7"), -7);
  EXPECT_EQ(parse_integer("+3"), 3);
  EXPECT_FALSE(parse_integer("99999999999999999999").has_value());
  EXPECT_FALSE(parse_integer("2.0").has_value());
  EXPECT_TRUE(is_integer_literal("99999999999999999999"));
  EXPECT_FALSE(is_integer_literal("1e3"));
}

// Python's repr(float), which canonical JSON (and so the robot hash) is made of.
TEST(NumberText, PythonRepr) {
  const std::pair<double, const char*> cases[] = {
      {0.15, "0.15"}, {1.0, "1.0"}, {0.0, "0.0"}, {-0.0, "-0.0"}, {1e-05, "1e-05"}, {0.0001, "0.0001"},
      {1e16, "1e+16"}, {1e15, "1000000000000000.0"}, {123456789012345678.0, "1.2345678901234568e+17"},
      {0.05729577951308232, "0.05729577951308232"}, {1.0 / 3.0, "0.3333333333333333"},
      {2.5e-308, "2.5e-308"}, {5e-324, "5e-324"}, {1.7976931348623157e308, "1.7976931348623157e+308"},
      {-12.5, "-12.5"}, {100.0, "100.0"}, {0.1 + 0.2, "0.30000000000000004"}};
  for (const auto& [v, text] : cases) EXPECT_EQ(python_repr(v), text);
  EXPECT_EQ(python_repr(std::numeric_limits<double>::infinity()), "inf");
  // Round trip over random doubles of every magnitude.
  std::mt19937_64 rng(3);
  for (int k = 0; k < 100000; ++k) {
    double x;
    const std::uint64_t bits = rng();
    std::memcpy(&x, &bits, sizeof x);
    if (!std::isfinite(x)) continue;
    ASSERT_EQ(parse_decimal(python_repr(x)), x) << python_repr(x);
  }
}

TEST(NumberText, FormatGIsPrintfG) {
  EXPECT_EQ(format_g(0.0029), "0.0029");
  EXPECT_EQ(format_g(2.0), "2");
  EXPECT_EQ(format_g(1e308), "1e+308");
  EXPECT_EQ(format_g(-0.05), "-0.05");
  EXPECT_EQ(format_g(1234567.0), "1.23457e+06");
}

TEST(NumberTextLocale, NoLocaleReachesTheNumbers) {
  ctrkit::testing::CommaLocale comma;
  if (!comma.active()) GTEST_SKIP() << comma.reason();
  ASSERT_TRUE(ctrkit::testing::CommaLocale::decimal_comma());
  EXPECT_EQ(parse_decimal("0.1234"), 0.1234);
  EXPECT_FALSE(parse_decimal("0,1234").has_value());
  EXPECT_EQ(python_repr(0.1234), "0.1234");
  EXPECT_EQ(format_g(0.0029), "0.0029");
}
