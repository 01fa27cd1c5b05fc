#include "ctrkit/forward_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

#include "ctrkit/small_matrix.hpp"

namespace ctrkit {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
// A Newton trial from a residual below this (rad) usually converges (quadratic
// convergence: the next residual is about its square): it computes the final
// pass's backbone and Jacobi fields as well, which the final pass would repeat.
constexpr double kLastTrialResidual = 1e-5;

}  // namespace

ForwardKinematics::ForwardKinematics(const Robot& robot, FKSettings settings)
    : settings_(settings), tips_(robot, settings.integration) {
  if (!(settings_.tolerance > 0.0 && settings_.tolerance < 1.0))
    throw InputError("FK tolerance must be in (0, 1) rad");
  if (settings_.max_iterations < 1 || settings_.max_iterations > 10000)
    throw InputError("FK max_iterations must be in [1, 10000]");
  if (!(settings_.fd_step > 0.0 && settings_.fd_step < 0.1))
    throw InputError("FK fd_step must be in (0, 0.1) rad");
}

// residual[k-1] = alpha_k(psi) - target_k for k = 1..n-1 (0-based tubes);
// jacobian[r][c] = d residual[r] / d psi[c+1] when non-null.
void ForwardKinematics::evaluate(const double* psi, double* residual, double* jacobian, bool final) {
  const int n = robot().num_tubes();
  const int u = n - 1;
  const bool variational = settings_.jacobian == JacobianMethod::kVariational;
  // The final pass's outputs include the variations, so they serve the Jacobian too.
  const unsigned outputs = final ? kTipShape | kTipStability
                                 : (jacobian != nullptr && variational ? kTipSensitivity : kTipTorsionOnly);
  tips_.solve(psi, outputs, sol_);
  ++last_.passes;
  final_ready_ = final;
  if (final)
    for (int i = 0; i < n; ++i) final_psi_[i] = psi[i];
  for (int k = 1; k < n; ++k) residual[k - 1] = sol_.alpha[k] - target_[k];
  if (jacobian == nullptr) return;
  if (variational) {
    const TubeMatrix j = angle_map_jacobian(sol_, n);
    for (int r = 0; r < u; ++r)
      for (int c = 0; c < u; ++c) jacobian[r * u + c] = j(r, c);
    return;
  }
  double shifted[kMaxTubes];
  TipSolution probe;
  for (int c = 0; c < u; ++c) {
    for (int i = 0; i < n; ++i) shifted[i] = psi[i];
    shifted[c + 1] += settings_.fd_step;
    tips_.solve(shifted, kTipTorsionOnly, probe);
    ++last_.passes;
    for (int r = 0; r < u; ++r)
      jacobian[r * u + c] = (probe.alpha[r + 1] - sol_.alpha[r + 1]) / settings_.fd_step;
  }
}

const char* to_string(FKStatus status) {
  switch (status) {
    case FKStatus::kStable: return "stable";
    case FKStatus::kBistable: return "bistable";
    case FKStatus::kUnstable: return "unstable";
    case FKStatus::kNotConverged: return "not_converged";
  }
  return "not_converged";
}

bool ForwardKinematics::newton(double* psi, double* residual_max, int max_iterations) {
  const int limit = max_iterations < 0 ? settings_.max_iterations : max_iterations;
  const int u = robot().num_tubes() - 1;
  if (u == 0) {
    *residual_max = 0.0;
    return true;
  }
  double r[kMaxTubes], jac[kMaxTubes * kMaxTubes];
  evaluate(psi, r, jac);
  double rnorm = norm2(r, u);
  bool converged = false;
  for (int it = 0;; ++it) {
    if (max_abs(r, u) < settings_.tolerance) {
      converged = true;
      break;
    }
    if (it >= limit) break;
    TubeMatrix a(u, u);
    TubeVector rhs(u);
    for (int i = 0; i < u; ++i) {
      for (int c = 0; c < u; ++c) a(i, c) = jac[i * u + c];
      rhs[i] = -r[i];
    }
    const Eigen::FullPivLU<TubeMatrix> lu(a);
    if (!lu.isInvertible()) break;
    const TubeVector solved = lu.solve(rhs);
    if (!solved.allFinite()) break;
    double step[kMaxTubes];
    for (int i = 0; i < u; ++i) step[i] = solved[i];
    // Keep each iterate within a quarter turn of the last: far from the
    // solution the linear model is not trustworthy beyond that.
    const double big = max_abs(step, u);
    if (big > 1.5) for (int i = 0; i < u; ++i) step[i] *= 1.5 / big;
    // Backtracking: accept the first step length that lowers |r|.
    double t = 1.0, trial[kMaxTubes], rt[kMaxTubes], jt[kMaxTubes * kMaxTubes];
    bool accepted = false;
    const bool near = max_abs(r, u) < kLastTrialResidual;
    for (int ls = 0; ls < 12 && !accepted; ++ls, t *= 0.5) {
      trial[0] = 0.0;
      for (int i = 0; i < u; ++i) trial[i + 1] = psi[i + 1] + t * step[i];
      evaluate(trial, rt, jt, near && ls == 0);
      const double tn = norm2(rt, u);
      const bool lower = std::isfinite(tn) && tn < rnorm;
      // A trial that carries the final pass's outputs counts only if taken and converged.
      final_ready_ = final_ready_ && lower && max_abs(rt, u) < settings_.tolerance;
      if (lower) {
        accepted = true;
        rnorm = tn;
        for (int i = 0; i < u; ++i) {
          psi[i + 1] = trial[i + 1];
          r[i] = rt[i];
        }
        for (int i = 0; i < u * u; ++i) jac[i] = jt[i];
      }
    }
    ++last_.iterations;
    if (!accepted) break;
  }
  *residual_max = max_abs(r, u);
  return converged;
}

