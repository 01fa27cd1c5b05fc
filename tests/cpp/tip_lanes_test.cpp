// The tip pass in SIMD lanes (src/detail/tip_lanes.hpp) against the
// one-configuration pass: lanes of different tables of one structure, with
// different step counts, a partial set of lanes, huge angles, and a lane of NaN
// beside good ones; in each build of the pass the CPU runs (AVX-512, AVX2, baseline).
#include "detail/tip_lanes.hpp"

#include "detail/cpu_levels.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "ctrkit/tip_ivp.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

struct Lanes {
  std::vector<std::unique_ptr<SegmentTable>> tables;
  std::vector<std::vector<double>> offsets, psi;
};

// Up to `count` tables of dupont2010 with the structure of the first, at random
// l3 and angles (angles of magnitude `scale`).
Lanes lanes_of_one_structure(const Robot& r, int count, double scale, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Lanes out;
  for (int tries = 0; tries < 1000 && static_cast<int>(out.tables.size()) < count; ++tries) {
    const double l3 = -0.075 + 0.057 * U(rng);
    std::vector<double> offset(3);
    r.reduced_offsets(&l3, offset.data());
    auto t = std::make_unique<SegmentTable>(r);
    t->build(offset.data(), IntegrationSettings());
    if (!out.tables.empty() && !detail::same_lane_structure(*out.tables[0], *t)) continue;
    out.tables.push_back(std::move(t));
    out.offsets.push_back(offset);
    out.psi.push_back({0.0, scale * (2 * U(rng) - 1), scale * (2 * U(rng) - 1)});
  }
  return out;
}

// Runs `body` with each build of the lockstep pass this CPU runs (the tests would
// otherwise see only the best), then goes back to the best.
template <class F>
void in_each_lane_variant(F body) {
  const std::vector<const char*> variants = detail::lane_variants();
  ASSERT_FALSE(variants.empty());
  for (const char* v : variants) {
    ASSERT_TRUE(detail::use_lane_variant(v)) << v;
    EXPECT_STREQ(detail::lane_variant(), v);
    SCOPED_TRACE(v);
    body();
  }
  ASSERT_TRUE(detail::use_lane_variant(variants.front()));
}

}  // namespace

TEST(TipLanes, VariantsAreTheCPUsBestFirst) {
  const std::vector<const char*> variants = detail::lane_variants();
  ASSERT_FALSE(variants.empty());
  EXPECT_STREQ(detail::lane_variant(), variants.front());
  EXPECT_FALSE(detail::use_lane_variant("x86-64-v9"));
  EXPECT_STREQ(detail::lane_variant(), variants.front());
#if CTRKIT_X86_LEVELS
  EXPECT_STREQ(variants.back(), "baseline");  // every x86-64 CPU runs the baseline
#endif
}

TEST(TipLanes, StructureAndSupport) {
  const Robot r = dupont2010();
  SegmentTable a(r), b(r), c(r);
  const double near[3] = {0.0, 0.0, -0.0500}, nearer[3] = {0.0, 0.0, -0.0501}, far[3] = {0.0, 0.0, -0.0185};
  a.build(near, IntegrationSettings());
  b.build(nearer, IntegrationSettings());
  c.build(far, IntegrationSettings());
  EXPECT_TRUE(detail::same_lane_structure(a, a));
  EXPECT_TRUE(detail::same_lane_structure(a, b));  // lengths differ, not the tubes or sections
  EXPECT_FALSE(detail::same_lane_structure(a, c));
  EXPECT_TRUE(detail::lanes_support(a));
  IntegrationSettings six;
  six.order = 6;
  c.build(far, six);
  EXPECT_FALSE(detail::lanes_support(c));
}

