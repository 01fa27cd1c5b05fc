#include "ctrkit/scene_file.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "file_input.hpp"
#include "number_text.hpp"
#include "yaml_input.hpp"

namespace ctrkit {
namespace {

using detail::YamlReader;

constexpr double kMaxCoordinate = 1e3;  // m: no scene is further away than any robot reaches

std::string stem(const std::string& source) {
  std::string base = source.substr(source.find_last_of('/') == std::string::npos ? 0 : source.find_last_of('/') + 1);
  const size_t dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base.erase(dot);
  return base;
}

double coordinate(YamlReader& y, const YAML::Node& v, const std::string& where) {
  const double x = y.number(v, where);
  if (std::fabs(x) > kMaxCoordinate)
    YamlReader::fail(where, "must be within +-" + detail::format_g(kMaxCoordinate) + " m, got " + YamlReader::show(v));
  return x;
}

// A 3x3 rotation matrix (3 rows of 3 numbers; orthonormal with det +1 to the
// precision the files are written with), row-major.
std::array<double, 9> read_rotation(YamlReader& y, const YAML::Node& rotation, const std::string& wr) {
  std::array<double, 9> m{};
  y.visit();
  if (!rotation.IsSequence() || rotation.size() != 3)
    YamlReader::fail(wr, "must be a 3x3 rotation matrix (3 rows of 3 numbers), got " + YamlReader::show(rotation));
  size_t r = 0;
  for (const auto& row : rotation) {
    y.visit();
    if (!row.IsSequence() || row.size() != 3)
      YamlReader::fail(wr, "must be a 3x3 rotation matrix (3 rows of 3 numbers), got " + YamlReader::show(rotation));
    for (size_t c = 0; c < 3; ++c) m[3 * r + c] = y.number(row[c], wr);
    ++r;
  }
  double worst = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += m[3 * i + k] * m[3 * j + k];
      worst = std::max(worst, std::fabs(dot - (i == j ? 1.0 : 0.0)));
    }
  const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                     m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (!(worst <= 1e-9) || !(det > 0.0))
    YamlReader::fail(wr, "must be a 3x3 rotation matrix (orthonormal, det +1), got " + YamlReader::show(rotation));
  return m;
}

// Three coordinates [x, y, z] within +-kMaxCoordinate m.
std::array<double, 3> read_point(YamlReader& y, const YAML::Node& v, const std::string& where) {
  y.visit();
  if (!v.IsSequence() || v.size() != 3)
    YamlReader::fail(where, "must be 3 numbers [x, y, z], got " + YamlReader::show(v));
  std::array<double, 3> p{};
  for (size_t i = 0; i < 3; ++i) p[i] = coordinate(y, v[i], where);
  return p;
}

std::string lower(std::string t) {
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return t;
}

SceneAnatomy read_anatomy(YamlReader& y, const YAML::Node& node, const std::string& w, const std::string& folder) {
  y.require_keys(node, {"mesh", "units", "side", "pose"}, w);
  SceneAnatomy a;
  const YAML::Node mesh = y.member(node, "mesh"), units = y.member(node, "units"), side = y.member(node, "side");
  if (YamlReader::missing(mesh)) YamlReader::fail(w, "missing key 'mesh' (an STL, OBJ or PLY file)");
  a.mesh = y.string(mesh, w + " mesh");
  const size_t dot = a.mesh.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : lower(a.mesh.substr(dot));
  if (ext != ".stl" && ext != ".obj" && ext != ".ply")
    YamlReader::fail(w + " mesh", "must be an STL, OBJ or PLY file (.stl, .obj, .ply), got " + YamlReader::show(mesh));
  a.path = !a.mesh.empty() && a.mesh[0] == '/' ? a.mesh : folder + a.mesh;
  if (YamlReader::missing(units)) YamlReader::fail(w, "missing key 'units' (m or mm: the mesh file's length unit)");
  a.units = y.string(units, w + " units");
  if (a.units == "m")
    a.scale = 1.0;
  else if (a.units == "mm")
    a.scale = 1e-3;
  else
    YamlReader::fail(w + " units", "must be m or mm, got " + YamlReader::show(units));
  if (YamlReader::missing(side))
    YamlReader::fail(w, "missing key 'side' (inside: the robot works inside this closed surface; outside: an obstacle)");
  const std::string sv = y.string(side, w + " side");
  if (sv != "inside" && sv != "outside")
    YamlReader::fail(w + " side", "must be inside or outside, got " + YamlReader::show(side));
  a.inside = sv == "inside";
  const YAML::Node pose = y.member(node, "pose");
  if (!YamlReader::missing(pose)) {
    y.require_keys(pose, {"position", "rotation"}, w + " pose");
    const YAML::Node position = y.member(pose, "position"), rotation = y.member(pose, "rotation");
    if (position.IsDefined()) a.position = read_point(y, position, w + " pose position");
    if (rotation.IsDefined()) a.rotation = read_rotation(y, rotation, w + " pose rotation");
  }
  return a;
}

SceneDie read_die(YamlReader& y, const YAML::Node& node, const std::string& w) {
  y.require_keys(node, {"center", "inradius", "rotation", "post_top", "beads"}, w);
  SceneDie die;
  const YAML::Node center = y.member(node, "center");
  if (!center.IsDefined()) YamlReader::fail(w, "missing key 'center' ([x, y, z] in m)");
  die.center = read_point(y, center, w + " center");
  const YAML::Node inradius = y.member(node, "inradius");
  if (inradius.IsDefined()) {
    die.inradius = y.positive(inradius, w + " inradius");
    if (die.inradius > 1.0) YamlReader::fail(w + " inradius", "must be at most 1 m, got " + YamlReader::show(inradius));
  }
  const YAML::Node rotation = y.member(node, "rotation");
  if (rotation.IsDefined()) die.rotation = read_rotation(y, rotation, w + " rotation");
  const YAML::Node post = y.member(node, "post_top");
  if (post.IsDefined()) die.post_top = coordinate(y, post, w + " post_top");
  const YAML::Node beads = y.member(node, "beads");
  if (!YamlReader::missing(beads)) {
    y.visit();
    if (!beads.IsSequence()) YamlReader::fail(w + " beads", "must be a list of face numbers 0..11, got " + YamlReader::show(beads));
    std::set<int> seen;
    for (const auto& f : beads) {
      const int face = static_cast<int>(y.integer(f, w + " beads", 0, 11, "face numbers run from 0 to 11"));
      if (!seen.insert(face).second) YamlReader::fail(w + " beads", "face " + std::to_string(face) + " is listed twice");
      die.beads.push_back(face);
    }
  }
  return die;
}

}  // namespace

