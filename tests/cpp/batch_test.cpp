// Row-parallel batches (batch.hpp, src/batch.cpp): every row once, in contiguous
// chunks, the first exception passed on after every chunk has finished, and the FK
// (unloaded and loaded, with derivatives) and stability batches giving the bits of
// single solves on one thread or several. Runs under TSan
// in CI (tools/run_sanitizers.sh).
#include "ctrkit/batch.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/stability.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

TEST(Batch, ThreadsAreBoundedByTheRows) {
  EXPECT_EQ(batch_threads(4, 10), 1);  // too few rows to pay for a thread
  EXPECT_EQ(batch_threads(4, 2 * kMinRowsPerThread), 2);
  EXPECT_EQ(batch_threads(3, 100 * kMinRowsPerThread), 3);
  EXPECT_GE(batch_threads(0, 100 * kMinRowsPerThread), 1);
  EXPECT_EQ(batch_threads(-2, 0), 1);
  // Rows that are each a large piece of work (an anatomy grid's planes) take a thread each.
  EXPECT_EQ(batch_threads(4, 3, 1), 3);
  EXPECT_EQ(batch_threads(4, 10, 1), 4);
  EXPECT_EQ(batch_threads(4, 10, 0), 4);  // 0 counts as 1
}

TEST(Batch, EveryRowOnceInContiguousChunks) {
  for (std::size_t rows : {0u, 1u, 63u, 64u, 200u, 1001u}) {
    for (int threads : {1, 2, 3, 7}) {
      std::vector<int> seen(rows, 0);
      std::atomic<int> chunks{0};
      parallel_rows(rows, threads, [&](std::size_t begin, std::size_t end) {
        ASSERT_LE(begin, end);
        ++chunks;
        for (std::size_t r = begin; r < end; ++r) ++seen[r];
      });
      for (std::size_t r = 0; r < rows; ++r) ASSERT_EQ(seen[r], 1) << rows << " rows, " << threads << " threads";
      EXPECT_EQ(chunks.load(), batch_threads(threads, rows));
    }
  }
  std::vector<int> seen(5, 0);
  std::atomic<int> chunks{0};
  parallel_rows(5, 3, [&](std::size_t begin, std::size_t end) {
    ++chunks;
    for (std::size_t r = begin; r < end; ++r) ++seen[r];
  }, 1);
  EXPECT_EQ(chunks.load(), 3);
  for (int v : seen) EXPECT_EQ(v, 1);
}

TEST(Batch, TheFirstErrorIsPassedOnAfterEveryChunk) {
  std::atomic<int> finished{0};
  EXPECT_THROW(parallel_rows(1000, 4,
                             [&](std::size_t begin, std::size_t) {
                               if (begin > 0) {
                                 ++finished;
                                 throw std::invalid_argument("row " + std::to_string(begin));
                               }
                               ++finished;
                             }),
               std::invalid_argument);
  EXPECT_EQ(finished.load(), 4);
}

namespace {

// Random joint vectors of r inside its limits, row-major.
std::vector<double> random_rows(const Robot& r, std::size_t rows, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int nj = r.num_joints();
  std::vector<double> q(rows * static_cast<std::size_t>(nj));
  for (std::size_t k = 0; k < rows; ++k) {
    double* row = q.data() + k * nj;
    for (int i = 0; i < r.num_tubes(); ++i) row[i] = (2 * U(rng) - 1) * M_PI;
    for (std::size_t j = 0; j < r.description().translations.size(); ++j) {
      const TranslationJoint& t = r.description().translations[j];
      row[r.num_tubes() + static_cast<int>(j)] = t.lower + (t.upper - t.lower) * U(rng);
    }
  }
  return q;
}

struct FKRows {
  std::vector<double> position, rotation, residual, twist, stability;
  std::unique_ptr<bool[]> converged, stable;  // (std::vector<bool> has no bool* to point to)
  std::vector<int> iterations, status, branches;
  explicit FKRows(std::size_t rows, int n)
      : position(3 * rows), rotation(9 * rows), residual(rows), twist(rows * static_cast<std::size_t>(n)),
        stability(rows), converged(new bool[rows]()), stable(new bool[rows]()), iterations(rows), status(rows),
        branches(rows) {}
  FKRowsOutput output() {
    return {position.data(), rotation.data(), residual.data(), twist.data(), converged.get(), iterations.data(),
            stability.data(), stable.get(), status.data(), branches.data()};
  }
};

}  // namespace

