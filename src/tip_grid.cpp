#include "ctrkit/tip_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "ctrkit/parallel_rows.hpp"
#include "detail/tip_lanes.hpp"

#include <Eigen/LU>

namespace ctrkit {
namespace {

// Writes each solved row into the grid's outputs.
struct GridSink final : detail::TipRowSink {
  GridSink(int n, const TipGridOutput& out) : n(n), out(out) {}
  void row(long r, const TipSolution& sol) override {
    const int u = n - 1;
    for (int i = 1; i < n; ++i) out.alpha[r * u + i - 1] = sol.alpha[i];
    const Vec3 t = sol.tip.R.col(2);
    for (int k = 0; k < 3; ++k) {
      out.tip[r * 6 + k] = sol.tip.p[k];
      out.tip[r * 6 + 3 + k] = t[k];
    }
    if (out.det != nullptr) out.det[r] = u > 0 ? angle_map_jacobian(sol, n).partialPivLu().determinant() : 1.0;
    if (out.rotation != nullptr)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) out.rotation[r * 9 + 3 * a + b] = sol.tip.R(a, b);
  }
  int n;
  const TipGridOutput& out;
};

}  // namespace

void solve_tip_grid(const Robot& robot, const IntegrationSettings& settings, const double* psi,
                    const double* translations, long rows, int threads, const TipGridOutput& out) {
  const int n = robot.num_tubes(), nf = robot.num_free_translations(), u = n - 1;
  const unsigned outputs = kTipShape | (out.det != nullptr ? kTipSensitivity : 0u);
  parallel_rows(static_cast<std::size_t>(std::max(rows, 0L)), threads, [&](std::size_t first, std::size_t last) {
    // The rows in SIMD lanes (detail/tip_lanes.hpp).
    GridSink sink(n, out);
    detail::TipLaneBatch batch(robot, settings, outputs, sink);
    double full[kMaxTubes] = {}, offset[kMaxTubes];
    for (long r = static_cast<long>(first); r < static_cast<long>(last); ++r) {
      for (int i = 1; i < n; ++i) full[i] = psi[r * u + i - 1];
      robot.reduced_offsets(translations + r * nf, offset);
      batch.add(r, offset, full);
    }
    batch.finish();
  });
}

}  // namespace ctrkit
