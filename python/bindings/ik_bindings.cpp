#include <nanobind/stl/string.h>

#include <cmath>

#include "arrays.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/inverse_kinematics.hpp"

namespace ctrkit::py {
namespace {

nb::dict result_dict(const Robot& robot, const IKResult& r) {
  const size_t nj = static_cast<size_t>(robot.num_joints());
  OutArray q = new_array({nj}), p = new_array({3}), t = new_array({3});
  for (size_t j = 0; j < nj; ++j) q.data()[j] = r.q[j];
  for (int k = 0; k < 3; ++k) {
    p.data()[k] = r.position[k];
    t.data()[k] = r.tangent[k];
  }
  nb::dict d;
  d["joints"] = q;
  d["position"] = p;
  d["tangent"] = t;
  d["status"] = std::string(to_string(r.status));
  d["iterations"] = r.iterations;
  d["evaluations"] = r.evaluations;
  d["position_error"] = r.position_error;
  d["angle_error"] = r.angle_error;
  d["microseconds"] = r.microseconds;
  return d;
}

Vec3 vec3(InVector v, const char* what) {
  if (v.shape(0) != 3) throw std::invalid_argument(std::string(what) + " must have 3 values");
  return Vec3(v.data()[0], v.data()[1], v.data()[2]);
}

const double* seed_of(const Robot& robot, InVector seed) {
  if (static_cast<int>(seed.shape(0)) != robot.num_joints())
    throw std::invalid_argument("seed must have " + std::to_string(robot.num_joints()) + " joint values");
  return seed.data();
}

// Targets (N x 6: position, tangent) solved in order, each from the previous
// solution (the first from `seed`, cold if asked), optionally refined exactly.
nb::dict solve_batch(const TipModel& model, const IKSettings& settings, InMatrix targets,
                     InVector seed, bool cold_first, bool exact, const IntegrationSettings& integration) {
  const Robot& robot = model.robot();
  require_columns(targets, 6, "target array");
  const double* s0 = seed_of(robot, seed);
  const size_t rows = targets.shape(0), nj = static_cast<size_t>(robot.num_joints());
  OutArray q = new_array({rows, nj}), perr = new_array({rows}), aerr = new_array({rows}),
           us = new_array({rows}), exact_us = new_array({rows});
  auto iters = new_array_of<int>({rows});
  auto status = new_array_of<int>({rows});
  {
    nb::gil_scoped_release release;
    InverseKinematics ik(model, settings);
    ExactRefinement refine(robot, settings, integration);
    double prev[kMaxJoints];
    for (size_t j = 0; j < nj; ++j) prev[j] = s0[j];
    for (size_t r = 0; r < rows; ++r) {
      const double* t = targets.data() + 6 * r;
      const Vec3 p(t[0], t[1], t[2]), tan(t[3], t[4], t[5]);
      IKResult res = (cold_first && r == 0) ? ik.solve_cold(p, tan, prev) : ik.solve(p, tan, prev);
      us.data()[r] = res.microseconds;
      if (exact && res.status != IKStatus::kInvalid) {
        const IKResult& e = refine.solve(p, tan, res.q);
        exact_us.data()[r] = e.microseconds;
        const int approx_iters = res.iterations;
        res = e;
        res.iterations += approx_iters;
      }
      for (size_t j = 0; j < nj; ++j) {
        q.data()[r * nj + j] = res.q[j];
        if (res.status != IKStatus::kInvalid) prev[j] = res.q[j];
      }
      perr.data()[r] = res.position_error;
      aerr.data()[r] = res.angle_error;
      iters.data()[r] = res.iterations;
      status.data()[r] = static_cast<int>(res.status);
    }
  }
  nb::dict d;
  d["joints"] = q;
  d["status"] = status;
  d["iterations"] = iters;
  d["position_error"] = perr;
  d["angle_error"] = aerr;
  d["microseconds"] = us;
  d["exact_microseconds"] = exact_us;
  return d;
}

// Exact IK over N targets: in order, each from the previous solution (the first
// from `seed`, cold if asked), or every one cold from `seed` (cold_each).
nb::dict exact_batch(const Robot& robot, const ExactIKSettings& settings, InMatrix targets, InVector seed,
                     bool cold_first, bool cold_each) {
  require_columns(targets, 6, "target array");
  const double* s0 = seed_of(robot, seed);
  const size_t rows = targets.shape(0), nj = static_cast<size_t>(robot.num_joints());
  OutArray q = new_array({rows, nj}), perr = new_array({rows}), aerr = new_array({rows}),
           us = new_array({rows}), stab = new_array({rows});
  auto evals = new_array_of<int>({rows});
  auto status = new_array_of<int>({rows});
  {
    nb::gil_scoped_release release;
    ExactIK ik(robot, settings);
    double prev[kMaxJoints];
    for (size_t j = 0; j < nj; ++j) prev[j] = s0[j];
    for (size_t r = 0; r < rows; ++r) {
      const double* t = targets.data() + 6 * r;
      const Vec3 p(t[0], t[1], t[2]), tan(t[3], t[4], t[5]);
      const bool cold = cold_each || (cold_first && r == 0);
      const IKResult& res = cold ? ik.solve_cold(p, tan, cold_each ? s0 : prev) : ik.solve(p, tan, prev);
      for (size_t j = 0; j < nj; ++j) {
        q.data()[r * nj + j] = res.q[j];
        if (res.status != IKStatus::kInvalid) prev[j] = res.q[j];
      }
      perr.data()[r] = res.position_error;
      aerr.data()[r] = res.angle_error;
      us.data()[r] = res.microseconds;
      stab.data()[r] = ik.last_stability();
      evals.data()[r] = res.evaluations;
      status.data()[r] = static_cast<int>(res.status);
    }
  }
  nb::dict d;
  d["joints"] = q;
  d["status"] = status;
  d["evaluations"] = evals;
  d["position_error"] = perr;
  d["angle_error"] = aerr;
  d["microseconds"] = us;
  d["stability"] = stab;
  return d;
}

}  // namespace

void bind_ik(nb::module_& m) {
  nb::class_<IKSettings>(m, "IKSettings")
      .def(nb::init<>())
      .def_rw("gamma", &IKSettings::gamma, "tangent-error scale, m/rad (0: the robot's)")
      .def_rw("position_tolerance", &IKSettings::position_tolerance, "m")
      .def_rw("angle_tolerance", &IKSettings::angle_tolerance, "rad")
      .def_rw("max_iterations", &IKSettings::max_iterations)
      .def_rw("max_microseconds", &IKSettings::max_microseconds, "0: no time budget")
      .def_rw("initial_damping", &IKSettings::initial_damping)
      .def_rw("max_rotation_step", &IKSettings::max_rotation_step, "rad per iteration")
      .def_rw("max_translation_step", &IKSettings::max_translation_step, "m per iteration")
      .def_rw("exact_position_tolerance", &IKSettings::exact_position_tolerance, "m, exact refinement")
      .def_rw("exact_angle_tolerance", &IKSettings::exact_angle_tolerance, "rad, exact refinement");

  m.attr("IK_STATUS") = nb::make_tuple("converged", "budget", "unreachable", "invalid");

  nb::class_<InverseKinematics>(m, "InverseKinematics")
      .def(nb::init<const TipModel&, IKSettings>(), nb::arg("model"), nb::arg("settings") = IKSettings(),
           nb::keep_alive<1, 2>())
      .def_prop_ro("gamma", &InverseKinematics::gamma)
      .def(
          "solve",
          [](InverseKinematics& ik, const TipModel& model, InVector p, InVector t, InVector seed,
             bool cold) {
            const Robot& robot = model.robot();
            const double* s = seed_of(robot, seed);
            const IKResult& r = cold ? ik.solve_cold(vec3(p, "position"), vec3(t, "tangent"), s)
                                     : ik.solve(vec3(p, "position"), vec3(t, "tangent"), s);
            return result_dict(robot, r);
          },
          nb::arg("model"), nb::arg("position"), nb::arg("tangent"), nb::arg("seed"), nb::arg("cold") = false);

  nb::class_<ExactRefinement>(m, "ExactRefinement")
      .def(nb::init<const Robot&, IKSettings, IntegrationSettings>(), nb::arg("robot"),
           nb::arg("settings") = IKSettings(), nb::arg("integration") = IntegrationSettings(),
           nb::keep_alive<1, 2>())
      .def(
          "solve",
          [](ExactRefinement& ex, const Robot& robot, InVector p, InVector t, InVector seed) {
            return result_dict(robot, ex.solve(vec3(p, "position"), vec3(t, "tangent"), seed_of(robot, seed)));
          },
          nb::arg("robot"), nb::arg("position"), nb::arg("tangent"), nb::arg("seed"));

  nb::class_<ExactIKSettings>(m, "ExactIKSettings")
      .def(nb::init<>())
      .def_rw("gamma", &ExactIKSettings::gamma, "tangent-error scale, m/rad (0: the robot's)")
      .def_rw("position_tolerance", &ExactIKSettings::position_tolerance, "m")
      .def_rw("angle_tolerance", &ExactIKSettings::angle_tolerance, "rad")
      .def_rw("max_evaluations", &ExactIKSettings::max_evaluations,
              "evaluations per solve (an exact FK solve or an analytic Jacobian pass)")
      .def_rw("secant_updates", &ExactIKSettings::secant_updates,
              "warm solves: Broyden updates of the Jacobian, analytic pass only when needed")
      .def_rw("max_microseconds", &ExactIKSettings::max_microseconds, "0: no time budget")
      .def_rw("initial_damping", &ExactIKSettings::initial_damping)
      .def_rw("max_rotation_step", &ExactIKSettings::max_rotation_step, "rad per iteration")
      .def_rw("max_translation_step", &ExactIKSettings::max_translation_step, "m per iteration")
      .def_rw("min_stability", &ExactIKSettings::min_stability,
              "reject iterates whose stability measure is below this (NaN: no check)")
      .def_rw("fk", &ExactIKSettings::fk, "settings of the exact model (LoadedFKSettings)");

  nb::class_<ExactIK>(m, "ExactIK")
      .def(nb::init<const Robot&, ExactIKSettings>(), nb::arg("robot"), nb::arg("settings") = ExactIKSettings(),
           nb::keep_alive<1, 2>())
      .def_prop_ro("gamma", &ExactIK::gamma)
      .def(
          "solve",
          [](ExactIK& ik, InVector p, InVector t, InVector seed, bool cold) {
            const Robot& robot = ik.robot();
            const double* s = seed_of(robot, seed);
            const Vec3 pv = vec3(p, "position"), tv = vec3(t, "tangent");
            IKResult r;
            {
              nb::gil_scoped_release release;
              r = cold ? ik.solve_cold(pv, tv, s) : ik.solve(pv, tv, s);
            }
            nb::dict d = result_dict(robot, r);
            d["stability"] = ik.last_stability();
            return d;
          },
          nb::arg("position"), nb::arg("tangent"), nb::arg("seed"), nb::arg("cold") = false);

  m.def("exact_ik_batch", &exact_batch, nb::arg("robot"), nb::arg("settings"), nb::arg("targets"),
        nb::arg("seed"), nb::arg("cold_first") = false, nb::arg("cold_each") = false,
        "Exact-model IK of N targets (N x 6): in order from the previous solution, or each cold from seed.");

  m.def("ik_batch", &solve_batch, nb::arg("model"), nb::arg("settings"), nb::arg("targets"), nb::arg("seed"),
        nb::arg("cold_first"), nb::arg("exact"), nb::arg("integration") = IntegrationSettings(),
        "Solves N targets (N x 6) in order, warm-starting each from the previous solution.");
}

}  // namespace ctrkit::py
