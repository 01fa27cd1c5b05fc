// Row-parallel batches (batch.hpp): every row once, in contiguous chunks, the
// first exception passed on after every chunk has finished, and a batch of FK
// solves that gives the same bits on one thread as on several. Runs under TSan
// in CI (tools/run_sanitizers.sh).
#include "ctrkit/batch.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <stdexcept>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

TEST(Batch, ThreadsAreBoundedByTheRows) {
  EXPECT_EQ(batch_threads(4, 10), 1);  // too few rows to pay for a thread
  EXPECT_EQ(batch_threads(4, 2 * kMinRowsPerThread), 2);
  EXPECT_EQ(batch_threads(3, 100 * kMinRowsPerThread), 3);
  EXPECT_GE(batch_threads(0, 100 * kMinRowsPerThread), 1);
  EXPECT_EQ(batch_threads(-2, 0), 1);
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

TEST(Batch, FKOverThreadsGivesTheBitsOfOneThread) {
  const Robot r = dupont2010();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const std::size_t rows = 300;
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
  auto run = [&](int threads) {
    std::vector<double> tips(rows * 3);
    parallel_rows(rows, threads, [&](std::size_t begin, std::size_t end) {
      ForwardKinematics fk(r);
      for (std::size_t k = begin; k < end; ++k) {
        const FKResult& res = fk.solve(q.data() + k * nj);
        for (int c = 0; c < 3; ++c) tips[3 * k + c] = res.tip.p[c];
      }
    });
    return tips;
  };
  const std::vector<double> one = run(1), three = run(3);
  for (std::size_t k = 0; k < one.size(); ++k) ASSERT_EQ(one[k], three[k]) << "value " << k;
}
