#include "ctrkit/shape.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace ctrkit {
namespace {

struct Record {
  double s;
  Transform G;
  double theta[kMaxTubes];
};

class Collector : public ShapeRecorder {
 public:
  explicit Collector(int n) : n_(n) {}
  void record(double s, const Transform& G, const double* theta) override {
    Record r;
    r.s = s;
    r.G = G;
    for (int i = 0; i < n_; ++i) r.theta[i] = theta[i];
    records.push_back(r);
  }
  std::vector<Record> records;

 private:
  int n_;
};

}  // namespace

std::vector<BackboneFrame> backbone_shape(const ForwardKinematics& fk, const double* q,
                                          const std::vector<double>& s) {
  const Robot& robot = fk.robot();
  const int n = robot.num_tubes();
  const TipSolver& last = fk.tip_solver();
  const double s_max = last.segments().s_max();
  // Arc lengths within rounding of the ends (a tip length summed in another
  // order, as Python's tip_arc_length does) are the ends.
  const double tol = 1e-12 * (1.0 + s_max);
  std::vector<double> at(s);
  for (double& v : at) {
    if (!(v >= -tol && v <= s_max + tol))
      throw std::invalid_argument("shape arc length " + std::to_string(v) +
                                  " m is outside [0, " + std::to_string(s_max) + "] m");
    v = std::min(std::max(v, 0.0), s_max);
  }

  TipSolver solver(robot, fk.settings().integration);
  solver.set_offsets_with_breaks(last.offsets(), at.data(), static_cast<int>(at.size()));
  Collector collector(n);
  TipSolution sol;
  solver.solve(fk.psi(), kTipShape, sol, &collector);

  // g(s) = g(s_max) G(s)^-1, then the rigid motion of theta_1 and l_1 (eq. 6):
  // Bishop frames transform by conjugation with Rz(c), tube angles shift by c.
  const FKResult& res = fk.last();
  const double c = res.rotation;
  TubePlacement place;
  robot.place(q, place);
  Transform base;
  base.R = rot_z(c);
  base.p = Vec3(0.0, 0.0, place.l1);
  const Transform unrotate = rot_z_transform(-c);
  const Transform g_tip = sol.bishop_tip;

  std::vector<BackboneFrame> out;
  out.reserve(at.size());
  for (double v : at) {
    // The breaks were merged within 1e-12 m: take the nearest boundary record.
    const Record* best = &collector.records.front();
    for (const Record& r : collector.records)
      if (std::fabs(r.s - v) < std::fabs(best->s - v)) best = &r;
    BackboneFrame f;
    f.s = v;
    f.frame = base * (g_tip * best->G.inverse()) * unrotate;
    for (int i = 0; i < n; ++i) {
      const double d = last.offsets()[i];
      const double e = d + robot.tube(i).length();
      if (v >= d - 1e-12 && v <= e + 1e-12) {
        f.present |= 1u << i;
        f.theta[i] = best->theta[i] + c;
      }
    }
    out.push_back(f);
  }
  return out;
}

}  // namespace ctrkit
