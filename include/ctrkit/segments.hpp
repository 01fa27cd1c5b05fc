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
};

/// Constant parameters of the tubes present on [s0, s1].
struct Segment {
  double s0 = 0.0, s1 = 0.0;
  /// Integration steps; 0 when the segment has a closed-form solution (s < 0, or
  /// at most one curved tube: no torsional coupling, the shape is a helix).
  int steps = 0;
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
