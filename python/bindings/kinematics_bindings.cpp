#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <optional>
#include <vector>

#include "arrays.hpp"
#include "ctrkit/tip_grid.hpp"
#include "checks.hpp"
#include "frames.hpp"
#include "ctrkit/batch.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/shape.hpp"
#include "ctrkit/stability.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit::py {
namespace {

nb::dict fk_to_dict(const Robot& robot, const FKResult& res) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  OutArray position = new_array({3}), rotation = new_array({3, 3});
  OutArray twist = new_array({n}), distal = new_array({n});
  copy_transform(res.tip, position.data(), rotation.data());
  for (size_t i = 0; i < n; ++i) {
    twist.data()[i] = res.twist[i];
    distal.data()[i] = res.distal_angle[i];
  }
  return dict_of("position", position, "rotation", rotation, "converged", res.converged,
                 "iterations", res.iterations, "passes", res.passes, "residual", res.residual, "twist", twist,
                 "distal_angle", distal, "stability", res.stability, "stability_s", res.stability_s,
                 "stable", res.stable, "status", to_string(res.status),
                 "stable_branches", res.stable_branches);
}

const double* optional_twist(const std::optional<InVector>& twist, const Robot& robot) {
  if (!twist) return nullptr;
  if (static_cast<int>(twist->shape(0)) != robot.num_tubes())
    throw InputError("twist guess must have " + std::to_string(robot.num_tubes()) +
                     " values (one per tube), got " +
                     std::to_string(twist->shape(0)));
  return twist->data();
}

void check_rows(const Robot& robot, const InMatrix& q, bool enforce_limits) {
  require_columns(q, static_cast<size_t>(robot.num_joints()), "joint array");
  const int nj = robot.num_joints();
  for (size_t row = 0; row < q.shape(0); ++row) {
    const std::string err = robot.check_joints(q.data() + row * nj, nj, enforce_limits);
    if (!err.empty()) throw InputError("row " + std::to_string(row) + ": " + err);
  }
}

nb::dict fk_batch(const Robot& robot, const FKSettings& settings, InMatrix q, bool warm_start,
                  bool enforce_limits, int threads) {
  check_rows(robot, q, enforce_limits);
  const size_t rows = q.shape(0), n = static_cast<size_t>(robot.num_tubes());
  OutArray position = new_array({rows, 3}), rotation = new_array({rows, 3, 3});
  OutArray residual = new_array({rows}), twist = new_array({rows, n});
  auto converged = new_array_of<bool>({rows});
  auto iterations = new_array_of<int>({rows});
  OutArray stability = new_array({rows});
  auto stable = new_array_of<bool>({rows});
  auto status = new_array_of<int>({rows});
  auto branches = new_array_of<int>({rows});
  double seconds = 0.0;
  {
    nb::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    fk_rows(robot, settings, q.data(), rows, warm_start, threads,
            {position.data(), rotation.data(), residual.data(), twist.data(), converged.data(), iterations.data(),
             stability.data(), stable.data(), status.data(), branches.data()});
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  // status: FKStatus values, an index into FK_STATUS; seconds: the C++ loop alone, for
  // overhead measurements.
  return dict_of("position", position, "rotation", rotation, "converged", converged, "iterations", iterations,
                 "residual", residual, "twist", twist, "stability", stability, "stable", stable,
                 "status", status, "stable_branches", branches, "seconds", seconds);
}

// The stability measure of the equilibria with distal angles psi (rows, n - 1
// values relative to tube 1) at the translations of joint rows q (their rotations
// are ignored): for stability maps, one tip pass a row, no root finding.
nb::dict tip_stability_batch(const Robot& robot, const IntegrationSettings& settings, InMatrix q,
                             InMatrix psi, int threads) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  check_rows(robot, q, false);
  require_columns(psi, n - 1, "distal angle array");
  const size_t rows = q.shape(0);
  if (psi.shape(0) != rows)
    throw InputError("joint and distal angle arrays must have the same rows");
  for (size_t k = 0; k < rows * (n - 1); ++k)
    if (!std::isfinite(psi.data()[k]))
      throw InputError("row " + std::to_string(k / (n - 1)) + ": distal angles must be finite");
  OutArray alpha = new_array({rows, n - 1}), stability = new_array({rows}), where = new_array({rows});
  {
    nb::gil_scoped_release release;
    stability_rows(robot, settings, q.data(), psi.data(), rows, threads,
                   {alpha.data(), stability.data(), where.data()});
  }
  return dict_of("alpha", alpha, "stability", stability, "stability_s", where);
}

nb::dict tip_ivp_batch(const Robot& robot, const IntegrationSettings& settings, InMatrix psi,
                       InMatrix free_translations, int threads) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  const size_t rows = check_tip_inputs(robot, psi, free_translations);
  OutArray alpha = new_array({rows, n - 1}), tip = new_array({rows, 6}), rotation = new_array({rows, 3, 3});
  double seconds = 0.0;
  {
    nb::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    solve_tip_grid(robot, settings, psi.data(), free_translations.data(), static_cast<long>(rows), threads,
                   {alpha.data(), tip.data(), nullptr, rotation.data()});
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  // tip: position and tangent (the rotation's third column), as tip_ivp_grid gives them.
  return dict_of("alpha", alpha, "tip", tip, "rotation", rotation, "seconds", seconds);
}

