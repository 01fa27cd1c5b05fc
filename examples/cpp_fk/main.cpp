// Forward kinematics of the dupont2010 robot from C++, with no Python involved.
//   ./cpp_fk [theta1 theta2 theta3 l1 l3]
//   ./cpp_fk --model FILE [joints...]   the saved real-time model (ctrkit fit) at the joints
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <ctrkit/ctrkit.hpp>

namespace {

ctrkit::Section section(double length, double radius, double relative_ei) {
  ctrkit::Section s;
  s.length = length;                            // m
  s.curvature = radius > 0 ? 1.0 / radius : 0;  // 1/m, straight when 0
  s.bending_stiffness = relative_ei;            // only ratios matter
  s.torsional_stiffness = relative_ei / 1.3;    // k_z = k_xy / (1 + nu)
  return s;
}

// Table 1 of Dupont et al. (ICRA 2010), as robots/dupont2010.yaml gives it.
ctrkit::Robot make_dupont2010() {
  ctrkit::RobotDescription d;
  d.name = "dupont2010";
  ctrkit::Tube t1, t2, t3;
  t1.sections = {section(0.150, 0.242, 1.0)};
  t2.sections = {section(0.018, 0.0, 1.53), section(0.150, 0.260, 1.53)};
  t3.sections = {section(0.186, 0.0, 0.21), section(0.057, 0.035, 0.07)};
  d.tubes = {t1, t2, t3};
  ctrkit::TranslationJoint l1, l3;
  l1.name = "l1";
  l1.tubes = {0, 1};  // tubes 1 and 2 translate together
  l1.lower = 0.0;
  l1.upper = 0.050;
  l3.name = "l3";
  l3.tubes = {2};
  l3.relative_to_tube1 = true;  // l3 is d_3, relative to tube 1
  l3.lower = -0.075;
  l3.upper = -0.018;
  d.translations = {l1, l3};
  return ctrkit::Robot(d);  // validates; throws std::invalid_argument naming the field
}

}  // namespace

// Loads a model file written by `ctrkit fit` and prints its tip at the joints
// (all digits, so that the Python and C++ evaluations can be compared).
int evaluate_model(const char* path, int argc, char** argv) {
  try {
    const ctrkit::LoadedModel loaded = ctrkit::load_model_file(path);
    const ctrkit::Robot& robot = loaded.model.robot();
    std::vector<double> q(static_cast<size_t>(robot.num_joints()), 0.0);
    if (argc != robot.num_joints()) {
      std::fprintf(stderr, "cpp_fk: %s needs %d joint values\n", robot.name().c_str(), robot.num_joints());
      return 2;
    }
    for (int i = 0; i < argc; ++i) q[static_cast<size_t>(i)] = std::atof(argv[i]);
    ctrkit::TipModelEvaluator evaluator(loaded.model);
    double out[6];
    evaluator.joints(q.data(), out, nullptr);
    std::printf("model %s: position %.17g %.17g %.17g tangent %.17g %.17g %.17g\n", robot.name().c_str(),
                out[0], out[1], out[2], out[3], out[4], out[5]);
    return 0;
  } catch (const ctrkit::ModelFileError& e) {
    std::fprintf(stderr, "cpp_fk: %s\n", e.what());
    return 2;
  }
}

int main(int argc, char** argv) {
  if (argc >= 3 && std::string(argv[1]) == "--model") return evaluate_model(argv[2], argc - 3, argv + 3);
  const ctrkit::Robot robot = make_dupont2010();
  double q[5] = {0.0, 0.0, 0.0, 0.0, -0.018};
  if (argc == 6)
    for (int i = 0; i < 5; ++i) q[i] = std::atof(argv[i + 1]);
  const std::string problem = robot.check_joints(q, 5);
  if (!problem.empty()) {
    std::fprintf(stderr, "cpp_fk: %s\n", problem.c_str());
    return 2;
  }
  ctrkit::ForwardKinematics fk(robot);
  const ctrkit::FKResult& tip = fk.solve(q);
  const auto p = tip.position(), t = tip.tangent();
  std::printf("tip position (m): %.9f %.9f %.9f\n", p.x(), p.y(), p.z());
  std::printf("tip tangent:      %.9f %.9f %.9f\n", t.x(), t.y(), t.z());
  std::printf("converged: %s in %d iterations\n", tip.converged ? "yes" : "no", tip.iterations);

  // Follow a slow rotation of tube 3 at 1 kHz, warm-starting each solve.
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 1000; ++k) {
    q[2] += 1e-3;
    fk.solve_warm(q);
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  std::printf("1000 warm-started solves: %.1f us each\n", us / 1000);
  return tip.converged ? 0 : 1;
}
