// Small dense matrices whose size is known only at run time but bounded by the
// number of tubes or joints. Eigen keeps them on the stack (fixed maximum size),
// so the solvers' hot paths never allocate.
#pragma once

#include <Eigen/Core>

#include "ctrkit/robot.hpp"

namespace ctrkit {

/// Largest number of joints (a rotation and a translation per tube).
inline constexpr int kMaxJoints = 2 * kMaxTubes;

using TubeMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxTubes, kMaxTubes>;
using TubeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxTubes, 1>;
using JointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;

}  // namespace ctrkit
