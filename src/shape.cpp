#include "ctrkit/shape.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "number_text.hpp"
#include "shape_sampling.hpp"

namespace ctrkit {
namespace detail {

std::vector<double> shape_arc_lengths(const std::vector<double>& s, double s_max) {
  const double tol = 1e-12 * (1.0 + s_max);
  std::vector<double> at(s);
  for (double& v : at) {
    if (!(v >= -tol && v <= s_max + tol))
      throw InputError("shape arc length " + format_g(v, 10) + " m is outside [0, " +
                       format_g(s_max, 10) + "] m");
    v = std::min(std::max(v, 0.0), s_max);
  }
  return at;
}

void ShapeCollector::record(double s, const Transform& G, const double* theta) {
  Record r;
  r.s = s;
  r.G = G;
  for (int i = 0; i < n_; ++i) r.theta[i] = theta[i];
  records_.push_back(r);
}

std::vector<BackboneFrame> ShapeCollector::frames(const Robot& robot, const double* offsets,
                                                  const std::vector<double>& at,
                                                  const Transform& left, const Transform& right,
                                                  double theta_shift) const {
  if (records_.empty()) throw std::logic_error("ShapeCollector::frames before a shaped pass");
  std::vector<BackboneFrame> out;
  out.reserve(at.size());
  for (double v : at) {
    const Record* best = &records_.front();
    for (const Record& r : records_)
      if (std::fabs(r.s - v) < std::fabs(best->s - v)) best = &r;
    BackboneFrame f;
    f.s = v;
    f.frame = left * best->G.inverse() * right;
    for (int i = 0; i < n_; ++i) {
      const double d = offsets[i], e = d + robot.tube(i).length();
      if (v >= d - 1e-12 && v <= e + 1e-12) {
        f.present |= 1u << i;
        f.theta[i] = best->theta[i] + theta_shift;
      }
    }
    out.push_back(f);
  }
  return out;
}

}  // namespace detail

std::vector<BackboneFrame> backbone_shape(const ForwardKinematics& fk, const double* q,
                                          const std::vector<double>& s) {
  const Robot& robot = fk.robot();
  const TipSolver& last = fk.tip_solver();
  const std::vector<double> at = detail::shape_arc_lengths(s, last.segments().s_max());

  TipSolver solver(robot, fk.settings().integration);
  solver.set_offsets_with_breaks(last.offsets(), at.data(), static_cast<int>(at.size()));
  detail::ShapeCollector collector(robot.num_tubes());
  TipSolution sol;
  solver.solve(fk.psi(), kTipShape, sol, &collector);

  // g(s) = g(s_max) G(s)^-1, then the rigid motion of theta_1 and l_1 (eq. 6):
  // Bishop frames transform by conjugation with Rz(c), tube angles shift by c.
  const double c = fk.last().rotation;
  TubePlacement place;
  robot.place(q, place);
  Transform base;
  base.R = rot_z(c);
  base.p = Vec3(0.0, 0.0, place.l1);
  return collector.frames(robot, last.offsets(), at, base * sol.bishop_tip, rot_z_transform(-c), c);
}

}  // namespace ctrkit
