// The one Levenberg-Marquardt core of both IKs (issue 9): the model IK
// (inverse_kinematics.cpp: InverseKinematics, ExactRefinement) and the exact IK
// (exact_ik.cpp: ExactIK) differ only in how a point is evaluated, differentiated
// and constrained, which a Problem supplies; the iteration, the damping, the
// constrained step, the monotone acceptance, the stall and forecast rules and the
// budget are here, once.
//
// The error is paper eq. 9-10 (detail/task_error.hpp): position, and the
// tangent error scaled by gamma. The budget (accepted steps,
// evaluations, microseconds on an IKClock) is checked before every evaluation of
// the Problem, a value or a Jacobian pass, so no evaluation starts once it is spent.
//
// A Problem P provides, for two slots (0, 1: the current point and the trial):
//   int num_joints() const;  int num_rotations() const;   // rotations first
//   const double* lower() const;  const double* upper() const;  // box, may be infinite
//   void add_rows(SmallQP& qp, const double* x) const;     // more rows on the step dq
//   bool evaluate(const double* x, int slot, int from);    // (p, t) at x into slot (from: the
//                                                          //  current slot, a warm start); false: unusable
//   bool acceptable(int slot) const;                       // e.g. the stability margin
//   bool differentiate(int slot);                          // the analytic Jacobian at slot
//   const double* value(int slot) const;                   // (p, t): 6 values
//   const double* jacobian(int slot) const;                // d(p, t)/dq: 6 x nj, row-major
//   bool has_jacobian(int slot) const;  bool exact_jacobian(int slot) const;
//   double secant_update(int from, int to);                // Broyden: to's Jacobian from from's
// Internal to the library; public only so that the tests can drive it with a fake
// problem and a fake clock.
#pragma once

#include <algorithm>
#include <climits>
#include <cmath>
#include <vector>

#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/small_qp.hpp"
#include "task_error.hpp"

