#include "ctrkit/robot_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// dupont2010's tubes and joints in the canonical form a model file embeds
// (docs/model-format.md); GJ is set to 0.5 everywhere, rotations unlimited.
std::string canonical(const std::string& l3_upper = "-0.018", const std::string& rot_lower = "\"-inf\"") {
  return R"({"name": "dupont2010", "description": "", "poisson_ratio": 0.3, "ik_gamma": )" +
         std::to_string(0.18 / M_PI) + R"(,
  "tubes": [
   {"name": "tube1", "outer_diameter": 0.00277, "inner_diameter": 0.00255,
    "sections": [{"length": 0.15, "curvature": )" + std::to_string(1 / 0.242) + R"(, "EI": 1.0, "GJ": 0.5}]},
   {"name": "tube2", "outer_diameter": 0.00241, "inner_diameter": 0.00197,
    "sections": [{"length": 0.018, "curvature": 0.0, "EI": 1.53, "GJ": 0.5},
                 {"length": 0.15, "curvature": )" + std::to_string(1 / 0.26) + R"(, "EI": 1.53, "GJ": 0.5}]},
   {"name": "tube3", "outer_diameter": 0.00185, "inner_diameter": 0.00165,
    "sections": [{"length": 0.186, "curvature": 0.0, "EI": 0.21, "GJ": 0.5},
                 {"length": 0.057, "curvature": )" + std::to_string(1 / 0.035) + R"(, "EI": 0.07, "GJ": 0.5}]}],
  "joints": {
   "rotations": [{"name": "theta1", "limits": [)" + rot_lower + R"(, "inf"]},
                 {"name": "theta2", "limits": ["-inf", "inf"]}, {"name": "theta3", "limits": ["-inf", "inf"]}],
   "translations": [{"name": "l1", "tubes": [1, 2], "relative_to_tube1": false, "limits": [0.0, 0.05]},
                    {"name": "l3", "tubes": [3], "relative_to_tube1": true, "limits": [-0.075, )" +
         l3_upper + R"(]}]}})";
}

std::string error_of(const std::string& text) {
  try {
    robot_description_from_json(json::parse(text));
  } catch (const json::JsonError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(RobotJson, ReadsEveryFieldOfTheCanonicalForm) {
  const RobotDescription d = robot_description_from_json(json::parse(canonical()));
  EXPECT_EQ(d.name, "dupont2010");
  ASSERT_EQ(d.tubes.size(), 3u);
  EXPECT_EQ(d.tubes[1].name, "tube2");
  EXPECT_EQ(d.tubes[2].outer_diameter, 0.00185);
  ASSERT_EQ(d.tubes[2].sections.size(), 2u);
  EXPECT_EQ(d.tubes[2].sections[1].length, 0.057);
  EXPECT_EQ(d.tubes[2].sections[1].bending_stiffness, 0.07);
  EXPECT_EQ(d.tubes[0].sections[0].torsional_stiffness, 0.5);
  ASSERT_EQ(d.rotations.size(), 3u);
  EXPECT_TRUE(std::isinf(d.rotations[0].lower) && d.rotations[0].lower < 0);
  EXPECT_TRUE(std::isinf(d.rotations[2].upper) && d.rotations[2].upper > 0);
  ASSERT_EQ(d.translations.size(), 2u);
  EXPECT_EQ(d.translations[0].tubes, (std::vector<int>{0, 1}));  // files count tubes from 1
  EXPECT_EQ(d.translations[1].tubes, (std::vector<int>{2}));
  EXPECT_TRUE(d.translations[1].relative_to_tube1);
  EXPECT_EQ(d.translations[1].lower, -0.075);
  EXPECT_NO_THROW(Robot{d});  // a valid robot
}

TEST(RobotJson, SameRobotComparesEveryNumberButNotNames) {
  const RobotDescription a = robot_description_from_json(json::parse(canonical()));
  RobotDescription b = a;
  b.name = "renamed";
  b.tubes[0].name = "outer";
  EXPECT_TRUE(same_robot(a, b));
  b = a;
  b.tubes[2].sections[1].curvature = std::nextafter(b.tubes[2].sections[1].curvature, 1e9);
  EXPECT_FALSE(same_robot(a, b));
  EXPECT_FALSE(same_robot(a, robot_description_from_json(json::parse(canonical("-0.019")))));
  EXPECT_FALSE(same_robot(a, robot_description_from_json(json::parse(canonical("-0.018", "-3.0")))));
  b = a;
  b.translations[0].relative_to_tube1 = true;
  EXPECT_FALSE(same_robot(a, b));
  b = a;
  b.tubes.pop_back();
  EXPECT_FALSE(same_robot(a, b));
}

TEST(RobotJson, MalformedDescriptionsNameTheField) {
  std::string text = canonical();
  EXPECT_EQ(error_of(std::string(text).replace(text.find("\"sections\""), 10, "\"sectionz\"")),
            "robot tube 1 has no key 'sections'");
  EXPECT_EQ(error_of(std::string(text).replace(text.find("0.00185"), 7, "\"wide\"")),
            "robot tube 3 outer_diameter must be a number, got a string");
  EXPECT_EQ(error_of(canonical("-0.018", "\"minus\"")),
            "rotation lower limit must be a number, got the string 'minus'");
  EXPECT_EQ(error_of(std::string(text).replace(text.find("[-0.075, -0.018]"), 16, "[-0.075]")),
            "translation limits must have 2 values");
  EXPECT_EQ(error_of("[]"), "robot must be an object, got an array");
}
