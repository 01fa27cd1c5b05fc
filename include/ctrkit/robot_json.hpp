// Robots in their canonical JSON form (what saved models embed; see
// docs/model-format.md): every number resolved to SI, stiffness as EI and GJ.
#pragma once

#include "ctrkit/json.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit {

/// Reads the canonical description. Throws json::JsonError for a malformed one;
/// constructing a Robot from the result validates the numbers.
RobotDescription robot_description_from_json(const json::Value& canonical);

/// True when the two describe the same tubes and joints (names aside), number for number.
bool same_robot(const RobotDescription& a, const RobotDescription& b);

}  // namespace ctrkit
