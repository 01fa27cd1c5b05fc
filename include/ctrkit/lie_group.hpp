// Rigid transforms and the SE(3) exponential used by the backbone integrator.
//
// A backbone frame g(s) = (R, p) obeys dg/ds = g * xi^(s) with the body twist
// xi = (omega = curvature, v = e_z). A step multiplies by exp(Omega) for a Magnus
// approximation Omega of the twist's integral; for constant curvature Omega is exact,
// so a constant-curvature step is an exact circular arc.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ctrkit/fast_math.hpp"

namespace ctrkit {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Rigid transform x -> R x + p.
struct Transform {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();

  Transform operator*(const Transform& o) const { return {R * o.R, R * o.p + p}; }
  Transform inverse() const {
    Transform t;
    t.R = R.transpose();
    t.p = -(t.R * p);
    return t;
  }
};

inline Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 m;
  m << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return m;
}

/// Pure rotation about z by angle a (as a transform).
inline Transform rot_z_transform(double a) { return {rot_z(a), Vec3::Zero()}; }

inline Mat3 hat(const Vec3& w) {
  Mat3 m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

/// exp of the twist (omega, v) in se(3), closed form (Rodrigues), with series
/// expansions near zero rotation so that small steps lose no accuracy.
inline Transform exp_se3(const Vec3& w, const Vec3& v) {
  const double t2 = w.squaredNorm();
  double a, b, c;  // sin t / t, (1 - cos t) / t^2, (t - sin t) / t^3
  if (t2 < 1e-2) {
    // Series: the closed forms lose digits to cancellation for small angles.
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)));
    b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)));
    c = 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0)));
  } else {
    const double t = std::sqrt(t2);
    double s, co;
    fast_sincos(t, s, co);
    a = s / t;
    b = (1.0 - co) / t2;
    c = (t - s) / (t2 * t);
  }
  // R = I + a [w] + b [w]^2 with [w]^2 = w w^T - |w|^2 I, written out.
  Transform g;
  const double d = 1.0 - b * t2;
  const double x = w.x(), y = w.y(), z = w.z();
  const double bxy = b * x * y, bxz = b * x * z, byz = b * y * z;
  g.R << d + b * x * x, bxy - a * z, bxz + a * y,  //
      bxy + a * z, d + b * y * y, byz - a * x,      //
      bxz - a * y, byz + a * x, d + b * z * z;
  const Vec3 wv = w.cross(v);
  g.p = v + b * wv + c * w.cross(wv);
  return g;
}

}  // namespace ctrkit
