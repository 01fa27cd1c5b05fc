#include "ctrkit/control/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

using namespace ctrkit;
using namespace ctrkit::control;

namespace {
MasterTrajectory line(std::size_t n, double dt) {  // x = time, tangent +z
  std::vector<double> t(n), p(3 * n, 0.0), tan(3 * n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = k * dt;
    p[3 * k] = t[k];
    tan[3 * k + 2] = 1.0;
  }
  return MasterTrajectory::waypoints(t, p, tan, true);
}
void expect_invalid(std::vector<double> t, std::vector<double> p, std::vector<double> tan, const char* what) {
  try {
    MasterTrajectory::waypoints(t, p, tan, false);
    FAIL() << "accepted: " << what;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(MasterTrajectory, RefusesBadWaypointsNamingTheProblem) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expect_invalid({}, {}, {}, "at least one waypoint");
  expect_invalid({0, 1}, {0, 0, 0}, {0, 0, 1, 0, 0, 1}, "3 position and 3 tangent values");
  expect_invalid({0, 0}, {0, 0, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 1}, "waypoint 1: times must be increasing");
  expect_invalid({0, nan}, {0, 0, 0, 0, 0, 0}, {0, 0, 1, 0, 0, 1}, "waypoint 1: time must be finite");
  expect_invalid({-1}, {0, 0, 0}, {0, 0, 1}, "time must be finite and >= 0");
  expect_invalid({0}, {nan, 0, 0}, {0, 0, 1}, "position must be finite");
  expect_invalid({0}, {0, 0, 0}, {0, 0, 0}, "tangent must be finite and non-zero");
  const double c[3] = {0, 0, 0.1}, t[3] = {0, 0, 1}, d[3] = {1, 0, 0}, z[3] = {0, 0, 0};
  EXPECT_THROW(MasterTrajectory::sinusoid(c, t, d, 0.0, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(MasterTrajectory::sinusoid(c, t, z, 0.01, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(MasterTrajectory::sinusoid(c, t, d, 0.01, nan, 1.0), std::invalid_argument);
  EXPECT_NO_THROW(MasterTrajectory::sinusoid(c, t, d, 0.01, 1.0, 1.0));
}

TEST(MasterTrajectory, MinimumJerkBetweenWaypointsAndSlerpedTangent) {
  const MasterTrajectory m =
      MasterTrajectory::waypoints({0.0, 1.0}, {0, 0, 0, 0.01, 0, 0}, {0, 0, 1, 1, 0, 0}, false);
  std::size_t cursor = 0;
  double p[3], t[3];
  ASSERT_TRUE(m.sample(0.5, cursor, p, t));
  EXPECT_NEAR(p[0], 0.005, 1e-15);  // s(1/2) = 1/2
  EXPECT_NEAR(t[0], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(t[2], std::sqrt(0.5), 1e-12);
  ASSERT_TRUE(m.sample(0.25, cursor, p, t));
  const double u = 0.25, s = u * u * u * (10 - 15 * u + 6 * u * u);
  EXPECT_NEAR(p[0], 0.01 * s, 1e-15);
  EXPECT_FALSE(m.sample(1.0001, cursor, p, t));  // after the end
  EXPECT_FALSE(m.sample(std::numeric_limits<double>::quiet_NaN(), cursor, p, t));
}

// Regression of issue 9 defect 7: sample() scanned from the first waypoint every
// cycle (2.8 ms per cycle an hour into a recording). With the cursor, a sweep of
// increasing times moves it forward only: total work O(waypoints + samples). The
// samples agree with a fresh search (a cursor reset to 0) everywhere.
TEST(MasterTrajectory, CursorSweepIsLinearAndAgreesWithAFreshSearch) {
  const std::size_t n = 3600 * 100;  // an hour at 100 Hz
  const MasterTrajectory m = line(n, 0.01);
  std::size_t cursor = 0, previous = 0, advanced = 0;
  double p[3], t[3];
  for (int k = 0; k <= 3600000; k += 997) {  // 1 kHz loop times, subsampled
    const double time = k * 1e-3;
    ASSERT_TRUE(m.sample(time, cursor, p, t));
    ASSERT_GE(cursor, previous);
    advanced += cursor - previous;
    previous = cursor;
    EXPECT_NEAR(p[0], time, 1e-9);
    std::size_t fresh = 0;
    double q[3], u[3];
    m.sample(time, fresh, q, u);
    ASSERT_EQ(fresh, cursor);
    ASSERT_EQ(q[0], p[0]);
  }
  EXPECT_LE(advanced, n);
  // Going back in time (a replay restarted) finds the segment by bisection.
  ASSERT_TRUE(m.sample(12.345, cursor, p, t));
  EXPECT_EQ(cursor, 1234u);
  EXPECT_NEAR(p[0], 12.345, 1e-9);
}

TEST(MasterTrajectory, SinusoidAndEmpty) {
  const double c[3] = {0, 0, 0.1}, t[3] = {0, 0, 2}, d[3] = {2, 0, 0};
  const MasterTrajectory m = MasterTrajectory::sinusoid(c, t, d, 0.01, 2.0, 1.0);
  std::size_t cursor = 0;
  double p[3], tan[3];
  ASSERT_TRUE(m.sample(0.125, cursor, p, tan));
  EXPECT_NEAR(p[0], 0.01, 1e-15);  // sin(pi/2), direction normalised
  EXPECT_EQ(tan[2], 1.0);
  EXPECT_FALSE(m.sample(1.01, cursor, p, tan));
  EXPECT_FALSE(MasterTrajectory().sample(0.0, cursor, p, tan));
  EXPECT_TRUE(MasterTrajectory().empty());
}
