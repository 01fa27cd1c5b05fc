// Scene files (docs/scene-format.md): dodecahedral dice with beads in some of
// their faces, for the bead task, and the anatomy the robot works in (meshes,
// which the Python package reads: io/anatomy.py); read and checked here (Python
// calls this reader).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "ctrkit/input_error.hpp"

namespace ctrkit {

/// A scene file that cannot be used; the message names the file, the field and the value.
class SceneFileError : public InputError {
 public:
  using InputError::InputError;
};

/// One die: a regular dodecahedron hanging from a vertical post.
struct SceneDie {
  std::array<double, 3> center{};  ///< m, base frame
  double inradius = 0.005;         ///< m, centre to face
  /// Die frame in the base frame, row-major; a rotation (orthonormal, det +1).
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double post_top = 0.0;           ///< m: the post runs up from the die to this z
  std::vector<int> beads;          ///< faces (0..11) holding a bead, each at most once
};

/// One mesh of the anatomy (docs/scene-format.md).
struct SceneAnatomy {
  std::string mesh;   ///< as the file gives it
  std::string path;   ///< resolved: a relative name is relative to the scene file's folder
  std::string units;  ///< "m" or "mm"
  double scale = 1.0; ///< m per mesh unit
  bool inside = true; ///< side: inside (a lumen the robot works in) or outside (an obstacle)
  std::array<double, 3> position{};  ///< the mesh frame's origin in the base frame, m
  /// The mesh frame in the base frame, row-major; a rotation (orthonormal, det +1).
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
};

struct BeadScene {
  std::string name;   ///< default: the file's stem
  std::string robot;  ///< the robot the scene was laid out for ("" when not given)
  double bead_diameter = 0.002;  ///< m
  std::vector<SceneDie> dice;    ///< may be empty when there is anatomy
  std::vector<SceneAnatomy> anatomy;
  /// m: the smallest distance allowed between any tube's outer surface and the anatomy.
  double clearance = 0.0;
};

/// Largest `clearance` a scene may ask for, m.
inline constexpr double kMaxSceneClearance = 0.05;

/// Reads and checks a scene file (regular files of at most 1 MiB); each mesh it
/// names must be a regular file.
BeadScene load_scene_file(const std::string& path);

/// Same, from YAML text (`source_name` starts the messages and gives the default name).
BeadScene parse_scene_yaml(const std::string& text, const std::string& source_name);

}  // namespace ctrkit
