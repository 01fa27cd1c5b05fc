// Robots for the C++ tests: the shipped robot files, and small ones built in code
// for closed-form checks.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ctrkit/lie_group.hpp"
#include "ctrkit/robot.hpp"
#include "ctrkit/robot_file.hpp"

namespace ctrkit::testing {

inline Section section(double length, double radius, double ei, double nu = 0.3) {
  Section s;
  s.length = length;
  s.curvature = radius > 0.0 ? 1.0 / radius : 0.0;
  s.bending_stiffness = ei;
  s.torsional_stiffness = ei / (1.0 + nu);
  return s;
}

inline Tube tube(std::vector<Section> sections, double od = 0.0, double id = 0.0) {
  Tube t;
  t.sections = std::move(sections);
  t.outer_diameter = od;
  t.inner_diameter = id;
  return t;
}

inline TranslationJoint translation(std::vector<int> tubes, bool relative, double lo, double hi) {
  TranslationJoint j;
  j.tubes = std::move(tubes);
  j.relative_to_tube1 = relative;
  j.lower = lo;
  j.upper = hi;
  return j;
}

/// A shipped robot file (python/ctrkit/robots/NAME.yaml), read by the library's
/// own reader: the tests use the same robots as the Python package and the users.
inline RobotDescription shipped_robot(const std::string& name) {
  return load_robot_file(std::string(CTRKIT_ROBOTS_DIR) + "/" + name + ".yaml").description;
}

/// Paper Table 1 as MODEL.md reads it: q = (theta1, theta2, theta3, l1, l3).
inline RobotDescription dupont2010_description() { return shipped_robot("dupont2010"); }
inline Robot dupont2010() { return Robot(dupont2010_description()); }

/// Four NiTi tubes, the built-in niti4: q = (theta1..4, l1, l2, l3, l4).
inline Robot niti4() { return Robot(shipped_robot("niti4")); }

/// Two NiTi tubes curved along their whole length, the built-in twotube: q = (theta1, theta2, l1, l2).
inline Robot twotube() { return Robot(shipped_robot("twotube")); }

/// One curved tube of radius r and length L; q = (theta1, l1).
inline Robot single_arc(double length = 0.1, double radius = 0.2) {
  RobotDescription d;
  d.tubes = {tube({section(length, radius, 1.0)})};
  d.translations = {translation({0}, false, 0.0, 0.05)};
  return Robot(d);
}

/// Two fully curved tubes with no translation joints; q = (theta1, theta2).
inline Robot two_arcs(double l1, double r1, double k1, double l2, double r2, double k2,
                      double gj_scale = 1.0) {
  RobotDescription d;
  Section a = section(l1, r1, k1), b = section(l2, r2, k2);
  a.torsional_stiffness *= gj_scale;
  b.torsional_stiffness *= gj_scale;
  d.tubes = {tube({a}), tube({b})};
  return Robot(d);
}

/// The middle of every translation range (rotations 0), projected onto the
/// coupled limits: a home every test and benchmark can start from.
inline std::vector<double> home_joints(const Robot& r) {
  const int n = r.num_tubes(), nj = r.num_joints();
  std::vector<double> q(static_cast<size_t>(nj), 0.0);
  for (int j = n; j < nj; ++j) {
    const TranslationJoint& t = r.description().translations[static_cast<size_t>(j - n)];
    q[static_cast<size_t>(j)] = 0.5 * (t.lower + t.upper);
  }
  r.project_joints(q.data());
  return q;
}

/// Joints uniform in the rotations (-pi, pi) and the translation limits, projected
/// onto the coupled limits.
inline std::vector<double> random_feasible_joints(const Robot& r, std::mt19937& rng) {
  const int n = r.num_tubes(), nj = r.num_joints();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> q(static_cast<size_t>(nj));
  for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = 3.14159265358979323846 * (2.0 * u(rng) - 1.0);
  for (int j = n; j < nj; ++j) {
    const TranslationJoint& t = r.description().translations[static_cast<size_t>(j - n)];
    q[static_cast<size_t>(j)] = t.lower + (t.upper - t.lower) * u(rng);
  }
  r.project_joints(q.data());
  return q;
}

/// A robot's description without its coupled limits (a reference that may go where
/// the robot may not).
inline Robot without_coupled_limits(const Robot& r) {
  RobotDescription d = r.description();
  d.coupled = CoupledLimits{};
  return Robot(d);
}

/// niti6's joints with tube 2's carriage 10 mm from tube 1's (the robot requires
/// 20 mm): their exact tip is a target the robot can reach only beyond its coupled
/// limits (or, by redundancy, another way).
inline constexpr double kNiti6BeyondSpacing[6] = {0.2, 0.5, -1.0, -0.150, -0.160, -0.190};

/// Angle between two directions, rad (accurate near 0, unlike acos of the dot).
inline double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

}  // namespace ctrkit::testing
