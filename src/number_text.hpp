// Numbers to and from text without the C locale: a controller whose toolkit set
// LC_NUMERIC to a comma locale must read "0.1234" as 0.1234 and print it so.
// Internal to the library (the file readers and writers use it).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace ctrkit::detail {

/// A decimal number as YAML 1.2 and JSON write it: [-+]digits[.digits][e[-+]digits]
/// (also ".5" and "5."), or the infinities and NaN (".inf", "-.inf", ".nan", and the
/// words "inf", "infinity", "nan" in any case, as Python's float() reads them).
/// Magnitudes beyond the double range read as +-infinity, below it as +-0.
/// Empty when the text is not a number.
std::optional<double> parse_decimal(std::string_view text);

/// A decimal integer [-+]digits; empty when the text is not one or does not fit.
std::optional<std::int64_t> parse_integer(std::string_view text);

/// True when the text is an integer literal (any size): [-+]digits.
bool is_integer_literal(std::string_view text);

/// Shortest text that reads back to the same double, formatted as Python's repr()
/// does ("0.15", "1.0", "1e-05", "1e+16", "inf", "nan"): canonical JSON uses it.
std::string python_repr(double value);

/// printf("%.<precision>g") in the C locale, whatever the process locale (error
/// messages use it: never std::to_string(double) or printf, which follow LC_NUMERIC).
std::string format_g(double value, int precision = 6);

}  // namespace ctrkit::detail
