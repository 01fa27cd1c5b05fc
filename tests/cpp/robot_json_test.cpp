#include "ctrkit/robot_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include "error_message.hpp"

using namespace ctrkit;

namespace {

const char* kCanonical =
    R"({"description":"","ik_gamma":0.0,"joints":{"rotations":[{"limits":["-inf","inf"],"name":"theta1"},)"
    R"({"limits":[-0.5,"inf"],"name":"theta2"}],"translations":[{"limits":[-0.04,0.0],"name":"l2",)"
    R"("relative_to_tube1":true,"tubes":[2]}]},"name":"t","poisson_ratio":0.3,"tubes":[{"inner_diameter":0.0,)"
    R"("name":"a","outer_diameter":0.0,"sections":[{"EI":1.0,"GJ":0.7692307692307692,"curvature":5.0,)"
    R"("length":0.1}]},{"inner_diameter":0.0,"name":"b","outer_diameter":0.0,"sections":[{"EI":0.5,"GJ":0.38,)"
    R"("curvature":8.0,"length":0.15}]}]})";

std::string error_of(const std::string& text) {
  return ctrkit::testing::message_of<RobotFileError>([&] { robot_from_canonical_json(text, "m.ctrkmodel"); });
}

}  // namespace

TEST(RobotJson, CanonicalTextReadsBackToItself) {
  const RobotFile r = robot_from_canonical_json(kCanonical, "c");
  EXPECT_EQ(r.canonical_json, kCanonical);
  EXPECT_EQ(r.description.rotations[1].lower, -0.5);
  EXPECT_TRUE(std::isinf(r.description.rotations[1].upper));
  EXPECT_EQ(r.description.translations[0].tubes, std::vector<int>{1});
  EXPECT_EQ(r.hash.size(), 64u);
  EXPECT_EQ(canonical_robot_json(r.description, r.description_text, r.poisson_ratio), kCanonical);
}

TEST(RobotJson, MalformedCanonicalRobots) {
  const std::string c = kCanonical;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = c;
    return s.replace(s.find(from), from.size(), to);
  };
  EXPECT_EQ(error_of(with("\"tubes\":[2]", "\"tubes\":[2.0]")),
            "m.ctrkmodel: robot.joints.translations[1].tubes[1]: must be an integer in [1, 8], got 2.0");
  EXPECT_EQ(error_of(with("\"length\":0.1", "\"length\":\"0.1\"")),
            "m.ctrkmodel: robot.tubes[1].sections[1].length: must be a number, got \"0.1\"");
  EXPECT_EQ(error_of(with("\"name\":\"t\"", "\"name\":\"t\",\"x\":1")), "m.ctrkmodel: robot: unknown key \"x\"");
  EXPECT_EQ(error_of(with("\"length\":0.1", "\"length\":-0.1")),
            "m.ctrkmodel: tube 1, section 1: length must be a finite number > 0, got -0.1");
  EXPECT_EQ(error_of(with("[-0.04,0.0]", "[-0.04]")),
            "m.ctrkmodel: robot.joints.translations[1].limits: must be [lower, upper], got [-0.04]");
  EXPECT_NE(error_of("{").find("m.ctrkmodel: "), std::string::npos);
}

TEST(RobotJson, SameRobotComparesNumbersNotNames) {
  RobotDescription a = robot_from_canonical_json(kCanonical, "").description, b = a;
  b.name = "other";
  b.tubes[0].name = "x";
  EXPECT_TRUE(same_robot(a, b));
  b.tubes[1].sections[0].curvature = std::nextafter(8.0, 9.0);  // one ulp
  EXPECT_FALSE(same_robot(a, b));
  b = a;
  b.coupled.carriage_spacing = 0.01;
  EXPECT_FALSE(same_robot(a, b));
  b = a;
  b.front_plate = true;
  EXPECT_FALSE(same_robot(a, b));
}

// A robot with relative stiffnesses (relative_EI: ratios to tube 1) embedded in
// a model file read back as absolute (N m^2): its loads would have been solved
// with ratios taken for stiffnesses. The flag is in the canonical text, only
// when set (absolute robots keep their hashes).
TEST(RobotJson, RelativeStiffnessReadsBackAsRelative) {
  const std::string c = kCanonical;
  std::string relative = c;
  relative.replace(relative.find("\"tubes\":[{"), 0, "\"relative_stiffness\":true,");  // sorted keys
  const RobotFile r = robot_from_canonical_json(relative, "m.ctrkmodel");
  EXPECT_TRUE(r.description.relative_stiffness);
  EXPECT_EQ(r.canonical_json, relative);
  EXPECT_EQ(canonical_robot_json(r.description, r.description_text, r.poisson_ratio), relative);
  const RobotFile a = robot_from_canonical_json(kCanonical, "");
  EXPECT_FALSE(a.description.relative_stiffness);
  EXPECT_EQ(a.canonical_json, kCanonical);  // absent when absolute
  EXPECT_NE(a.hash, r.hash);
  EXPECT_FALSE(same_robot(a.description, r.description));  // the same numbers, another robot under a load
  std::string bad = relative;
  bad.replace(bad.find("\"relative_stiffness\":true"), 25, "\"relative_stiffness\":1");
  EXPECT_EQ(error_of(bad), "m.ctrkmodel: robot.relative_stiffness: must be true or false, got 1");
}
