// One design against its task (task_reach.hpp): the stability survey and the
// targets' exact IK, each one call over the whole batch with the GIL released.
#include <cmath>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "ctrkit/task_reach.hpp"

namespace ctrkit::py {
namespace {

nb::dict survey(TaskReach& reach, InMatrix translations, InMatrix psi) {
  const Robot& robot = reach.robot();
  const size_t n = static_cast<size_t>(robot.num_tubes()), nj = static_cast<size_t>(robot.num_joints());
  if (n < 2) throw std::invalid_argument("a stability survey needs at least two tubes");
  require_columns(translations, nj - n, "translation sample array");
  require_columns(psi, n - 1, "distal angle array");
  StabilitySurvey s;
  {
    nb::gil_scoped_release release;
    s = reach.survey(translations.data(), static_cast<int>(translations.shape(0)), psi.data(),
                     static_cast<int>(psi.shape(0)));
  }
  return dict_of("min_stability", s.min_stability, "equilibria", s.equilibria, "seeds", s.seeds,
                 "microseconds", s.microseconds);
}

// targets: (T, 7) rows position, tangent, cone half-angle (NaN: the angle tolerance; >= pi: any tangent).
nb::dict reach_targets(TaskReach& reach, InMatrix targets) {
  const size_t nj = static_cast<size_t>(reach.robot().num_joints());
  require_columns(targets, 7, "target array");
  const size_t count = targets.shape(0);
  std::vector<ReachTarget> tg(count);
  for (size_t k = 0; k < count; ++k) {
    const double* r = targets.data() + 7 * k;
    tg[k].position = Vec3(r[0], r[1], r[2]);
    tg[k].tangent = Vec3(r[3], r[4], r[5]);
    tg[k].cone = r[6];
    if (!tg[k].position.allFinite() || !tg[k].tangent.allFinite() || !(std::isnan(r[6]) || r[6] >= 0.0))
      throw std::invalid_argument("target row " + std::to_string(k) + " is not finite");
  }
  std::vector<ReachOutcome> out(count);
  {
    nb::gil_scoped_release release;
    reach.reach(tg.data(), static_cast<int>(count), out.data());
  }
  OutArray q = new_array({count, nj}), perr = new_array({count}), aerr = new_array({count}),
           stab = new_array({count}), us = new_array({count});
  auto reached = new_array_of<bool>({count});
  auto tries = new_array_of<int>({count});
  auto evals = new_array_of<int>({count});
  for (size_t k = 0; k < count; ++k) {
    for (size_t j = 0; j < nj; ++j) q.data()[k * nj + j] = out[k].q[j];
    reached.data()[k] = out[k].reached;
    perr.data()[k] = out[k].position_error;
    aerr.data()[k] = out[k].angle_error;
    stab.data()[k] = out[k].stability;
    tries.data()[k] = out[k].tries;
    evals.data()[k] = out[k].evaluations;
    us.data()[k] = out[k].microseconds;
  }
  return dict_of("reached", reached, "joints", q, "position_error", perr, "angle_error", aerr,
                 "stability", stab, "tries", tries, "evaluations", evals, "microseconds", us);
}

}  // namespace

void bind_design(nb::module_& m) {
  nb::class_<ReachSettings>(m, "ReachSettings")
      .def(nb::init<>())
      .def_rw("ik", &ReachSettings::ik, "the exact IK of every try (ExactIKSettings)")
      .def_rw("stability_margin", &ReachSettings::stability_margin, "seeds and IK iterates keep this measure")
      .def_rw("position_tolerance", &ReachSettings::position_tolerance, "m")
      .def_rw("angle_tolerance", &ReachSettings::angle_tolerance, "rad, targets without a cone")
      .def_rw("seeds_per_target", &ReachSettings::seeds_per_target, "IK starts per target at most")
      .def_rw("cone_gamma_scale", &ReachSettings::cone_gamma_scale, "tangent weight of a cone's second solve");

  nb::class_<TaskReach>(m, "TaskReach")
      .def(nb::init<const Robot&, ReachSettings>(), nb::arg("robot"), nb::arg("settings") = ReachSettings(),
           nb::keep_alive<1, 2>())
      .def("survey", &survey, nb::arg("translations"), nb::arg("psi"),
           "The stability measure at translation samples (rows) x distal angles (rows); keeps the IK seeds.")
      .def("reach", &reach_targets, nb::arg("targets"),
           "Targets (T x 7: position, tangent, cone) from the survey's seeds.");
}

}  // namespace ctrkit::py