const FKResult& ForwardKinematics::solve(const double* q, const double* twist_guess) {
  const Robot& rb = robot();
  const int n = rb.num_tubes();
  const std::string problem = rb.check_joints(q, rb.num_joints(), /*enforce_limits=*/false);
  if (!problem.empty()) throw InputError(problem);
  TubePlacement place;
  rb.place(q, place);
  tips_.set_offsets(place.offset);

  // Targets: input angles relative to tube 1, reduced exactly to [-pi, pi].
  const double theta1 = std::remainder(place.theta[0], kTwoPi);
  target_[0] = 0.0;
  for (int i = 1; i < n; ++i)
    target_[i] = std::remainder(std::remainder(place.theta[i], kTwoPi) - theta1, kTwoPi);

  final_ready_ = false;
  last_.passes = 0;
  last_.iterations = 0;
  last_.converged = false;
  last_.stable_branches = -1;
  if (twist_guess != nullptr || !settings_.cold_search) {
    double twist[kMaxTubes] = {};
    if (twist_guess != nullptr)
      for (int i = 0; i < n; ++i) twist[i] = std::isfinite(twist_guess[i]) ? twist_guess[i] : 0.0;
    psi_[0] = 0.0;
    for (int i = 1; i < n; ++i) psi_[i] = target_[i] - (twist[i] - twist[0]);
    last_.converged = newton(psi_, &last_.residual);
    // A warm start that fails (its branch ended: a snap) falls back to the search.
    if (!last_.converged && twist_guess != nullptr && settings_.cold_search) cold_start();
  } else {
    cold_start();
  }

  // Final pass with the backbone and the Jacobi fields, at the distal angles found
  // (done already when the last Newton trial converged there).
  bool done = final_ready_;
  for (int i = 0; i < n && done; ++i) done = final_psi_[i] == psi_[i];
  if (!done) {
    tips_.solve(psi_, kTipShape | kTipStability, sol_);
    ++last_.passes;
  }
  final_ready_ = false;
  last_.rotation = q[0] - sol_.proximal[0];
  Transform base;
  base.R = rot_z(q[0]);
  base.p = Vec3(0.0, 0.0, place.l1);
  last_.tip = base * sol_.tip;
  for (int i = 0; i < n; ++i) {
    last_.twist[i] = sol_.proximal[i] - psi_[i];
    last_.distal_angle[i] = q[i] - last_.twist[i];
  }
  // A non-finite tip is never a solution, whatever the residual says.
  if (!(last_.tip.p.allFinite() && last_.tip.R.allFinite() && std::isfinite(last_.residual)))
    last_.converged = false;
  last_.stability = sol_.stability;
  last_.stability_s = sol_.stability_s;
  last_.stable = last_.converged && last_.stability > 0.0;
  if (!last_.converged)
    last_.status = FKStatus::kNotConverged;
  else if (!last_.stable)
    last_.status = FKStatus::kUnstable;
  else
    last_.status = last_.stable_branches >= 2 ? FKStatus::kBistable : FKStatus::kStable;
  return last_;
}

void solve_along_path(const Robot& robot, const double* q, std::size_t rows, const double* twist0, PathTip* out) {
  FKSettings branch_only;
  branch_only.cold_search = false;
  ForwardKinematics track(robot, branch_only), cold(robot);
  const int nt = robot.num_tubes(), nj = robot.num_joints();
  double prev[kMaxTubes] = {};
  bool have = twist0 != nullptr;
  if (have)
    for (int i = 0; i < nt; ++i) prev[i] = twist0[i];
  for (std::size_t r = 0; r < rows; ++r) {
    const double* qr = q + r * static_cast<std::size_t>(nj);
    const FKResult& res = have ? track.solve(qr, prev) : cold.solve(qr);
    PathTip& o = out[r];
    o.converged = res.converged;
    o.stability = res.stability;
    for (int k = 0; k < 3; ++k) {
      o.position[k] = res.tip.p[k];
      o.tangent[k] = res.tip.R(k, 2);
    }
    for (int i = 0; i < nt; ++i) o.twist[i] = res.twist[i];
    have = res.converged;
    if (have)
      for (int i = 0; i < nt; ++i) prev[i] = res.twist[i];
  }
}

}  // namespace ctrkit

