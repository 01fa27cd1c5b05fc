// Forward kinematics of a robot file from C++, with no Python involved.
//   ./cpp_fk [theta1 theta2 theta3 l1 l3]      dupont2010 (the shipped robot file)
//   ./cpp_fk --robot FILE [joints...]          another robot file
//   ./cpp_fk --model FILE [joints...]          the saved real-time model (ctrkit fit) at the joints
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <ctrkit/ctrkit.hpp>

namespace {

// A robot file: the shipped dupont2010.yaml unless --robot FILE is given. The
// reader checks it as the Python package does (one reader, in the library).
ctrkit::Robot load_robot(const std::string& path) {
  return ctrkit::Robot(ctrkit::load_robot_file(path).description);
}

}  // namespace

// Loads a model file written by `ctrkit fit` and prints its tip at the joints
// (all digits, so that the Python and C++ evaluations can be compared).
int solve(const ctrkit::Robot& robot, std::vector<double>& q);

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
  std::string path = std::string(CTRKIT_ROBOTS_DIR) + "/dupont2010.yaml";
  if (argc >= 3 && std::string(argv[1]) == "--robot") {
    path = argv[2];
    argc -= 2;
    argv += 2;
  }
  std::vector<double> q;
  try {
    const ctrkit::Robot robot = load_robot(path);
    // Default joints: zero rotations, translations mid-range (dupont2010: tube 3's
    // tip flush with tube 2's, the closed-form check of docs/).
    q.assign(static_cast<size_t>(robot.num_joints()), 0.0);
    const auto& translations = robot.description().translations;
    for (size_t j = 0; j < translations.size(); ++j)
      q[static_cast<size_t>(robot.num_tubes()) + j] = 0.5 * (translations[j].lower + translations[j].upper);
    if (robot.name() == "dupont2010") q = {0.0, 0.0, 0.0, 0.0, -0.018};
    if (argc == robot.num_joints() + 1)
      for (int i = 0; i < robot.num_joints(); ++i) q[static_cast<size_t>(i)] = std::atof(argv[i + 1]);
    return solve(robot, q);
  } catch (const ctrkit::RobotFileError& e) {
    std::fprintf(stderr, "cpp_fk: %s\n", e.what());
    return 2;
  }
}

int solve(const ctrkit::Robot& robot, std::vector<double>& qv) {
  double* q = qv.data();
  const int nj = robot.num_joints();
  const std::string problem = robot.check_joints(q, nj);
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

  // Follow a slow rotation of the innermost tube at 1 kHz, warm-starting each solve.
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 1000; ++k) {
    q[robot.num_tubes() - 1] += 1e-3;
    fk.solve_warm(q);
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  std::printf("1000 warm-started solves: %.1f us each\n", us / 1000);
  return tip.converged ? 0 : 1;
}
