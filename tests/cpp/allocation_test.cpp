// The hot paths allocate nothing: global operator new is counted around them.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <chrono>
#include <thread>

#include "ctrkit/clearance.hpp"
#include "ctrkit/control.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/stability.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "ctrkit/tip_model.hpp"
#include "test_meshes.hpp"
#include "test_robots.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

// A model of dupont2010's layout whose tip stands still at z = 0.15 m, tangent +z: the loop
// tests here count allocations, not where the tip goes.
TipModel still_model(const Robot& r) {
  TranslationBasis spline;
  spline.pieces = {{-0.075, -0.05, -0.036}, {-0.036, -0.018}};
  std::vector<double> coef(static_cast<size_t>(10 * 25 * kModelOutputs), 0.0);
  for (size_t b = 0; b < 10; ++b) {
    coef[b * 25 * kModelOutputs + 2] = 0.15;  // z
    coef[b * 25 * kModelOutputs + 5] = 1.0;   // t_z
  }
  return TipModel(r, TipModelSpec{{2, 2}, {spline}}, coef);
}

}  // namespace

TEST(Allocation, HotPathsAllocateNothing) {
  Robot r = dupont2010();
  TipSolver tips(r);
  ForwardKinematics fk(r);
  TipSolution sol;
  double d[3] = {0.0, 0.0, -0.05};
  tips.set_offsets(d);
  const double warmup[5] = {0.1, 0.2, 0.3, 0.0, -0.05};
  fk.solve(warmup);

  const long before = g_allocations.load();
  for (int k = 0; k < 100; ++k) {
    d[2] = -0.02 - 0.0005 * k;  // new offsets: the segment table is rebuilt in place
    tips.set_offsets(d);
    const double psi[3] = {0.0, 0.01 * k, -0.02 * k};
    tips.solve(psi, kTipShape | kTipSensitivity, sol);
    stability_measure(tips, psi, sol);  // the Jacobi fields (an IK constraint)
    const double q[5] = {0.01 * k, 1.0 - 0.01 * k, 2.0, 0.0001 * k, -0.02 - 0.0005 * k};
    fk.solve(q);
    fk.solve_warm(q);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);

  // The model evaluator, with and without the Jacobian.
  TranslationBasis spline;
  spline.pieces = {{-0.075, -0.05, -0.036}, {-0.036, -0.018}};
  TipModel model(r, TipModelSpec{{3, 4}, {spline}},
                     std::vector<double>(static_cast<size_t>(10 * 7 * 9 * kModelOutputs), 0.01));
  TipModelEvaluator ev(model);
  double out[6], jac[30];
  const long before_model = g_allocations.load();
  for (int k = 0; k < 100; ++k) {
    const double q[5] = {0.01 * k, 1.0, 2.0, 0.01, -0.07 + 0.0005 * k};
    ev.joints(q, out, nullptr);
    ev.joints(q, out, jac);
  }
  EXPECT_EQ(g_allocations.load() - before_model, 0);

  // A model with a translation map (niti6 in u = (l1, l1 - l2, l2 - l3), l1 rigid), and its IK.
  const Robot n6(shipped_robot("niti6"));
  TranslationBasis constant, s2, s3;
  constant.kind = TranslationBasis::Kind::kFourier;
  constant.wavelength = 0.16;
  constant.origin = -0.2;
  s2.pieces = {{0.02, 0.035, 0.05}, {0.05, 0.06}};
  s3.pieces = {{0.02, 0.04, 0.055}, {0.055, 0.06}};
  TipModelSpec mapped{{2, 2}, {constant, s2, s3}, {-0.2, 0.02, 0.02}, {-0.12, 0.06, 0.06}};
  mapped.translation_matrix = {1, 0, 0, 1, -1, 0, 0, 1, -1};
  mapped.translation_rigid = {1, 0, 0};
  std::vector<double> mc(static_cast<size_t>(1 * 10 * 10 * 25 * kModelOutputs), 0.001);
  for (size_t b = 0; b < 100; ++b) mc[b * 25 * kModelOutputs + 5] = 1.0;
  TipModel mapped_model(n6, mapped, mc);
  TipModelEvaluator mev(mapped_model);
  InverseKinematics mik(mapped_model);
  double mjac[36];
  const double home6[6] = {0.0, 0.5, -0.5, -0.16, -0.2, -0.24};
  const long before_mapped = g_allocations.load();
  for (int k = 0; k < 100; ++k) {
    const double q[6] = {0.01 * k, 1.0, 2.0, -0.15, -0.19 + 0.0001 * k, -0.235};
    mev.joints(q, out, nullptr);
    mev.joints(q, out, mjac);
    (void)mapped_model.in_domain(q);
    mik.solve(Vec3(0.0, 0.0, 0.1), Vec3(0.0, 0.0, 1.0), home6);
  }
  EXPECT_EQ(g_allocations.load() - before_mapped, 0);
  const long before_probe = g_allocations.load();
  // The counter works: an allocation is seen.
  auto* probe = new int(3);
  EXPECT_EQ(g_allocations.load() - before_probe, 1);
  delete probe;
}

