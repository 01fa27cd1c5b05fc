// Robots in their canonical JSON form (docs/robot-format.md, "Identity"; what
// saved models embed): every number resolved to SI, stiffness as EI and GJ, keys
// sorted, numbers in their shortest round-trip form (as Python's repr writes
// them), infinities as the strings "inf" / "-inf". Two files that describe the
// same robot have the same canonical text, and so the same hash.
#pragma once

#include <string>

#include "ctrkit/robot.hpp"
#include "ctrkit/robot_file.hpp"

namespace ctrkit {

/// The canonical text. `front_plate`, `relative_stiffness` and `joints.coupled`
/// appear only when set, so robots without them keep the identity they had
/// before those fields existed.
std::string canonical_robot_json(const RobotDescription& robot, const std::string& description_text,
                                 double poisson_ratio);

/// Reads a canonical description (e.g. a model header's "robot" member), checks
/// it (every key known, every type right, Robot validation) and regenerates its
/// canonical text and hash. Throws RobotFileError starting with `source`.
RobotFile robot_from_canonical_json(const std::string& json_text, const std::string& source);

/// True when the two describe the same tubes and joints (names aside), number for
/// number, with stiffnesses of the same kind (relative or absolute).
bool same_robot(const RobotDescription& a, const RobotDescription& b);

}  // namespace ctrkit
