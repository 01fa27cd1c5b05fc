#include "ctrkit/loaded_kinematics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

/// One tube of a single section (curvature kappa), fixed: q = (theta1).
Robot single_tube(double length, double kappa, double ei, double gj, double od = 0.0) {
  RobotDescription d;
  Section s;
  s.length = length;
  s.curvature = kappa;
  s.bending_stiffness = ei;
  s.torsional_stiffness = gj;
  d.tubes = {tube({s}, od)};
  return Robot(d);
}

// Central differences of solves need them converged far below the default
// tolerance: a residual e moves a difference quotient by about e / h. Probes start
// from a solution without its kept Jacobian (probe_start), so that every step is a
// full Newton step and the last one lands at the rounding floor, not just under
// the tolerance as the secant steps do.
LoadedFKSettings tight_solves() {
  LoadedFKSettings s;
  s.tolerance = 1e-14;
  return s;
}

LoadedFKResult probe_start(const LoadedFKResult& solution) {
  LoadedFKResult start = solution;
  start.newton_size = 0;
  return start;
}

std::vector<double> random_joints(const Robot& r, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> q(static_cast<size_t>(r.num_joints()));
  for (int i = 0; i < r.num_tubes(); ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
  for (size_t j = 0; j < r.description().translations.size(); ++j) {
    const TranslationJoint& t = r.description().translations[j];
    q[static_cast<size_t>(r.num_tubes()) + j] = t.lower + (t.upper - t.lower) * U(rng);
  }
  return q;
}

TipWrench random_wrench(std::mt19937& rng, double fmax, double mmax) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  TipWrench w;
  w.force = fmax * Vec3(U(rng), U(rng), U(rng));
  w.moment = mmax * Vec3(U(rng), U(rng), U(rng));
  return w;
}

// Independent planar elastica (no ctrkit code): a straight rod along z clamped at
// s = 0, tip force (fx, 0, fz) and moment my about y. phi is the tangent's angle
// from z toward x; EI phi' = M_y(s), so EI phi'' = -fx cos phi + fz sin phi with
// EI phi'(L) = my. Shooting on phi'(0) (secant), RK4 with 20000 steps.
Vec3 planar_elastica(double L, double ei, double fx, double fz, double my, double* tip_angle) {
  auto run = [&](double c, double& phi_l, double& x, double& z) {
    const int N = 20000;
    const double h = L / N;
    double y[4] = {0.0, c, 0.0, 0.0};  // phi, phi', x, z
    auto f = [&](const double* s, double* d) {
      d[0] = s[1];
      d[1] = (-fx * std::cos(s[0]) + fz * std::sin(s[0])) / ei;
      d[2] = std::sin(s[0]);
      d[3] = std::cos(s[0]);
    };
    for (int k = 0; k < N; ++k) {
      double k1[4], k2[4], k3[4], k4[4], t[4];
      f(y, k1);
      for (int i = 0; i < 4; ++i) t[i] = y[i] + 0.5 * h * k1[i];
      f(t, k2);
      for (int i = 0; i < 4; ++i) t[i] = y[i] + 0.5 * h * k2[i];
      f(t, k3);
      for (int i = 0; i < 4; ++i) t[i] = y[i] + h * k3[i];
      f(t, k4);
      for (int i = 0; i < 4; ++i) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    phi_l = y[0];
    x = y[2];
    z = y[3];
    return ei * y[1] - my;
  };
  double c0 = (my + fx * L) / ei * 0.5, c1 = c0 * 1.1 + 1e-3;
  double phi, x, z;
  double r0 = run(c0, phi, x, z), r1 = run(c1, phi, x, z);
  for (int it = 0; it < 60 && std::fabs(r1) > 1e-14 * (std::fabs(my) + std::fabs(fx) * L + 1e-30);
       ++it) {
    const double c2 = c1 - r1 * (c1 - c0) / (r1 - r0);
    c0 = c1;
    r0 = r1;
    c1 = c2;
    r1 = run(c1, phi, x, z);
  }
  run(c1, phi, x, z);
  if (tip_angle != nullptr) *tip_angle = phi;
  return Vec3(x, 0.0, z);
}

// Central differences of the tip (position, rotation vector) of a solver.
template <class Solve>
Eigen::Matrix<double, 6, 1> central(Solve solve, double h) {
  const LoadedFKResult plus = solve(h), minus = solve(-h);
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = (plus.tip.p - minus.tip.p) / (2 * h);
  d.tail<3>() = log_so3(plus.tip.R * minus.tip.R.transpose()) / (2 * h);
  return d;
}

// Relative disagreement of an analytic column with its finite difference, per
// block (position, rotation), each relative to its own size or, when that is
// (nearly) zero, to the other block's at the robot's length scale ell: a base
// translation moves the tip without turning it.
double disagreement(const Eigen::Matrix<double, 6, 1>& a, const Eigen::Matrix<double, 6, 1>& fd) {
  const double ell = 0.1;  // m
  const double np = fd.head<3>().norm(), nr = fd.tail<3>().norm();
  const double ep = (a.head<3>() - fd.head<3>()).norm() / std::max(np, ell * nr);
  const double er = (a.tail<3>() - fd.tail<3>()).norm() / std::max(nr, np / ell);
  return std::max(ep, er);
}

}  // namespace

