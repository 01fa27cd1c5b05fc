// One backbone step of the integrators (shared by the unloaded tip solve and the
// loaded solver): the fourth-order Magnus step on SE(3) and the closed-form helix
// of a segment with one curved tube and no load.
#pragma once

#include "ctrkit/lie_group.hpp"

namespace ctrkit {

/// Backbone step for the body twist xi(s) = (omega = (ub, 0), v = e_z) over a step
/// of length h, with omega given at the step's start (a), middle (m) and end (b):
/// fourth-order Magnus, Omega = h/6 (xi_a + 4 xi_m + xi_b) + h^2/12 [xi_a, xi_b].
/// The twist Omega = (w, v); the step is exp(Omega).
inline void magnus_twist(const double ua[2], const double um[2], const double ub[2], double h,
                         Vec3& w, Vec3& v) {
  const double w6 = h / 6.0, c12 = h * h / 12.0;
  w = Vec3(w6 * (ua[0] + 4.0 * um[0] + ub[0]), w6 * (ua[1] + 4.0 * um[1] + ub[1]),
           c12 * (ua[0] * ub[1] - ua[1] * ub[0]));
  v = Vec3(c12 * (ua[1] - ub[1]), -c12 * (ua[0] - ub[0]), h);
}

/// Change of magnus_twist for changes of the curvatures (dua, dum, dub) and of h.
inline void magnus_twist_variation(const double ua[2], const double um[2], const double ub[2],
                                   double h, const double dua[2], const double dum[2],
                                   const double dub[2], double dh, Vec3& dw, Vec3& dv) {
  const double w6 = h / 6.0, c12 = h * h / 12.0, dw6 = dh / 6.0, dc12 = h * dh / 6.0;
  dw = Vec3(w6 * (dua[0] + 4.0 * dum[0] + dub[0]) + dw6 * (ua[0] + 4.0 * um[0] + ub[0]),
            w6 * (dua[1] + 4.0 * dum[1] + dub[1]) + dw6 * (ua[1] + 4.0 * um[1] + ub[1]),
            c12 * (dua[0] * ub[1] + ua[0] * dub[1] - dua[1] * ub[0] - ua[1] * dub[0]) +
                dc12 * (ua[0] * ub[1] - ua[1] * ub[0]));
  dv = Vec3(c12 * (dua[1] - dub[1]) + dc12 * (ua[1] - ub[1]),
            -c12 * (dua[0] - dub[0]) - dc12 * (ua[0] - ub[0]), dh);
}

inline Transform magnus_step(const double ua[2], const double um[2], const double ub[2],
                             double h) {
  Vec3 w, v;
  magnus_twist(ua, um, ub, h, w, v);
  return exp_se3(w, v);
}

/// A twist (omega, v) of se(3) and its Lie bracket, the commutator of the 4 x 4
/// matrices: [x, y] = (wx x wy, wx x vy - wy x vx).
struct Twist {
  Vec3 w, v;
};
inline Twist bracket(const Twist& x, const Twist& y) {
  return {x.w.cross(y.w), x.w.cross(y.v) - y.w.cross(x.v)};
}
inline Twist operator+(const Twist& x, const Twist& y) { return {x.w + y.w, x.v + y.v}; }
inline Twist operator*(double a, const Twist& x) { return {a * x.w, a * x.v}; }

/// Nodes of the sixth-order Magnus step: Gauss-Legendre on [0, 1].
inline constexpr double kGauss3Node[3] = {0.5 - 0.3872983346207416885, 0.5, 0.5 + 0.3872983346207416885};

/// Sixth-order Magnus step for g' = g xi, xi = (omega = (u, 0), v = e_z), over a
/// step of length h, with the curvature u given at the three Gauss nodes
/// kGauss3Node (in the direction of the step). The method of Blanes, Casas, Oteo
/// and Ros (Phys. Rep. 470, 2009, sec. 4) for Y' = A Y, applied as
/// Omega[A] = -Omega_left[-A]: for a product on the right the single commutators
/// change sign and the double ones do not.
inline void magnus6_twist(const double u1[2], const double u2[2], const double u3[2], double h,
                          Vec3& w, Vec3& v) {
  const Vec3 ez(0.0, 0.0, 1.0);
  const Twist a1{Vec3(-h * u2[0], -h * u2[1], 0.0), -h * ez};
  const double c2 = -h * 1.2909944487358056284;  // -sqrt(15) h / 3
  const Twist a2{Vec3(c2 * (u3[0] - u1[0]), c2 * (u3[1] - u1[1]), 0.0), Vec3::Zero()};
  const double c3 = -h * 10.0 / 3.0;
  const Twist a3{Vec3(c3 * (u3[0] - 2.0 * u2[0] + u1[0]), c3 * (u3[1] - 2.0 * u2[1] + u1[1]), 0.0),
                 Vec3::Zero()};
  const Twist k1 = bracket(a1, a2);
  const Twist k2 = (-1.0 / 60.0) * bracket(a1, 2.0 * a3 + k1);
  const Twist left = a1 + (1.0 / 12.0) * a3 + (1.0 / 240.0) * bracket((-20.0) * a1 + (-1.0) * a3 + k1, a2 + k2);
  w = -left.w;
  v = -left.v;
}

/// Closed-form backbone of a segment with one curved tube, whose angle rotates at
/// the constant rate tau = m / k_z: in that tube's material frame the twist is
/// constant, (omega = (0, kappa_b, tau), v = e_z). Angles at the segment's ends.
inline Transform helix_segment(double kappa_b, double tau, double theta_a, double theta_b,
                               double len) {
  return rot_z_transform(theta_a) * exp_se3(Vec3(0.0, kappa_b * len, tau * len),
                                            Vec3(0.0, 0.0, len)) *
         rot_z_transform(-theta_b);
}

}  // namespace ctrkit
