// The IK batches (ik_batch.hpp): a path of targets followed as a hand-written loop
// of the IK would follow it (bit for bit), a row the IK refuses not carried into
// the next, every row cold from the seed on request, and the exact refinement's
// iterations added to the model's.
#include "ctrkit/ik_batch.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "test_models.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// Exact tips (position, tangent) of a slow joint-space sweep of dupont2010, with a
// NaN target in row `bad` (the IK refuses it: status invalid).
std::vector<double> sweep_targets(const Robot& r, int rows, int bad) {
  ForwardKinematics fk(r);
  std::vector<double> targets;
  for (int k = 0; k < rows; ++k) {
    const double t = 0.02 * k;
    const double q[5] = {0.3 * t, 1.0 - t, -2.0 + 0.5 * t, 0.01 + 0.01 * t, -0.05};
    const FKResult& res = fk.solve_warm(q);
    const Vec3 p = res.position(), tg = res.tangent();
    targets.insert(targets.end(), {p.x(), p.y(), p.z(), tg.x(), tg.y(), tg.z()});
  }
  if (bad >= 0) targets[6 * static_cast<size_t>(bad)] = std::numeric_limits<double>::quiet_NaN();
  return targets;
}

struct Rows {
  std::vector<double> q, perr, aerr, us, exact_us, stab;
  std::vector<int> status, iters, evals;
  Rows(size_t rows, int nj)
      : q(rows * static_cast<size_t>(nj)), perr(rows), aerr(rows), us(rows), exact_us(rows), stab(rows),
        status(rows), iters(rows), evals(rows) {}
  IKRowsOutput output() {
    return {q.data(), status.data(), iters.data(), evals.data(), perr.data(),
            aerr.data(), us.data(), exact_us.data(), stab.data()};
  }
};

}  // namespace

TEST(IKBatch, ExactRowsFollowThePathAsAHandWrittenLoopWould) {
  const Robot r = dupont2010();
  const int rows = 40, nj = r.num_joints(), bad = 17;
  const std::vector<double> targets = sweep_targets(r, rows, bad);
  const std::vector<double> seed = {0.0, 1.0, -2.0, 0.01, -0.05};
  ExactIKSettings settings;
  Rows got(rows, nj);
  exact_ik_rows(r, settings, targets.data(), rows, seed.data(), true, false, got.output());
  ExactIK ik(r, settings);
  std::vector<double> prev = seed;
  for (int k = 0; k < rows; ++k) {
    const double* t = targets.data() + 6 * k;
    const Vec3 p(t[0], t[1], t[2]), tg(t[3], t[4], t[5]);
    const IKResult& res = k == 0 ? ik.solve_cold(p, tg, prev.data()) : ik.solve(p, tg, prev.data());
    ASSERT_EQ(got.status[static_cast<size_t>(k)], static_cast<int>(res.status)) << "row " << k;
    for (int j = 0; j < nj; ++j) ASSERT_EQ(got.q[static_cast<size_t>(k * nj + j)], res.q[j]) << "row " << k;
    EXPECT_EQ(got.evals[static_cast<size_t>(k)], res.evaluations);
    EXPECT_EQ(got.stab[static_cast<size_t>(k)], ik.last_stability());
    if (res.status != IKStatus::kInvalid) prev.assign(res.q, res.q + nj);
  }
  EXPECT_EQ(got.status[bad], static_cast<int>(IKStatus::kInvalid));
  EXPECT_EQ(got.status[bad + 1], static_cast<int>(IKStatus::kConverged));  // from the last valid answer
  for (int k = 0; k < rows; ++k)
    if (k != bad) EXPECT_EQ(got.status[static_cast<size_t>(k)], static_cast<int>(IKStatus::kConverged)) << k;
}

TEST(IKBatch, ColdEachSolvesEveryRowFromTheSeed) {
  const Robot r = dupont2010();
  const int rows = 4, nj = r.num_joints();
  const std::vector<double> targets = sweep_targets(r, rows, -1);
  const std::vector<double> seed = home_joints(r);
  Rows got(rows, nj);
  exact_ik_rows(r, ExactIKSettings(), targets.data(), rows, seed.data(), false, true, got.output());
  for (int k = rows - 1; k >= 0; --k) {  // a fresh solver each: no state from other rows
    ExactIK ik(r);
    const double* t = targets.data() + 6 * k;
    const IKResult& res = ik.solve_cold(Vec3(t[0], t[1], t[2]), Vec3(t[3], t[4], t[5]), seed.data());
    for (int j = 0; j < nj; ++j) EXPECT_EQ(got.q[static_cast<size_t>(k * nj + j)], res.q[j]) << "row " << k;
  }
}

TEST(IKBatch, ModelRowsAndTheirExactRefinement) {
  const Robot r = dupont2010();
  const TipModel model = smooth_model(r);
  const int rows = 12, nj = r.num_joints();
  // The model's own tips along a sweep: reachable for its IK.
  TipModelEvaluator ev(model);
  std::vector<double> targets;
  for (int k = 0; k < rows; ++k) {
    const double q[5] = {0.05 * k, 0.5, -0.5 + 0.05 * k, 0.02, -0.05};
    double out[6];
    ev.joints(q, out, nullptr);
    targets.insert(targets.end(), out, out + 6);
  }
  const std::vector<double> seed = {0.0, 0.5, -0.5, 0.02, -0.05};
  IKSettings settings;
  Rows plain(rows, nj), refined(rows, nj);
  model_ik_rows(model, settings, targets.data(), rows, seed.data(), false, false, IntegrationSettings(),
                plain.output());
  model_ik_rows(model, settings, targets.data(), rows, seed.data(), false, true, IntegrationSettings(),
                refined.output());
  InverseKinematics ik(model, settings);
  ExactRefinement refine(r, settings);
  std::vector<double> prev = seed, prev_refined = seed;
  InverseKinematics ik2(model, settings);
  for (int k = 0; k < rows; ++k) {
    const double* t = targets.data() + 6 * k;
    const Vec3 p(t[0], t[1], t[2]), tg(t[3], t[4], t[5]);
    const IKResult a = ik.solve(p, tg, prev.data());
    for (int j = 0; j < nj; ++j) ASSERT_EQ(plain.q[static_cast<size_t>(k * nj + j)], a.q[j]) << "row " << k;
    EXPECT_EQ(plain.iters[static_cast<size_t>(k)], a.iterations);
    EXPECT_EQ(plain.exact_us[static_cast<size_t>(k)], 0.0);
    prev.assign(a.q, a.q + nj);
    const IKResult m = ik2.solve(p, tg, prev_refined.data());
    const IKResult e = refine.solve(p, tg, m.q);
    for (int j = 0; j < nj; ++j) ASSERT_EQ(refined.q[static_cast<size_t>(k * nj + j)], e.q[j]) << "row " << k;
    EXPECT_EQ(refined.iters[static_cast<size_t>(k)], e.iterations + m.iterations);
    EXPECT_EQ(refined.status[static_cast<size_t>(k)], static_cast<int>(e.status));
    prev_refined.assign(e.q, e.q + nj);
  }
}