// A robot with relative stiffness has no load scale: it solves without load
// (calibration needs that) but refuses a load and the compliance, saying why.
TEST(LoadedKinematics, RelativeStiffnessSolvesOnlyWithoutLoad) {
  RobotDescription d = dupont2010_description();
  d.relative_stiffness = true;
  Robot r(d);
  LoadedForwardKinematics fk(r);
  ForwardKinematics unloaded(r);
  const double q[5] = {0.3, 1.0, 2.5, 0.01, -0.05};
  EXPECT_LT((fk.solve(q, TipWrench{}).tip.p - unloaded.solve(q).tip.p).norm(), 1e-12);
  LoadedDerivatives der;
  EXPECT_NO_THROW(fk.derivatives(kJointJacobian | kStability, der));
  for (int k = 0; k < 2; ++k) {
    try {
      if (k == 0) {
        TipWrench w;
        w.force.x() = 0.01;
        fk.solve(q, w);
      } else {
        fk.derivatives(kCompliance, der);
      }
      FAIL() << "no error";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("relative"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("dupont2010"), std::string::npos) << e.what();
    }
  }
}

// Derivatives with respect to the section parameters (EI, GJ, curvature) match
// central differences of solves of the changed robot.
TEST(LoadedKinematics, SectionParameterDerivativesMatchCentralDifferences) {
  std::mt19937 rng(21);
  for (const RobotDescription& desc : {niti4().description(), dupont2010_description()}) {
    Robot r(desc);
    const bool loaded = desc.name == "niti4";
    int sections = 0;
    for (const Tube& t : desc.tubes) sections += static_cast<int>(t.sections.size());
    // One direction per parameter kind and section.
    std::vector<SectionChange> dirs(static_cast<size_t>(3 * sections * sections));
    for (int s = 0; s < sections; ++s) {
      dirs[static_cast<size_t>((3 * s + 0) * sections + s)].bending_stiffness = 1.0;
      dirs[static_cast<size_t>((3 * s + 1) * sections + s)].torsional_stiffness = 1.0;
      dirs[static_cast<size_t>((3 * s + 2) * sections + s)].curvature = 1.0;
    }
    const int count = 3 * sections;
    for (int trial = 0; trial < 3; ++trial) {
      const std::vector<double> q = random_joints(r, rng);
      const TipWrench w = loaded ? random_wrench(rng, 0.2, 2e-3) : TipWrench{};
      LoadedForwardKinematics fk(r);
      const LoadedFKResult base = fk.solve(q.data(), w), start = probe_start(base);
      ASSERT_TRUE(base.converged);
      std::vector<double> dtip(static_cast<size_t>(6 * count));
      fk.parameter_derivatives(dirs.data(), count, dtip.data());
      for (int k = 0; k < count; ++k) {
        const int s = k / 3, kind = k % 3;
        int tube = 0, sec = s;
        while (sec >= static_cast<int>(desc.tubes[static_cast<size_t>(tube)].sections.size()))
          sec -= static_cast<int>(desc.tubes[static_cast<size_t>(tube++)].sections.size());
        const Section& orig = desc.tubes[static_cast<size_t>(tube)].sections[static_cast<size_t>(sec)];
        const double value = kind == 0 ? orig.bending_stiffness
                             : kind == 1 ? orig.torsional_stiffness
                                         : orig.curvature;
        const double h = kind == 2 ? 1e-5 * (1.0 + std::fabs(value)) : 1e-5 * value;
        auto solve = [&](double e) {
          RobotDescription changed = desc;
          Section& x = changed.tubes[static_cast<size_t>(tube)].sections[static_cast<size_t>(sec)];
          (kind == 0 ? x.bending_stiffness : kind == 1 ? x.torsional_stiffness : x.curvature) += e;
          Robot rc(changed);
          LoadedForwardKinematics probe(rc, tight_solves());
          return LoadedFKResult(probe.solve(q.data(), w, &start));
        };
        Eigen::Matrix<double, 6, 1> a;
        for (int row = 0; row < 6; ++row) a[row] = dtip[static_cast<size_t>(row * count + k)];
        const Eigen::Matrix<double, 6, 1> fd = central(solve, h);
        if (fd.norm() * std::fabs(h) < 1e-13) {  // no effect (a straight section's curvature...)
          EXPECT_LT(a.norm() * std::fabs(h), 1e-12) << desc.name << " parameter " << k;
          continue;
        }
        EXPECT_LT(disagreement(a, fd), 1e-6) << desc.name << " parameter " << k << "\n"
                           << a.transpose() << "\n" << fd.transpose();
      }
    }
  }
}

