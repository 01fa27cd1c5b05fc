#include "ctrkit/control/safety.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ctrkit/control/pid.hpp"
#include "ctrkit/control/safety_flags.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

// Regression of issue 9 defect 4: a master at (1e307, 0, 0) gave force -inf,
// the saturation multiplied it by 0 and NaN went to the master.
TEST(Safety, ForceFeedbackIsFiniteAndSaturatedForAnyFiniteInput) {
  Vec3 f;
  ASSERT_TRUE(feedback_force(Vec3(0, 0, 0.1), Vec3(1e307, 0, 0), 200.0, 3.0, f));
  EXPECT_TRUE(f.allFinite());
  EXPECT_NEAR(f.norm(), 3.0, 1e-12);
  EXPECT_LT(f.x(), 0);  // pulls toward the slave
  ASSERT_TRUE(feedback_force(Vec3(-1.7e308, 0, 0), Vec3(1.7e308, 1e308, 0), 200.0, 3.0, f));
  EXPECT_TRUE(f.allFinite());
  EXPECT_NEAR(f.norm(), 3.0, 1e-12);
  // Unsaturated: gain * difference exactly.
  ASSERT_TRUE(feedback_force(Vec3(0.001, 0, 0), Vec3(0, 0.002, 0), 200.0, 3.0, f));
  EXPECT_NEAR(f.x(), 0.2, 1e-15);
  EXPECT_NEAR(f.y(), -0.4, 1e-15);
  ASSERT_TRUE(feedback_force(Vec3(0.1, 0, 0), Vec3(0.1, 0, 0), 200.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(feedback_force(Vec3(nan, 0, 0), Vec3(0, 0, 0), 200.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
}

TEST(Safety, PlausibleCommands) {
  const double t[3] = {0, 0, 1}, z[3] = {0, 0, 0}, inf = std::numeric_limits<double>::infinity();
  const double near[3] = {0.01, 0, 0.15}, far[3] = {1e307, 0, 0}, bad[3] = {inf, 0, 0};
  EXPECT_TRUE(plausible_command(near, t, 1.0));
  EXPECT_FALSE(plausible_command(far, t, 1.0));
  EXPECT_FALSE(plausible_command(bad, t, 1.0));
  EXPECT_FALSE(plausible_command(near, z, 1.0));
}

TEST(Safety, RateLimitBoundsStepAndTurnEvenForOppositeTangents) {
  Vec3 want(0.01, 0, 0), want_t(0, 0, -1);
  const std::uint32_t f = rate_limit(Vec3::Zero(), Vec3::UnitZ(), 2e-4, 3e-3, want, want_t);
  EXPECT_EQ(f, kSafetyRateLimited);
  EXPECT_NEAR(want.norm(), 2e-4, 1e-15);
  EXPECT_NEAR(std::acos(want_t.z()), 3e-3, 1e-9);
  EXPECT_TRUE(want_t.allFinite());
  Vec3 small(1e-5, 0, 0), same_t = Vec3::UnitZ();
  EXPECT_EQ(rate_limit(Vec3::Zero(), Vec3::UnitZ(), 2e-4, 3e-3, small, same_t), kSafetyOk);
  EXPECT_EQ(small.x(), 1e-5);
}

TEST(Safety, FlagsHaveUniqueBitsAndNames) {
  std::uint32_t all = 0;
  for (const SafetyFlagInfo& f : kSafetyFlags) {
    EXPECT_EQ(f.bit & (f.bit - 1), 0u) << f.name;  // one bit each
    EXPECT_EQ(all & f.bit, 0u) << f.name;
    all |= f.bit;
  }
  EXPECT_EQ(kSafetyNoCommand & kSafetyRateLimited, 0u);
}

TEST(JointPid, SaturatesAndDoesNotWindUp) {
  JointPid pid;
  pid.configure(100.0, 50.0, 0.0, 1.0);
  for (int k = 0; k < 1000; ++k) EXPECT_EQ(pid.update(1.0, 0.0, 1e-3), 1.0);  // saturated: no integral growth
  EXPECT_EQ(pid.integral(), 0.0);
  pid.update(0.001, 0.0, 1e-3);  // unsaturated: integrates
  EXPECT_NEAR(pid.integral(), 1e-6, 1e-18);
}
