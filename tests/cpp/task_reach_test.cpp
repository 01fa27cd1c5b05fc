#include "ctrkit/task_reach.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/stability.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// Translation samples inside the joint and coupled limits (rejection), rotations 0.
std::vector<double> translation_samples(const Robot& r, int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = r.num_tubes(), nj = r.num_joints();
  std::vector<double> out, q(static_cast<size_t>(nj), 0.0);
  while (static_cast<int>(out.size()) < count * (nj - n)) {
    for (int j = n; j < nj; ++j) {
      const TranslationJoint& t = r.description().translations[static_cast<size_t>(j - n)];
      q[static_cast<size_t>(j)] = t.lower + (t.upper - t.lower) * U(rng);
    }
    if (r.check_joints(q.data(), nj).empty()) out.insert(out.end(), q.begin() + n, q.end());
  }
  return out;
}

// tests/robots/snap2.yaml: two NiTi tubes, curved tips of radius 50 mm over 0.1 m
// (lambda = 2.28 > pi/2 at full overlap: it snaps), the inner one retractable.
Robot snap2() {
  const double ei1 = 60e9 * M_PI * (std::pow(1.40e-3, 4) - std::pow(1.20e-3, 4)) / 64.0;
  const double ei2 = 60e9 * M_PI * (std::pow(1.10e-3, 4) - std::pow(0.97e-3, 4)) / 64.0;
  RobotDescription d;
  d.tubes = {tube({section(0.1, 0.0, ei1), section(0.1, 0.05, ei1)}),
             tube({section(0.1, 0.0, ei2), section(0.1, 0.05, ei2)})};
  d.translations = {translation({0}, false, 0.0, 0.05), translation({1}, true, -0.1, 0.0)};
  return Robot(d);
}

// A grid of m points per relative distal angle.
std::vector<double> psi_grid(int tubes, int m) {
  std::vector<double> out;
  const int u = tubes - 1;
  int total = 1;
  for (int i = 0; i < u; ++i) total *= m;
  for (int k = 0; k < total; ++k)
    for (int i = 0, c = k; i < u; ++i, c /= m) out.push_back(-M_PI + 2.0 * M_PI * (c % m) / m);
  return out;
}

// Surveys niti6 at 10 translation samples (drawn with `seed`) x 6 x 6 distal angles.
void survey_niti6(TaskReach& reach, unsigned seed) {
  const Robot& r = reach.robot();
  std::mt19937 rng(seed);
  const std::vector<double> tr = translation_samples(r, 10, rng), psi = psi_grid(r.num_tubes(), 6);
  reach.survey(tr.data(), 10, psi.data(), static_cast<int>(psi.size()) / (r.num_tubes() - 1));
}

}  // namespace

TEST(TaskReach, SurveyMinimumIsTheSmallestMeasureOfItsEquilibria) {
  // The survey's minimum against the measure solved one equilibrium at a time
  // (stability_measure on a TipSolver of its own), on niti6 (snap-free by design)
  // and snap2 (snaps where the curves overlap).
  for (const char* file : {"niti6", "snap2"}) {
    const Robot r = std::string(file) == "niti6" ? Robot(shipped_robot("niti6")) : snap2();
    std::mt19937 rng(3);
    const int n = r.num_tubes(), nj = r.num_joints(), K = 6, m = 8;
    const std::vector<double> tr = translation_samples(r, K, rng), psi = psi_grid(n, m);
    const int P = static_cast<int>(psi.size()) / (n - 1);
    ReachSettings s;
    s.stability_margin = 0.2;
    TaskReach reach(r, s);
    const StabilitySurvey& sv = reach.survey(tr.data(), K, psi.data(), P);
    EXPECT_EQ(sv.equilibria, K * P);
    TipSolver tips(r);
    TipSolution work;
    TubePlacement place;
    double lowest = 1.0;
    int above = 0;
    std::vector<double> q(static_cast<size_t>(nj), 0.0), full(static_cast<size_t>(n), 0.0);
    for (int k = 0; k < K; ++k) {
      for (int j = n; j < nj; ++j) q[static_cast<size_t>(j)] = tr[static_cast<size_t>(k * (nj - n) + j - n)];
      r.place(q.data(), place);
      tips.set_offsets(place.offset);
      for (int p = 0; p < P; ++p) {
        for (int i = 1; i < n; ++i) full[static_cast<size_t>(i)] = psi[static_cast<size_t>(p * (n - 1) + i - 1)];
        const double v = stability_measure(tips, full.data(), work).value;
        lowest = std::min(lowest, v);
        above += v >= s.stability_margin;
      }
    }
    EXPECT_EQ(sv.min_stability, lowest) << file;
    EXPECT_EQ(sv.seeds, above) << file;
    if (std::string(file) == "niti6") {
      EXPECT_GT(sv.min_stability, 0.5);  // docs/robot-format.md: >= 0.61 over random joints
    } else {
      EXPECT_LT(sv.min_stability, 0.0);  // snap2 snaps: some sampled equilibrium is unstable
    }
  }
}