TEST(LoadedKinematics, RefusesNonFiniteInput) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r);
  std::vector<double> q = {0, 0, 0, 0, 0.01, -0.02, -0.05, -0.07};
  TipWrench w;
  w.force.x() = std::nan("");
  EXPECT_THROW(fk.solve(q.data(), w), std::invalid_argument);
  w.force.x() = 0.0;
  w.moment.z() = INFINITY;
  EXPECT_THROW(fk.solve(q.data(), w), std::invalid_argument);
  q[0] = std::nan("");
  EXPECT_THROW(fk.solve(q.data(), TipWrench{}), std::invalid_argument);
}

// With no load the loaded solver is the unloaded model: the same tip to 1e-12 m (both
// shooting to 1e-13 rad).
TEST(LoadedKinematics, ZeroLoadReproducesTheUnloadedSolution) {
  std::mt19937 rng(5);
  // dupont2010's file gives relative stiffnesses, which a load refuses; at zero
  // load its ratios may be read as N m^2 (the shapes depend on ratios only).
  RobotDescription dupont_as_absolute = dupont2010_description();
  dupont_as_absolute.relative_stiffness = false;
  for (const Robot& r : {niti4(), twotube(), Robot(dupont_as_absolute)}) {
    FKSettings tight;
    tight.tolerance = 1e-13;
    LoadedFKSettings tight_loaded;
    tight_loaded.tolerance = 1e-13;
    ForwardKinematics unloaded(r, tight);
    LoadedForwardKinematics loaded(r, tight_loaded);
    double worst_p = 0.0, worst_r = 0.0;
    for (int k = 0; k < 100; ++k) {
      const std::vector<double> q = random_joints(r, rng);
      const FKResult& a = unloaded.solve(q.data());
      const LoadedFKResult& b = loaded.solve(q.data(), TipWrench{});
      ASSERT_TRUE(a.converged && b.converged) << r.name();
      worst_p = std::max(worst_p, (a.tip.p - b.tip.p).norm());
      worst_r = std::max(worst_r, (a.tip.R - b.tip.R).norm());
      EXPECT_LT(b.base_moment.norm(), 1e-12);
    }
    EXPECT_LT(worst_p, 1e-12) << r.name();
    EXPECT_LT(worst_r, 1e-11) << r.name();
  }
}

// lab3 (examples/my_robot) at joints ForwardKinematics solves (its cold start searches
// the branches) where the plain cold start, from untwisted tubes, does not converge:
// with cold_search the loaded solver starts from the unloaded FK and gives its tip.
TEST(LoadedKinematics, ColdSearchStartsFromTheForwardKinematicsSolution) {
  const Robot robot(load_robot_file(std::string(CTRKIT_ROBOTS_DIR) + "/../../../examples/my_robot/lab3.yaml")
                        .description);
  const double q[5] = {1.857110815419598, 0.5562771109674762, -2.3211779325769144, -0.1933007740882577,
                       -0.2580030198962437};
  ForwardKinematics fk(robot);
  const FKResult& u = fk.solve(q);
  ASSERT_TRUE(u.converged && u.stable);
  // Without the search the cold start is the unloaded Newton solve from the
  // untwisted tubes; here it finds the same solution (this solver's own shooting
  // from there, the start before, did not converge at these joints).
  LoadedForwardKinematics plain(robot);
  const LoadedFKResult& p = plain.solve(q, TipWrench{});
  ASSERT_TRUE(p.converged);
  EXPECT_LT((p.tip.p - u.tip.p).norm(), 1e-12);
  LoadedFKSettings settings;
  settings.cold_search = true;
  LoadedForwardKinematics searched(robot, settings);
  const LoadedFKResult& r = searched.solve(q, TipWrench{});
  ASSERT_TRUE(r.converged);
  EXPECT_LT((r.tip.p - u.tip.p).norm(), 1e-12);
  EXPECT_LT((r.tip.R - u.tip.R).norm(), 1e-11);
}

// A straight cantilever with a small tip force: Euler-Bernoulli, deflection
// F L^3 / (3 EI) and slope F L^2 / (2 EI) (relative corrections O((F L^2/EI)^2)).
TEST(LoadedKinematics, SmallForceOnAStraightTubeIsTheCantilever) {
  const double L = 0.2, ei = 0.01;
  Robot r = single_tube(L, 0.0, ei, ei / 1.3);
  LoadedForwardKinematics fk(r);
  const double F = 1e-5 * ei / (L * L);
  for (double theta : {0.0, 0.7}) {
    for (int axis = 0; axis < 2; ++axis) {
      TipWrench w;
      w.force[axis] = F;
      const double q[1] = {theta};
      const LoadedFKResult& res = fk.solve(q, w);
      ASSERT_TRUE(res.converged);
      const double deflection = F * L * L * L / (3 * ei), slope = F * L * L / (2 * ei);
      EXPECT_NEAR(res.position()[axis], deflection, 1e-9 * deflection);
      EXPECT_NEAR(res.position()[1 - axis], 0.0, 1e-15);
      EXPECT_NEAR(std::asin(res.tangent()[axis]), slope, 1e-9 * slope);
      // The base holds the moment p_tip x F.
      EXPECT_LT((res.base_moment - res.position().cross(w.force)).norm(), 1e-15 * F * L);
    }
  }
}