TEST(Batch, FKRowsAreSingleSolvesBitForBitWhateverTheThreads) {
  const Robot r = dupont2010();
  const std::size_t rows = 300;
  const int nj = r.num_joints(), n = r.num_tubes();
  const std::vector<double> q = random_rows(r, rows, 9);
  FKRows one(rows, n), three(rows, n);
  fk_rows(r, FKSettings(), q.data(), rows, false, 1, one.output());
  fk_rows(r, FKSettings(), q.data(), rows, false, 3, three.output());
  EXPECT_EQ(one.position, three.position);
  EXPECT_EQ(one.rotation, three.rotation);
  EXPECT_EQ(one.twist, three.twist);
  EXPECT_EQ(one.status, three.status);
  ForwardKinematics fk(r);
  for (std::size_t k = 0; k < rows; k += 29) {
    const FKResult& res = fk.solve(q.data() + k * nj);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(one.position[3 * k + c], res.tip.p[c]);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) EXPECT_EQ(one.rotation[9 * k + 3 * a + b], res.tip.R(a, b));
    for (int i = 0; i < n; ++i) EXPECT_EQ(one.twist[k * n + i], res.twist[i]);
    EXPECT_EQ(one.residual[k], res.residual);
    EXPECT_EQ(one.converged[k], res.converged);
    EXPECT_EQ(one.iterations[k], res.iterations);
    EXPECT_EQ(one.stability[k], res.stability);
    EXPECT_EQ(one.stable[k], res.stable);
    EXPECT_EQ(one.status[k], static_cast<int>(res.status));
    EXPECT_EQ(one.branches[k], res.stable_branches);
  }
  // Null outputs are not written.
  std::vector<double> only(3 * rows);
  FKRowsOutput partial;
  partial.position = only.data();
  fk_rows(r, FKSettings(), q.data(), rows, false, 2, partial);
  EXPECT_EQ(only, one.position);
}

TEST(Batch, WarmFKRowsStartEachRowFromThePrevious) {
  // A slow sweep: each row warm from the last one's twist, as one FK solver would go.
  const Robot r = dupont2010();
  const int nj = r.num_joints(), n = r.num_tubes();
  const std::size_t rows = 200;
  std::vector<double> q;
  for (std::size_t k = 0; k < rows; ++k) {
    const double t = 1e-2 * static_cast<double>(k);
    const double row[5] = {0.3 * t, 1.0 - t, -2.0 + 0.5 * t, 0.01, -0.05};
    q.insert(q.end(), row, row + nj);
  }
  FKRows warm(rows, n);
  fk_rows(r, FKSettings(), q.data(), rows, true, 4, warm.output());  // one thread whatever is asked
  ForwardKinematics fk(r);
  for (std::size_t k = 0; k < rows; ++k) {
    const FKResult& res = fk.solve(q.data() + k * nj, k > 0 ? fk.last().twist : nullptr);
    ASSERT_EQ(warm.position[3 * k], res.tip.p[0]) << "row " << k;
    ASSERT_EQ(warm.branches[k], res.stable_branches) << "row " << k;
  }
}