TEST(TaskReach, ReachesTipsOfItsJointSpaceCheckedByAnIndependentFK) {
  const Robot r(shipped_robot("niti6"));
  const int n = r.num_tubes(), nj = r.num_joints();
  std::mt19937 rng(11);
  ReachSettings s;
  TaskReach reach(r, s);
  survey_niti6(reach, 11);
  // Goals: cold FK tips of random joint vectors inside the limits, turned anywhere.
  ForwardKinematics fk(r);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<ReachTarget> targets;
  const std::vector<double> goal_tr = translation_samples(r, 8, rng);
  for (int k = 0; k < 8; ++k) {
    std::vector<double> q(static_cast<size_t>(nj));
    for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
    for (int j = n; j < nj; ++j) q[static_cast<size_t>(j)] = goal_tr[static_cast<size_t>(k * (nj - n) + j - n)];
    const FKResult& g = fk.solve(q.data());
    ASSERT_TRUE(g.stable);
    ReachTarget t;
    t.position = g.position();
    t.tangent = g.tangent();
    targets.push_back(t);
  }
  // And one a metre away: never reached.
  ReachTarget far;
  far.position = Vec3(1.0, 0.0, 0.0);
  far.tangent = Vec3(1.0, 0.0, 0.0);
  targets.push_back(far);
  std::vector<ReachOutcome> out(targets.size());
  reach.reach(targets.data(), static_cast<int>(targets.size()), out.data());
  int reached = 0;
  for (size_t k = 0; k + 1 < targets.size(); ++k) {
    if (!out[k].reached) continue;
    ++reached;
    EXPECT_TRUE(r.check_joints(out[k].q, nj).empty());
    const FKResult& c = fk.solve(out[k].q);
    EXPECT_TRUE(c.stable);
    EXPECT_GE(c.stability, s.stability_margin - 1e-9);
    EXPECT_NEAR(out[k].stability, c.stability, 1e-6);  // the outcome's measure is its answer's
    EXPECT_LE((c.position() - targets[k].position).norm(), s.position_tolerance + 1e-9);
    EXPECT_LE(angle_between(c.tangent(), targets[k].tangent), s.angle_tolerance + 1e-9);
    EXPECT_GT(out[k].evaluations, 0);
  }
  EXPECT_GE(reached, 7);  // tips of its own joint space
  EXPECT_FALSE(out.back().reached);
  EXPECT_GT(out.back().position_error, 0.1);
}