// Large loads: the elastica, from an independent planar shooting solver.
TEST(LoadedKinematics, LargeForceIsTheElastica) {
  const double L = 0.2, ei = 0.01;
  Robot r = single_tube(L, 0.0, ei, ei / 1.3);
  LoadedForwardKinematics fk(r);
  struct Case {
    double fx, fz, my;
  };
  // F L^2 / EI up to 8: tip angles beyond 90 degrees; with axial compression too.
  for (const Case& c : {Case{0.5, 0.0, 0.0}, Case{2.0, 0.0, 0.0}, Case{1.0, -0.5, 0.0},
                        Case{0.5, 0.3, -0.02}}) {
    TipWrench w;
    w.force = Vec3(c.fx, 0.0, c.fz);
    w.moment = Vec3(0.0, c.my, 0.0);
    const double q[1] = {0.0};
    const LoadedFKResult& res = fk.solve(q, w);
    ASSERT_TRUE(res.converged) << c.fx;
    double phi;
    const Vec3 expected = planar_elastica(L, ei, c.fx, c.fz, c.my, &phi);
    EXPECT_LT((res.position() - expected).norm(), 2e-9) << c.fx << " tip " << expected.transpose();
    EXPECT_NEAR(std::atan2(res.tangent().x(), res.tangent().z()), phi, 1e-8);
  }
}

// A curved tube with a moment about its bending axis stays an arc, of curvature
// kappa + M / EI; a moment about the tangent twists it by M L / GJ.
TEST(LoadedKinematics, TipMomentOnACurvedTubeChangesItsCurvature) {
  const double L = 0.1, kappa = 5.0, ei = 0.02, gj = ei / 1.3;
  Robot r = single_tube(L, kappa, ei, gj);
  LoadedForwardKinematics fk(r);
  for (double M : {0.3 * ei * kappa, -0.5 * ei * kappa, 2.0 * ei * kappa}) {
    TipWrench w;
    w.moment = Vec3(0.0, M, 0.0);
    const double q[1] = {0.0};
    const LoadedFKResult& res = fk.solve(q, w);
    ASSERT_TRUE(res.converged);
    const double k = kappa + M / ei;
    const Vec3 arc((1 - std::cos(k * L)) / k, 0.0, std::sin(k * L) / k);
    EXPECT_LT((res.position() - arc).norm(), 1e-10) << M;
    EXPECT_NEAR(std::atan2(res.tangent().x(), res.tangent().z()), k * L, 1e-10);
  }
  // Straight tube, moment about the tangent: a pure twist of the tip frame.
  Robot straight = single_tube(L, 0.0, ei, gj);
  LoadedForwardKinematics fs(straight);
  TipWrench twist;
  twist.moment = Vec3(0.0, 0.0, 1e-3);
  const double q[1] = {0.2};
  const LoadedFKResult& res = fs.solve(q, twist);
  EXPECT_LT((res.position() - Vec3(0, 0, L)).norm(), 1e-14);
  EXPECT_NEAR(std::atan2(res.tip.R(1, 0), res.tip.R(0, 0)), 0.2 + 1e-3 * L / gj, 1e-12);
}

// Translating the whole robot (l1 without a front plate) moves the tip along z.
TEST(LoadedKinematics, BaseTranslationIsRigid) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r);
  std::mt19937 rng(2);
  const std::vector<double> q = random_joints(r, rng);
  const TipWrench w = random_wrench(rng, 0.1, 1e-3);
  const LoadedFKResult a = fk.solve(q.data(), w);
  std::vector<double> q2 = q;
  q2[4] += 0.01;
  const LoadedFKResult b = fk.solve(q2.data(), w);
  EXPECT_LT((b.position() - a.position() - Vec3(0, 0, 0.01)).norm(), 1e-12);
  EXPECT_LT((b.tip.R - a.tip.R).norm(), 1e-11);
}

TEST(LoadedKinematics, WarmStartsConvergeFast) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r);
  std::mt19937 rng(3);
  std::vector<double> q = random_joints(r, rng);
  const TipWrench w = random_wrench(rng, 0.1, 1e-3);
  ASSERT_TRUE(fk.solve(q.data(), w).converged);
  for (int k = 0; k < 50; ++k) {
    q[0] += 1e-3;  // a turn of tube 1 is no rigid motion under load
    q[2] -= 2e-3;
    q[6] += 1e-5;
    const LoadedFKResult& res = fk.solve_warm(q.data(), w);
    ASSERT_TRUE(res.converged);
    EXPECT_LE(res.iterations, 3);
    EXPECT_EQ(res.load_levels, 1);
  }
}

