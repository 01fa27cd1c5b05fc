// Many configurations per call, over threads (parallel_rows.hpp): the FK, loaded FK
// and stability batches (src/batch.cpp), which the bindings and C++ studies call.
#pragma once

#include <cstddef>

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "ctrkit/parallel_rows.hpp"

namespace ctrkit {

/// Where fk_rows writes, row r at r x (the values per row); every pointer may be
/// null (that output is not written).
struct FKRowsOutput {
  double* position = nullptr;   ///< rows x 3, m
  double* rotation = nullptr;   ///< rows x 9, row-major
  double* residual = nullptr;   ///< rows
  double* twist = nullptr;      ///< rows x n, rad
  bool* converged = nullptr;    ///< rows
  int* iterations = nullptr;    ///< rows
  double* stability = nullptr;  ///< rows
  bool* stable = nullptr;       ///< rows
  int* status = nullptr;        ///< rows: FKStatus values
  int* stable_branches = nullptr;  ///< rows
};

/// The exact FK of `rows` joint vectors (row-major, num_joints values each; the caller
/// checks them, Robot::check_joints), on `threads` threads (<= 0: all cores). Cold, so
/// that each row's result is the same whatever the threads; `warm_start`: each row
/// from the previous row's twist, on one thread (the rows then depend on each other).
void fk_rows(const Robot& robot, const FKSettings& settings, const double* q, std::size_t rows, bool warm_start,
             int threads, const FKRowsOutput& out);

/// Where loaded_fk_rows writes (each may be null).
struct LoadedFKRowsOutput {
  double* position = nullptr;        ///< rows x 3, m
  double* rotation = nullptr;        ///< rows x 9, row-major
  double* residual = nullptr;        ///< rows
  double* twist = nullptr;           ///< rows x n, rad
  double* base_moment = nullptr;     ///< rows x 3, N m
  bool* converged = nullptr;         ///< rows
  int* iterations = nullptr;         ///< rows
  int* load_levels = nullptr;        ///< rows
  double* max_strain = nullptr;      ///< rows
  bool* overstrained = nullptr;      ///< rows
  double* joint_jacobian = nullptr;  ///< rows x 6 x num_joints (asked for when not null)
  double* compliance = nullptr;      ///< rows x 6 x 6 (asked for when not null)
  double* stability = nullptr;       ///< rows (asked for when not null)
};

/// The exact FK under tip wrenches (`loads`, one a row) of `rows` joint vectors
/// (checked by the caller), with the derivatives whose outputs are given (one
/// LoadedForwardKinematics::derivatives pass a row). Threads and `warm_start` (each
/// row from the previous row's solution) as fk_rows.
void loaded_fk_rows(const Robot& robot, const LoadedFKSettings& settings, const double* q, const TipWrench* loads,
                    std::size_t rows, bool warm_start, int threads, const LoadedFKRowsOutput& out);

/// Where stability_rows writes (each may be null).
struct StabilityRowsOutput {
  double* alpha = nullptr;       ///< rows x (n-1): input angles alpha_2..n of the equilibrium
  double* stability = nullptr;   ///< rows: its stability measure (min over s of det X)
  double* arc_length = nullptr;  ///< rows: where the minimum is
};

/// The equilibria with distal angles psi (rows x (n-1), relative to tube 1) at the
/// translations of the joint rows q (their rotations do not matter): one tip pass a
/// row, no root finding (stability maps). Threads as fk_rows.
void stability_rows(const Robot& robot, const IntegrationSettings& settings, const double* q, const double* psi,
                    std::size_t rows, int threads, const StabilityRowsOutput& out);

}  // namespace ctrkit
