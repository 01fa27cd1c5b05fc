#include "ctrkit/scene_file.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include "error_message.hpp"

using namespace ctrkit;

namespace {

const std::string kShipped = std::string(CTRKIT_ROBOTS_DIR) + "/../scenes/beads_dupont2010.yaml";

std::string error_of(const std::string& text) {
  return ctrkit::testing::message_of<SceneFileError>([&] { parse_scene_yaml(text, "scene.yaml"); });
}

const char* kDie = "dice:\n  - {center: [0.01, 0.0, 0.2], inradius: 0.005, post_top: 0.25, beads: [0, 1, 2]}\n";

}  // namespace

TEST(SceneFile, ReadsTheShippedScene) {
  const BeadScene s = load_scene_file(kShipped);
  EXPECT_EQ(s.name, "beads");
  EXPECT_EQ(s.robot, "dupont2010");
  EXPECT_EQ(s.bead_diameter, 0.002);
  ASSERT_EQ(s.dice.size(), 3u);
  EXPECT_EQ(s.dice[0].beads, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(s.dice[0].center[0], -0.03959536997750547);
  EXPECT_EQ(s.dice[0].rotation[0], 0.4513328886252962);
}

TEST(SceneFile, Defaults) {
  const BeadScene s = parse_scene_yaml(kDie, "/x/my_scene.yaml");
  EXPECT_EQ(s.name, "my_scene");
  EXPECT_EQ(s.robot, "");
  EXPECT_EQ(s.dice[0].rotation[4], 1.0);
}

TEST(SceneFile, ErrorsNameFileFieldAndValue) {
  EXPECT_EQ(error_of("name: x\n"), "scene.yaml: missing key 'dice' (a list of dice) or 'anatomy' (a list of meshes)");
  EXPECT_EQ(error_of("dice: []\n"), "scene.yaml: dice: must be a non-empty list of dice, got []");
  EXPECT_EQ(error_of("dice: [5]\n"), "scene.yaml: dice[1]: must be a mapping of keys to values, got 5");
  EXPECT_EQ(error_of("dice: [{center: [1, 2]}]\n"), "scene.yaml: dice[1] center: must be 3 numbers [x, y, z], got [1, 2]");
  EXPECT_EQ(error_of("dice: [{center: [1, 2, .nan]}]\n"), "scene.yaml: dice[1] center: must be a finite number, got .nan");
  EXPECT_EQ(error_of("dice: [{center: [1, 2, 1e308]}]\n"), "scene.yaml: dice[1] center: must be within +-1000 m, got 1e308");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], beads: [12]}]\n"),
            "scene.yaml: dice[1] beads: face numbers run from 0 to 11, got 12");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], beads: [1, 1]}]\n"), "scene.yaml: dice[1] beads: face 1 is listed twice");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], inradius: 0}]\n"), "scene.yaml: dice[1] inradius: must be > 0, got 0");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], rotation: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}]\n"),
            "scene.yaml: dice[1] rotation: must be a 3x3 rotation matrix (orthonormal, det +1), got [[1, 0, 0], [0, 1, 0], [0, 0, -1]]");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], rotation: [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}]\n").substr(0, 45),
            "scene.yaml: dice[1] rotation: must be a 3x3 r");
  EXPECT_EQ(error_of("dice: [{center: [0, 0, 0], colour: red}]\n").substr(0, 41), "scene.yaml: dice[1]: unknown key 'colour'");
  EXPECT_EQ(error_of(std::string(kDie) + "bead_diameter: -1\n"), "scene.yaml: bead_diameter: must be > 0, got -1");
  try {
    load_scene_file("/dev/zero");
    FAIL();
  } catch (const SceneFileError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/zero: cannot read: a character device, not a regular file");
  }
}

namespace {
const char* kLumen = "anatomy:\n  - {mesh: vessel.stl, units: mm, side: inside}\n";
}  // namespace

