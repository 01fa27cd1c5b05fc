#include "ctrkit/shape.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

TEST(Shape, EndsAtTheTipAndStartsAtTheBase) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  const double q[5] = {0.4, 1.2, -2.0, 0.02, -0.06};
  const FKResult tip = fk.solve(q);
  const double s_max = fk.tip_solver().segments().s_max();
  std::vector<double> s;
  for (int k = 0; k <= 100; ++k) s.push_back(s_max * k / 100.0);
  const auto frames = backbone_shape(fk, q, s);
  ASSERT_EQ(frames.size(), s.size());
  EXPECT_LT((frames.front().frame.p - Vec3(0, 0, 0.02)).norm(), 1e-15);
  EXPECT_LT((frames.front().frame.R - rot_z(0.0)).norm(), 1e-14);  // Bishop frame = base at s = 0
  // Within the integration error: the sample breaks change the steps slightly.
  EXPECT_LT((frames.back().frame.p - tip.position()).norm(), 1e-8);
  EXPECT_LT((frames.back().frame.R.col(2) - tip.tangent()).norm(), 1e-8);
  // The tip tube's angle at the tip turns the Bishop frame into the material frame.
  const Mat3 material = frames.back().frame.R * rot_z(frames.back().theta[2]);
  EXPECT_LT((material - tip.tip.R).norm(), 1e-8);
  // Unit speed: chords of short pieces are nearly their arc lengths.
  for (size_t k = 1; k < frames.size(); ++k) {
    const double chord = (frames[k].frame.p - frames[k - 1].frame.p).norm();
    const double ds = s[k] - s[k - 1];
    EXPECT_LE(chord, ds * (1 + 1e-12));
    EXPECT_GT(chord, ds * (1 - 1e-3));
    EXPECT_LT((frames[k].frame.R.transpose() * frames[k].frame.R - Mat3::Identity()).norm(), 1e-12);
  }
  // Tube presence: tube 1 ends at 150 mm, tube 3 is present to the tip.
  for (const BackboneFrame& f : frames) {
    EXPECT_EQ(static_cast<bool>(f.present & 1u), f.s <= 0.150 + 1e-12);
    EXPECT_TRUE(f.present & 4u);
  }
}

TEST(Shape, SingleArcSamplesLieOnTheCircle) {
  Robot r = single_arc(0.1, 0.2);
  ForwardKinematics fk(r);
  const double q[2] = {0.0, 0.0};
  fk.solve(q);
  const std::vector<double> s = {0.0, 0.025, 0.05, 0.1};
  for (const BackboneFrame& f : backbone_shape(fk, q, s)) {
    EXPECT_NEAR(f.frame.p.x(), 0.2 * (1 - std::cos(f.s / 0.2)), 1e-15);
    EXPECT_NEAR(f.frame.p.z(), 0.2 * std::sin(f.s / 0.2), 1e-15);
  }
}

TEST(Shape, RejectsArcLengthsOutsideTheRobot) {
  Robot r = single_arc(0.1, 0.2);
  ForwardKinematics fk(r);
  const double q[2] = {0.0, 0.0};
  fk.solve(q);
  EXPECT_THROW(backbone_shape(fk, q, {-0.01}), std::invalid_argument);
  EXPECT_THROW(backbone_shape(fk, q, {0.2}), std::invalid_argument);
  EXPECT_THROW(backbone_shape(fk, q, {NAN}), std::invalid_argument);
}
