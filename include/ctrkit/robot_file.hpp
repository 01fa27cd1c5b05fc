// Robot files (docs/robot-format.md): YAML in, a validated robot out, together
// with its canonical JSON text (what model files embed) and the SHA-256 of that
// text, the robot's identity. This is the one reader and the one set of checks:
// the Python package calls it too.
#pragma once

#include <string>

#include "ctrkit/input_error.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit {

/// A robot file that cannot be used; the message names the file, the place in
/// it and the value: "robot.yaml: tube 2, section 1 length: must be > 0, got -0.01".
class RobotFileError : public InputError {
 public:
  using InputError::InputError;
};

/// Poisson ratio assumed when a file gives none: k_z = k_xy / (1 + nu).
inline constexpr double kDefaultPoissonRatio = 0.3;

/// Largest robot, plant or scene file read (the built-in ones are a few KB).
inline constexpr std::size_t kMaxRobotFileBytes = std::size_t{1} << 20;

/// A robot as a file describes it.
struct RobotFile {
  RobotDescription description;  ///< validated: Robot(description) succeeds; default names filled in
  std::string description_text;  ///< the file's free-text `description:` ("" when absent)
  double poisson_ratio = kDefaultPoissonRatio;
  /// Sorted keys, every number in SI, stiffness as EI and GJ, shortest round-trip
  /// numbers, infinities as "inf"/"-inf" (docs/robot-format.md, "Identity").
  std::string canonical_json;
  std::string hash;    ///< SHA-256 of canonical_json, 64 lowercase hex digits
  std::string source;  ///< the file name given (or the name used in messages)
};

/// Reads and checks a robot file. Throws RobotFileError. Refuses non-regular files
/// (FIFOs, devices) and files over kMaxRobotFileBytes.
RobotFile load_robot_file(const std::string& path);

/// Same, from YAML text; `source_name` starts every message ("" for none) and gives
/// the default robot name (its stem).
RobotFile parse_robot_yaml(const std::string& text, const std::string& source_name);

}  // namespace ctrkit
