#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>

#include <cmath>

#include "arrays.hpp"
#include "clearance_dict.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/ik_batch.hpp"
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
  return dict_of("joints", q, "position", p, "tangent", t, "status", std::string(to_string(r.status)),
                 "iterations", r.iterations, "evaluations", r.evaluations, "position_error", r.position_error,
                 "angle_error", r.angle_error, "microseconds", r.microseconds);
}

Vec3 vec3(InVector v, const char* what) {
  if (v.shape(0) != 3) throw InputError(std::string(what) + " must have 3 values");
  return Vec3(v.data()[0], v.data()[1], v.data()[2]);
}

const double* seed_of(const Robot& robot, InVector seed) {
  if (static_cast<int>(seed.shape(0)) != robot.num_joints())
    throw InputError("seed must have " + std::to_string(robot.num_joints()) + " joint values");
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
  // q, status, iterations, evaluations, position and angle errors, times, stability
  const IKRowsOutput out{q.data(),  status.data(), iters.data(),    nullptr, perr.data(),
                         aerr.data(), us.data(),   exact_us.data(), nullptr};
  {
    nb::gil_scoped_release release;
    model_ik_rows(model, settings, targets.data(), rows, s0, cold_first, exact, integration, out);
  }
  return dict_of("joints", q, "status", status, "iterations", iters, "position_error", perr,
                 "angle_error", aerr, "microseconds", us, "exact_microseconds", exact_us);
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
  const IKRowsOutput out{q.data(), status.data(), nullptr, evals.data(), perr.data(),
                         aerr.data(), us.data(), nullptr, stab.data()};
  {
    nb::gil_scoped_release release;
    exact_ik_rows(robot, settings, targets.data(), rows, s0, cold_first, cold_each, out);
  }
  return dict_of("joints", q, "status", status, "evaluations", evals, "position_error", perr,
                 "angle_error", aerr, "microseconds", us, "stability", stab);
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
      .def_rw("fk", &ExactIKSettings::fk, "settings of the exact model (LoadedFKSettings)")
      .def_rw("clearance", &ExactIKSettings::clearance,
              "with an anatomy: the clearance every accepted iterate keeps, m")
      .def_rw("clearance_activation", &ExactIKSettings::clearance_activation,
              "clearance minima below clearance + this (m) are rows of the step")
      .def_rw("null_space", &ExactIKSettings::null_space, "secondary goals of a redundant robot (NullSpaceSettings)");

  nb::class_<NullSpaceSettings>(m, "NullSpaceSettings")
      .def(nb::init<>())
      .def_rw("max_steps", &NullSpaceSettings::max_steps, "null-space steps after convergence (0: none)")
      .def_rw("max_evaluations", &NullSpaceSettings::max_evaluations)
      .def_rw("clearance_weight", &NullSpaceSettings::clearance_weight)
      .def_rw("comfort_clearance", &NullSpaceSettings::comfort_clearance, "m above the scene's clearance")
      .def_rw("stability_weight", &NullSpaceSettings::stability_weight)
      .def_rw("comfort_stability", &NullSpaceSettings::comfort_stability)
      .def_rw("limits_weight", &NullSpaceSettings::limits_weight);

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
            if (ik.has_anatomy()) d["clearance"] = clearance_point_dict(ik.last_clearance());
            const NullSpaceReport& ns = ik.last_null_space();
            nb::dict n;
            n["steps"] = ns.steps;
            n["evaluations"] = ns.evaluations;
            n["objective_before"] = ns.objective_before;
            n["objective_after"] = ns.objective_after;
            n["clearance_term_before"] = ns.clearance_term_before;
            n["clearance_term_after"] = ns.clearance_term_after;
            n["stability_term_before"] = ns.stability_term_before;
            n["stability_term_after"] = ns.stability_term_after;
            n["limits_term_before"] = ns.limits_term_before;
            n["limits_term_after"] = ns.limits_term_after;
            d["null_space"] = n;
            return d;
          },
          nb::arg("position"), nb::arg("tangent"), nb::arg("seed"), nb::arg("cold") = false)
      .def(
          "set_anatomy",
          [](ExactIK& ik, std::shared_ptr<Anatomy> anatomy, bool exact, double coarse_spacing, double sample_spacing) {
            ClearanceSettings s;
            s.exact = exact;
            s.coarse_spacing = coarse_spacing;
            s.sample_spacing = sample_spacing;
            ik.set_anatomy(std::move(anatomy), s);
          },
          nb::arg("anatomy").none(), nb::arg("exact") = true,
          nb::arg("coarse_spacing") = ClearanceSettings().coarse_spacing,
          nb::arg("sample_spacing") = ClearanceSettings().sample_spacing,
          "The anatomy the backbone keeps clear of (None: none); exact distances or the built grid.")
      .def_prop_rw("position_only", &ExactIK::position_only, &ExactIK::set_position_only,
                   "the task is the tip position alone (the tangent is ignored)");

  m.def("exact_ik_batch", &exact_batch, nb::arg("robot"), nb::arg("settings"), nb::arg("targets"),
        nb::arg("seed"), nb::arg("cold_first") = false, nb::arg("cold_each") = false,
        "Exact-model IK of N targets (N x 6): in order from the previous solution, or each cold from seed.");

  m.def("ik_batch", &solve_batch, nb::arg("model"), nb::arg("settings"), nb::arg("targets"), nb::arg("seed"),
        nb::arg("cold_first"), nb::arg("exact"), nb::arg("integration") = IntegrationSettings(),
        "Solves N targets (N x 6) in order, warm-starting each from the previous solution.");
}

}  // namespace ctrkit::py
