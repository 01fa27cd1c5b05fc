// Bead scene files (docs/scene-format.md): dodecahedral dice with beads in some of
// their faces, for the bead task; read and checked here (Python calls this reader).
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace ctrkit {

/// A scene file that cannot be used; the message names the file, the field and the value.
class SceneFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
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

struct BeadScene {
  std::string name;   ///< default: the file's stem
  std::string robot;  ///< the robot the scene was laid out for ("" when not given)
  double bead_diameter = 0.002;  ///< m
  std::vector<SceneDie> dice;    ///< at least one
};

/// Reads and checks a scene file (regular files of at most 1 MiB).
BeadScene load_scene_file(const std::string& path);

/// Same, from YAML text (`source_name` starts the messages and gives the default name).
BeadScene parse_scene_yaml(const std::string& text, const std::string& source_name);

}  // namespace ctrkit
