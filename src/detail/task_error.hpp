// The tip error of paper eq. 9-10 and its exact Jacobian, shared by the IK on
// the real-time model (inverse_kinematics.cpp) and on the exact model
// (exact_ik.cpp), through their one LM core (levenberg_marquardt.hpp). Internal header.
#pragma once

#include <algorithm>
#include <cmath>

#include "ctrkit/lie_group.hpp"

namespace ctrkit::detail {

// Tip error of eq. 9 (with the angle by atan2, valid beyond 90 degrees) and
// its Jacobian from the Jacobian of (p, t). `jt` rows: 6 x nj, (p, t) order.
struct TaskError {
  double r[6];
  double position_error, angle_error;
};

inline void task_error(const double* pt, const Vec3& pd, const Vec3& td, double gamma, TaskError& e) {
  const Vec3 p(pt[0], pt[1], pt[2]), t(pt[3], pt[4], pt[5]);
  const Vec3 dp = p - pd;
  const Vec3 c = t.cross(td);
  const double s = c.norm(), co = t.dot(td);
  const double phi = std::atan2(s, co);
  // phi * c / |c|; at s -> 0 the factor phi / s -> 1 (or the direction is
  // undefined for antiparallel tangents: any perpendicular, take one).
  Vec3 rot;
  if (s > 1e-12) {
    rot = (gamma * phi / s) * c;
  } else if (co > 0) {
    rot = gamma * c;
  } else {
    const Vec3 any = std::fabs(td.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    rot = gamma * phi * td.cross(any).normalized();
  }
  for (int k = 0; k < 3; ++k) {
    e.r[k] = dp[k];
    e.r[3 + k] = rot[k];
  }
  e.position_error = dp.norm();
  e.angle_error = phi;
}

// d r / d q from d(p, t) / d q, exactly: r_rot = gamma (phi / s) c with
// c = t x t_des, s = |c|, phi = atan2(s, t . t_des). An approximate derivative
// would make -J^T r a poor descent direction at large angles.
inline void task_jacobian(const double* pt, const double* jpt, int nj, const Vec3& td, double gamma,
                   double* jr) {
  const Vec3 t(pt[3], pt[4], pt[5]);
  const Vec3 c = t.cross(td);
  const double s = c.norm(), co = t.dot(td);
  const double phi = std::atan2(s, co);
  const bool small = s < 1e-8;
  const double ratio = small ? (co > 0 ? 1.0 : phi / std::max(s, 1e-300)) : phi / s;
  for (int j = 0; j < nj; ++j) {
    for (int k = 0; k < 3; ++k) jr[k * nj + j] = jpt[k * nj + j];
    const Vec3 dt(jpt[3 * nj + j], jpt[4 * nj + j], jpt[5 * nj + j]);
    const Vec3 dc = dt.cross(td);
    Vec3 dr = ratio * dc;
    if (!small) {
      const double ds = c.dot(dc) / s;
      const double dphi = (co * ds - s * td.dot(dt)) / (s * s + co * co);
      dr += ((dphi * s - phi * ds) / (s * s)) * c;
    }
    for (int k = 0; k < 3; ++k) jr[(3 + k) * nj + j] = gamma * dr[k];
  }
}

inline double cost_of(const double* r) {
  double c = 0.0;
  for (int k = 0; k < 6; ++k) c += r[k] * r[k];
  return 0.5 * c;
}

}  // namespace ctrkit::detail
