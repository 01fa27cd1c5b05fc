// The tip pass in SIMD lanes (src/detail/tip_lanes.hpp) against the
// one-configuration pass: lanes of different tables of one structure, with
// different step counts, a partial set of lanes, huge angles, and a lane of NaN
// beside good ones.
#include "detail/tip_lanes.hpp"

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

}  // namespace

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
      detail::solve_tip_lanes(in, r.num_tubes(), out);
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
}

TEST(TipLanes, ANaNLaneLeavesTheOthersAlone) {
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
  detail::solve_tip_lanes(in, r.num_tubes(), out);
  EXPECT_TRUE(std::isnan(out.tip[2].p[0]));
  TipSolver solver(r);
  TipSolution sol;
  for (int k : {0, 1, 3, 7}) {
    solver.set_offsets(l.offsets[static_cast<size_t>(k)].data());
    solver.solve(l.psi[static_cast<size_t>(k)].data(), kTipShape, sol);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(out.tip[k].p[i], sol.tip.p[i], 1e-13) << "lane " << k;
  }
}
