// The stability measure (stability.hpp) and the cold start of ForwardKinematics,
// which searches for the stable solution (docs/stability.md).
#include "ctrkit/stability.hpp"

#include <algorithm>
#include <cmath>

namespace ctrkit {
namespace {

constexpr double kPi = 3.14159265358979323846264338327950288;
constexpr double kTwoPi = 2.0 * kPi;
// Continuation from the aligned robot: steps of at most this much input angle.
constexpr double kContinuationStep = kPi / 8.0;
// Newton steps allowed for one continuation step before it is halved.
constexpr int kContinuationIterations = 10;
// Grid over the distal angles: at most this many points (per dimension at least 2,
// at most 24).
constexpr int kGridBudget = 81;
constexpr int kMaxGrid = 128;
// Newton solves from the best local minima of the grid.
constexpr int kGridSeeds = 6;
// Distinct solutions differ by more than this in some distal angle, rad.
constexpr double kSameRoot = 1e-6;
constexpr int kMaxRoots = 1 + kGridSeeds;
// Newton steps of the whole search, in units of FKSettings::max_iterations (8
// left 7 of 3000 cold starts of examples/my_robot unconverged: the continuation
// had spent it before the grid seeds ran).
constexpr int kSearchBudget = 16;

}  // namespace

StabilityMeasure stability_measure(const TipSolver& tips, const double* psi, TipSolution& work) {
  tips.solve(psi, kTipStability, work);
  return stability_measure(work);
}

void ForwardKinematics::cold_start() {
  const int n = robot().num_tubes(), u = n - 1;
  psi_[0] = 0.0;
  if (u == 0) {
    last_.converged = true;
    last_.residual = 0.0;
    last_.stable_branches = 1;
    return;
  }
  // Where the energy is convex whatever the rotations (TipSolver::has_unique_solution)
  // the solution is unique and stable: one Newton solve from untwisted tubes finds
  // it, and the search below would only find it again. The measure depends only on
  // the offsets, so it is decided once per translation.
  bool same_offsets = unique_known_;
  for (int i = 0; i < n && same_offsets; ++i) same_offsets = unique_offsets_[i] == tips_.offsets()[i];
  if (!same_offsets) {
    unique_ = tips_.has_unique_solution();
    unique_known_ = true;
    for (int i = 0; i < n; ++i) unique_offsets_[i] = tips_.offsets()[i];
  }
  if (unique_) {
    for (int i = 0; i < n; ++i) psi_[i] = target_[i];
    if (newton(psi_, &last_.residual)) {
      last_.converged = true;
      last_.stable_branches = 1;
      return;
    }
  }
  struct Root {
    double psi[kMaxTubes];
    double residual;
    double stability;
    int iterations;  // Newton steps that led to it
  };
  Root roots[kMaxRoots];
  int count = 0;
  TipSolution probe;
  // Records a converged solution unless it is one already found; returns its index.
  auto add_root = [&](const double* p, double residual, int iterations) {
    for (int k = 0; k < count; ++k) {
      double d = 0.0;
      for (int i = 1; i < n; ++i) d = std::max(d, std::fabs(p[i] - roots[k].psi[i]));
      if (d < kSameRoot) return k;
    }
    if (count == kMaxRoots) return -1;
    Root& r = roots[count];
    for (int i = 0; i < n; ++i) r.psi[i] = p[i];
    r.residual = residual;
    r.iterations = iterations;
    tips_.solve(p, kTipStability, probe);
    ++last_.passes;
    r.stability = probe.stability;
    return count++;
  };

  double target[kMaxTubes];
  for (int i = 0; i < n; ++i) target[i] = target_[i];

  // 1. Continuation from the aligned, untwisted robot (psi = 0 solves alpha = 0
  // exactly, and it is stable: every bending interaction is at its minimum), the
  // input angles turned linearly to the target (each by at most half a turn): the
  // solution a quasi-static rotation from alignment reaches.
  double p[kMaxTubes] = {};
  int continued = -1;
  const int before = last_.iterations;
  // The whole search takes at most this many Newton steps (each solve at most
  // max_iterations): a small iteration budget keeps a cold start small too.
  const int budget = kSearchBudget * settings_.max_iterations;
  auto exhausted = [&] { return last_.iterations - before >= budget; };
  // Turns the input angles linearly from 0 to `goal` (relative to tube 1), each
  // step a short Newton solve from the last solution (a step that needs more than
  // kContinuationIterations is halved: near a fold Newton crawls, and the full
  // iteration limit there spent the budget before the grid below could run).
  // Leaves p at the last solution reached; returns whether it got to the goal.
  double end_residual = 0.0;
  auto continue_to = [&](const double* goal) {
    for (int i = 0; i < n; ++i) p[i] = 0.0;
    double biggest = 0.0;
    for (int i = 1; i < n; ++i) biggest = std::max(biggest, std::fabs(goal[i]));
    double done = 0.0, step = biggest > 0.0 ? std::min(1.0, kContinuationStep / biggest) : 1.0;
    const double max_step = step;
    while (done < 1.0) {
      const double level = std::min(1.0, done + step);
      double trial[kMaxTubes];
      trial[0] = 0.0;
      for (int i = 1; i < n; ++i) {
        target_[i] = level * goal[i];
        trial[i] = p[i] + (level - done) * goal[i];  // same twists, next angles
      }
      double res;
      const bool last = level >= 1.0;
      if (newton(trial, &res, last ? -1 : kContinuationIterations)) {
        for (int i = 1; i < n; ++i) p[i] = trial[i];
        done = level;
        step = std::min(2.0 * step, max_step);
        end_residual = res;
      } else {
        step *= 0.5;
        if (step < 1e-4 * max_step || exhausted()) return false;
      }
    }
    return true;
  };
  // The input angles' shortest way round first; if that ends at a fold, the other
  // way round for every tube turned by more than a quarter turn (the same input
  // angles, another path, often another branch: on a bistable robot the short way
  // may end where its branch folds while the long way reaches a stable solution).
  if (continue_to(target)) {
    continued = add_root(p, end_residual, last_.iterations - before);
  } else if (!exhausted()) {
    double other[kMaxTubes];
    bool differs = false;
    for (int i = 0; i < n; ++i) {
      other[i] = target[i];
      if (i > 0 && std::fabs(target[i]) > 0.5 * kPi) {
        other[i] = target[i] - std::copysign(kTwoPi, target[i]);
        differs = true;
      }
    }
    double reached[kMaxTubes];
    for (int i = 0; i < n; ++i) reached[i] = p[i];
    if (differs && continue_to(other)) {
      // The same configuration, written for the shortest-way targets (a whole turn
      // of a tube's distal angle turns its input angle by a whole turn): so it is
      // recognised as the grid's root below, and twists come out as physical.
      for (int i = 1; i < n; ++i) p[i] += target[i] - other[i];
      continued = add_root(p, end_residual, last_.iterations - before);
    } else {
      for (int i = 0; i < n; ++i) p[i] = reached[i];  // report the first path's end if all fails
    }
  }
  for (int i = 0; i < n; ++i) target_[i] = target[i];

  // 2. A grid over the distal angles (one torsion pass a point): Newton from the
  // local minima of the wrapped residual, so that every branch is found.
  int per = 2;
  while (per < 24 && std::pow(per + 1, u) <= kGridBudget) ++per;
  int total = 1;
  for (int k = 0; k < u; ++k) total *= per;
  double score[kMaxGrid];
  auto grid_psi = [&](int g, double* out) {
    out[0] = 0.0;
    for (int k = 1; k < n; ++k) {
      out[k] = target[k] + kTwoPi * (g % per) / per;
      g /= per;
    }
  };
  for (int g = 0; g < total; ++g) {
    double q[kMaxTubes];
    grid_psi(g, q);
    tips_.solve(q, kTipTorsionOnly, probe);
    ++last_.passes;
    double worst = 0.0;
    for (int k = 1; k < n; ++k) worst = std::max(worst, std::fabs(std::remainder(probe.alpha[k] - target[k], kTwoPi)));
    score[g] = std::isfinite(worst) ? worst : 1e300;
  }
  int seeds[kGridSeeds];
  int nseeds = 0;
  for (int g = 0; g < total; ++g) {
    bool minimum = true;
    int stride = 1;
    for (int k = 0; k < u && minimum; ++k, stride *= per) {
      const int j = (g / stride) % per;
      const int up = g + ((j + 1) % per - j) * stride, down = g + ((j + per - 1) % per - j) * stride;
      minimum = score[g] <= score[up] && score[g] <= score[down];
    }
    if (!minimum || score[g] >= 1e300) continue;
    // Keep the kGridSeeds best, sorted.
    int at = nseeds < kGridSeeds ? nseeds++ : kGridSeeds;
    if (at == kGridSeeds) {
      if (score[g] >= score[seeds[kGridSeeds - 1]]) continue;
      at = kGridSeeds - 1;
    }
    while (at > 0 && score[seeds[at - 1]] > score[g]) {
      seeds[at] = seeds[at - 1];
      --at;
    }
    seeds[at] = g;
  }
  for (int k = 0; k < nseeds && !exhausted(); ++k) {
    double q[kMaxTubes];
    grid_psi(seeds[k], q);
    tips_.solve(q, kTipTorsionOnly, probe);
    ++last_.passes;
    // The grid point shifted by whole turns so that its residual is the wrapped one.
    for (int i = 1; i < n; ++i) {
      const double r = probe.alpha[i] - target[i];
      q[i] -= r - std::remainder(r, kTwoPi);
    }
    double res;
    const int start = last_.iterations;
    if (newton(q, &res)) add_root(q, res, last_.iterations - start);
  }

  // 3. The continuation's solution when it is stable, else the most stable one.
  int stable = 0, best = -1;
  for (int k = 0; k < count; ++k) {
    if (roots[k].stability > 0.0) ++stable;
    if (best < 0 || roots[k].stability > roots[best].stability) best = k;
  }
  const int chosen = continued >= 0 && roots[continued].stability > 0.0 ? continued : best;
  last_.stable_branches = stable;
  if (chosen >= 0) {
    for (int i = 0; i < n; ++i) psi_[i] = roots[chosen].psi[i];
    last_.converged = true;
    last_.residual = roots[chosen].residual;
    last_.iterations = roots[chosen].iterations;
  } else {
    // Nothing converged: report where the continuation stopped.
    for (int i = 0; i < n; ++i) psi_[i] = p[i];
    double r[kMaxTubes];
    evaluate(psi_, r, nullptr);
    last_.converged = false;
    last_.iterations -= before;
    double worst = 0.0;
    for (int i = 0; i < u; ++i) worst = std::max(worst, std::fabs(r[i]));
    last_.residual = worst;
  }
}

}  // namespace ctrkit
