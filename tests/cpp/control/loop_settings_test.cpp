// The loop's settings are checked field by field, each refusal naming the field.
#include "ctrkit/control/loop_settings.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include "../error_message.hpp"

using namespace ctrkit::control;

namespace {

std::string refusal(const std::function<void(LoopSettings&)>& change) {
  LoopSettings s;
  change(s);
  return ctrkit::testing::message_of<std::invalid_argument>([&] { validate(s); }, "");
}

}  // namespace

TEST(LoopSettings, TheDefaultsAreValid) { EXPECT_NO_THROW(validate(LoopSettings())); }

TEST(LoopSettings, EachBadFieldIsRefusedByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refusal([](LoopSettings& s) { s.rate_hz = 5.0; }).find("loop rate"), std::string::npos);
  EXPECT_NE(refusal([&](LoopSettings& s) { s.watchdog_s = nan; }).find("watchdog_s"), std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.max_tip_speed = 0.0; }).find("max_tip_speed"), std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.force_gain = -1.0; }).find("force_gain"), std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.ik_budget.max_evaluations = 0; }).find("ik_budget.max_evaluations"),
            std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.ik_budget.max_microseconds = INFINITY; }).find("max_microseconds"),
            std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.fk_max_iterations = 5000; }).find("fk_max_iterations"),
            std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.plant_checks.following_window_s = 0.0; }).find("following_window_s"),
            std::string::npos);
  EXPECT_NE(refusal([](LoopSettings& s) { s.plant_checks.velocity_margin = 0.5; }).find("velocity_margin"),
            std::string::npos);
}