// A warm start steps with the start's kept Newton Jacobian: the solution is the one
// a start without it finds, whether that Jacobian is good or garbage.
TEST(LoadedKinematics, AWarmStartWithTheKeptJacobianFindsTheSameSolution) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r), plain(r);
  std::mt19937 rng(11);
  std::normal_distribution<double> N01(0.0, 1.0);
  const int u = r.num_tubes() + 3;
  for (int k = 0; k < 40; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    const TipWrench w = random_wrench(rng, 0.1, 1e-3);
    std::vector<double> near = q;
    for (int j = 0; j < r.num_joints(); ++j) near[static_cast<size_t>(j)] += j < r.num_tubes() ? 2e-3 : 2e-5;
    r.project_joints(near.data());
    const LoadedFKResult start = fk.solve(near.data(), w);
    ASSERT_TRUE(start.converged);
    ASSERT_EQ(start.newton_size, u);
    LoadedFKResult stripped = start, garbage = start;
    stripped.newton_size = 0;
    for (int i = 0; i < u * u; ++i) garbage.newton_jacobian[i] = N01(rng);
    const LoadedFKResult ref = plain.solve(q.data(), w, &stripped);
    ASSERT_TRUE(ref.converged);
    // derivatives() keeps the exact Jacobian at the solution instead of Newton's last one.
    LoadedDerivatives d;
    fk.solve(near.data(), w);
    fk.derivatives(kCompliance, d);
    const LoadedFKResult exact_kept = fk.last();
    ASSERT_EQ(exact_kept.newton_size, u);
    for (const LoadedFKResult* from : {&start, static_cast<const LoadedFKResult*>(&garbage), &exact_kept}) {
      const LoadedFKResult& res = fk.solve(q.data(), w, from);
      ASSERT_TRUE(res.converged) << k;
      EXPECT_LT((res.position() - ref.position()).norm(), 1e-9) << k;
      EXPECT_LT((res.tip.R - ref.tip.R).norm(), 1e-8) << k;
      EXPECT_EQ(res.newton_size, u);
    }
  }
}

// Without load, turning every tube by the same angle is a rigid rotation about z:
// the kept Jacobian of a solution turned so is the start's, turned (T J T^T in the
// orientation's rows and columns). A warm start from the unturned solution
// converges at its first pass and keeps the turned Jacobian; a cold solve of the
// turned joints finds it afresh.
TEST(LoadedKinematics, TheKeptJacobianTurnsWithTheRobot) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r), cold(r);
  std::mt19937 rng(12);
  const int n = r.num_tubes(), u = n + 3;
  const TipWrench none;
  for (int k = 0; k < 10; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    std::vector<double> turned = q;
    for (int i = 0; i < n; ++i) turned[static_cast<size_t>(i)] = std::remainder(q[static_cast<size_t>(i)] + 1.0, 2 * M_PI);
    const LoadedFKResult start = fk.solve(q.data(), none);
    const LoadedFKResult fresh = cold.solve(turned.data(), none);
    ASSERT_TRUE(start.converged && fresh.converged);
    const LoadedFKResult& warm = fk.solve(turned.data(), none, &start);
    ASSERT_TRUE(warm.converged);
    EXPECT_EQ(warm.iterations, 0);
    ASSERT_EQ(warm.newton_size, u);
    ASSERT_EQ(fresh.newton_size, u);
    double scale = 0.0, diff = 0.0, unturned = 0.0;
    for (int i = 0; i < u * u; ++i) {
      scale = std::max(scale, std::fabs(fresh.newton_jacobian[i]));
      diff = std::max(diff, std::fabs(warm.newton_jacobian[i] - fresh.newton_jacobian[i]));
      unturned = std::max(unturned, std::fabs(start.newton_jacobian[i] - fresh.newton_jacobian[i]));
    }
    EXPECT_LT(diff, 1e-5 * scale) << k;
    EXPECT_GT(unturned, 1e-2 * scale) << k;  // the turn matters: the test can fail
  }
}