TEST(Batch, StabilityRowsAreSinglePassesWhateverTheThreads) {
  const Robot r = dupont2010();
  const std::size_t rows = 200;
  const int nj = r.num_joints(), n = r.num_tubes();
  const std::vector<double> q = random_rows(r, rows, 4);
  std::vector<double> psi(rows * 2);
  for (std::size_t k = 0; k < rows; ++k) {
    psi[2 * k] = -M_PI + 2 * M_PI * static_cast<double>(k % 13) / 13;
    psi[2 * k + 1] = -M_PI + 2 * M_PI * static_cast<double>(k % 7) / 7;
  }
  std::vector<double> a1(rows * 2), s1(rows), w1(rows), a2(rows * 2), s2(rows), w2(rows);
  stability_rows(r, IntegrationSettings(), q.data(), psi.data(), rows, 1, {a1.data(), s1.data(), w1.data()});
  stability_rows(r, IntegrationSettings(), q.data(), psi.data(), rows, 3, {a2.data(), s2.data(), w2.data()});
  EXPECT_EQ(a1, a2);
  EXPECT_EQ(s1, s2);
  EXPECT_EQ(w1, w2);
  // The rows run in SIMD lanes (tip_lanes.cpp): the single pass's numbers to rounding.
  TipSolver solver(r);
  TipSolution sol;
  TubePlacement place;
  for (std::size_t k = 0; k < rows; k += 17) {
    r.place(q.data() + k * nj, place);
    solver.set_offsets(place.offset);
    const double full[3] = {0.0, psi[2 * k], psi[2 * k + 1]};
    const StabilityMeasure m = stability_measure(solver, full, sol);
    EXPECT_NEAR(s1[k], m.value, 1e-13);
    EXPECT_NEAR(w1[k], m.arc_length, 1e-15);
    for (int i = 1; i < n; ++i) EXPECT_NEAR(a1[2 * k + i - 1], sol.alpha[i], 1e-14);
    EXPECT_GT(m.value, 0.0);  // dupont2010 does not snap
  }
}

TEST(Batch, LoadedFKRowsAreSingleSolvesWithTheirDerivatives) {
  const Robot r(shipped_robot("niti6"));
  const std::size_t rows = 40;
  const int nj = r.num_joints(), n = r.num_tubes();
  std::vector<double> q = random_rows(r, rows, 5);
  for (std::size_t k = 0; k < rows; ++k) r.project_joints(q.data() + k * nj);
  std::vector<TipWrench> loads(rows);
  for (std::size_t k = 0; k < rows; ++k) loads[k].force = Vec3(0.02 * std::sin(double(k)), 0.01, -0.03);
  struct Out {
    std::vector<double> p, R, res, tw, bm, strain, jac, comp, stab;
    std::unique_ptr<bool[]> conv, over;
    std::vector<int> it, lv;
    Out(std::size_t rows, int n, int nj)
        : p(3 * rows), R(9 * rows), res(rows), tw(rows * n), bm(3 * rows), strain(rows), jac(rows * 6 * nj),
          comp(rows * 36), stab(rows), conv(new bool[rows]()), over(new bool[rows]()), it(rows), lv(rows) {}
    LoadedFKRowsOutput output() {
      return {p.data(), R.data(), res.data(), tw.data(), bm.data(), conv.get(), it.data(), lv.data(),
              strain.data(), over.get(), jac.data(), comp.data(), stab.data()};
    }
  };
  Out one(rows, n, nj), three(rows, n, nj);
  loaded_fk_rows(r, LoadedFKSettings(), q.data(), loads.data(), rows, false, 1, one.output());
  loaded_fk_rows(r, LoadedFKSettings(), q.data(), loads.data(), rows, false, 3, three.output());
  EXPECT_EQ(one.p, three.p);
  EXPECT_EQ(one.jac, three.jac);
  EXPECT_EQ(one.stab, three.stab);
  LoadedForwardKinematics fk(r);
  LoadedDerivatives der;
  for (std::size_t k = 0; k < rows; k += 7) {
    const LoadedFKResult& res = fk.solve(q.data() + k * nj, loads[k]);
    ASSERT_TRUE(res.converged);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(one.p[3 * k + c], res.tip.p[c]);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(one.bm[3 * k + c], res.base_moment[c]);
    EXPECT_EQ(one.lv[k], res.load_levels);
    EXPECT_EQ(one.strain[k], res.max_strain);
    fk.derivatives(kJointJacobian | kCompliance | kStability, der);
    for (int c = 0; c < 6 * nj; ++c) EXPECT_EQ(one.jac[k * 6 * nj + c], der.joint_jacobian[c]);
    for (int c = 0; c < 36; ++c) EXPECT_EQ(one.comp[k * 36 + c], der.compliance[c]);
    EXPECT_EQ(one.stab[k], der.stability);
  }
}