TEST(Allocation, LoadedSolvesAndDerivativesAllocateNothing) {
  Robot r = niti4();
  LoadedForwardKinematics fk(r);
  TipWrench w;
  w.force = Vec3(0.05, -0.02, 0.01);
  w.moment = Vec3(1e-4, 0.0, -2e-4);
  const double warmup[8] = {0.1, 0.2, 0.3, 0.4, 0.01, -0.02, -0.05, -0.07};
  fk.solve(warmup, w);
  LoadedDerivatives d;
  std::vector<SectionChange> dirs(8 * 8);  // 8 directions of niti4's 8 sections
  for (int k = 0; k < 8; ++k) dirs[static_cast<size_t>(k * 8 + k)].curvature = 1.0;
  double dtip[6 * 8];
  const long before = g_allocations.load();
  for (int k = 0; k < 30; ++k) {
    const double q[8] = {0.1 + 0.01 * k, 0.2, 0.3, 0.4, 0.01, -0.02 - 0.0002 * k, -0.05, -0.07};
    fk.solve(q, w);             // cold: unloaded start and load levels
    fk.solve_warm(q, w);
    fk.derivatives(kJointJacobian | kCompliance | kStability, d);
    fk.parameter_derivatives(dirs.data(), 8, dtip);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(Allocation, ClearanceAndItsGradientAllocateNothing) {
  // The grid (the loop's) and the exact distances, with the joint gradient.
  Robot r(shipped_robot("niti6"));
  auto anatomy = std::make_shared<Anatomy>();
  anatomy->add(ctrkit::testing::lumen_mesh(0.012, -0.01, 0.2, 32, 30).build(AnatomySide::kInside));
  const double c[3] = {0.004, 0.0, 0.1};
  anatomy->add(ctrkit::testing::sphere_mesh(0.003, c, 2).build(AnatomySide::kOutside));
  AnatomyFieldSettings fs;
  fs.threads = 1;
  anatomy->build_field(fs);
  ClearanceSettings exact;
  exact.exact = true;
  BackboneClearance grid(r, anatomy), brute(r, anatomy, exact);
  ForwardKinematics fk(r);
  LoadedForwardKinematics lfk(r);
  double q[6] = {0.1, 0.5, -1.0, -0.15, -0.18, -0.21};
  fk.solve(q);
  grid.evaluate(fk, q, INFINITY);
  brute.evaluate(fk, q, INFINITY);
  lfk.solve(q, TipWrench{});
  double g[kMaxClearanceMinima * kMaxJoints];
  LoadedDerivatives tip;
  grid.gradients(lfk, g, &tip);
  const long before = g_allocations.load();
  int minima = 0;
  for (int k = 0; k < 30; ++k) {
    q[1] = 0.5 + 0.03 * k;
    q[5] = -0.21 + 0.0005 * k;
    fk.solve_warm(q);
    minima += grid.evaluate(fk, q, 0.004).num_minima;
    brute.evaluate(fk, q, INFINITY);
    lfk.solve(q, TipWrench{});
    grid.gradients(lfk, g, &tip);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(minima, 0);  // the gradient pass ran with points
}

TEST(Allocation, ExactIKAllocatesNothing) {
  // Warm solves along a path, with the stability margin on, and cold solves; on
  // the plate robot with coupled limits (the constrained QP step) and dupont2010.
  for (const char* name : {"niti6", "dupont2010"}) {
    Robot r(shipped_robot(name));
    ExactIKSettings s;
    s.min_stability = 0.0;
    ExactIK ik(r, s);
    ExactCycleIK cycle(r);
    ForwardKinematics fk(r);
    const int nj = r.num_joints();
    double q[6] = {0.1, 0.2, 0.3, -0.15, -0.2, -0.3};
    if (nj == 5) {
      q[3] = 0.02;
      q[4] = -0.04;
    }
    r.project_joints(q);
    const Vec3 p0 = fk.solve(q).position(), t0 = fk.last().tangent();
    ik.solve(p0, t0, q);
    ik.solve_cold(p0, t0, q);
    cycle.solve(p0, t0, q, IKBudget{});
    const long before = g_allocations.load();
    for (int k = 0; k < 20; ++k) {
      double g[6];
      for (int j = 0; j < nj; ++j) g[j] = q[j] + (j < r.num_tubes() ? 0.002 * k : -0.0002 * k);
      const Vec3 p = fk.solve(g).position(), t = fk.last().tangent();
      ik.solve(p, t, q);
      cycle.solve(p, t, q, IKBudget{});
      if (k % 5 == 0) ik.solve_cold(p, t, q);
    }
    // The loop's own way: each cycle seeded with the last answer (no seed
    // evaluation; Broyden updates and, now and then, an analytic Jacobian pass).
    double seed[6];
    for (int j = 0; j < nj; ++j) seed[j] = q[j];
    for (int k = 0; k < 40; ++k) {
      double g[6];
      for (int j = 0; j < nj; ++j) g[j] = q[j] + (j < r.num_tubes() ? 0.003 * k : -0.0001 * k);
      const Vec3 p = fk.solve(g).position(), t = fk.last().tangent();
      const IKResult& res = cycle.solve(p, t, seed, IKBudget{});
      for (int j = 0; j < nj; ++j) seed[j] = res.q[j];
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << name;
  }
}

TEST(Allocation, ExactIKWithAnatomyAndNullSpaceAllocatesNothing) {
  // The loop's distances (the grid), the clearance rows, moving a start clear, the
  // null space (clearance, stability by differences, limits), position only.
  Robot r(shipped_robot("niti6"));
  const double* q0 = ctrkit::testing::kNiti6LumenJoints;
  const auto anatomy = ctrkit::testing::niti6_lumen(r, true);
  ExactIKSettings s;
  s.clearance = 3e-4;
  s.null_space.max_steps = 5;
  s.null_space.comfort_stability = 2.0;  // the stability term active: its differences run
  ExactIK ik(r, s);
  ik.set_anatomy(anatomy);
  ForwardKinematics fk(r);
  double q1[6];
  for (int j = 0; j < 6; ++j) q1[j] = q0[j];
  q1[1] += 0.2;  // 0.7 mm through the wall
  const Vec3 p1 = fk.solve(q1).position(), t1 = fk.last().tangent();
  ik.solve(p1, t1, q0);
  ik.solve(p1, t1, q1);
  ik.solve_cold(p1, t1, q0);
  ik.set_position_only(true);
  ik.solve(p1, t1, q0);
  ik.set_position_only(false);
  const long before = g_allocations.load();
  int steps = 0;
  for (int k = 0; k < 10; ++k) {
    double g[6];
    for (int j = 0; j < 6; ++j) g[j] = q0[j] + (j < 3 ? 0.01 * k : 0.0002 * k);
    const Vec3 p = fk.solve(g).position(), t = fk.last().tangent();
    ik.solve(p, t, k % 2 == 0 ? q0 : q1);
    steps += ik.last_null_space().steps;
    if (k % 5 == 0) ik.solve_cold(p, t, q0);
    ik.set_position_only(k % 3 == 0);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(steps, 0);
}

TEST(Allocation, ControlLoopCyclesAllocateNothing) {
  Robot r = dupont2010();
  TipModel model = still_model(r);
  LoopSettings settings;
  settings.request_realtime = false;
  ModelCycleIK ik(model);
  SimulatedPlant plant(r, PlantSettings());
  ControlLoop loop(r, ik, plant, settings);
  const double q0[5] = {0.0, 1.5, 2.5, 0.02, -0.05};
  loop.start(q0);
  const double p[3] = {0.0, 0.0, 0.15}, t[3] = {0.0, 0.0, 1.0};
  loop.command(p, t);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const long before = g_allocations.load();
  const auto cycles = loop.cycles();
  for (int k = 0; k < 30; ++k) {  // the master keeps commanding; the loop keeps cycling
    loop.command(p, t);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const long during = g_allocations.load() - before;
  loop.stop();
  EXPECT_GT(loop.cycles() - cycles, 20u);  // it cycled (how often depends on the machine's load)
  EXPECT_EQ(during, 0);

  // The pure cycle with the model's IK and the simulated plant, stepped by hand.
  ControlCycle cycle(r, ik, settings, PlantSettings());
  double q_now[5];
  plant.prepare(q0, 0.0, q_now);
  cycle.reset(q_now);
  CycleInputs in;
  in.command.present = true;
  for (int k = 0; k < 3; ++k) {
    in.command.p[k] = p[k];
    in.command.t[k] = t[k];
  }
  const long before_cycle = g_allocations.load();
  for (int k = 0; k < 200; ++k) {
    in.time = in.command.time = k * 1e-3;
    in.command.p[0] = 1e-4 * (k % 7);
    plant.read(in.time, in.plant);
    plant.write(in.time, 1e-3, cycle.step(in).actuator);
  }
  EXPECT_EQ(g_allocations.load() - before_cycle, 0);
}

TEST(Allocation, CyclesInsideAnAnatomyAllocateNothing) {
  // The measured joints' clearance, the IK's clearance rows and the virtual fixture:
  // niti6 in a 4 mm lumen, the master pushed sideways into its wall.
  Robot r(shipped_robot("niti6"));
  const double* q0 = ctrkit::testing::kNiti6LumenJoints;
  const auto anatomy = ctrkit::testing::niti6_lumen(r, true);
  LoopSettings settings;
  settings.request_realtime = false;
  settings.ik_budget.max_microseconds = 0.0;
  settings.anatomy.anatomy = anatomy;
  settings.anatomy.clearance = 3e-4;
  ExactCycleIK ik(r);
  PlantSettings ps;
  SimulatedPlant plant(r, ps);
  ControlCycle cycle(r, ik, settings, ps);
  double q_now[6];
  plant.prepare(q0, 0.0, q_now);
  cycle.reset(q_now);
  ForwardKinematics fk(r);
  const FKResult tip = fk.solve(q0);
  const Vec3 side = tip.tangent().cross(Vec3::UnitZ()).normalized();
  CycleInputs in;
  in.command.present = true;
  std::uint32_t seen = 0;
  const long before = g_allocations.load();
  for (int k = 0; k < 600; ++k) {
    in.time = in.command.time = k * 1e-3;
    const Vec3 m = tip.position() + side * (1e-5 * k);  // 6 mm in 0.6 s: through the wall
    for (int c = 0; c < 3; ++c) {
      in.command.p[c] = m[c];
      in.command.t[c] = tip.tangent()[c];
    }
    plant.read(in.time, in.plant);
    const CycleOutputs& out = cycle.step(in);
    seen |= out.safety;
    plant.write(in.time, 1e-3, out.actuator);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(seen & kSafetyFixture) << seen;  // the fixture's path ran
}

TEST(Allocation, CyclesUnderAContactLoadAllocateNothing) {
  // The plant's contact plane (control/tip_load.hpp): every cycle solves the
  // loaded tip warm and iterates the contact force with the compliance.
  Robot r = dupont2010();
  TipModel model = still_model(r);
  const double q0[5] = {0.0, 1.5, 2.5, 0.02, -0.05};
  ForwardKinematics fk(r);
  const Vec3 tip = fk.solve(q0).position(), tangent = fk.solve(q0).tangent();
  PlantSettings ps;
  ps.load.contact = true;
  ps.load.plane_normal = (-tangent + Vec3(0.3, 0.2, 0.0)).normalized();
  ps.load.plane_point = tip + 2e-3 * ps.load.plane_normal;  // the unloaded tip 2 mm inside
  ps.load.stiffness = 1000.0;
  ps.load.stiffness_unit = 0.049;
  ps.load.feedback = ForceFeedback::kBoth;
  LoopSettings settings;
  settings.request_realtime = false;
  ModelCycleIK ik(model);
  ControlCycle cycle(r, ik, settings, ps);
  SimulatedPlant plant(r, ps);
  double q_now[5];
  plant.prepare(q0, 0.0, q_now);
  cycle.reset(q_now);
  CycleInputs in;
  in.command.present = true;
  const double p[3] = {0.0, 0.0, 0.15}, t[3] = {0.0, 0.0, 1.0};
  for (int k = 0; k < 3; ++k) {
    in.command.p[k] = p[k];
    in.command.t[k] = t[k];
  }
  double contact = 0.0;
  const long before = g_allocations.load();
  for (int k = 0; k < 200; ++k) {
    in.time = in.command.time = k * 1e-3;
    in.command.p[0] = 1e-4 * (k % 7);
    plant.read(in.time, in.plant);
    const CycleOutputs& out = cycle.step(in);
    contact = std::max(contact, std::fabs(out.record.tip_force[0]) + std::fabs(out.record.tip_force[1]) +
                                    std::fabs(out.record.tip_force[2]));
    plant.write(in.time, 1e-3, out.actuator);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(contact, 0.1);  // N: the cycles did meet the wall
}