// A cold start under load solves on a coarse grid first and refines on the fine one:
// the solution is the fine grid's (the same as without the coarse stage, to the
// tolerance). (Its speed is bench_loads'.)
TEST(LoadedKinematics, ACoarseColdStartFindsTheFineGridsSolution) {
  for (const Robot& r : {niti4(), Robot(shipped_robot("niti6"))}) {
    LoadedFKSettings off;
    off.cold_coarsening = 1;
    LoadedForwardKinematics coarse_first(r), fine_only(r, off);
    std::mt19937 rng(13);
    for (int k = 0; k < 40; ++k) {
      const std::vector<double> q = random_feasible_joints(r, rng);
      const TipWrench w = random_wrench(rng, 0.1, 1e-3);
      const LoadedFKResult& a = coarse_first.solve(q.data(), w);
      const LoadedFKResult& b = fine_only.solve(q.data(), w);
      ASSERT_TRUE(a.converged && b.converged) << r.name() << " " << k;
      EXPECT_LT((a.position() - b.position()).norm(), 1e-10) << r.name() << " " << k;
      EXPECT_LT((a.tip.R - b.tip.R).norm(), 1e-9) << r.name() << " " << k;
    }
  }
  LoadedFKSettings bad;
  bad.cold_coarsening = 0;
  EXPECT_THROW(LoadedForwardKinematics(niti4(), bad), InputError);
  // A grid already near the coarsest the settings allow: the coarse one stays within
  // them (it is nothing the user asked for, so it must not fail on its own).
  LoadedFKSettings coarse_already;
  coarse_already.integration.max_step = 0.5;
  coarse_already.integration.max_turn = 0.8;
  const Robot robot = niti4();  // the solver keeps a reference to it
  LoadedForwardKinematics fk(robot, coarse_already);
  std::mt19937 rng(14);
  const std::vector<double> q = random_feasible_joints(robot, rng);
  EXPECT_TRUE(fk.solve(q.data(), random_wrench(rng, 0.1, 1e-3)).converged);
}

// A load far beyond the tubes' bending scale (niti4 with E in GPa written as
// 70, i.e. 1e9 times too soft) is refused at once with a message about units;
// it ran for over 10 minutes from the CLI before (up to 1e6 steps a segment,
// levels x iterations x line search).
TEST(LoadedKinematics, ALoadNoTubeCarriesIsRefusedNamingTheUnits) {
  RobotDescription soft = niti4().description();
  for (Tube& tube : soft.tubes)
    for (Section& s : tube.sections) {
      s.bending_stiffness *= 1e-9;
      s.torsional_stiffness *= 1e-9;
    }
  Robot r(soft);
  LoadedForwardKinematics fk(r);
  std::mt19937 rng(5);
  const std::vector<double> q = random_joints(r, rng);
  TipWrench w;
  w.force = Vec3(0.05, 0.0, 0.0);
  try {
    fk.solve(q.data(), w);
    FAIL() << "a load 1e9 times beyond the tubes' scale was solved";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("check the robot file's units"), std::string::npos) << e.what();
  }
  // The same load on the real robot is an ordinary one.
  Robot real = niti4();
  LoadedForwardKinematics ok(real);
  EXPECT_TRUE(ok.solve(q.data(), w).converged);
}

// One solve spends at most max_passes integration passes (+ the first and the
// final one), whatever the load; real loads stay far inside the default.
TEST(LoadedKinematics, EverySolveEndsWithinItsPassBudget) {
  Robot r = niti4();
  std::mt19937 rng(7);
  LoadedFKSettings tight;
  tight.max_passes = 10;
  LoadedForwardKinematics fk_tight(r, tight), fk(r);
  int most = 0, cut = 0;
  for (int k = 0; k < 20; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    const TipWrench w = random_wrench(rng, 2.0, 2e-2);
    const LoadedFKResult& full = fk.solve(q.data(), w);
    ASSERT_TRUE(full.converged) << k;
    most = std::max(most, full.passes);
    const LoadedFKResult& res = fk_tight.solve(q.data(), w);
    EXPECT_LE(res.passes, tight.max_passes + 2) << k;
    if (!res.converged) ++cut;
  }
  EXPECT_GT(cut, 0) << "no solve needed more than 10 passes: the budget was not exercised";
  EXPECT_LT(most, LoadedFKSettings().max_passes / 10) << "cold solves of real loads spend " << most;
}

// The strain of a solution is the bending strain at the tubes' outer surface,
// OD / 2 |curvature - precurvature|: a moment M about a curved tube's bending axis
// changes its curvature by M / EI everywhere; a small force on a straight
// cantilever bends its base by F L / EI; a tube alone unloaded keeps its own shape.
TEST(LoadedKinematics, StrainIsTheBendingStrainAtTheOuterSurface) {
  const double L = 0.1, kappa = 5.0, ei = 0.02, gj = ei / 1.3, od = 2e-3;
  Robot arc = single_tube(L, kappa, ei, gj, od);
  LoadedForwardKinematics fk(arc);
  const double q[1] = {0.4};
  for (double M : {0.3 * ei * kappa, -0.5 * ei * kappa}) {
    TipWrench w;
    w.moment = Vec3(0.0, M, 0.0);
    const LoadedFKResult& res = fk.solve(q, w);
    ASSERT_TRUE(res.converged);
    EXPECT_NEAR(res.max_strain, 0.5 * od * std::fabs(M) / ei, 1e-7 * res.max_strain) << M;
    EXPECT_EQ(res.strain_tube, 0);
    EXPECT_FALSE(res.overstrained);
  }
  EXPECT_NEAR(fk.solve(q, TipWrench{}).max_strain, 0.0, 1e-15);
  Robot straight = single_tube(L, 0.0, ei, gj, od);
  LoadedForwardKinematics fs(straight);
  TipWrench w;
  w.force = Vec3(1e-4 * ei / (L * L), 0.0, 0.0);
  const LoadedFKResult& res = fs.solve(q, w);
  ASSERT_TRUE(res.converged);
  EXPECT_NEAR(res.max_strain, 0.5 * od * w.force.x() * L / ei, 1e-4 * res.max_strain);
  EXPECT_NEAR(res.strain_s, 0.0, 1e-12);  // the base carries the largest moment
  // Without diameters the strain is unknown.
  Robot bare = single_tube(L, kappa, ei, gj);
  LoadedForwardKinematics fb(bare);
  EXPECT_TRUE(std::isnan(fb.solve(q, TipWrench{}).max_strain));
}

