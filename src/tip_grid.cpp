#include "ctrkit/tip_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "ctrkit/parallel_rows.hpp"
#include "detail/tip_lanes.hpp"

#include <Eigen/LU>

namespace ctrkit {
namespace {

// Row r of the outputs; `sol` carries dproximal when out.det is wanted.
void put_row(long r, int n, const double* proximal, const Transform& tip, const TipSolution& sol,
             const TipGridOutput& out) {
  const int u = n - 1;
  if (out.det != nullptr) out.det[r] = u > 0 ? angle_map_jacobian(sol, n).partialPivLu().determinant() : 1.0;
  for (int i = 1; i < n; ++i) out.alpha[r * u + i - 1] = proximal[i] - proximal[0];
  const Vec3 t = tip.R.col(2);
  for (int k = 0; k < 3; ++k) {
    out.tip[r * 6 + k] = tip.p[k];
    out.tip[r * 6 + 3 + k] = t[k];
  }
  if (out.rotation != nullptr)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) out.rotation[r * 9 + 3 * a + b] = tip.R(a, b);
}

// One thread's rows of a grid, solved kTipLanes at a time: each row's
// segment table goes to a group of tables of its structure, and a full group is
// one lockstep pass (detail/tip_lanes.hpp). Rows with the translations of the row
// before share its table (a fit's slices: every row of a slice). A row's result
// depends only on the row, whichever group it lands in.
class LaneGroups {
 public:
  LaneGroups(const Robot& robot, const IntegrationSettings& settings, const TipGridOutput& out)
      : robot_(robot), settings_(settings), out_(out), fallback_(robot, settings),
        outputs_(kTipShape | (out.det != nullptr ? kTipSensitivity : 0u)) {
    tables_.reserve(kTables);  // never more: the groups point into it
  }

  void add(long row, const double* translations, const double* psi) {
    const int n = robot_.num_tubes(), nf = robot_.num_free_translations();
    bool same = last_ >= 0;
    for (int j = 0; j < nf && same; ++j) same = last_translations_[j] == translations[j];
    if (!same) {
      const int t = free_table();
      double offset[kMaxTubes];
      robot_.reduced_offsets(translations, offset);
      tables_[static_cast<std::size_t>(t)].build(offset, settings_);
      last_ = t;
      for (int j = 0; j < nf; ++j) last_translations_[j] = translations[j];
    }
    const SegmentTable& table = tables_[static_cast<std::size_t>(last_)];
    if (!detail::lanes_support(table)) {
      fallback_.set_free_translations(translations);
      fallback_.solve(psi, outputs_, sol_);
      put_row(row, n, sol_.proximal, sol_.tip, sol_, out_);
      return;
    }
    Group* group = nullptr;
    for (Group& g : groups_)
      if (g.lanes > 0 && detail::same_lane_structure(tables_[static_cast<std::size_t>(g.table[0])], table)) {
        group = &g;
        break;
      }
    if (group == nullptr) {
      for (Group& g : groups_)
        if (g.lanes == 0) group = &g;
      if (group == nullptr) {
        // Every group holds another structure: the fullest goes now.
        group = &groups_[0];
        for (Group& g : groups_)
          if (g.lanes > group->lanes) group = &g;
        run(*group);
      }
    }
    const int l = group->lanes++;
    group->table[l] = last_;
    ++refs_[last_];
    group->row[l] = row;
    for (int i = 0; i < n; ++i) group->psi[l][i] = psi[i];
    if (group->lanes == detail::kTipLanes) run(*group);
  }

  void finish() {
    for (Group& g : groups_)
      if (g.lanes > 0) run(g);
  }

 private:
  static constexpr int kGroups = 4;
  // Every lane of every group can hold its own table, and one more is the last row's.
  static constexpr int kTables = kGroups * detail::kTipLanes + 2;

  struct Group {
    int lanes = 0;
    int table[detail::kTipLanes];
    long row[detail::kTipLanes];
    double psi[detail::kTipLanes][kMaxTubes];
  };

  // A table no lane and no next row can use (made on first need: a short batch
  // makes one or two).
  int free_table() {
    const int made = static_cast<int>(tables_.size());
    for (int t = 0; t < made; ++t)
      if (refs_[t] == 0 && t != last_) return t;
    tables_.emplace_back(robot_);  // made < kTables: at most kTables - 1 are in use
    return made;
  }

  void run(Group& g) {
    detail::TipLanesInput in;
    in.lanes = g.lanes;
    for (int l = 0; l < g.lanes; ++l) {
      in.table[l] = &tables_[static_cast<std::size_t>(g.table[l])];
      in.psi[l] = g.psi[l];
    }
    const int n = robot_.num_tubes();
    const bool variations = outputs_ & kTipSensitivity;
    detail::solve_tip_lanes(in, n, variations, result_);
    for (int l = 0; l < g.lanes; ++l) {
      if (variations)
        for (int i = 0; i < n; ++i)
          for (int col = 0; col < n; ++col) sol_.dproximal[i][col] = result_.dproximal[l][i][col];
      put_row(g.row[l], n, result_.proximal[l], result_.tip[l], sol_, out_);
      --refs_[g.table[l]];
    }
    g.lanes = 0;
  }

  const Robot& robot_;
  const IntegrationSettings& settings_;
  const TipGridOutput& out_;
  TipSolver fallback_;
  const unsigned outputs_;
  TipSolution sol_;  // the fallback's solution, and the lanes' variations for the determinant
  std::vector<SegmentTable> tables_;
  int refs_[kTables] = {};
  int last_ = -1;
  double last_translations_[kMaxTubes] = {};
  Group groups_[kGroups];
  detail::TipLanesOutput result_;
};

}  // namespace

void solve_tip_grid(const Robot& robot, const IntegrationSettings& settings, const double* psi,
                    const double* translations, long rows, int threads, const TipGridOutput& out) {
  const int n = robot.num_tubes(), nf = robot.num_free_translations(), u = n - 1;
  parallel_rows(static_cast<std::size_t>(std::max(rows, 0L)), threads, [&](std::size_t first, std::size_t last) {
    const long begin = static_cast<long>(first), end = static_cast<long>(last);
    double full[kMaxTubes] = {};
    LaneGroups groups(robot, settings, out);
    for (long r = begin; r < end; ++r) {
      for (int i = 1; i < n; ++i) full[i] = psi[r * u + i - 1];
      groups.add(r, translations + r * nf, full);
    }
    groups.finish();
  });
}

}  // namespace ctrkit
