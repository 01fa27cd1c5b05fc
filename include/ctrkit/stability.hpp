// Elastic stability of an unloaded solution: the Jacobi (conjugate-point) test
// (Gilbert, Hendrick, Webster, "Elastic stability of concentric tube robots: a
// stability measure and design test", IEEE T-RO 2016; Ha, Park, Dupont 2014 for the
// same test by shooting). docs/stability.md has the derivation.
//
// The torsion problem is the Euler-Lagrange system of the elastic energy with the
// angles fixed at each tube's proximal end (s = d_i) and free (zero moment) at its
// distal end. A solution is stable when the second variation of the energy is
// positive definite. The Jacobi fields are the variations of the solution with
// respect to the distal angles psi_1..n, integrated from the tips (where they start
// as the identity with zero moment: they meet the free-end conditions) toward the
// proximal ends, by the same RK4 steps as the solution (the exact derivative of the
// discrete map). With
//
//   X(s) = d( theta_i(max(s, d_i)) )_i / d(psi_1..n)      (X(s_max) = I),
//
// the rows of the tubes whose proximal end lies above s frozen at their proximal
// values, the second variation of the problem clamped at s is positive definite
// until det X first vanishes (a conjugate point). So the solution is stable iff
// det X(s) > 0 for every s in [lowest proximal end, tip]. The measure is
//
//   stability = min over s of det X(s)                (<= 1; 1: no torsional coupling),
//
// dimensionless (an angle per angle), equal to det(d alpha / d psi) of the shooting
// map at the base when the minimum is there, > 0 stable, 0 exactly at a fold of the
// tip map (where a quasi-static rotation snaps), < 0 on an unstable branch.
// Turning every distal angle together turns every angle (X(s) 1 = 1), so det X is
// the determinant of the reduced (n-1) x (n-1) matrix d(theta_i - theta_1)/d(psi_k).
// The loaded solver (loaded_kinematics.hpp, kStability) carries the same matrix
// with the backbone orientation added; at zero load both agree (tested).
#pragma once

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

struct StabilityMeasure {
  /// min over s of det X(s); > 0 stable.
  double value = 1.0;
  /// Arc length of the minimum, m (the lowest proximal end when the shooting map
  /// itself is nearly singular; inside the robot for a conjugate point there).
  double arc_length = 0.0;
  bool stable() const { return value > 0.0; }
};

/// The measure at distal angles psi (num_tubes values, only differences matter)
/// for the tip solver's current offsets: one tip pass with the Jacobi fields.
/// `work` receives the pass (its alpha are the input angles this psi solves).
/// Allocates nothing: fit for a control loop or an IK constraint.
StabilityMeasure stability_measure(const TipSolver& tips, const double* psi, TipSolution& work);

/// The measure a pass with kTipStability computed.
inline StabilityMeasure stability_measure(const TipSolution& solution) {
  StabilityMeasure m;
  m.value = solution.stability;
  m.arc_length = solution.stability_s;
  return m;
}

/// The measure of the last solution of `fk` (its FKResult carries it too).
inline StabilityMeasure stability_measure(const ForwardKinematics& fk) {
  StabilityMeasure m;
  m.value = fk.last().stability;
  m.arc_length = fk.last().stability_s;
  return m;
}

}  // namespace ctrkit
