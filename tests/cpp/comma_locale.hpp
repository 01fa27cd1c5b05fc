// A comma-decimal locale for the tests that numbers do not depend on the locale
// (Qt-based controllers call setlocale(LC_ALL, "")). de_DE.UTF-8 is made with
// localedef when the machine lacks it; the test skips, saying why, only when it
// cannot be made.
#pragma once

#include <clocale>
#include <cstdlib>
#include <locale>
#include <stdexcept>
#include <string>

namespace ctrkit::testing {

/// Switches the C and C++ global locales to de_DE.UTF-8 for its lifetime.
class CommaLocale {
 public:
  CommaLocale() {
    if (std::setlocale(LC_ALL, kName) == nullptr) {
      // Missing on this machine: make it (needs the locales data and write access).
      const int rc = std::system("localedef -i de_DE -f UTF-8 de_DE.UTF-8 >/dev/null 2>&1");
      if (std::setlocale(LC_ALL, kName) == nullptr) {
        reason_ = "locale de_DE.UTF-8 is missing and `localedef -i de_DE -f UTF-8 de_DE.UTF-8` failed (exit " +
                  std::to_string(rc) + ")";
        return;
      }
    }
    try {
      previous_ = std::locale::global(std::locale(kName));
    } catch (const std::runtime_error& e) {
      reason_ = std::string("std::locale(\"de_DE.UTF-8\") failed: ") + e.what();
      std::setlocale(LC_ALL, "C");
      return;
    }
    active_ = true;
  }
  ~CommaLocale() {
    if (active_) std::locale::global(previous_);
    std::setlocale(LC_ALL, "C");
  }
  CommaLocale(const CommaLocale&) = delete;
  CommaLocale& operator=(const CommaLocale&) = delete;

  bool active() const { return active_; }
  const std::string& reason() const { return reason_; }
  /// The C library really uses a comma now (the test would prove nothing otherwise).
  static bool decimal_comma() { return std::string(std::localeconv()->decimal_point) == ","; }

 private:
  static constexpr const char* kName = "de_DE.UTF-8";
  bool active_ = false;
  std::string reason_;
  std::locale previous_;
};

}  // namespace ctrkit::testing
