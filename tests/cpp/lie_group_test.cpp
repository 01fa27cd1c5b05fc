#include "ctrkit/lie_group.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

using namespace ctrkit;

namespace {

// exp of the 4x4 twist matrix by scaling and squaring of a long Taylor series.
Eigen::Matrix4d expm(const Eigen::Matrix4d& a) {
  // Square only as often as needed to bring the norm below 1/2: every squaring
  // doubles the rounding error of the reference.
  const double norm = a.norm();
  const int squarings = norm > 0.5 ? static_cast<int>(std::ceil(std::log2(norm / 0.5))) : 0;
  const Eigen::Matrix4d x = a / std::pow(2.0, squarings);
  Eigen::Matrix4d term = Eigen::Matrix4d::Identity(), sum = term;
  for (int k = 1; k < 25; ++k) {
    term = term * x / k;
    sum += term;
  }
  for (int k = 0; k < squarings; ++k) sum = sum * sum;
  return sum;
}

Eigen::Matrix4d twist_matrix(const Vec3& w, const Vec3& v) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m.topLeftCorner<3, 3>() = hat(w);
  m.topRightCorner<3, 1>() = v;
  return m;
}

}  // namespace

TEST(LieGroup, ExpMatchesMatrixExponential) {
  std::mt19937 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  for (double scale : {1e-9, 1e-5, 1e-3, 0.3, 1.0, 3.0}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Vec3 w = scale * Vec3(N(rng), N(rng), N(rng));
      const Vec3 v(N(rng), N(rng), N(rng));
      const Transform g = exp_se3(w, v);
      const Eigen::Matrix4d ref = expm(twist_matrix(w, v));
      EXPECT_LT((g.R - ref.topLeftCorner<3, 3>()).norm(), 2e-14) << "scale " << scale;
      EXPECT_LT((g.p - ref.topRightCorner<3, 1>()).norm(), 2e-14) << "scale " << scale;
      EXPECT_LT((g.R.transpose() * g.R - Mat3::Identity()).norm(), 1e-14);
    }
  }
}

TEST(LieGroup, ConstantCurvatureIsAnExactArc) {
  const double kappa = 1.0 / 0.035, len = 0.057;
  const Transform g = exp_se3(Vec3(0.0, kappa * len, 0.0), Vec3(0.0, 0.0, len));
  const double phi = kappa * len;
  EXPECT_NEAR(g.p.x(), (1.0 - std::cos(phi)) / kappa, 1e-16);
  EXPECT_NEAR(g.p.y(), 0.0, 1e-17);
  EXPECT_NEAR(g.p.z(), std::sin(phi) / kappa, 1e-16);
  EXPECT_NEAR(g.R(0, 2), std::sin(phi), 1e-15);  // tangent bends toward +x
}

TEST(LieGroup, InverseAndComposition) {
  const Transform a = exp_se3(Vec3(0.1, -0.2, 0.3), Vec3(1, 2, 3));
  const Transform b = a * a.inverse();
  EXPECT_LT((b.R - Mat3::Identity()).norm(), 1e-15);
  EXPECT_LT(b.p.norm(), 1e-15);
  EXPECT_LT((rot_z(0.7) - rot_z_transform(0.7).R).norm(), 0.0 + 1e-300);
}