// Two tubes unloaded: the closed form's strain (constant along each helix) is the
// integrated one's, which a load too small to move the tip switches to.
TEST(LoadedKinematics, UnloadedStrainIsTheIntegratedOne) {
  Robot r = twotube();
  LoadedForwardKinematics fk(r);
  std::mt19937 rng(3);
  for (int k = 0; k < 5; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    const LoadedFKResult& closed = fk.solve(q.data(), TipWrench{});
    ASSERT_TRUE(closed.converged);
    const double e = closed.max_strain;
    EXPECT_GT(e, 0.0);
    TipWrench tiny;
    tiny.force = Vec3(1e-12, 0.0, 0.0);
    const LoadedFKResult& integrated = fk.solve(q.data(), tiny);
    ASSERT_TRUE(integrated.converged);
    EXPECT_NEAR(integrated.max_strain, e, 1e-9 * e) << k;
  }
}

// A load that strains NiTi beyond what it recovers is flagged (overstrained): a
// solution beyond the limit, and a continuation that reaches a level beyond it,
// which stops there (not converged) with the strain of that level: the whole load
// strains more. max_strain = 0 turns the limit off.
TEST(LoadedKinematics, ALoadBeyondTheRecoverableStrainIsOverstrained) {
  const double L = 0.2, ei = 0.01, od = 2e-3;
  Robot r = single_tube(L, 0.0, ei, ei / 1.3, od);
  const double q[1] = {0.0};
  LoadedForwardKinematics fk(r);
  LoadedFKSettings off;
  off.max_strain = 0.0;
  LoadedForwardKinematics free(r, off);
  // A force on the straight cantilever: 2 % at its base, then 12.6 % (the elastica).
  const double f0 = 0.04 * ei / (0.5 * od * L);
  TipWrench inside, beyond;
  inside.force = Vec3(f0, 0.0, 0.0);
  beyond.force = Vec3(20 * f0, 0.0, 0.0);
  const LoadedFKResult& ok = fk.solve(q, inside);
  EXPECT_TRUE(ok.converged);
  EXPECT_FALSE(ok.overstrained);
  EXPECT_GT(ok.max_strain, 0.01);
  EXPECT_EQ(ok.load_fraction, 1.0);
  const LoadedFKResult& flagged = fk.solve(q, beyond);
  ASSERT_TRUE(flagged.converged);
  EXPECT_TRUE(flagged.overstrained);
  EXPECT_GT(flagged.max_strain, kNiTiRecoverableStrain);
  EXPECT_FALSE(free.solve(q, beyond).overstrained);
  // 100 N across twotube's bending plane: the continuation reaches the whole load at 9.1 %,
  // unless the limit stops it at the first level beyond 8 %.
  Robot two = twotube();
  const double home[4] = {0.0, 0.0, 0.025, -0.02};
  TipWrench across;
  across.force = Vec3(0.0, 100.0, 0.0);
  LoadedForwardKinematics two_free(two, off), two_fk(two);
  const LoadedFKResult& all = two_free.solve(home, across);
  ASSERT_TRUE(all.converged);
  EXPECT_GT(all.load_levels, 2);
  EXPECT_GT(all.max_strain, kNiTiRecoverableStrain);
  EXPECT_FALSE(all.overstrained);
  const LoadedFKResult& stopped = two_fk.solve(home, across);
  EXPECT_TRUE(stopped.overstrained);
  EXPECT_FALSE(stopped.converged);
  EXPECT_LT(stopped.load_fraction, 1.0);
  EXPECT_GT(stopped.max_strain, kNiTiRecoverableStrain);  // that level's strain
  EXPECT_LT(stopped.max_strain, all.max_strain);          // the whole load strains more
  EXPECT_LT(stopped.steps, all.steps);
  LoadedFKSettings bad_limit;
  bad_limit.max_strain = -0.1;
  EXPECT_THROW(LoadedForwardKinematics(r, bad_limit), InputError);
}

