// The tip initial-value solve (paper III.A): given each tube's angle at its own
// distal end (psi_i) and zero torsional moment there, integrate from the tip back
// to the proximal ends in one pass. Output: the input angles, and the tip frame.
//
// Integrator: classical RK4 for the torsion state, and for the backbone a
// fourth-order Magnus step on SE(3) using the curvature at both ends of the step and
// at its middle (Simpson nodes; the middle angle comes from the cubic Hermite
// interpolant of the step). Segments without torsional coupling are solved in
// closed form (a helix). The backbone is accumulated backward as
// G(s) = g(s)^-1 g(s_max), so the pass needs no storage.
#pragma once

#include <vector>

#include "ctrkit/lie_group.hpp"
#include "ctrkit/torsion_rhs.hpp"
#include "ctrkit/segments.hpp"
#include "ctrkit/small_matrix.hpp"

namespace ctrkit {

/// What a tip solve computes beyond the proximal angles.
enum TipOutput : unsigned {
  kTipTorsionOnly = 0,
  kTipShape = 1u << 0,        ///< the tip frame
  kTipSensitivity = 1u << 1,  ///< d(theta_i(d_i)) / d(psi_k)
  /// The Jacobi (conjugate-point) stability measure along s (implies
  /// kTipSensitivity): TipSolution::stability, stability_s (stability.hpp).
  kTipStability = 1u << 2,
};

/// Samples of the Jacobi determinant (kTipStability) inside a segment whose angles
/// are linear in s (twisting only, or at most one curved tube): there the
/// determinant is a polynomial of degree <= n in s.
inline constexpr int kStabilitySamples = 8;

struct TipSolution {
  /// theta_i at each tube's proximal end (s = d_i), for the given psi.
  double proximal[kMaxTubes];
  /// Input angles alpha_i(0) = theta_i(d_i) - theta_1(0); alpha[0] = 0.
  double alpha[kMaxTubes];
  /// d proximal[i] / d psi[k] (with kTipSensitivity).
  double dproximal[kMaxTubes][kMaxTubes];
  /// Tip frame in the reduced base frame (theta_1(0) = l_1 = 0): the material
  /// frame of the tip tube; its z axis is the tip tangent (with kTipShape).
  Transform tip;
  /// Bishop frame at the tip before removing the rigid rotation (with kTipShape).
  Transform bishop_tip;
  /// With kTipStability: min over s of det X(s), X(s) the Jacobi matrix
  /// d(theta_1..n at max(s, d_i)) / d(psi_1..n) (X = I at the tip); > 0 means no
  /// conjugate point on the whole robot (stable). See stability.hpp.
  double stability = 1.0;
  /// Arc length of that minimum, m (with kTipStability).
  double stability_s = 0.0;
};

/// d alpha_i(0) / d psi_k for i, k = 2..n (psi_1 fixed): the Jacobian of the map
/// from tip angles to input angles, from a solve with kTipSensitivity. Newton
/// shooting inverts it; where its determinant is <= 0 the map folds.
inline TubeMatrix angle_map_jacobian(const TipSolution& s, int num_tubes) {
  const int u = num_tubes - 1;
  TubeMatrix j(u, u);
  for (int r = 0; r < u; ++r)
    for (int c = 0; c < u; ++c) j(r, c) = s.dproximal[r + 1][c + 1] - s.dproximal[0][c + 1];
  return j;
}

/// Receives the backbone state at every segment boundary during a shaped pass
/// (used to sample the shape). `G` is g(s)^-1 g(s_max); `theta` is indexed by tube
/// and valid for the tubes present at s.
struct ShapeRecorder {
  virtual ~ShapeRecorder() = default;
  virtual void record(double s, const Transform& G, const double* theta) = 0;
  /// > 0: also record after every integration step of a coupled segment and every
  /// node_spacing() (m) inside a closed-form segment (nodes for interpolating the
  /// backbone between them: clearance.hpp).
  virtual double node_spacing() const { return 0.0; }
};

/// Reusable solver for one robot: owns the segment table and all work memory.
class TipSolver {
 public:
  explicit TipSolver(const Robot& robot, IntegrationSettings settings = {});

  const Robot& robot() const { return *robot_; }
  const IntegrationSettings& settings() const { return settings_; }
  /// Sets the tube offsets d_i (num_tubes values, d_1 = 0) and rebuilds the
  /// segments when they changed.
  void set_offsets(const double* offset);
  /// Sets offsets from the free translation values of the reduced model.
  void set_free_translations(const double* values);
  const SegmentTable& segments() const { return table_; }
  const double* offsets() const { return offset_; }

  /// One pass for tip angles psi (num_tubes values; only differences matter).
  void solve(const double* psi, unsigned outputs, TipSolution& out,
             ShapeRecorder* recorder = nullptr) const;

  /// The Jacobi test of the worst case of the second variation at the current
  /// offsets: every pair of curved tubes coupled as if at its most destabilising
  /// relative angle (the Hessian of the coupling energy bounded below, segment by
  /// segment). Returns min over s of det X(s) of those Jacobi fields. When it is
  /// > 0 the elastic energy is strictly convex for these translations whatever
  /// the rotations, so the torsion problem has exactly one solution and it is
  /// stable: no branch search is needed (docs/stability.md). For two tubes on one
  /// curved overlap it is > 0 exactly when lambda < pi / 2. Depends only on the
  /// offsets and allocates nothing.
  double convexity_measure() const;
  /// True when the torsion problem at the current offsets provably has exactly one
  /// solution, stable, whatever the rotations: first a closed-form energy bound
  /// (each tube's torsional stiffness against twice its coupling, weighted by the
  /// distance from its proximal end: a few operations a segment), then, when that
  /// bound is not enough, convexity_measure() > 1e-3 (room for the integrator's
  /// error). Allocates nothing.
  bool has_unique_solution() const;

  /// Rebuilds the segments with extra breaks (for shape sampling).
  void set_offsets_with_breaks(const double* offset, const double* breaks, int num_breaks);

 private:
  const Robot* robot_;
  IntegrationSettings settings_;
  SegmentTable table_;
  double offset_[kMaxTubes];
  bool built_ = false;
  bool has_extra_breaks_ = false;
};

}  // namespace ctrkit
