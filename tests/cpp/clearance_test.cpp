#include "ctrkit/clearance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ctrkit/shape.hpp"
#include "test_meshes.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Two straight tubes (OD 3 and 1.6 mm), each translated on its own: the backbone
// is the z axis from l1 to the tip.
Robot straight_robot() {
  RobotDescription d;
  d.tubes = {tube({section(0.10, 0.0, 1.0)}, 3e-3, 2.6e-3), tube({section(0.16, 0.0, 0.5)}, 1.6e-3, 1.2e-3)};
  d.translations = {translation({0}, false, 0.0, 0.02), translation({1}, true, 0.0, 0.05)};
  return Robot(d);
}

// Two obstacle spheres near the backbones' reach; with `chamber`, inside a box too
// (a grid of the box would take long: its band is 0.3 m^2 of walls).
std::shared_ptr<Anatomy> posts(bool chamber, bool grid) {
  auto a = std::make_shared<Anatomy>();
  if (chamber) {
    const double lo[3] = {-0.09, -0.09, -0.02}, hi[3] = {0.09, 0.09, 0.3};
    a->add(box_mesh(lo, hi).build(AnatomySide::kInside, "chamber"));
  }
  const double c1[3] = {0.03, 0.0, 0.17}, c2[3] = {-0.02, 0.025, 0.12};
  a->add(sphere_mesh(0.012, c1, 2).build(AnatomySide::kOutside, "post1"));
  a->add(sphere_mesh(0.008, c2, 2).build(AnatomySide::kOutside, "post2"));
  if (grid) {
    AnatomyFieldSettings s;
    s.threads = 1;
    a->build_field(s);
  }
  return a;
}
std::shared_ptr<Anatomy> chamber(bool grid) { return posts(true, grid); }

double brute_force(const Robot& r, const Anatomy& a, const ForwardKinematics& fk, const double* q, double ds) {
  return brute_force_clearance(r, a, fk, q, ds);
}

}  // namespace

