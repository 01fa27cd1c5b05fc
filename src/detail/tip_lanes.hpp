// Tip passes of several configurations at once, one per SIMD lane (tip_lanes.cpp).
//
// Configurations can share a pass when their segment tables have the same
// structure: the same tubes and sections segment by segment, so that every lane
// runs the same operations on its own numbers. Only the segments' lengths, their
// step counts and the angles differ between lanes. A lane whose segment has fewer
// steps than another's holds its state while the others finish, so each lane
// follows the discretisation of the one-configuration pass (tip_ivp.cpp) and
// agrees with it to rounding, whatever the other lanes hold.
#pragma once

#include "ctrkit/lie_group.hpp"
#include "ctrkit/segments.hpp"

namespace ctrkit::detail {

/// Configurations per lockstep pass: one AVX-512 register of doubles (two AVX2
/// registers, four SSE2 ones on machines without it).
inline constexpr int kTipLanes = 8;

/// True when the lockstep pass covers this table: every numerically integrated
/// segment is of order 4 (the order-6 steps are not written in lanes).
bool lanes_support(const SegmentTable& table);

/// True when two tables can share a lockstep pass (same structure, see above).
bool same_lane_structure(const SegmentTable& a, const SegmentTable& b);

struct TipLanesInput {
  int lanes = 0;                             ///< 1..kTipLanes
  const SegmentTable* table[kTipLanes] = {};  ///< all of one structure, each lanes_support()
  const double* psi[kTipLanes] = {};          ///< num_tubes distal angles each
};

struct TipLanesOutput {
  double proximal[kTipLanes][kMaxTubes];  ///< theta_i at each tube's proximal end
  /// With variations: TipSolution::dproximal of each lane.
  double dproximal[kTipLanes][kMaxTubes][kMaxTubes];
  Transform tip[kTipLanes];  ///< TipSolution::tip of each lane
};

/// The shape pass (kTipShape) of every lane, with `variations` also
/// kTipSensitivity (d proximal / d psi). Allocates nothing.
void solve_tip_lanes(const TipLanesInput& in, int num_tubes, bool variations, TipLanesOutput& out);

}  // namespace ctrkit::detail