namespace ctrkit::detail {

/// Limits of one solve: accepted steps, evaluations (values and Jacobian passes)
/// and microseconds since `start_us` on `clock` (0: no time limit).
struct LMBudget {
  int max_iterations = INT_MAX;
  int max_evaluations = INT_MAX;
  double max_microseconds = 0.0;
  IKClock* clock = nullptr;
  double start_us = 0.0;
  bool time_spent() const {
    return max_microseconds > 0.0 && clock != nullptr && clock->now_us() - start_us > max_microseconds;
  }
};

/// The tangent-error scale when neither the settings nor the robot give one:
/// 180 mm / pi rad.
inline constexpr double kDefaultIKGamma = 0.18 / 3.14159265358979323846;

/// The tangent-error scale of a solve (eq. 10): the settings', else the robot's
/// ik_gamma, else kDefaultIKGamma.
inline double ik_gamma(const LMSettings& s, const Robot& r) {
  if (s.gamma > 0.0) return s.gamma;
  if (r.description().ik_gamma > 0.0) return r.description().ik_gamma;
  return kDefaultIKGamma;
}

inline double elapsed_us(IKClock* clock, double start_us) { return clock->now_us() - start_us; }

/// Checks one IK request (finite position, a finite non-zero tangent, a finite
/// seed within 1e6) and starts `res` from the seed: false and status kInvalid
/// (res.q the seed's finite values) when it is refused; else td is the unit tangent.
inline bool prepare_ik_request(const Robot& robot, const Vec3& pd, const Vec3& td_in,
                               const double* seed, Vec3& td, IKResult& res) {
  res = IKResult();
  const int nj = robot.num_joints();
  bool ok = pd.allFinite() && td_in.allFinite() && td_in.norm() > 1e-9 && seed != nullptr;
  for (int j = 0; ok && j < nj; ++j) ok = std::isfinite(seed[j]) && std::fabs(seed[j]) < 1e6;
  if (!ok) {
    res.status = IKStatus::kInvalid;
    if (seed != nullptr)
      for (int j = 0; j < nj; ++j) res.q[j] = std::isfinite(seed[j]) ? seed[j] : 0.0;
    return false;
  }
  td = td_in.normalized();
  for (int j = 0; j < nj; ++j) res.q[j] = seed[j];
  return true;
}

/// The robot's coupled limits as rows on the step dq at x (every IK's QP). Aimed
/// 1e-13 inside, so that rounding never accumulates outside over many steps (an x a
/// hair outside is pulled back in).
inline void add_coupled_rows(SmallQP& qp, const std::vector<CoupledConstraint>& coupled, const double* x) {
  for (const CoupledConstraint& c : coupled) {
    double row[kMaxJoints] = {};
    for (int t = 0; t < c.count; ++t) row[c.joint[t]] += c.coef[t];
    qp.add_row(row, c.bound - c.value(x) + 1e-13);
  }
}

/// A Broyden-updated Jacobian whose prediction along the last step was off by more
/// than this (relative) is recomputed before the next step.
inline constexpr double kSecantMismatch = 0.1;
/// A step whose forecast gain (the Gauss-Newton model's) is below this fraction of
/// the cost is not taken: a local minimum.
inline constexpr double kMinForecastGain = 1e-4;

/// Runs LM from x (num_joints values; already evaluated into slot `cur`, counted
/// by the caller in res.evaluations). `secant`: update the Jacobian of accepted
/// points by Broyden's formula (else an analytic pass at each accepted point that
/// has none); `refresh`: the current point's Jacobian must be recomputed first.
/// On return x, res (q, status, errors, position, tangent, iterations,
/// evaluations, jacobians) describe the final point, and `cur` is its slot.
template <class P>
void levenberg_marquardt(P& p, const LMSettings& s, const LMBudget& budget, const Vec3& pd, const Vec3& td,
                         double gamma, bool secant, bool refresh, double* x, IKResult& res, int& cur) {
  const int nj = p.num_joints(), nrot = p.num_rotations();
  const double* lo = p.lower();
  const double* hi = p.upper();
  int tri = 1 - cur;
  auto out_of_budget = [&]() { return res.evaluations >= budget.max_evaluations || budget.time_spent(); };
  TaskError e;
  task_error(p.value(cur), pd, td, gamma, e);
  double cost = cost_of(e.r);
  double lambda = s.initial_damping;
  int stalls = 0;
  res.status = IKStatus::kBudget;
  double jr[6 * kMaxJoints];
  SmallQP qp;
  while (true) {
    if (e.position_error <= s.position_tolerance && e.angle_error <= s.angle_tolerance) {
      res.status = IKStatus::kConverged;
      break;
    }
    if (res.iterations >= budget.max_iterations || out_of_budget()) break;
    if (refresh || !p.has_jacobian(cur) || (!p.exact_jacobian(cur) && !secant)) {
      // An analytic Jacobian pass at the current point: one evaluation.
      ++res.evaluations;
      ++res.jacobians;
      refresh = false;
      if (!p.differentiate(cur)) {
        res.status = IKStatus::kUnreachable;
        break;
      }
      if (out_of_budget()) break;
    }
    task_jacobian(p.value(cur), p.jacobian(cur), nj, td, gamma, jr);
    double g[kMaxJoints];
    JointMatrix h(nj, nj);
    for (int i = 0; i < nj; ++i) {
      g[i] = 0.0;
      for (int k = 0; k < 6; ++k) g[i] += jr[k * nj + i] * e.r[k];
      for (int j = 0; j <= i; ++j) {
        double v = 0.0;
        for (int k = 0; k < 6; ++k) v += jr[k * nj + i] * jr[k * nj + j];
        h(i, j) = h(j, i) = v;
      }
    }
    // The step's constraints on dq: the box, the trust region, the problem's rows.
    qp.reset(nj);
    for (int j = 0; j < nj; ++j) {
      const double cap = j < nrot ? s.max_rotation_step : s.max_translation_step;
      qp.add_bound(j, std::max(lo[j] - x[j], -cap), +1);
      qp.add_bound(j, std::min(hi[j] - x[j], cap), -1);
    }
    p.add_rows(qp, x);
    double trace = 0.0;
    for (int i = 0; i < nj; ++i) trace += h(i, i);
    const double floor = 1e-12 * (trace / nj + 1e-300);
    bool accepted = false, budget_spent = false, at_minimum = false;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      JointMatrix a = h;
      for (int i = 0; i < nj; ++i) a(i, i) += lambda * (h(i, i) + floor) + floor;
      if (qp.solve(a, g) != QPStatus::kSolved) {
        lambda *= 10.0;
        continue;
      }
      double xn[kMaxJoints];
      double moved = 0.0;
      for (int j = 0; j < nj; ++j) {
        xn[j] = std::min(std::max(x[j] + qp.x[j], lo[j]), hi[j]);
        moved = std::max(moved, std::fabs(xn[j] - x[j]));
      }
      if (moved == 0.0) break;  // no feasible descent: a constrained minimum
      if (attempt == 0 && lambda <= 1e-3) {
        // The linear model's own forecast for the (barely damped) step: when it
        // promises less than kMinForecastGain of the cost, the point is a
        // (constrained) local minimum above the tolerance, with an exact Jacobian;
        // with an updated one, recompute it first. No evaluation spent on it.
        double rp[6];
        for (int k = 0; k < 6; ++k) {
          rp[k] = e.r[k];
          for (int j = 0; j < nj; ++j) rp[k] += jr[k * nj + j] * (xn[j] - x[j]);
        }
        if (cost - cost_of(rp) < kMinForecastGain * cost) {
          if (p.exact_jacobian(cur))
            at_minimum = true;
          else
            refresh = true;
          break;
        }
      }
      if (out_of_budget()) {
        budget_spent = true;
        break;
      }
      bool fine = p.evaluate(xn, tri, cur);
      ++res.evaluations;
      double cn = INFINITY;
      TaskError en;
      if (fine) {
        task_error(p.value(tri), pd, td, gamma, en);
        cn = cost_of(en.r);
      }
      fine = fine && std::isfinite(cn) && cn < cost;
      const bool ok = fine && p.acceptable(tri);
      // The new point's Jacobian: a secant update, or (only for a point that is
      // accepted) an analytic pass when the evaluation did not give one.
      double mismatch = 0.0;
      bool differentiated = true;
      if (ok && !p.has_jacobian(tri)) {
        if (secant) {
          mismatch = p.secant_update(cur, tri);
        } else {
          ++res.jacobians;
          differentiated = p.differentiate(tri);
        }
      }
      if (ok && differentiated) {
        accepted = true;
        const double gain = cost - cn;
        // A stalled error (tiny relative gains) with an exact Jacobian is a local
        // minimum above the tolerance; with an updated one, refresh it first.
        if (gain < 1e-3 * cost) {
          if (p.exact_jacobian(cur))
            ++stalls;
          else
            refresh = true;
        } else {
          stalls = 0;
        }
        refresh = refresh || mismatch > kSecantMismatch;
        for (int j = 0; j < nj; ++j) x[j] = xn[j];
        std::swap(cur, tri);
        e = en;
        cost = cn;
        lambda = std::max(lambda * (gain > 0.25 * cost ? 0.2 : 0.5), 1e-12);
      } else if (!p.exact_jacobian(cur)) {
        refresh = true;  // the updated Jacobian misled the step: recompute it here
        break;
      } else {
        lambda *= 8.0;
      }
    }
    if (budget_spent) break;
    if (at_minimum) {
      res.status = IKStatus::kUnreachable;
      break;
    }
    if (accepted) {
      ++res.iterations;
      if (stalls >= 3) {
        res.status = IKStatus::kUnreachable;
        break;
      }
    } else if (!refresh) {
      res.status = IKStatus::kUnreachable;  // no step lowers the error
      break;
    }
  }
  const double* pt = p.value(cur);
  for (int j = 0; j < nj; ++j) res.q[j] = x[j];
  res.position = Vec3(pt[0], pt[1], pt[2]);
  res.tangent = Vec3(pt[3], pt[4], pt[5]);
  res.position_error = e.position_error;
  res.angle_error = e.angle_error;
}

}  // namespace ctrkit::detail