// One solve spends at most about max_steps integration steps, whatever the load:
// max_passes alone is no bound on time, since a pass's steps grow with the load.
TEST(LoadedKinematics, EverySolveEndsWithinItsStepBudget) {
  Robot r = twotube();
  std::mt19937 rng(11);
  LoadedFKSettings tight;
  tight.max_steps = 2e4;
  tight.max_strain = 0.0;
  LoadedForwardKinematics fk(r, tight);
  int cut = 0;
  for (int k = 0; k < 5; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    TipWrench w;
    w.force = Vec3(50, 50, 50);
    const LoadedFKResult& res = fk.solve(q.data(), w);
    EXPECT_LT(res.steps, 2 * tight.max_steps) << k;
    if (!res.converged) ++cut;
  }
  EXPECT_GT(cut, 0) << "no solve needed more than 2e4 steps: the budget was not exercised";
}

// Compliance and joint Jacobians are derivatives of the solver's own map: they
// match central differences to 1e-6 (relative, per block).
TEST(LoadedKinematics, DerivativesMatchCentralDifferences) {
  std::mt19937 rng(11);
  for (const Robot& r : {niti4(), twotube()}) {
    LoadedForwardKinematics fk(r), probe(r, tight_solves());
    const int nj = r.num_joints();
    double worst = 0.0;
    for (int trial = 0; trial < 6; ++trial) {
      const std::vector<double> q = random_joints(r, rng);
      const TipWrench w = random_wrench(rng, 0.2, 2e-3);
      const LoadedFKResult base = fk.solve(q.data(), w), start = probe_start(base);
      ASSERT_TRUE(base.converged);
      LoadedDerivatives d;
      fk.derivatives(kJointJacobian | kCompliance, d);
      for (int k = 0; k < 6; ++k) {
        const double h = k < 3 ? 1e-4 : 1e-6;
        auto solve = [&](double e) {
          TipWrench we = w;
          if (k < 3)
            we.force[k] += e;
          else
            we.moment[k - 3] += e;
          return probe.solve(q.data(), we, &start);
        };
        Eigen::Matrix<double, 6, 1> a;
        for (int row = 0; row < 6; ++row) a[row] = d.compliance[row * 6 + k];
        const double e = disagreement(a, central(solve, h));
        worst = std::max(worst, e);
        EXPECT_LT(e, 1e-6) << r.name() << " compliance column " << k;
      }
      for (int j = 0; j < nj; ++j) {
        const double h = j < r.num_tubes() ? 1e-6 : 1e-7;
        auto solve = [&](double e) {
          std::vector<double> qe = q;
          qe[static_cast<size_t>(j)] += e;
          return probe.solve(qe.data(), w, &start);
        };
        Eigen::Matrix<double, 6, 1> a;
        for (int row = 0; row < 6; ++row) a[row] = d.joint_jacobian[row * nj + j];
        const double e = disagreement(a, central(solve, h));
        worst = std::max(worst, e);
        EXPECT_LT(e, 1e-6) << r.name() << " joint " << j;
      }
    }
    std::printf("%s: worst relative disagreement with central differences %.2e\n",
                r.name().c_str(), worst);
  }
}

// With no load the Jacobi determinant at the base is det(d alpha / d psi) of the
// unloaded tip map; it stays positive for robots that cannot snap.
TEST(LoadedKinematics, StabilityMeasureWithoutLoadIsTheAngleMapDeterminant) {
  std::mt19937 rng(8);
  Robot r = niti4();
  ForwardKinematics unloaded(r);
  LoadedForwardKinematics loaded(r);
  TipSolver tips(r);
  for (int k = 0; k < 20; ++k) {
    const std::vector<double> q = random_joints(r, rng);
    unloaded.solve(q.data());
    TubePlacement place;
    r.place(q.data(), place);
    tips.set_offsets(place.offset);
    TipSolution sol;
    tips.solve(unloaded.psi(), kTipSensitivity, sol);
    const double det = angle_map_jacobian(sol, r.num_tubes()).determinant();
    loaded.solve(q.data(), TipWrench{});
    LoadedDerivatives d;
    loaded.derivatives(kStability, d);
    EXPECT_NEAR(d.base_determinant, det, 1e-9 * std::fabs(det));
    EXPECT_GT(d.stability, 0.0);
    EXPECT_LE(d.stability, 1.0);
  }
}

// The backbone under load: frames start at the base and end at the tip.
TEST(LoadedKinematics, ShapeEndsAtTheTip) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r);
  std::mt19937 rng(4);
  const std::vector<double> q = random_joints(r, rng);
  const LoadedFKResult res = fk.solve(q.data(), random_wrench(rng, 0.2, 1e-3));
  const double s_max = fk.segments().s_max();
  const std::vector<BackboneFrame> f = fk.shape({0.0, 0.5 * s_max, s_max});
  ASSERT_EQ(f.size(), 3u);
  EXPECT_LT((f[0].frame.p - Vec3(0, 0, q[4])).norm(), 1e-15);
  EXPECT_LT((f[0].frame.R - Mat3::Identity()).norm(), 1e-14);
  EXPECT_LT((f[2].frame.p - res.position()).norm(), 1e-9);
  EXPECT_LT((f[2].frame.R.col(2) - res.tangent()).norm(), 1e-9);
  EXPECT_THROW(fk.shape({s_max + 0.01}), std::invalid_argument);
}
