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

/// Rotation vector of R (the inverse of the SO(3) exponential), angle in [0, pi].
inline Vec3 log_so3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);  // via the quaternion: accurate near 0 and pi
  return aa.angle() * aa.axis();
}

/// Inverse of the left Jacobian of SO(3) at phi: d log(exp(d^) exp(phi^)) / d d
/// at d = 0, so that log(exp(d^) R) = log(R) + J_l^-1(log R) d + O(d^2).
inline Mat3 so3_left_jacobian_inverse(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  double c;  // 1/t^2 - (1 + cos t) / (2 t sin t)
  if (t2 < 1e-4) {
    c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    const double t = std::sqrt(t2);
    c = 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  }
  const Mat3 P = hat(phi);
  return Mat3::Identity() - 0.5 * P + c * P * P;
}

/// Left Jacobian of SE(3) at the twist (w, v), rotation first: for a small change
/// d of the twist, exp((w, v) + d) = exp((J d)^) exp((w, v)) + O(|d|^2), with
/// J = [[Jw, 0], [Q, Jw]] (Barfoot, State Estimation for Robotics, sec. 7.1.5).
inline void se3_left_jacobian(const Vec3& w, const Vec3& v, Mat3& Jw, Mat3& Q) {
  const double t2 = w.squaredNorm();
  double c1, c2, c3, c4;
  // c1 = (1 - cos t)/t^2, c2 = (t - sin t)/t^3, c3 = (t^2 + 2 cos t - 2)/(2 t^4),
  // c4 = (2 t - 3 sin t + t cos t)/(2 t^5); their series below t = 0.5 (the
  // closed forms cancel there).
  if (t2 < 0.25) {
    c1 = c2 = c3 = c4 = 0.0;
    double p = 1.0, f1 = 2.0, f2 = 6.0, f3 = 24.0, f4 = 120.0;  // (2k+2)!, (2k+3)!, ...
    for (int k = 0; k < 9; ++k) {
      const double sgn = (k & 1) ? -1.0 : 1.0;
      c1 += sgn * p / f1;
      c2 += sgn * p / f2;
      c3 += sgn * p / f3;
      c4 += sgn * (k + 1) * p / f4;
      p *= t2;
      f1 *= (2 * k + 3) * (2 * k + 4);
      f2 *= (2 * k + 4) * (2 * k + 5);
      f3 *= (2 * k + 5) * (2 * k + 6);
      f4 *= (2 * k + 6) * (2 * k + 7);
    }
  } else {
    const double t = std::sqrt(t2), s = std::sin(t), c = std::cos(t);
    c1 = (1.0 - c) / t2;
    c2 = (t - s) / (t2 * t);
    c3 = (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2);
    c4 = (2.0 * t - 3.0 * s + t * c) / (2.0 * t2 * t2 * t);
  }
  const Mat3 P = hat(w), V = hat(v);
  const Mat3 PP = P * P, PV = P * V, VP = V * P, PVP = PV * P;
  Jw = Mat3::Identity() + c1 * P + c2 * PP;
  Q = 0.5 * V + c2 * (PV + VP + PVP) + c3 * (PP * V + VP * P - 3.0 * PVP) +
      c4 * (PVP * P + P * PVP);
}

}  // namespace ctrkit
