#include "ctrkit/control/safety.hpp"

#include <algorithm>
#include <cmath>

#include "ctrkit/control/safety_flags.hpp"

namespace ctrkit::control {

bool plausible_command(const double* p, const double* t, double max_distance) noexcept {
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(p[k]) || !std::isfinite(t[k])) return false;
  const Vec3 pos(p[0], p[1], p[2]), tan(t[0], t[1], t[2]);
  return tan.norm() > 1e-9 && pos.norm() <= max_distance;
}

std::uint32_t rate_limit(const Vec3& cur, const Vec3& cur_t, double max_step, double max_angle, Vec3& want,
                         Vec3& want_t) noexcept {
  std::uint32_t flags = kSafetyOk;
  const Vec3 step = want - cur;
  const double len = step.norm();
  if (len > max_step) {
    want = cur + step * (max_step / len);
    flags |= kSafetyRateLimited;
  }
  const Vec3 axis = cur_t.cross(want_t);
  const double ang = std::atan2(axis.norm(), cur_t.dot(want_t));
  if (ang > max_angle && ang > 1e-12) {
    // Antiparallel tangents have no unique axis: turn about any perpendicular.
    const Vec3 ax = axis.norm() > 1e-12 ? Vec3(axis.normalized()) : Vec3(cur_t.unitOrthogonal());
    want_t = Eigen::AngleAxisd(max_angle, ax) * cur_t;
    flags |= kSafetyRateLimited;
  }
  return flags;
}

bool feedback_force(const Vec3& slave, const Vec3& master, double gain, double limit, Vec3& force) noexcept {
  force.setZero();
  if (!slave.allFinite() || !master.allFinite() || !std::isfinite(gain) || !std::isfinite(limit)) return false;
  // The difference of two finite vectors can overflow; scale it first so that
  // neither the difference nor its norm does (1e307 - (-1e307) is infinite).
  const Vec3 half = 0.5 * slave - 0.5 * master;
  const double m = half.cwiseAbs().maxCoeff();
  if (m == 0.0) return true;
  const Vec3 unit = half / m;  // largest component +-1: its norm is in [1, sqrt 3]
  const double n = unit.norm();
  // |gain * (slave - master)| = gain * 2 m n; compare without overflow.
  if (gain * n * 2.0 <= limit / m) {
    force = (gain * 2.0 * m) * unit;
  } else {
    force = (limit / n) * unit;
  }
  return force.allFinite();
}

bool wall_force(const Vec3& slave, const Vec3& master, const Vec3& normal, double c, double clearance, double range,
                double stiffness, double limit, Vec3& force) noexcept {
  force.setZero();
  if (!slave.allFinite() || !master.allFinite() || !normal.allFinite() || !std::isfinite(c) ||
      !std::isfinite(clearance) || !std::isfinite(range) || !std::isfinite(stiffness) || !std::isfinite(limit))
    return false;
  const double len = normal.norm();
  if (!(len > 0.0) || !(range > 0.0)) return true;
  const Vec3 n = normal / len;
  const double w = std::min(std::max(1.0 - (c - clearance) / range, 0.0), 1.0);
  // The push into the wall, with the difference halved first as feedback_force does
  // (finite for any finite input).
  const double depth = 0.5 * slave.dot(n) - 0.5 * master.dot(n);
  if (!(w > 0.0) || !(depth > 0.0) || !std::isfinite(depth)) return true;
  const double magnitude = stiffness * w <= 0.5 * limit / depth ? 2.0 * stiffness * w * depth : limit;
  force = magnitude * n;
  return force.allFinite();
}

}  // namespace ctrkit::control
