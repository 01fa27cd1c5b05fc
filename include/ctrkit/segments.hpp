// Arc-length segments with constant parameters.
//
// For one set of tube offsets the common centreline is cut at every section
// boundary, tube end and s = 0, so that each segment sees constant stiffness and
// precurvature. The integrators step inside a segment and never across a break.
#pragma once

#include <cstdint>
#include <vector>

#include "ctrkit/robot.hpp"

namespace ctrkit {

/// The coarsest steps IntegrationSettings may ask for (SegmentTable::build refuses more).
inline constexpr double kMaxIntegrationStep = 1.0;  ///< m
inline constexpr double kMaxIntegrationTurn = 2.0;  ///< rad

/// Step-size settings of the integrators.
///
/// Only segments where two or more curved tubes interact are integrated
/// numerically (the others have closed-form solutions and take one step). There a
/// step is at most `max_step` long and h * rate <= max_turn, where rate is the
/// largest of the bound sum_j |k_xy,j kappa_j| / sum_j k_xy,j on the backbone
/// curvature and the torsional frequencies sqrt(|d(dm_i/ds)/d theta_i| / k_z,i).
/// The second bound is scale-free: tighter or softer tubes get shorter steps.
struct IntegrationSettings {
  double max_step = 0.025;  ///< m
  double max_turn = 0.1;   ///< rad
  /// Order of the unloaded tip pass (tip_ivp.hpp): 4 (classical RK4 and a
  /// fourth-order Magnus step) or 6 (Butcher's sixth-order RK and the sixth-order
  /// Magnus step on Gauss nodes: about twice the work per step, for tight
  /// tolerances). The loaded solver is fourth order whatever this says.
  int order = 4;
  /// > 0: the requested worst-case tip position error, m. Each coupled segment
  /// of the unloaded pass then gets the order and the step count that meet it at
  /// the lower cost (IntegrationSettings::for_tolerance; `max_step`, `max_turn`
  /// and `order` are not used there); the loaded solver still steps by
  /// `max_step` and `max_turn`. 0: the steps and the order given.
  double tolerance = 0.0;

  /// Settings for a tip position error of at most `tolerance` (m, in [1e-12,
  /// 1e-3]). The step needed by each order comes from the error constants of
  /// kToleranceErrorConstant (error ~ C_p (h rate / 0.1 rad)^p, measured on the
  /// shipped robots, worst case, with a factor 2 of margin); a segment takes order
  /// 6 when it needs fewer than half the steps of order 4 (a step costs about
  /// twice as much).
  static IntegrationSettings for_tolerance(double tolerance) {
    IntegrationSettings s;
    s.tolerance = tolerance;
    return s;
  }
};

/// Worst-case tip error of one unit of step scale (max_step 25 mm, max_turn 0.1
/// rad) for order 4 and 6: error ~ C (scale)^order. Measured by
/// benchmarks/bench_tip_accuracy.cpp's robots (the worst: niti6 with 120/110/100
/// mm curved sections, 3.2e-8 and 1.3e-11 m), doubled.
inline constexpr double kToleranceErrorConstant4 = 6.4e-8;
inline constexpr double kToleranceErrorConstant6 = 2.6e-11;

/// Constant parameters of the tubes present on [s0, s1].
struct Segment {
  double s0 = 0.0, s1 = 0.0;
  /// Integration steps; 0 when the segment has a closed-form solution (s < 0, or
  /// at most one curved tube: no torsional coupling, the shape is a helix).
  int steps = 0;
  int order = 4;  ///< of the integration steps (IntegrationSettings::order, or chosen by its tolerance)
  bool bending = false;  ///< s0 >= 0: the tubes bend here (otherwise they only twist)
  int count = 0;         ///< number of tubes present
  int tube[kMaxTubes];   ///< their indices
  int curved = -1;       ///< with steps == 0 and one curved tube: its index, else -1
  double inv_kz[kMaxTubes];  ///< 1 / k_z per present tube (indexed like tube[])
  double kk[kMaxTubes];      ///< k_xy * kappa per present tube
  double kk_over_K[kMaxTubes];  ///< k_xy * kappa / sum(k_xy)
  /// The section of each present tube here (indexed like tube[]): its stiffness
  /// and precurvature, for solvers that need more than the sums above (loads).
  const Section* section[kMaxTubes];
  std::uint32_t distal_ends = 0;    ///< bit i: tube i's distal end is at s1
  std::uint32_t proximal_ends = 0;  ///< bit i: tube i's proximal end is at s0
};

/// The segments of one tube placement, from s_min (lowest proximal end) to
/// s_max (the tip). Capacity is reserved once per robot; rebuilding for new
/// offsets allocates nothing unless more extra breaks are requested than reserved.
class SegmentTable {
 public:
  /// Capacity for `extra_breaks` extra breaks is reserved too.
  explicit SegmentTable(const Robot& robot, int extra_breaks = 0);

  /// Rebuilds for offsets d (num_tubes values). `extra` adds breaks (e.g. where
  /// shape samples are wanted); they are clipped to [s_min, s_max].
  void build(const double* offset, const IntegrationSettings& settings,
             const double* extra = nullptr, int num_extra = 0);

  const std::vector<Segment>& segments() const { return segments_; }
  double s_min() const { return s_min_; }
  double s_max() const { return s_max_; }
  /// The tube whose distal end reaches furthest (the innermost one on a tie).
  int tip_tube() const { return tip_tube_; }
  /// Total integration steps (cost measure).
  int total_steps() const;

 private:
  const Robot* robot_;
  std::vector<double> breaks_;
  std::vector<Segment> segments_;
  double s_min_ = 0.0, s_max_ = 0.0;
  int tip_tube_ = 0;
};

}  // namespace ctrkit
