// Robots built in code for the C++ tests (the Python tests use the YAML files).
#pragma once

#include <cmath>
#include <vector>

#include "ctrkit/robot.hpp"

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

/// Paper Table 1 as MODEL.md reads it: q = (theta1, theta2, theta3, l1, l3).
inline RobotDescription dupont2010_description() {
  RobotDescription d;
  d.name = "dupont2010";
  d.tubes = {tube({section(0.150, 0.242, 1.0)}, 2.77e-3, 2.55e-3),
             tube({section(0.018, 0.0, 1.53), section(0.150, 0.260, 1.53)}, 2.41e-3, 1.97e-3),
             tube({section(0.186, 0.0, 0.21), section(0.057, 0.035, 0.07)}, 1.85e-3, 1.65e-3)};
  d.translations = {translation({0, 1}, false, 0.0, 0.050),
                    translation({2}, true, -0.075, -0.018)};
  d.ik_gamma = 0.18 / M_PI;
  return d;
}
inline Robot dupont2010() { return Robot(dupont2010_description()); }

/// Four NiTi tubes, the built-in niti4: q = (theta1..4, l1, l2, l3, l4).
inline Robot niti4() {
  auto ei = [](double od, double id) { return 60e9 * M_PI * (std::pow(od, 4) - std::pow(id, 4)) / 64; };
  const double e1 = ei(2.8e-3, 2.4e-3), e2 = ei(2.2e-3, 1.9e-3), e3 = ei(1.6e-3, 1.3e-3),
               e4 = ei(1.0e-3, 0.75e-3);
  RobotDescription d;
  d.name = "niti4";
  d.tubes = {tube({section(0.100, 0.0, e1), section(0.050, 0.250, e1)}),
             tube({section(0.150, 0.0, e2), section(0.040, 0.200, e2)}),
             tube({section(0.200, 0.0, e3), section(0.040, 0.150, e3)}),
             tube({section(0.240, 0.0, e4), section(0.035, 0.100, e4)})};
  d.translations = {translation({0}, false, 0.0, 0.050), translation({1}, true, -0.040, -0.010),
                    translation({2}, true, -0.075, -0.045), translation({3}, true, -0.100, -0.060)};
  return Robot(d);
}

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

}  // namespace ctrkit::testing
