// Many IK targets per call, in order: a path of targets followed as a controller
// would (each from the previous answer), or every target from one seed. For
// studies, scripts and the Python package's batch calls.
#pragma once

#include <cstddef>

#include "ctrkit/exact_ik.hpp"
#include "ctrkit/inverse_kinematics.hpp"

namespace ctrkit {

/// Where the IK batches write, row r at r x (the values per row); any pointer may
/// be null (that output is not written).
struct IKRowsOutput {
  double* q = nullptr;                   ///< rows x num_joints: the answers
  int* status = nullptr;                 ///< rows: IKStatus values
  int* iterations = nullptr;             ///< rows
  int* evaluations = nullptr;            ///< rows
  double* position_error = nullptr;      ///< rows, m
  double* angle_error = nullptr;         ///< rows, rad
  double* microseconds = nullptr;        ///< rows: the (first) solve's time
  double* exact_microseconds = nullptr;  ///< rows: model_ik_rows' exact refinement's time
  double* stability = nullptr;           ///< rows: exact_ik_rows' stability measure at the answer
};

/// The real-time model's IK of `rows` targets (row-major: position, tangent), in
/// order, each from the previous valid answer (the first from `seed`, cold when
/// `cold_first`). `exact`: each answer then refined on the exact model
/// (ExactRefinement; its iterations added to the model's).
void model_ik_rows(const TipModel& model, const IKSettings& settings, const double* targets, std::size_t rows,
                   const double* seed, bool cold_first, bool exact, const IntegrationSettings& integration,
                   const IKRowsOutput& out);

/// The exact model's IK of `rows` targets: in order from the previous valid answer
/// (the first from `seed`, cold when `cold_first`), or with `cold_each` every one
/// cold from `seed`.
void exact_ik_rows(const Robot& robot, const ExactIKSettings& settings, const double* targets, std::size_t rows,
                   const double* seed, bool cold_first, bool cold_each, const IKRowsOutput& out);

}  // namespace ctrkit