TEST(TipLanes, EachLaneIsItsSingleSolve) {
  in_each_lane_variant([&] {
    const Robot r = dupont2010();
    std::mt19937 rng(3);
    for (double scale : {3.2, 1e9}) {  // 1e9 rad: where fast_sincos hands over to the library
      for (int count : {8, 3}) {
        const Lanes l = lanes_of_one_structure(r, count, scale, rng);
        ASSERT_EQ(static_cast<int>(l.tables.size()), count);
        detail::TipLanesInput in;
        in.lanes = count;
        bool steps_differ = false;
        for (int k = 0; k < count; ++k) {
          in.table[k] = l.tables[static_cast<size_t>(k)].get();
          in.psi[k] = l.psi[static_cast<size_t>(k)].data();
          steps_differ |= l.tables[static_cast<size_t>(k)]->total_steps() != l.tables[0]->total_steps();
        }
        if (count == 8) EXPECT_TRUE(steps_differ);  // the held lanes are exercised
        detail::TipLanesOutput out;
        detail::solve_tip_lanes(in, r.num_tubes(), kTipShape, out);
        TipSolver solver(r);
        TipSolution sol;
        for (int k = 0; k < count; ++k) {
          solver.set_offsets(l.offsets[static_cast<size_t>(k)].data());
          solver.solve(l.psi[static_cast<size_t>(k)].data(), kTipShape, sol);
          for (int i = 0; i < 3; ++i) {
            EXPECT_NEAR(out.proximal[k][i], sol.proximal[i], 1e-15 * std::max(1.0, scale)) << "lane " << k;
            EXPECT_NEAR(out.tip[k].p[i], sol.tip.p[i], 1e-13) << "lane " << k;
            for (int j = 0; j < 3; ++j) EXPECT_NEAR(out.tip[k].R(i, j), sol.tip.R(i, j), 1e-12) << "lane " << k;
          }
        }
      }
    }
  });
}

TEST(TipLanes, ANaNLaneLeavesTheOthersAlone) {
  in_each_lane_variant([&] {
    const Robot r = dupont2010();
    std::mt19937 rng(5);
    Lanes l = lanes_of_one_structure(r, 8, 3.0, rng);
    ASSERT_EQ(l.tables.size(), 8u);
    l.psi[2][1] = std::nan("");
    detail::TipLanesInput in;
    in.lanes = 8;
    for (int k = 0; k < 8; ++k) {
      in.table[k] = l.tables[static_cast<size_t>(k)].get();
      in.psi[k] = l.psi[static_cast<size_t>(k)].data();
    }
    detail::TipLanesOutput out;
    detail::solve_tip_lanes(in, r.num_tubes(), kTipShape, out);
    EXPECT_TRUE(std::isnan(out.tip[2].p[0]));
    TipSolver solver(r);
    TipSolution sol;
    for (int k : {0, 1, 3, 7}) {
      solver.set_offsets(l.offsets[static_cast<size_t>(k)].data());
      solver.solve(l.psi[static_cast<size_t>(k)].data(), kTipShape, sol);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(out.tip[k].p[i], sol.tip.p[i], 1e-13) << "lane " << k;
    }
  });
}

