#include "number_text.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

namespace ctrkit::detail {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool equals_nocase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

// The decimal exponent of the leading digit of a syntactically valid mantissa and
// exponent (saturated), used only to tell overflow from underflow.
long long leading_exponent(std::string_view int_part, std::string_view frac_part, long long exp) {
  size_t z = 0;
  while (z < int_part.size() && int_part[z] == '0') ++z;
  if (z < int_part.size()) return static_cast<long long>(int_part.size() - z) - 1 + exp;
  size_t j = 0;
  while (j < frac_part.size() && frac_part[j] == '0') ++j;
  return exp - static_cast<long long>(j) - 1;
}

}  // namespace

std::optional<double> parse_decimal(std::string_view text) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::string_view s = text;
  bool negative = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    negative = s[0] == '-';
    s.remove_prefix(1);
  }
  std::string_view word = s;
  if (!word.empty() && word[0] == '.') word.remove_prefix(1);
  if (equals_nocase(word, "inf") || equals_nocase(s, "infinity")) return negative ? -kInf : kInf;
  if (equals_nocase(word, "nan")) return std::numeric_limits<double>::quiet_NaN();

  size_t i = 0;
  const size_t int_begin = i;
  while (i < s.size() && is_digit(s[i])) ++i;
  const std::string_view int_part = s.substr(int_begin, i - int_begin);
  std::string_view frac_part;
  if (i < s.size() && s[i] == '.') {
    const size_t f = ++i;
    while (i < s.size() && is_digit(s[i])) ++i;
    frac_part = s.substr(f, i - f);
  }
  if (int_part.empty() && frac_part.empty()) return std::nullopt;
  long long exp = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    bool exp_negative = false;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) exp_negative = s[i++] == '-';
    const size_t e = i;
    while (i < s.size() && is_digit(s[i])) {
      if (exp < 100000000) exp = exp * 10 + (s[i] - '0');
      ++i;
    }
    if (i == e) return std::nullopt;
    if (exp_negative) exp = -exp;
  }
  if (i != s.size()) return std::nullopt;

  double value = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) {
    value = leading_exponent(int_part, frac_part, exp) > 0 ? kInf : 0.0;
  } else if (ec != std::errc() || end != s.data() + s.size()) {
    return std::nullopt;
  }
  return negative ? -value : value;
}

bool is_integer_literal(std::string_view text) {
  std::string_view s = text;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.remove_prefix(1);
  return !s.empty() && std::all_of(s.begin(), s.end(), is_digit);
}

std::optional<std::int64_t> parse_integer(std::string_view text) {
  if (!is_integer_literal(text)) return std::nullopt;
  std::string_view s = text;
  if (s[0] == '+') s.remove_prefix(1);
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

std::string python_repr(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::scientific);
  const std::string sci(buf, res.ptr);  // e.g. "-1.2345e-05": shortest round-trip digits
  const size_t e = sci.find('e');
  std::string mantissa = sci.substr(0, e);
  const int exp10 = std::stoi(sci.substr(e + 1));
  std::string sign;
  if (mantissa[0] == '-') {
    sign = "-";
    mantissa.erase(0, 1);
  }
  std::string digits;
  for (char c : mantissa)
    if (c != '.') digits += c;
  const int decpt = exp10 + 1;  // value = 0.digits x 10^decpt
  const int nd = static_cast<int>(digits.size());
  std::string out;
  if (decpt <= -4 || decpt > 16) {
    out = digits.substr(0, 1);
    if (nd > 1) out += "." + digits.substr(1);
    const int x = decpt - 1;
    out += x < 0 ? "e-" : "e+";
    const std::string xs = std::to_string(x < 0 ? -x : x);
    out += (xs.size() < 2 ? "0" : "") + xs;
  } else if (decpt <= 0) {
    out = "0." + std::string(static_cast<size_t>(-decpt), '0') + digits;
  } else if (decpt >= nd) {
    out = digits + std::string(static_cast<size_t>(decpt - nd), '0') + ".0";
  } else {
    out = digits.substr(0, static_cast<size_t>(decpt)) + "." + digits.substr(static_cast<size_t>(decpt));
  }
  return sign + out;
}

std::string format_g(double value, int precision) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, precision);
  return std::string(buf, res.ptr);
}

}  // namespace ctrkit::detail