TEST(TaskReach, ConesAndPositionOnlyTargetsAcceptWhatTheirTangentAllows) {
  const Robot r(shipped_robot("niti6"));
  const int nj = r.num_joints();
  ReachSettings s;
  TaskReach reach(r, s);
  survey_niti6(reach, 17);
  ForwardKinematics fk(r);
  const double q[6] = {0.3, 1.0, -0.5, -0.16, -0.20, -0.24};
  ASSERT_TRUE(r.check_joints(q, nj).empty()) << r.check_joints(q, nj);
  const FKResult& g = fk.solve(q);
  ASSERT_TRUE(g.stable);
  // The tangent turned 60 degrees away (about an axis normal to it): as an exact
  // tangent out of reach, inside a 70 degree cone reachable, a position alone too.
  const Vec3 t = g.tangent(), normal = t.cross(Vec3::UnitZ()).normalized();
  const Vec3 off = Eigen::AngleAxisd(M_PI / 3.0, normal) * t;
  // A narrow cone around a tangent pointing back toward the base: the position is
  // reached (the loose solve) but no tangent in the cone, so not reached.
  const Vec3 back = Eigen::AngleAxisd(2.0 * M_PI / 3.0, normal) * t;
  ReachTarget exact, cone, point, narrow;
  exact.position = cone.position = point.position = narrow.position = g.position();
  exact.tangent = cone.tangent = off;
  cone.cone = 70.0 * M_PI / 180.0;
  point.cone = M_PI;
  narrow.tangent = back;
  narrow.cone = 10.0 * M_PI / 180.0;
  const ReachTarget targets[4] = {exact, cone, point, narrow};
  ReachOutcome out[4];
  reach.reach(targets, 4, out);
  EXPECT_FALSE(out[0].reached);
  ASSERT_TRUE(out[1].reached);
  ASSERT_TRUE(out[2].reached);
  EXPECT_FALSE(out[3].reached);
  EXPECT_LE(out[3].position_error, s.position_tolerance);
  EXPECT_GT(out[3].angle_error, narrow.cone);
  for (int k = 1; k < 3; ++k) {
    const FKResult& c = fk.solve(out[k].q);
    EXPECT_TRUE(c.stable);
    EXPECT_LE((c.position() - g.position()).norm(), s.position_tolerance + 1e-9);
  }
  const FKResult& c = fk.solve(out[1].q);
  EXPECT_LE(angle_between(c.tangent(), off), cone.cone + 1e-9);
}

TEST(TaskReach, WithoutSeedsTheExactIKsColdStartStillReaches) {
  // A margin no equilibrium meets (1 - 1e-12: only uncoupled tubes) leaves no seed.
  const Robot r(shipped_robot("niti6"));
  const int n = r.num_tubes();
  std::mt19937 rng(2);
  const std::vector<double> tr = translation_samples(r, 2, rng), psi = psi_grid(n, 4);
  ReachSettings s;
  s.stability_margin = 0.0;
  TaskReach reach(r, s);
  ForwardKinematics fk(r);
  const double q[6] = {0.0, 0.5, 0.2, -0.16, -0.20, -0.24};
  const FKResult& g = fk.solve(q);
  ReachTarget t;
  t.position = g.position();
  t.tangent = g.tangent();
  ReachOutcome out;
  reach.survey(tr.data(), 0, psi.data(), static_cast<int>(psi.size()) / (n - 1));
  reach.reach(&t, 1, &out);
  EXPECT_TRUE(out.reached);
  EXPECT_EQ(out.tries, 1);
}

TEST(TaskReach, RefusesBadSettingsAndSamples) {
  const Robot r(shipped_robot("niti6"));
  ReachSettings s;
  s.stability_margin = 1.0;
  EXPECT_THROW(TaskReach(r, s), std::invalid_argument);
  s = ReachSettings();
  s.seeds_per_target = 0;
  EXPECT_THROW(TaskReach(r, s), std::invalid_argument);
  TaskReach reach(r, ReachSettings());
  const double outside[3] = {0.0, 0.0, 0.0};  // l = 0: beyond the translation limits
  const double psi[2] = {0.0, 0.0};
  EXPECT_THROW(reach.survey(outside, 1, psi, 1), std::invalid_argument);
}