TEST(SceneFile, AnatomyWithoutDice) {
  const BeadScene s = parse_scene_yaml(std::string(kLumen) + "clearance: 0.0003\n", "/data/scenes/lumen.yaml");
  EXPECT_TRUE(s.dice.empty());
  ASSERT_EQ(s.anatomy.size(), 1u);
  EXPECT_EQ(s.anatomy[0].mesh, "vessel.stl");
  EXPECT_EQ(s.anatomy[0].path, "/data/scenes/vessel.stl");  // relative to the scene file
  EXPECT_EQ(s.anatomy[0].scale, 1e-3);
  EXPECT_TRUE(s.anatomy[0].inside);
  EXPECT_EQ(s.anatomy[0].rotation[8], 1.0);
  EXPECT_EQ(s.clearance, 0.0003);
  const BeadScene posed = parse_scene_yaml(
      "dice:\n  - {center: [0, 0, 0.2]}\nanatomy:\n  - mesh: /abs/post.PLY\n    units: m\n    side: outside\n"
      "    pose: {position: [0.01, 0, 0.1], rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}\n",
      "scene.yaml");
  EXPECT_EQ(posed.dice.size(), 1u);
  EXPECT_EQ(posed.anatomy[0].path, "/abs/post.PLY");
  EXPECT_FALSE(posed.anatomy[0].inside);
  EXPECT_EQ(posed.anatomy[0].position[0], 0.01);
  EXPECT_EQ(posed.anatomy[0].rotation[1], -1.0);
  EXPECT_EQ(posed.clearance, 0.0);
}

TEST(SceneFile, AnatomyErrorsNameTheField) {
  EXPECT_EQ(error_of("anatomy: []\n"), "scene.yaml: anatomy: must be a non-empty list of meshes, got []");
  EXPECT_EQ(error_of("anatomy: [{units: mm, side: inside}]\n"),
            "scene.yaml: anatomy[1]: missing key 'mesh' (an STL, OBJ or PLY file)");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.dae, units: mm, side: inside}]\n"),
            "scene.yaml: anatomy[1] mesh: must be an STL, OBJ or PLY file (.stl, .obj, .ply), got 'v.dae'");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, side: inside}]\n"),
            "scene.yaml: anatomy[1]: missing key 'units' (m or mm: the mesh file's length unit)");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, units: cm, side: inside}]\n"),
            "scene.yaml: anatomy[1] units: must be m or mm, got 'cm'");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, units: mm}]\n").substr(0, 48),
            "scene.yaml: anatomy[1]: missing key 'side' (insi");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, units: mm, side: in}]\n"),
            "scene.yaml: anatomy[1] side: must be inside or outside, got 'in'");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, units: mm, side: inside, pose: {position: [0, 0]}}]\n"),
            "scene.yaml: anatomy[1] pose position: must be 3 numbers [x, y, z], got [0, 0]");
  EXPECT_EQ(error_of("anatomy: [{mesh: v.stl, units: mm, side: inside, pose: {scale: 2}}]\n").substr(0, 52),
            "scene.yaml: anatomy[1] pose: unknown key 'scale' (al");
  EXPECT_EQ(error_of(std::string(kLumen) + "clearance: -0.001\n"),
            "scene.yaml: clearance: must be in [0, 0.05] m, got -0.001");
  EXPECT_EQ(error_of(std::string(kLumen) + "clearance: 0.3\n"), "scene.yaml: clearance: must be in [0, 0.05] m, got 0.3");
  EXPECT_EQ(error_of(std::string(kDie) + "clearance: 0.001\n"),
            "scene.yaml: clearance: is given but the scene has no anatomy");
}

TEST(SceneFile, AMissingMeshIsNamed) {
  const std::string path = ::testing::TempDir() + "/lumen_scene.yaml";
  {
    std::ofstream f(path);
    f << kLumen;
  }
  try {
    load_scene_file(path);
    FAIL();
  } catch (const SceneFileError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": anatomy[1] mesh: no such file 'vessel.stl' (looked for " +
                                         ::testing::TempDir() + "/vessel.stl)");
  }
  {
    std::ofstream f(::testing::TempDir() + "/vessel.stl");
    f << "solid x\nendsolid x\n";
  }
  EXPECT_EQ(load_scene_file(path).anatomy.size(), 1u);
  std::remove(path.c_str());
  std::remove((::testing::TempDir() + "/vessel.stl").c_str());
}
