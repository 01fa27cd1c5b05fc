// The canonical robot reader on parsed JSON, for the model-file loader. Internal.
#pragma once

#include <string>

#include "ctrkit/robot_file.hpp"
#include "json_input.hpp"

namespace ctrkit::detail {

/// Reads a canonical description (`where` names it in messages, e.g. "robot").
/// Throws ReaderError for a malformed one and InputError (from Robot)
/// for one that describes no valid robot. `source` of the result is left empty.
RobotFile robot_from_canonical(const Json& canonical, const std::string& where);

}  // namespace ctrkit::detail