TEST(Clearance, StraightRobotOnTheAxisOfALumen) {
  const Robot r = straight_robot();
  auto a = std::make_shared<Anatomy>();
  const int sides = 64;
  a->add(lumen_mesh(0.005, -0.01, 0.4, sides, 20).build(AnatomySide::kInside));
  ForwardKinematics fk(r);
  const double q[4] = {0.3, -0.2, 0.01, 0.03};
  ASSERT_TRUE(fk.solve(q).converged);
  ClearanceSettings s;
  s.exact = true;
  BackboneClearance c(r, a, s);
  const ClearanceResult& res = c.evaluate(fk, q, INFINITY);
  ASSERT_TRUE(res.valid);
  // Every point of the axis is the facets' apothem from the wall; tube 1 is the wider.
  EXPECT_NEAR(res.closest.clearance, 0.005 * std::cos(kPi / sides) - 1.5e-3, 1e-12);
  EXPECT_EQ(res.closest.tube, 0);
  EXPECT_NEAR(res.closest.point.x(), 0.0, 1e-12);
  EXPECT_NEAR(res.closest.surface_point.norm() - res.closest.point.norm(), 0.0, 2e-3);
  EXPECT_NEAR((res.closest.surface_point - res.closest.point).norm(), 1.5e-3, 1e-12);
  EXPECT_NEAR(std::hypot(res.closest.anatomy_point.x(), res.closest.anatomy_point.y()),
              0.005 * std::cos(kPi / sides), 1e-12);
  // Backbone: the z axis from l1.
  Vec3 p, t;
  c.backbone_at(0.05, p, t);
  EXPECT_NEAR((p - Vec3(0, 0, 0.06)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((t - Vec3(0, 0, 1)).norm(), 0.0, 1e-12);
  // A robot through the far cap: negative clearance there.
  const double deep[4] = {0.0, 0.0, 0.02, 0.05};  // tip at 0.02 + 0.05 + 0.16 = 0.23 m
  auto short_lumen = std::make_shared<Anatomy>();
  short_lumen->add(lumen_mesh(0.005, -0.01, 0.2, sides, 10).build(AnatomySide::kInside));
  BackboneClearance c2(r, short_lumen, s);
  ASSERT_TRUE(fk.solve(deep).converged);
  const ClearanceResult& through = c2.evaluate(fk, deep, INFINITY);
  EXPECT_NEAR(through.closest.clearance, -(0.23 - 0.2) - 0.8e-3, 1e-12);
  EXPECT_EQ(through.closest.tube, 1);
  EXPECT_NEAR(through.closest.s, 0.21, 1e-12);
}

TEST(Clearance, MatchesBruteForceOverTheBackbone) {
  for (const std::string name : {"dupont2010", "niti6"}) {
    const Robot r(shipped_robot(name));
    const auto exact_anatomy = chamber(false);
    const auto posts_exact = posts(false, false), posts_grid = posts(false, true);
    ForwardKinematics fk(r);
    ClearanceSettings s;
    s.exact = true;
    BackboneClearance exact(r, exact_anatomy, s);
    BackboneClearance grid(r, posts_grid), grid_ref(r, posts_exact, s);
    std::mt19937 rng(17);
    double worst_exact = 0.0, worst_grid = 0.0;
    for (int k = 0; k < 12; ++k) {
      const std::vector<double> q = random_feasible_joints(r, rng);
      if (!fk.solve(q.data()).converged) continue;
      const double ref = brute_force(r, *exact_anatomy, fk, q.data(), 1e-4);
      const ClearanceResult& e = exact.evaluate(fk, q.data(), INFINITY);
      ASSERT_TRUE(e.valid);
      // The sampled minimum is above the true one by the sampling error only.
      // Through a post (< 0) the distance is the polyhedron's, kinked at every face.
      EXPECT_NEAR(e.closest.clearance, ref, ref > 0.0 ? 2e-6 : 2e-5) << name << " " << k;
      worst_exact = std::max(worst_exact, std::fabs(e.closest.clearance - ref));
      // The grid against the exact distance (the posts alone): within the band, close.
      const ClearanceResult& g = grid.evaluate(fk, q.data(), INFINITY);
      const double posts_ref = grid_ref.evaluate(fk, q.data(), INFINITY).closest.clearance;
      ASSERT_TRUE(g.valid);
      const double band = 3e-3 - r.tube(g.closest.tube).outer_diameter / 2;
      if (posts_ref < band) {
        EXPECT_NEAR(g.closest.clearance, posts_ref, 1e-4) << name << " " << k;
        worst_grid = std::max(worst_grid, std::fabs(g.closest.clearance - posts_ref));
      } else {
        EXPECT_GT(g.closest.clearance, band - 4.4e-4);
      }
      // With a threshold below it, the screening alone certifies it.
      const ClearanceResult& screened = exact.evaluate(fk, q.data(), ref - 1e-3);
      EXPECT_EQ(screened.num_minima, 0);
      EXPECT_GE(screened.closest.clearance, ref - 1e-6);
    }
    RecordProperty(name + "_worst_exact", std::to_string(worst_exact));
    RecordProperty(name + "_worst_grid", std::to_string(worst_grid));
  }
}

TEST(Clearance, BackboneIsTheShapeBetweenNodes) {
  const Robot r(shipped_robot("niti6"));
  ForwardKinematics fk(r);
  ClearanceSettings s;
  s.exact = true;
  BackboneClearance c(r, chamber(false), s);
  std::mt19937 rng(4);
  for (int k = 0; k < 5; ++k) {
    const std::vector<double> q = random_feasible_joints(r, rng);
    ASSERT_TRUE(fk.solve(q.data()).converged);
    c.evaluate(fk, q.data(), INFINITY);
    const double s_max = fk.tip_solver().segments().s_max();
    std::vector<double> at;
    for (int j = 0; j <= 97; ++j) at.push_back(s_max * j / 97);
    const std::vector<BackboneFrame> frames = backbone_shape(fk, q.data(), at);
    for (size_t j = 0; j < at.size(); ++j) {
      Vec3 p, t;
      c.backbone_at(at[j], p, t);
      EXPECT_NEAR((p - frames[j].frame.p).norm(), 0.0, 1e-7) << at[j];
      EXPECT_NEAR((t - frames[j].frame.R.col(2)).norm(), 0.0, 5e-5) << at[j];  // the interpolant's slope
    }
  }
}

TEST(Clearance, BackboneJacobiansMatchFiniteDifferences) {
  for (const std::string name : {"dupont2010", "niti6", "niti4"}) {
    const Robot r(shipped_robot(name));
    const int nj = r.num_joints();
    ForwardKinematics fk(r);
    LoadedForwardKinematics lfk(r);
    std::mt19937 rng(9);
    for (int k = 0; k < 4; ++k) {
      std::vector<double> q = random_feasible_joints(r, rng);
      const FKResult& res = fk.solve(q.data());
      ASSERT_TRUE(res.converged);
      // The loaded solver at zero load: the same solution.
      lfk.solve(q.data(), TipWrench{});
      const double s_max = lfk.segments().s_max();
      // Arc lengths inside (not on a moving break: the derivative is one-sided there).
      const double at[4] = {0.0137, 0.31 * s_max, 0.77 * s_max, s_max};
      double J[4 * 3 * kMaxJoints];
      LoadedDerivatives tip;
      lfk.backbone_jacobians(at, 4, J, &tip);
      LoadedDerivatives ref;
      lfk.derivatives(kJointJacobian, ref);
      // The extra breaks change the integration steps: the same to the integration error.
      for (int j = 0; j < 3 * nj; ++j) EXPECT_NEAR(tip.joint_jacobian[j], ref.joint_jacobian[j], 1e-7);
      for (int j = 0; j < nj; ++j) {
        const double h = j < r.num_tubes() ? 1e-6 : 1e-7;
        std::vector<double> qp = q, qm = q;
        qp[static_cast<size_t>(j)] += h;
        qm[static_cast<size_t>(j)] -= h;
        std::vector<double> sp(at, at + 4), sm(at, at + 4);
        ForwardKinematics fp(r), fm(r);
        ASSERT_TRUE(fp.solve(qp.data(), res.twist).converged);
        ASSERT_TRUE(fm.solve(qm.data(), res.twist).converged);
        // The tip moves with the joints: compare it at its own arc length.
        sp[3] = fp.tip_solver().segments().s_max();
        sm[3] = fm.tip_solver().segments().s_max();
        const auto a = backbone_shape(fp, qp.data(), sp), b = backbone_shape(fm, qm.data(), sm);
        for (int p = 0; p < 4; ++p) {
          const Vec3 fd = (a[static_cast<size_t>(p)].frame.p - b[static_cast<size_t>(p)].frame.p) / (2 * h);
          for (int row = 0; row < 3; ++row)
            EXPECT_NEAR(J[(3 * p + row) * nj + j], fd[row], 2e-5 * (1.0 + fd.norm()))
                << name << " q" << j << " point " << p << " row " << row;
        }
      }
    }
  }
}

TEST(Clearance, GradientIsTheMinimumsDerivative) {
  const Robot r(shipped_robot("dupont2010"));
  const int nj = r.num_joints();
  const auto anatomy = chamber(false);
  ClearanceSettings s;
  s.exact = true;
  s.sample_spacing = 2e-4;
  BackboneClearance c(r, anatomy, s);
  ForwardKinematics fk(r);
  LoadedForwardKinematics lfk(r);
  std::mt19937 rng(23);
  int checked = 0;
  for (int k = 0; k < 40 && checked < 4; ++k) {
    std::vector<double> q = random_feasible_joints(r, rng);
    const FKResult& res = fk.solve(q.data());
    if (!res.converged) continue;
    const ClearanceResult& cr = c.evaluate(fk, q.data(), 0.02);
    // Near a post, not through it: inside a polyhedron its distance has kinks everywhere.
    if (cr.num_minima == 0 || cr.minima[0].mesh == 0 || cr.minima[0].clearance <= 0.0) continue;
    const double s0 = cr.minima[0].s;
    if (s0 < 1e-3 || s0 > fk.tip_solver().segments().s_max() - 1e-3) continue;  // an end: a kink
    lfk.solve(q.data(), TipWrench{});
    double g[kMaxClearanceMinima * kMaxJoints];
    c.gradients(lfk, g);
    const double f0 = cr.minima[0].clearance;
    for (int j = 0; j < nj; ++j) {
      const double h = j < r.num_tubes() ? 1e-5 : 1e-6;
      double v[2];
      for (int side = 0; side < 2; ++side) {
        std::vector<double> qq = q;
        qq[static_cast<size_t>(j)] += side == 0 ? h : -h;
        ForwardKinematics f2(r);
        ASSERT_TRUE(f2.solve(qq.data(), res.twist).converged);
        v[side] = c.evaluate(f2, qq.data(), 0.02).minima[0].clearance;
      }
      const double fd = (v[0] - v[1]) / (2 * h);
      EXPECT_NEAR(g[j], fd, 2e-3 * std::fabs(fd) + 1e-5) << "q" << j << " f0 " << f0;
    }
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

TEST(Clearance, JointClearanceIsTheFKThenTheMeasure) {
  // The joints-in form (scripts, the Python package): the exact FK, then the measure
  // on its solution, bit for bit; the gradient from the zero-load solve; a batch of
  // rows their smallest clearances.
  const Robot r(shipped_robot("dupont2010"));
  const int nj = r.num_joints();
  const auto anatomy = chamber(false);
  ClearanceSettings s;
  s.exact = true;
  JointClearance joint(r, anatomy, s);
  BackboneClearance c(r, anatomy, s);
  ForwardKinematics fk(r);
  LoadedForwardKinematics lfk(r);
  std::mt19937 rng(29);
  std::vector<double> rows;
  for (int k = 0; k < 6; ++k) {
    std::vector<double> q = random_feasible_joints(r, rng);
    rows.insert(rows.end(), q.begin(), q.end());
    ASSERT_TRUE(fk.solve(q.data()).converged);
    const ClearanceResult& want = c.evaluate(fk, q.data(), 0.02);
    const ClearanceResult* got = joint.at(q.data(), 0.02);
    ASSERT_NE(got, nullptr);
    EXPECT_EQ(got->closest.clearance, want.closest.clearance);
    EXPECT_EQ(got->closest.s, want.closest.s);
    ASSERT_EQ(got->num_minima, want.num_minima);
    if (want.num_minima > 0) {
      double g1[kMaxClearanceMinima * kMaxJoints], g2[kMaxClearanceMinima * kMaxJoints];
      joint.gradients(q.data(), g1);
      lfk.solve(q.data(), TipWrench{});
      c.gradients(lfk, g2);
      for (int j = 0; j < want.num_minima * nj; ++j) EXPECT_EQ(g1[j], g2[j]);
    }
  }
  std::vector<double> smallest(6);
  joint.smallest(rows.data(), 6, smallest.data());
  for (int k = 0; k < 6; ++k) {
    ASSERT_TRUE(fk.solve(rows.data() + k * nj).converged);
    EXPECT_EQ(smallest[static_cast<size_t>(k)],
              c.evaluate(fk, rows.data() + k * nj, std::numeric_limits<double>::infinity()).closest.clearance);
  }
}

TEST(Clearance, RefusesWhatItCannotMeasure) {
  const Robot r = single_arc();  // no outer diameter
  ClearanceSettings exact;
  exact.exact = true;
  try {
    BackboneClearance c(r, chamber(false), exact);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has no outer_diameter"), std::string::npos) << e.what();
  }
  EXPECT_THROW(BackboneClearance(straight_robot(), chamber(false), ClearanceSettings{}), std::invalid_argument);
}