// The variations d proximal / d psi of each lane: the single solve's, on robots of
// two to four tubes.
TEST(TipLanes, VariationsAreTheSingleSolves) {
  in_each_lane_variant([&] {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    for (const char* name : {"twotube", "dupont2010", "niti4"}) {
      const Robot r(shipped_robot(name));
      const int n = r.num_tubes(), nf = r.num_free_translations();
      std::vector<double> t(static_cast<size_t>(nf)), offset(static_cast<size_t>(n));
      for (int j = 0; j < nf; ++j) {
        const TranslationJoint& tj = r.description().translations[static_cast<size_t>(r.free_translations()[j])];
        t[static_cast<size_t>(j)] = 0.5 * (tj.lower + tj.upper);
      }
      r.reduced_offsets(t.data(), offset.data());
      SegmentTable table(r);
      table.build(offset.data(), IntegrationSettings());
      std::vector<std::vector<double>> psi(5, std::vector<double>(static_cast<size_t>(n), 0.0));
      detail::TipLanesInput in;
      in.lanes = 5;
      for (int k = 0; k < 5; ++k) {
        for (int i = 1; i < n; ++i) psi[static_cast<size_t>(k)][static_cast<size_t>(i)] = M_PI * (2 * U(rng) - 1);
        in.table[k] = &table;
        in.psi[k] = psi[static_cast<size_t>(k)].data();
      }
      detail::TipLanesOutput out;
      detail::solve_tip_lanes(in, n, kTipShape | kTipSensitivity, out);
      TipSolver solver(r);
      solver.set_offsets(offset.data());
      TipSolution sol;
      for (int k = 0; k < 5; ++k) {
        solver.solve(psi[static_cast<size_t>(k)].data(), kTipShape | kTipSensitivity, sol);
        for (int i = 0; i < n; ++i) {
          EXPECT_NEAR(out.proximal[k][i], sol.proximal[i], 1e-14) << name;
          for (int col = 0; col < n; ++col)
            EXPECT_NEAR(out.dproximal[k][i][col], sol.dproximal[i][col], 1e-13) << name << " " << i << ", " << col;
        }
        EXPECT_NEAR(out.tip[k].p[0], sol.tip.p[0], 1e-15) << name;
      }
    }
  });
}

// The Jacobi stability measure in lanes (TipLaneBatch with kTipStability): the
// single pass's value and arc length, on robots that can and cannot snap, with
// random translations (many structures, different step counts). Without the
// coupled limits, so that the tubes overlap enough to snap somewhere.
TEST(TipLanes, StabilityIsTheSinglePass) {
  in_each_lane_variant([&] {
    struct Rows final : detail::TipRowSink {
      std::vector<TipSolution> got;
      void row(long r, const TipSolution& s) override { got[static_cast<size_t>(r)] = s; }
    };
    std::mt19937 rng(13);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    int negative = 0;
    for (const char* name : {"dupont2010", "niti6", "niti4", "twotube"}) {
      const Robot r = without_coupled_limits(Robot(shipped_robot(name)));
      const int n = r.num_tubes();
      const int count = 150;
      std::vector<std::vector<double>> q, psi;
      for (int k = 0; k < count; ++k) {
        q.push_back(random_feasible_joints(r, rng));
        std::vector<double> p(static_cast<size_t>(n), 0.0);
        for (int i = 1; i < n; ++i) p[static_cast<size_t>(i)] = M_PI * (2 * U(rng) - 1);
        psi.push_back(p);
      }
      Rows sink;
      sink.got.resize(count);
      detail::TipLaneBatch batch(r, IntegrationSettings(), kTipStability, sink);
      TubePlacement place;
      for (int k = 0; k < count; ++k) {
        r.place(q[static_cast<size_t>(k)].data(), place);
        batch.add(k, place.offset, psi[static_cast<size_t>(k)].data());
      }
      batch.finish();
      TipSolver solver(r);
      TipSolution sol;
      for (int k = 0; k < count; ++k) {
        r.place(q[static_cast<size_t>(k)].data(), place);
        solver.set_offsets(place.offset);
        solver.solve(psi[static_cast<size_t>(k)].data(), kTipStability, sol);
        const TipSolution& got = sink.got[static_cast<size_t>(k)];
        EXPECT_NEAR(got.stability, sol.stability, 1e-12 * std::max(1.0, std::fabs(sol.stability))) << name << " row " << k;
        EXPECT_NEAR(got.stability_s, sol.stability_s, 1e-12) << name << " row " << k;
        for (int i = 1; i < n; ++i) EXPECT_NEAR(got.alpha[i], sol.alpha[i], 1e-13) << name << " row " << k;
        negative += sol.stability <= 0.0;
      }
    }
    EXPECT_GT(negative, 0);  // unstable rows too: the measure's sign is exercised
  });
}
