#include "ctrkit/scene_file.hpp"

#include <algorithm>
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

SceneDie read_die(YamlReader& y, const YAML::Node& node, const std::string& w) {
  y.require_keys(node, {"center", "inradius", "rotation", "post_top", "beads"}, w);
  SceneDie die;
  const YAML::Node center = y.member(node, "center");
  y.visit();
  if (!center.IsDefined()) YamlReader::fail(w, "missing key 'center' ([x, y, z] in m)");
  if (!center.IsSequence() || center.size() != 3)
    YamlReader::fail(w + " center", "must be 3 numbers [x, y, z], got " + YamlReader::show(center));
  for (size_t i = 0; i < 3; ++i) die.center[i] = coordinate(y, center[i], w + " center");
  const YAML::Node inradius = y.member(node, "inradius");
  if (inradius.IsDefined()) {
    die.inradius = y.positive(inradius, w + " inradius");
    if (die.inradius > 1.0) YamlReader::fail(w + " inradius", "must be at most 1 m, got " + YamlReader::show(inradius));
  }
  const YAML::Node rotation = y.member(node, "rotation");
  if (rotation.IsDefined()) {
    y.visit();
    const std::string wr = w + " rotation";
    if (!rotation.IsSequence() || rotation.size() != 3)
      YamlReader::fail(wr, "must be a 3x3 rotation matrix (3 rows of 3 numbers), got " + YamlReader::show(rotation));
    size_t r = 0;
    for (const auto& row : rotation) {
      y.visit();
      if (!row.IsSequence() || row.size() != 3)
        YamlReader::fail(wr, "must be a 3x3 rotation matrix (3 rows of 3 numbers), got " + YamlReader::show(rotation));
      for (size_t c = 0; c < 3; ++c) die.rotation[3 * r + c] = y.number(row[c], wr);
      ++r;
    }
    // R R^T = I and det R = +1, to the precision the files are written with.
    const auto& m = die.rotation;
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
  }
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
    y.require_keys(top, {"name", "robot", "bead_diameter", "dice"}, "");
    const YAML::Node name = y.member(top, "name"), robot = y.member(top, "robot");
    scene.name = name.IsDefined() ? y.string(name, "name") : (source_name.empty() ? "scene" : stem(source_name));
    if (robot.IsDefined()) scene.robot = y.string(robot, "robot");
    const YAML::Node bead = y.member(top, "bead_diameter");
    if (bead.IsDefined()) {
      scene.bead_diameter = y.positive(bead, "bead_diameter");
      if (scene.bead_diameter > 1.0)
        YamlReader::fail("bead_diameter", "must be at most 1 m, got " + YamlReader::show(bead));
    }
    const YAML::Node dice = y.member(top, "dice");
    y.visit();
    if (!dice.IsDefined()) YamlReader::fail("", "missing key 'dice' (a list of dice)");
    if (!dice.IsSequence() || dice.size() == 0)
      YamlReader::fail("dice", "must be a non-empty list of dice, got " + YamlReader::show(dice));
    size_t k = 0;
    for (const auto& d : dice) scene.dice.push_back(read_die(y, d, "dice[" + std::to_string(++k) + "]"));
  } catch (const detail::InputError& e) {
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
  return parse_scene_yaml(text, path);
}

}  // namespace ctrkit