BeadScene parse_scene_yaml(const std::string& text, const std::string& source_name) {
  const std::string prefix = source_name.empty() ? "" : source_name + ": ";
  BeadScene scene;
  try {
    const YAML::Node top = detail::parse_yaml_document(text);
    YamlReader y;
    y.require_keys(top, {"name", "robot", "bead_diameter", "dice", "anatomy", "clearance"}, "");
    const YAML::Node name = y.member(top, "name"), robot = y.member(top, "robot");
    scene.name = name.IsDefined() ? y.string(name, "name") : (source_name.empty() ? "scene" : stem(source_name));
    if (robot.IsDefined()) scene.robot = y.string(robot, "robot");
    const YAML::Node bead = y.member(top, "bead_diameter");
    if (bead.IsDefined()) {
      scene.bead_diameter = y.positive(bead, "bead_diameter");
      if (scene.bead_diameter > 1.0)
        YamlReader::fail("bead_diameter", "must be at most 1 m, got " + YamlReader::show(bead));
    }
    const YAML::Node dice = y.member(top, "dice"), anatomy = y.member(top, "anatomy");
    y.visit();
    if (YamlReader::missing(dice) && YamlReader::missing(anatomy))
      YamlReader::fail("", "missing key 'dice' (a list of dice) or 'anatomy' (a list of meshes)");
    if (!YamlReader::missing(dice)) {
      if (!dice.IsSequence() || dice.size() == 0)
        YamlReader::fail("dice", "must be a non-empty list of dice, got " + YamlReader::show(dice));
      size_t k = 0;
      for (const auto& d : dice) scene.dice.push_back(read_die(y, d, "dice[" + std::to_string(++k) + "]"));
    }
    if (!YamlReader::missing(anatomy)) {
      y.visit();
      if (!anatomy.IsSequence() || anatomy.size() == 0)
        YamlReader::fail("anatomy", "must be a non-empty list of meshes, got " + YamlReader::show(anatomy));
      const size_t slash = source_name.find_last_of('/');
      const std::string folder = slash == std::string::npos ? "" : source_name.substr(0, slash + 1);
      size_t k = 0;
      for (const auto& a : anatomy)
        scene.anatomy.push_back(read_anatomy(y, a, "anatomy[" + std::to_string(++k) + "]", folder));
    }
    const YAML::Node clearance = y.member(top, "clearance");
    if (!YamlReader::missing(clearance)) {
      scene.clearance = y.number(clearance, "clearance");
      if (!(scene.clearance >= 0.0 && scene.clearance <= kMaxSceneClearance))
        YamlReader::fail("clearance", "must be in [0, " + detail::format_g(kMaxSceneClearance) + "] m, got " +
                                          YamlReader::show(clearance));
      if (scene.anatomy.empty()) YamlReader::fail("clearance", "is given but the scene has no anatomy");
    }
  } catch (const detail::ReaderError& e) {
    throw SceneFileError(prefix + e.what());
  }
  return scene;
}

BeadScene load_scene_file(const std::string& path) {
  std::string text;
  try {
    text = detail::read_regular_file(path, detail::kMaxYamlFileBytes, "scene file");
  } catch (const detail::FileInputError& e) {
    throw SceneFileError(path + ": " + e.what());
  }
  BeadScene scene = parse_scene_yaml(text, path);
  size_t k = 0;
  for (const SceneAnatomy& a : scene.anatomy) {
    ++k;
    struct stat st;
    if (::stat(a.path.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
      throw SceneFileError(path + ": anatomy[" + std::to_string(k) + "] mesh: " +
                           (::stat(a.path.c_str(), &st) != 0 ? "no such file '" : "not a regular file '") + a.mesh +
                           "' (looked for " + a.path + ")");
  }
  return scene;
}

}  // namespace ctrkit
