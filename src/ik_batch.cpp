#include "ctrkit/ik_batch.hpp"

namespace ctrkit {
namespace {

void put(const IKResult& res, int nj, std::size_t r, const IKRowsOutput& out) {
  if (out.q != nullptr)
    for (int j = 0; j < nj; ++j) out.q[r * static_cast<std::size_t>(nj) + static_cast<std::size_t>(j)] = res.q[j];
  if (out.status != nullptr) out.status[r] = static_cast<int>(res.status);
  if (out.iterations != nullptr) out.iterations[r] = res.iterations;
  if (out.evaluations != nullptr) out.evaluations[r] = res.evaluations;
  if (out.position_error != nullptr) out.position_error[r] = res.position_error;
  if (out.angle_error != nullptr) out.angle_error[r] = res.angle_error;
}

// The next row starts from a valid answer; after an invalid one, from the last valid.
void carry(const IKResult& res, int nj, double* prev) {
  if (res.status == IKStatus::kInvalid) return;
  for (int j = 0; j < nj; ++j) prev[j] = res.q[j];
}

}  // namespace

void model_ik_rows(const TipModel& model, const IKSettings& settings, const double* targets, std::size_t rows,
                   const double* seed, bool cold_first, bool exact, const IntegrationSettings& integration,
                   const IKRowsOutput& out) {
  const Robot& robot = model.robot();
  const int nj = robot.num_joints();
  InverseKinematics ik(model, settings);
  ExactRefinement refine(robot, settings, integration);
  double prev[kMaxJoints];
  for (int j = 0; j < nj; ++j) prev[j] = seed[j];
  for (std::size_t r = 0; r < rows; ++r) {
    const double* t = targets + 6 * r;
    const Vec3 p(t[0], t[1], t[2]), tan(t[3], t[4], t[5]);
    IKResult res = (cold_first && r == 0) ? ik.solve_cold(p, tan, prev) : ik.solve(p, tan, prev);
    if (out.microseconds != nullptr) out.microseconds[r] = res.microseconds;
    if (out.exact_microseconds != nullptr) out.exact_microseconds[r] = 0.0;
    if (exact && res.status != IKStatus::kInvalid) {
      const int model_iterations = res.iterations;
      res = refine.solve(p, tan, res.q);
      if (out.exact_microseconds != nullptr) out.exact_microseconds[r] = res.microseconds;
      res.iterations += model_iterations;
    }
    put(res, nj, r, out);
    carry(res, nj, prev);
  }
}

void exact_ik_rows(const Robot& robot, const ExactIKSettings& settings, const double* targets, std::size_t rows,
                   const double* seed, bool cold_first, bool cold_each, const IKRowsOutput& out) {
  const int nj = robot.num_joints();
  ExactIK ik(robot, settings);
  double prev[kMaxJoints];
  for (int j = 0; j < nj; ++j) prev[j] = seed[j];
  for (std::size_t r = 0; r < rows; ++r) {
    const double* t = targets + 6 * r;
    const Vec3 p(t[0], t[1], t[2]), tan(t[3], t[4], t[5]);
    const bool cold = cold_each || (cold_first && r == 0);
    const IKResult& res = cold ? ik.solve_cold(p, tan, cold_each ? seed : prev) : ik.solve(p, tan, prev);
    put(res, nj, r, out);
    if (out.microseconds != nullptr) out.microseconds[r] = res.microseconds;
    if (out.stability != nullptr) out.stability[r] = ik.last_stability();
    carry(res, nj, prev);
  }
}

}  // namespace ctrkit
