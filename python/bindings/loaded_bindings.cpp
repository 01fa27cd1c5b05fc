// The exact model under a tip wrench (docs/loads.md): one solve, batches, the
// derivatives (joint Jacobian, compliance, stability) and the backbone.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "frames.hpp"
#include "ctrkit/batch.hpp"
#include "ctrkit/loaded_kinematics.hpp"

namespace ctrkit::py {
namespace {

TipWrench wrench(const double* force, const double* moment) {
  TipWrench w;
  w.force = Vec3(force[0], force[1], force[2]);
  w.moment = Vec3(moment[0], moment[1], moment[2]);
  if (!w.force.allFinite()) throw InputError("the tip force must be finite");
  if (!w.moment.allFinite()) throw InputError("the tip moment must be finite");
  return w;
}

void require_three(const InVector& v, const char* what) {
  if (v.shape(0) != 3)
    throw InputError(std::string(what) + " must have 3 components (x, y, z), got " +
                     std::to_string(v.shape(0)));
}

void check_q(const Robot& robot, const double* q, size_t count, bool enforce_limits,
             const std::string& where = "") {
  const std::string err = robot.check_joints(q, static_cast<int>(count), enforce_limits);
  if (!err.empty()) throw InputError(where + err);
}

nb::dict result_to_dict(const Robot& robot, const LoadedFKResult& res) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  OutArray position = new_array({3}), rotation = new_array({3, 3});
  OutArray twist = new_array({n}), distal = new_array({n});
  OutArray bishop = new_array({3, 3}), base_moment = new_array({3});
  copy_transform(res.tip, position.data(), rotation.data());
  for (size_t i = 0; i < n; ++i) {
    twist.data()[i] = res.twist[i];
    distal.data()[i] = res.distal_angle[i];
  }
  for (int r = 0; r < 3; ++r) {
    base_moment.data()[r] = res.base_moment[r];
    for (int c = 0; c < 3; ++c) bishop.data()[3 * r + c] = res.tip_bishop(r, c);
  }
  // The kept Newton Jacobian (row-major here, column-major in the result), or None.
  nb::object newton = nb::none();
  if (res.newton_size > 0) {
    const size_t u = static_cast<size_t>(res.newton_size);
    OutArray jac = new_array({u, u});
    for (size_t i = 0; i < u; ++i)
      for (size_t c = 0; c < u; ++c) jac.data()[i * u + c] = res.newton_jacobian[c * u + i];
    newton = nb::cast(jac);
  }
  return dict_of("position", position, "rotation", rotation, "converged", res.converged,
                 "iterations", res.iterations, "passes", res.passes, "steps", res.steps,
                 "load_levels", res.load_levels, "residual", res.residual, "twist", twist,
                 "distal_angle", distal, "tip_bishop", bishop, "base_moment", base_moment,
                 "max_strain", res.max_strain, "strain_tube", res.strain_tube, "strain_s", res.strain_s,
                 "overstrained", res.overstrained, "load_fraction", res.load_fraction,
                 "newton_jacobian", newton);
}

nb::dict derivatives_to_dict(const Robot& robot, const LoadedDerivatives& der, unsigned what) {
  nb::dict d;
  if (what & kJointJacobian) {
    const size_t nj = static_cast<size_t>(robot.num_joints());
    OutArray jac = new_array({6, nj});
    for (size_t k = 0; k < 6 * nj; ++k) jac.data()[k] = der.joint_jacobian[k];
    d["joint_jacobian"] = jac;
  }
  if (what & kCompliance) {
    OutArray c = new_array({6, 6});
    for (size_t k = 0; k < 36; ++k) c.data()[k] = der.compliance[k];
    d["compliance"] = c;
  }
  if (what & kStability) {
    d["stability"] = der.stability;
    d["stability_s"] = der.stability_s;
    d["base_determinant"] = der.base_determinant;
  }
  return d;
}

unsigned flags(bool joint_jacobian, bool compliance, bool stability) {
  return (joint_jacobian ? kJointJacobian : 0u) | (compliance ? kCompliance : 0u) |
         (stability ? kStability : 0u);
}

nb::dict loaded_fk_batch(const Robot& robot, const LoadedFKSettings& settings, InMatrix q,
                         InMatrix force, InMatrix moment, bool warm_start, bool enforce_limits,
                         bool joint_jacobian, bool compliance, bool stability, int threads) {
  require_columns(q, static_cast<size_t>(robot.num_joints()), "joint array");
  require_columns(force, 3, "force array");
  require_columns(moment, 3, "moment array");
  const size_t rows = q.shape(0), n = static_cast<size_t>(robot.num_tubes());
  const size_t nj = static_cast<size_t>(robot.num_joints());
  if (force.shape(0) != rows || moment.shape(0) != rows)
    throw InputError("joint, force and moment arrays must have the same rows, got " +
                     std::to_string(rows) + ", " + std::to_string(force.shape(0)) +
                     ", " + std::to_string(moment.shape(0)));
  std::vector<TipWrench> loads(rows);
  for (size_t r = 0; r < rows; ++r) {
    const std::string where = "row " + std::to_string(r) + ": ";
    check_q(robot, q.data() + r * nj, nj, enforce_limits, where);
    try {
      loads[r] = wrench(force.data() + 3 * r, moment.data() + 3 * r);
    } catch (const std::invalid_argument& e) {
      throw InputError(where + e.what());
    }
  }
  OutArray position = new_array({rows, 3}), rotation = new_array({rows, 3, 3});
  OutArray residual = new_array({rows}), twist = new_array({rows, n});
  OutArray base_moment = new_array({rows, 3});
  auto converged = new_array_of<bool>({rows});
  auto iterations = new_array_of<int>({rows});
  auto levels = new_array_of<int>({rows});
  OutArray strain = new_array({rows});
  auto overstrained = new_array_of<bool>({rows});
  OutArray jac = new_array({joint_jacobian ? rows : 0, 6, nj});
  OutArray comp = new_array({compliance ? rows : 0, 6, 6});
  OutArray stab = new_array({stability ? rows : 0});
  LoadedFKRowsOutput out{position.data(), rotation.data(), residual.data(), twist.data(), base_moment.data(),
                         converged.data(), iterations.data(), levels.data(), strain.data(), overstrained.data(),
                         joint_jacobian ? jac.data() : nullptr, compliance ? comp.data() : nullptr,
                         stability ? stab.data() : nullptr};
  double seconds = 0.0;
  {
    nb::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    loaded_fk_rows(robot, settings, q.data(), loads.data(), rows, warm_start, threads, out);
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  nb::dict d = dict_of("position", position, "rotation", rotation, "converged", converged, "iterations", iterations,
                       "load_levels", levels, "residual", residual, "twist", twist, "base_moment", base_moment,
                       "max_strain", strain, "overstrained", overstrained);
  if (joint_jacobian) d["joint_jacobian"] = jac;
  if (compliance) d["compliance"] = comp;
  if (stability) d["stability"] = stab;
  d["seconds"] = seconds;  // the C++ loop alone
  return d;
}

}  // namespace

void bind_loaded(nb::module_& m) {
  nb::class_<LoadedFKSettings>(m, "LoadedFKSettings")
      .def(nb::init<>())
      .def_rw("integration", &LoadedFKSettings::integration)
      .def_rw("tolerance", &LoadedFKSettings::tolerance, "residual tolerance, rad")
      .def_rw("max_iterations", &LoadedFKSettings::max_iterations, "Newton steps per load level")
      .def_rw("max_load_levels", &LoadedFKSettings::max_load_levels,
              "load levels of the continuation")
      .def_rw("max_passes", &LoadedFKSettings::max_passes,
              "integration passes one solve may spend (a bound on its time); reached: not converged")
      .def_rw("max_steps", &LoadedFKSettings::max_steps,
              "integration steps one solve may spend (its time, whatever the load); reached: not converged")
      .def_rw("cold_search", &LoadedFKSettings::cold_search,
              "a cold start takes the unloaded solution from ForwardKinematics' branch search (ctrkit fk's)")
      .def_rw("max_strain", &LoadedFKSettings::max_strain,
              "largest bending strain a loaded solution may have (0: no limit); default NiTi's 8 %")
      .def_rw("cold_coarsening", &LoadedFKSettings::cold_coarsening,
              "a cold start under load solves first on an integration grid this many times coarser, "
              "then refines on the fine one (1: off; default 8)");

  nb::class_<LoadedForwardKinematics>(m, "LoadedForwardKinematics")
      .def(nb::init<const Robot&, LoadedFKSettings>(), nb::arg("robot"),
           nb::arg("settings") = LoadedFKSettings(), nb::keep_alive<1, 2>())
      .def(
          "solve",
          [](LoadedForwardKinematics& fk, InVector q, InVector force, InVector moment,
             bool warm, std::optional<InVector> start_twist,
             std::optional<InMatrix> start_tip_bishop, double start_theta1,
             std::optional<InMatrix> start_newton_jacobian) {
            const Robot& r = fk.robot();
            check_q(r, q.data(), q.shape(0), false);
            require_three(force, "force");
            require_three(moment, "moment");
            const TipWrench w = wrench(force.data(), moment.data());
            if (start_twist.has_value() != start_tip_bishop.has_value())
              throw InputError("a start needs both the twist and the tip orientation");
            if (start_twist) {
              // A start from a previous result's twists and tip orientation.
              LoadedFKResult start;
              const int n = r.num_tubes();
              if (static_cast<int>(start_twist->shape(0)) != n)
                throw InputError("start twist must have " + std::to_string(n) +
                                 " values (one per tube)");
              if (start_tip_bishop->shape(0) != 3 || start_tip_bishop->shape(1) != 3)
                throw InputError("start tip orientation must be 3 x 3");
              for (int i = 0; i < n; ++i) start.twist[i] = start_twist->data()[i];
              for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) start.tip_bishop(a, b) = start_tip_bishop->data()[3 * a + b];
              start.theta1 = start_theta1;
              start.converged = true;
              if (start_newton_jacobian) {
                const int u = n + 3;
                if (static_cast<int>(start_newton_jacobian->shape(0)) != u ||
                    static_cast<int>(start_newton_jacobian->shape(1)) != u)
                  throw InputError("start Newton Jacobian must be " + std::to_string(u) + " x " +
                                   std::to_string(u) + " (tubes + 3)");
                for (int i = 0; i < u; ++i)
                  for (int c = 0; c < u; ++c)
                    start.newton_jacobian[c * u + i] = start_newton_jacobian->data()[i * u + c];
                start.newton_size = u;  // a non-finite one is not used (the solver checks)
              }
              return result_to_dict(r, fk.solve(q.data(), w, &start));
            }
            return result_to_dict(r, fk.solve(q.data(), w, warm ? &fk.last() : nullptr));
          },
          nb::arg("q"), nb::arg("force"), nb::arg("moment"), nb::arg("warm") = false,
          nb::arg("start_twist") = nb::none(), nb::arg("start_tip_bishop") = nb::none(),
          nb::arg("start_theta1") = 0.0, nb::arg("start_newton_jacobian") = nb::none(),
          "Solves joints q under a tip force (N) and moment (N m), base frame; `warm` "
          "starts from the last solution, a start (twist, tip orientation, theta1, and "
          "optionally the Newton Jacobian it kept) from a previous result.")
      .def(
          "derivatives",
          [](LoadedForwardKinematics& fk, bool joint_jacobian, bool compliance, bool stability) {
            LoadedDerivatives der;
            const unsigned what = flags(joint_jacobian, compliance, stability);
            fk.derivatives(what, der);
            return derivatives_to_dict(fk.robot(), der, what);
          },
          nb::arg("joint_jacobian") = true, nb::arg("compliance") = true,
          nb::arg("stability") = true, "Derivatives at the last solution.")
      .def(
          "parameter_derivatives",
          [](LoadedForwardKinematics& fk, nb::ndarray<const double, nb::ndim<3>, nb::c_contig,
                                                      nb::device::cpu> directions) {
            int sections = 0;
            for (const Tube& t : fk.robot().description().tubes)
              sections += static_cast<int>(t.sections.size());
            if (directions.shape(1) != static_cast<size_t>(sections) || directions.shape(2) != 3)
              throw InputError("directions must have shape (count, " +
                               std::to_string(sections) + ", 3): (EI, GJ, curvature) "
                               "per section");
            const size_t count = directions.shape(0);
            std::vector<SectionChange> dirs(count * static_cast<size_t>(sections));
            for (size_t k = 0; k < dirs.size(); ++k) {
              dirs[k].bending_stiffness = directions.data()[3 * k];
              dirs[k].torsional_stiffness = directions.data()[3 * k + 1];
              dirs[k].curvature = directions.data()[3 * k + 2];
            }
            OutArray out = new_array({6, count});
            fk.parameter_derivatives(dirs.data(), static_cast<int>(count), out.data());
            return out;
          },
          nb::arg("directions"),
          "d(tip)/d(t) at the last solution for directions of the section parameters: "
          "(count, sections, 3) changes of (EI, GJ, curvature); returns (6, count).")
      .def(
          "shape",
          [](LoadedForwardKinematics& fk, InVector s) {
            std::vector<double> samples(s.data(), s.data() + s.shape(0));
            return frames_to_dict(fk.shape(samples), fk.robot().num_tubes());
          },
          nb::arg("s"), "Backbone frames at arc lengths s for the last solution.");

  m.def("loaded_fk_batch", &loaded_fk_batch, nb::arg("robot"), nb::arg("settings"), nb::arg("q"),
        nb::arg("force"), nb::arg("moment"), nb::arg("warm_start"), nb::arg("enforce_limits"),
        nb::arg("joint_jacobian") = false, nb::arg("compliance") = false,
        nb::arg("stability") = false, nb::arg("threads") = 0,
        "Loaded forward kinematics for every row (joints, force, moment), in C++ without the GIL, "
        "over `threads` threads (0: one per core; warm-started rows: one).");
}

}  // namespace ctrkit::py