nb::dict shape(const Robot& robot, const FKSettings& settings, InVector q, InVector s,
               std::optional<InVector> twist_guess) {
  const std::string err =
      robot.check_joints(q.data(), static_cast<int>(q.shape(0)), /*enforce_limits=*/false);
  if (!err.empty()) throw InputError(err);
  ForwardKinematics fk(robot, settings);
  const FKResult& res = fk.solve(q.data(), optional_twist(twist_guess, robot));
  std::vector<double> samples(s.data(), s.data() + s.shape(0));
  nb::dict d = frames_to_dict(backbone_shape(fk, q.data(), samples), robot.num_tubes());
  d["fk"] = fk_to_dict(robot, res);
  const double* off = fk.tip_solver().offsets();
  const size_t n = static_cast<size_t>(robot.num_tubes());
  OutArray offsets = new_array({n});
  for (size_t i = 0; i < n; ++i) offsets.data()[i] = off[i];
  d["offsets"] = offsets;
  d["s_max"] = fk.tip_solver().segments().s_max();
  return d;
}

}  // namespace

void bind_kinematics(nb::module_& m) {
  nb::class_<IntegrationSettings>(m, "IntegrationSettings")
      .def(nb::init<>())
      .def_rw("max_step", &IntegrationSettings::max_step, "longest step, m")
      .def_rw("max_turn", &IntegrationSettings::max_turn,
              "largest step * rate (backbone curvature or torsional frequency), rad")
      .def_rw("order", &IntegrationSettings::order,
              "order of the unloaded tip pass: 4 (RK4, fourth-order Magnus) or 6 (for tight tolerances)")
      .def_rw("tolerance", &IntegrationSettings::tolerance,
              "> 0: the tip position error asked for, m; each segment then gets the order and steps "
              "that meet it (max_step, max_turn and order unused by the unloaded pass); 0: off")
      .def_static("for_tolerance", &IntegrationSettings::for_tolerance, nb::arg("tolerance"),
                  "settings for a worst-case tip position error of at most `tolerance` m");

  nb::enum_<JacobianMethod>(m, "JacobianMethod")
      .value("variational", JacobianMethod::kVariational)
      .value("finite_difference", JacobianMethod::kFiniteDifference);

  nb::class_<FKSettings>(m, "FKSettings")
      .def(nb::init<>())
      .def_rw("integration", &FKSettings::integration)
      .def_rw("tolerance", &FKSettings::tolerance, "input-angle tolerance, rad")
      .def_rw("max_iterations", &FKSettings::max_iterations)
      .def_rw("jacobian", &FKSettings::jacobian)
      .def_rw("fd_step", &FKSettings::fd_step, "finite-difference step, rad")
      .def_rw("cold_search", &FKSettings::cold_search,
              "a cold start searches for the stable solution (docs/stability.md)");
  // FKStatus names by value (fk_batch returns the values).
  nb::list statuses;
  for (FKStatus st : {FKStatus::kStable, FKStatus::kBistable, FKStatus::kUnstable,
                      FKStatus::kNotConverged})
    statuses.append(to_string(st));
  m.attr("FK_STATUS") = nb::tuple(statuses);

  nb::class_<ForwardKinematics>(m, "ForwardKinematics")
      .def(nb::init<const Robot&, FKSettings>(), nb::arg("robot"), nb::arg("settings") = FKSettings(),
           nb::keep_alive<1, 2>())
      .def(
          "solve",
          [](ForwardKinematics& fk, InVector q, std::optional<InVector> twist_guess) {
            const Robot& r = fk.robot();
            const std::string err = r.check_joints(q.data(), static_cast<int>(q.shape(0)), false);
            if (!err.empty()) throw InputError(err);
            return fk_to_dict(r, fk.solve(q.data(), optional_twist(twist_guess, r)));
          },
          nb::arg("q"), nb::arg("twist_guess") = nb::none())
      .def(
          "solve_warm",
          [](ForwardKinematics& fk, InVector q) {
            const Robot& r = fk.robot();
            const std::string err = r.check_joints(q.data(), static_cast<int>(q.shape(0)), false);
            if (!err.empty()) throw InputError(err);
            return fk_to_dict(r, fk.solve_warm(q.data()));
          },
          nb::arg("q"));

  m.def("fk_batch", &fk_batch, nb::arg("robot"), nb::arg("settings"), nb::arg("q"),
        nb::arg("warm_start"), nb::arg("enforce_limits"), nb::arg("threads") = 0,
        "Forward kinematics for every row of q (N x num_joints), in C++ without the GIL, over "
        "`threads` threads (0: one per core; warm-started rows: one).");
  m.def("tip_stability_batch", &tip_stability_batch, nb::arg("robot"), nb::arg("settings"),
        nb::arg("q"), nb::arg("psi"), nb::arg("threads") = 0,
        "Input angles and stability measure of the equilibria with distal angles psi (rows) at the "
        "translations of joint rows q.");
  m.def("tip_ivp_batch", &tip_ivp_batch, nb::arg("robot"), nb::arg("settings"), nb::arg("psi"),
        nb::arg("free_translations"), nb::arg("threads") = 0,
        "Tip initial-value solves: rows of distal angles psi_2..n and free translations.");
  m.def("shape", &shape, nb::arg("robot"), nb::arg("settings"), nb::arg("q"), nb::arg("s"),
        nb::arg("twist_guess") = nb::none(), "Backbone frames at arc lengths s.");
}

}  // namespace ctrkit::py
