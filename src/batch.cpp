#include "ctrkit/batch.hpp"

#include "ctrkit/stability.hpp"
#include "detail/tip_lanes.hpp"

namespace ctrkit {
namespace {

// Row r of the tip outputs (each may be null): position (3), rotation (9, row-major),
// twist (n).
void put_tip(const Transform& tip, const double* twist, int n, std::size_t r, double* position, double* rotation,
             double* twists) {
  if (position != nullptr)
    for (int k = 0; k < 3; ++k) position[3 * r + k] = tip.p[k];
  if (rotation != nullptr)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) rotation[9 * r + 3 * a + b] = tip.R(a, b);
  if (twists != nullptr)
    for (int i = 0; i < n; ++i) twists[r * n + i] = twist[i];
}

}  // namespace

void fk_rows(const Robot& robot, const FKSettings& settings, const double* q, std::size_t rows, bool warm_start,
             int threads, const FKRowsOutput& out) {
  const int n = robot.num_tubes(), nj = robot.num_joints();
  parallel_rows(rows, warm_start ? 1 : threads, [&](std::size_t begin, std::size_t end) {
    ForwardKinematics fk(robot, settings);
    for (std::size_t r = begin; r < end; ++r) {
      const FKResult& res = fk.solve(q + r * nj, warm_start && r > begin ? fk.last().twist : nullptr);
      put_tip(res.tip, res.twist, n, r, out.position, out.rotation, out.twist);
      if (out.residual != nullptr) out.residual[r] = res.residual;
      if (out.converged != nullptr) out.converged[r] = res.converged;
      if (out.iterations != nullptr) out.iterations[r] = res.iterations;
      if (out.stability != nullptr) out.stability[r] = res.stability;
      if (out.stable != nullptr) out.stable[r] = res.stable;
      if (out.status != nullptr) out.status[r] = static_cast<int>(res.status);
      if (out.stable_branches != nullptr) out.stable_branches[r] = res.stable_branches;
    }
  });
}

void loaded_fk_rows(const Robot& robot, const LoadedFKSettings& settings, const double* q, const TipWrench* loads,
                    std::size_t rows, bool warm_start, int threads, const LoadedFKRowsOutput& out) {
  const int n = robot.num_tubes(), nj = robot.num_joints();
  const unsigned what = (out.joint_jacobian != nullptr ? kJointJacobian : 0u) |
                        (out.compliance != nullptr ? kCompliance : 0u) | (out.stability != nullptr ? kStability : 0u);
  parallel_rows(rows, warm_start ? 1 : threads, [&](std::size_t begin, std::size_t end) {
    LoadedForwardKinematics fk(robot, settings);
    LoadedDerivatives der;
    for (std::size_t r = begin; r < end; ++r) {
      const LoadedFKResult& res = fk.solve(q + r * nj, loads[r], warm_start && r > begin ? &fk.last() : nullptr);
      put_tip(res.tip, res.twist, n, r, out.position, out.rotation, out.twist);
      if (out.residual != nullptr) out.residual[r] = res.residual;
      if (out.base_moment != nullptr)
        for (int k = 0; k < 3; ++k) out.base_moment[3 * r + k] = res.base_moment[k];
      if (out.converged != nullptr) out.converged[r] = res.converged;
      if (out.iterations != nullptr) out.iterations[r] = res.iterations;
      if (out.load_levels != nullptr) out.load_levels[r] = res.load_levels;
      if (out.max_strain != nullptr) out.max_strain[r] = res.max_strain;
      if (out.overstrained != nullptr) out.overstrained[r] = res.overstrained;
      if (what == 0) continue;
      fk.derivatives(what, der);
      if (out.joint_jacobian != nullptr)
        for (int k = 0; k < 6 * nj; ++k) out.joint_jacobian[r * 6 * nj + k] = der.joint_jacobian[k];
      if (out.compliance != nullptr)
        for (int k = 0; k < 36; ++k) out.compliance[r * 36 + k] = der.compliance[k];
      if (out.stability != nullptr) out.stability[r] = der.stability;
    }
  });
}

void stability_rows(const Robot& robot, const IntegrationSettings& settings, const double* q, const double* psi,
                    std::size_t rows, int threads, const StabilityRowsOutput& out) {
  const int n = robot.num_tubes(), nj = robot.num_joints(), u = n - 1;
  // The passes in SIMD lanes (detail/tip_lanes.hpp); each row as stability_measure gives it.
  struct Sink final : detail::TipRowSink {
    Sink(int n, const StabilityRowsOutput& out) : n(n), out(out) {}
    void row(long r, const TipSolution& sol) override {
      const StabilityMeasure m = stability_measure(sol);
      if (out.alpha != nullptr)
        for (int i = 1; i < n; ++i) out.alpha[r * (n - 1) + i - 1] = sol.alpha[i];
      if (out.stability != nullptr) out.stability[r] = m.value;
      if (out.arc_length != nullptr) out.arc_length[r] = m.arc_length;
    }
    int n;
    const StabilityRowsOutput& out;
  };
  parallel_rows(rows, threads, [&](std::size_t begin, std::size_t end) {
    Sink sink(n, out);
    detail::TipLaneBatch batch(robot, settings, kTipStability, sink);
    TubePlacement place;
    double full[kMaxTubes] = {};
    for (std::size_t r = begin; r < end; ++r) {
      robot.place(q + r * nj, place);
      for (int i = 1; i < n; ++i) full[i] = psi[r * u + i - 1];
      batch.add(static_cast<long>(r), place.offset, full);
    }
    batch.finish();
  });
}

}  // namespace ctrkit
