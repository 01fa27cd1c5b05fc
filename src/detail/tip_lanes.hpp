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

#include <string>
#include <vector>

#include "ctrkit/lie_group.hpp"
#include "ctrkit/segments.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit::detail {

/// Configurations per lockstep pass: one AVX-512 register of doubles (two AVX2
/// registers, four SSE2 ones on machines without it).
inline constexpr int kTipLanes = 8;

/// True when the lockstep pass covers this table: every numerically integrated
/// segment is of order 4 (the order-6 steps are not written in lanes).
bool lanes_support(const SegmentTable& table);

/// The builds of the lockstep pass this CPU runs, best first: "x86-64-v4",
/// "x86-64-v3", "baseline" (x86-64 Linux with GCC), or "portable" (the one build
/// of another compiler or target, or of -march with AVX-512).
std::vector<const char*> lane_variants();
/// The build solve_tip_lanes uses: the best, unless use_lane_variant chose another.
const char* lane_variant();
/// Makes solve_tip_lanes use `name` (one of lane_variants()); false if it is not
/// one. For the tests, which run the lanes in each build: call it from one thread
/// while no lane pass runs.
bool use_lane_variant(const std::string& name);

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
  Transform tip[kTipLanes];  ///< TipSolution::tip of each lane (with kTipShape)
  /// With kTipStability: TipSolution::stability and stability_s of each lane.
  double stability[kTipLanes], stability_s[kTipLanes];
};

/// The pass of every lane for `outputs` (TipOutput): kTipShape, kTipShape |
/// kTipSensitivity, or kTipStability (with the variations, without the shape).
/// Allocates nothing.
void solve_tip_lanes(const TipLanesInput& in, int num_tubes, unsigned outputs, TipLanesOutput& out);

/// Receives the rows a TipLaneBatch has solved.
struct TipRowSink {
  virtual ~TipRowSink() = default;
  /// Row `row`: proximal and alpha, and what the batch's outputs ask for (tip,
  /// dproximal, stability and stability_s).
  virtual void row(long row, const TipSolution& solution) = 0;
};

/// One thread's rows of tip passes, solved kTipLanes at a time. Each row's segment
/// table joins an open group of its structure (up to four are open); a full group
/// is one lockstep pass, and a row that matches no open group sends the fullest on
/// its way. A row at the offsets of the row before shares its table (every row of
/// a fit's slice or of a stability map's translation node). Rows whose table the
/// lanes do not cover take the single pass. A row's result depends only on the row,
/// whichever group it lands in; rows reach the sink out of order.
class TipLaneBatch {
 public:
  /// `outputs`: as solve_tip_lanes takes them.
  TipLaneBatch(const Robot& robot, const IntegrationSettings& settings, unsigned outputs, TipRowSink& sink);
  /// Queues row `row` at tube offsets `offset` (num_tubes values) with distal
  /// angles `psi` (num_tubes values, psi_1 = 0).
  void add(long row, const double* offset, const double* psi);
  /// Solves the rows still queued.
  void finish();

 private:
  static constexpr int kGroups = 4;
  // Every lane of every group can hold its own table, and one more is the last row's.
  static constexpr int kTables = kGroups * kTipLanes + 2;
  struct Group {
    int lanes = 0;
    int table[kTipLanes];
    long row[kTipLanes];
    double psi[kTipLanes][kMaxTubes];
  };
  int free_table();
  void run(Group& g);

  const Robot& robot_;
  const IntegrationSettings settings_;
  const unsigned outputs_;
  TipRowSink& sink_;
  TipSolver fallback_;
  TipSolution sol_;
  std::vector<SegmentTable> tables_;  // reserved for kTables: the groups point into it
  int refs_[kTables] = {};
  int last_ = -1;                  // the table of the last row's offsets
  bool last_in_lanes_ = false;     // lanes_support of that table
  double last_offset_[kMaxTubes] = {};
  Group groups_[kGroups];
  TipLanesOutput result_;
};

}  // namespace ctrkit::detail
