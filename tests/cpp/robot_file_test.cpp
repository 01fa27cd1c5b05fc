#include "ctrkit/robot_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "comma_locale.hpp"
#include "ctrkit/robot_json.hpp"
#include "error_message.hpp"

using namespace ctrkit;

namespace {

std::string shipped(const std::string& name) { return std::string(CTRKIT_ROBOTS_DIR) + "/" + name + ".yaml"; }

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::string& dupont_text() {
  static const std::string text = read_text(shipped("dupont2010"));
  return text;
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  if (at == std::string::npos) throw std::logic_error("dupont2010.yaml lacks " + from);
  return s.replace(at, from.size(), to);
}

std::string error_of(const std::string& text, const std::string& source = "robot.yaml") {
  return ctrkit::testing::message_of<RobotFileError>([&] { parse_robot_yaml(text, source); });
}

std::string file_error_of(const std::string& path) {
  return ctrkit::testing::message_of<RobotFileError>([&] { load_robot_file(path); });
}

std::string temp_file(const std::string& name, const std::string& bytes) {
  const std::string path = ::testing::TempDir() + "ctrkit_robot_file_" + std::to_string(::getpid()) + "_" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

#define EXPECT_HAS(haystack, needle) EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

}  // namespace

TEST(RobotFile, ShippedRobotsKeepTheirIdentity) {
  // The hashes the robot files had when Python computed them: saved models record
  // them, so the C++ reader must give the same canonical text. dupont2010's
  // changed (from 747466f2...) when "relative_stiffness":true entered the
  // canonical text of robots with relative stiffnesses (docs/robot-format.md).
  const std::map<std::string, std::string> hashes = {
      {"dupont2010", "8af6fb407fe8f62c388d244844cc202478155c1c34efaf38741c57770b76af2b"},
      {"niti4", "0e1b82b7d429aca24ed89e4fb49a5fc33dff7cdd7e4443a69d079cceaf83be65"},
      {"twotube", "9a8db9bba578657500c8919a0481b71eb0b850450c1355e1abc58d15e6236945"}};
  for (const auto& [name, hash] : hashes) {
    const RobotFile r = load_robot_file(shipped(name));
    EXPECT_EQ(r.hash, hash) << name << ": " << r.canonical_json;
    EXPECT_EQ(r.description.name, name);
    EXPECT_EQ(r.source, shipped(name));
    // The canonical text reads back to itself.
    EXPECT_EQ(robot_from_canonical_json(r.canonical_json, "c").canonical_json, r.canonical_json);
  }
}

TEST(RobotFile, Dupont2010IsTable1) {
  const RobotFile r = load_robot_file(shipped("dupont2010"));
  const RobotDescription& d = r.description;
  ASSERT_EQ(d.tubes.size(), 3u);
  EXPECT_EQ(d.tubes[0].sections[0].length, 0.150);
  EXPECT_EQ(d.tubes[0].sections[0].curvature, 1 / 0.242);
  EXPECT_EQ(d.tubes[1].sections[0].curvature, 0.0);
  EXPECT_EQ(d.tubes[2].sections[1].bending_stiffness, 0.07);
  EXPECT_EQ(d.tubes[2].sections[1].torsional_stiffness, 0.07 / 1.3);
  EXPECT_EQ(d.tubes[0].outer_diameter, 2.77e-3);
  EXPECT_EQ(d.translations[0].tubes, (std::vector<int>{0, 1}));
  EXPECT_TRUE(d.translations[1].relative_to_tube1);
  EXPECT_EQ(d.translations[1].lower, -0.075);
  EXPECT_TRUE(std::isinf(d.rotations[0].lower));
  EXPECT_EQ(d.rotations[2].name, "theta3");
  EXPECT_EQ(d.ik_gamma, 0.05729577951308232);
  EXPECT_EQ(r.poisson_ratio, 0.3);
  EXPECT_FALSE(d.front_plate);
  EXPECT_TRUE(std::isnan(d.coupled.carriage_spacing));
  EXPECT_TRUE(d.relative_stiffness);  // relative_EI: ratios, not N m^2
  EXPECT_FALSE(load_robot_file(shipped("niti4")).description.relative_stiffness);
  Robot robot(d);
  EXPECT_EQ(robot.num_joints(), 5);
}

TEST(RobotFile, SpellingDoesNotChangeTheHash) {
  const RobotFile a = parse_robot_yaml(dupont_text(), "a");
  const RobotFile b = parse_robot_yaml(
      replaced(dupont_text(), "{length: 0.150, radius: 0.242, relative_EI: 1.0}",
               "{length: \"150e-3\", curvature: 4.132231404958678, relative_EI: 1}"),
      "b");
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_NE(parse_robot_yaml(replaced(dupont_text(), "length: 0.150", "length: 0.151"), "c").hash, a.hash);
}

TEST(RobotFile, FrontPlateAndCoupledLimits) {
  // dupont2010's tubes behind a plate: translations measured from it (<= 0), none relative.
  std::string plate = replaced(dupont_text(), "tubes:\n", "front_plate: true\ntubes:\n");
  plate = replaced(plate, "{name: l1, tubes: [1, 2], limits: [0.0, 0.050]}", "{name: l1, tubes: [1, 2], limits: [-0.05, 0.0]}");
  plate = replaced(plate, "{name: l3, tubes: [3], relative_to_tube1: true, limits: [-0.075, -0.018]}",
                   "{name: l3, tubes: [3], limits: [-0.1, -0.05]}");
  const std::string text = plate + "  coupled: {carriage_spacing: 0.01, distal_extension: 0.0}\n";
  const RobotFile r = parse_robot_yaml(text, "plate.yaml");
  EXPECT_TRUE(r.description.front_plate);
  EXPECT_EQ(r.description.coupled.carriage_spacing, 0.01);
  EXPECT_EQ(r.description.coupled.distal_extension, 0.0);
  EXPECT_HAS(r.canonical_json, "\"front_plate\":true");
  EXPECT_HAS(r.canonical_json, "\"coupled\":{\"carriage_spacing\":0.01,\"distal_extension\":0.0}");
  const RobotFile back = robot_from_canonical_json(r.canonical_json, "c");
  EXPECT_EQ(back.hash, r.hash);
  EXPECT_TRUE(same_robot(back.description, r.description));
  EXPECT_FALSE(same_robot(back.description, parse_robot_yaml(dupont_text(), "").description));
  // Off by default, and then absent from the canonical text (old hashes stay).
  EXPECT_EQ(parse_robot_yaml(replaced(dupont_text(), "tubes:\n", "front_plate: false\ntubes:\n"), "").hash,
            parse_robot_yaml(dupont_text(), "").hash);
  EXPECT_HAS(error_of(replaced(dupont_text(), "tubes:\n", "front_plate: 1\ntubes:\n")),
             "robot.yaml: front_plate: must be true or false, got 1");
  EXPECT_HAS(error_of(dupont_text() + "  coupled: {carriage_spacing: -0.01}\n"),
             "joints.coupled carriage_spacing: must be in [0, 1000] m, got -0.01");
  EXPECT_HAS(error_of(dupont_text() + "  coupled: {distal_extension: 1e9}\n"),
             "joints.coupled distal_extension: must be within +-1000 m, got 1e9");
  EXPECT_HAS(error_of(dupont_text() + "  coupled: {spacing: 0.01}\n"), "joints.coupled: unknown key 'spacing'");
}

// The messages of the Python reader, which its tests (tests/python/io) keep as the spec.
TEST(RobotFile, ErrorsNameFileFieldAndValue) {
  const std::string& t = dupont_text();
  const std::string sec21 = "{length: 0.018, relative_EI: 1.53}";
  const std::string sec32 = "{length: 0.057, radius: 0.035, relative_EI: 0.07}";
  const std::string l3 = "{name: l3, tubes: [3], relative_to_tube1: true, limits: [-0.075, -0.018]}";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {t + "colour: red\n", "robot.yaml: unknown key 'colour' (allowed: description, front_plate, ik_gamma, joints, name, poisson_ratio, tubes)"},
      {replaced(t, sec21, "{length: 0.018, relative_EI: 1.53, lenght: 0.1}"), "robot.yaml: tube 2, section 1: unknown key 'lenght'"},
      {replaced(t, sec21, "{length: -0.01, relative_EI: 1.53}"), "robot.yaml: tube 2, section 1 length: must be > 0, got -0.01"},
      {replaced(t, sec21, "{length: 0, relative_EI: 1.53}"), "tube 2, section 1 length: must be > 0, got 0"},
      {replaced(t, sec21, "{length: abc, relative_EI: 1.53}"), "tube 2, section 1 length: must be a number, got 'abc'"},
      {replaced(t, sec21, "{length: .nan, relative_EI: 1.53}"), "tube 2, section 1 length: must be a finite number, got .nan"},
      {replaced(t, "inner_diameter: 2.55e-3", "inner_diameter: 2.9e-3"), "robot.yaml: tube 1: inner_diameter 0.0029 m must be smaller than outer_diameter 0.00277 m"},
      {replaced(t, "outer_diameter: 1.85e-3", "outer_diameter: 2.0e-3"), "robot.yaml: tube 3: outer diameter 0.002 m does not fit inside tube 2"},
      {replaced(t, "limits: [-0.075, -0.018]", "limits: [-0.01, -0.05]"), "robot.yaml: joints.translations[2] limits: lower limit -0.01 is above upper limit -0.05"},
      {replaced(t, "limits: [-0.075, -0.018]", "limits: [-0.01]"), "joints.translations[2] limits: must be a list [lower, upper], got [-0.01]"},
      {replaced(t, "limits: [-0.075, -0.018]", "limits: [-2000, -1]"), "within +-1000 m"},
      {replaced(t, "tubes: [3]", "tubes: [4]"), "joints.translations[2] tubes: tube numbers run from 1 to 3, got 4"},
      {replaced(t, "tubes: [3]", "tubes: [2]"), "tube 2 is already moved by another translation joint"},
      {replaced(t, "tubes: [3]", "tubes: [3.0]"), "tube numbers run from 1 to 3, got 3.0"},
      {replaced(t, "tubes: [3]", "tubes: ['3']"), "tube numbers run from 1 to 3, got '3'"},
      {replaced(t, "tubes: [3]", "tubes: [99999999999999999999999]"), "tube numbers run from 1 to 3, got 99999999999999999999999"},
      {replaced(t, "tubes: [3]", "tubes: []"), "'tubes' must be a non-empty list of tube numbers (1 = outermost), got []"},
      {replaced(t, "radius: 0.242,", "radius: 0.242, curvature: 5.0,"), "tube 1, section 1: give curvature or radius, not both"},
      {replaced(t, "radius: 0.242,", "radius: -0.2,"), "tube 1, section 1 radius: must be > 0, got -0.2"},
      {replaced(t, sec32, "{length: 0.057, radius: 0.035}"), "tube 3, section 2: needs a bending stiffness: EI, relative_EI or E (here or on the tube)"},
      {replaced(t, sec32, "{length: 0.057, radius: 0.035, relative_EI: 0.07, EI: 0.5}"), "tube 3, section 2: give one bending stiffness, got EI, relative_EI"},
      {replaced(t, sec32, "{length: 0.057, radius: 0.035, EI: 0.5}"), "tube 3, section 2: mixes relative and absolute stiffnesses"},
      {replaced(t, "relative_EI: 1.0}", "relative_EI: 2.0}"), "tube 1, section 1 relative_EI: stiffnesses are relative to tube 1: must be 1, got 2"},
      {replaced(t, "poisson_ratio: 0.3", "poisson_ratio: 0.7"), "robot.yaml: poisson_ratio: must be in (-1, 0.5], got 0.7"},
      {replaced(t, "ik_gamma: 0.05729577951308232", "ik_gamma: -1"), "robot.yaml: ik_gamma: must be >= 0 (m/rad), got -1"},
      {t.substr(0, t.find("tubes:")), "robot.yaml: missing key 'tubes'"},
      {t.substr(0, t.find("tubes:")) + "tubes: []\n", "robot.yaml: tubes: must be a non-empty list of tubes, got []"},
      {replaced(t, "- {length: 0.150, radius: 0.242, relative_EI: 1.0}", "[]"), "robot.yaml: tube 1: 'sections' must be a non-empty list, got []"},
      {replaced(t, "  translations:\n", "  rotations: [{}, {}]\n  translations:\n"), "robot.yaml: joints.rotations: must list one rotation per tube (3), got [{}, {}]"},
      {replaced(t, "  translations:\n", "  rotations: [{limits: [1, 0]}, {}, {}]\n  translations:\n"), "joints.rotations[1] limits: lower limit 1 is above upper limit 0"},
      {replaced(t, "{name: l1,", "{name: theta2,"), "joint name 'theta2' is used twice"},
      {replaced(t, "relative_to_tube1: true", "relative_to_tube1: 'yes'"), "joints.translations[2] relative_to_tube1: must be true or false, got 'yes'"},
      {replaced(t, "tubes: [1, 2],", "tubes: [1, 2], relative_to_tube1: true,"), "moves tube 1, so it cannot be relative to tube 1"},
      {replaced(t, "{name: l1, tubes: [1, 2], limits: [0.0, 0.050]}", "{name: l1, tubes: [1, 2]}"), "joints.translations[1]: missing key 'limits' ([lower, upper] in m)"},
      {replaced(t, "  - name: tube1\n", "  - 5\n  - name: tube1\n"), "robot.yaml: tube 1: must be a mapping of keys to values, got 5"},
      {"- 1\n- 2\n", "robot.yaml: must be a mapping of keys to values, got [1, 2]"},
      {replaced(t, "name: dupont2010", "name: 2010"), "robot.yaml: name: must be a string, got 2010"},
      {replaced(t, "name: dupont2010", "name: {a: 1}"), "robot.yaml: name: must be a string, got {'a': 1}"},
      {replaced(t, "name: dupont2010", "name: dupont2010\nname: other"), "robot.yaml: key 'name' is given twice"},
      {replaced(t, "name: dupont2010", "name: !!python/object:os.system x"), "name: unsupported YAML tag 'tag:yaml.org,2002:python/object:os.system'"},
      {t.substr(0, t.find("tubes:")) + "tubes: {a: 1}\n", "tubes: must be a non-empty list of tubes, got {'a': 1}"},
  };
  for (const auto& [text, expected] : cases) EXPECT_HAS(error_of(text), expected);
  // Without a source name the messages have no prefix.
  EXPECT_EQ(error_of(replaced(t, "poisson_ratio: 0.3", "poisson_ratio: 0.7"), ""),
            "poisson_ratio: must be in (-1, 0.5], got 0.7");
}

TEST(RobotFile, DefaultsFollowTheFile) {
  const std::string t = replaced(replaced(dupont_text(), "name: dupont2010\n", ""), "{name: l1, ", "{");
  const RobotFile r = parse_robot_yaml(t, "/some/where/my_robot.yaml");
  EXPECT_EQ(r.description.name, "my_robot");
  EXPECT_EQ(r.description.translations[0].name, "l1");
  EXPECT_EQ(parse_robot_yaml(t, "").description.name, "robot");
  // YAML 1.1 booleans, numbers as strings, null rotations.
  const RobotFile y = parse_robot_yaml(
      replaced(replaced(dupont_text(), "relative_to_tube1: true", "relative_to_tube1: yes"), "  translations:\n",
               "  rotations: [~, {}, {name: spin, limits: [-.inf, 1]}]\n  translations:\n"),
      "");
  EXPECT_TRUE(y.description.translations[1].relative_to_tube1);
  EXPECT_EQ(y.description.rotations[2].name, "spin");
  EXPECT_EQ(y.description.rotations[2].upper, 1.0);
  EXPECT_EQ(y.description.rotations[0].name, "theta1");
}

// Defect 10: integer literals above 1e308 and outer_diameter: 1e308 gave Python tracebacks.
TEST(RobotFile, HugeNumbersGiveOneLineErrors) {
  const std::string& t = dupont_text();
  const std::string big(400, '9');
  EXPECT_HAS(error_of(replaced(t, "length: 0.150", "length: " + big)),
             "robot.yaml: tube 1, section 1 length: must be a finite number, got 9999999999");
  EXPECT_HAS(error_of(replaced(t, "length: 0.150", "length: 1e400")),
             "tube 1, section 1 length: must be a finite number, got 1e400");
  EXPECT_HAS(error_of(replaced(t, "length: 0.150", "length: -1e400")), "must be a finite number, got -1e400");
  EXPECT_HAS(error_of(replaced(t, "length: 0.150", "length: 1e-400")), "tube 1, section 1 length: must be > 0, got 1e-400");
  EXPECT_HAS(error_of(replaced(t, "ik_gamma: 0.05729577951308232", "ik_gamma: " + big)), "ik_gamma: must be a finite number");
  EXPECT_HAS(error_of(replaced(t, "outer_diameter: 2.77e-3", "outer_diameter: 1e308")),
             "robot.yaml: tube 1: diameters must be at most 1000 m, got outer 1e+308, inner 0.00255");
  const std::string niti = read_text(shipped("niti4"));
  EXPECT_HAS(error_of(replaced(niti, "outer_diameter: 2.8e-3", "outer_diameter: 1e308")),
             "tube 1: diameters must be at most 1000 m");
  EXPECT_HAS(error_of(replaced(niti, "E: 60.0e9", "E: 1e308")), "tube 1, section 1: bending stiffness 1.38858");
  EXPECT_HAS(error_of(replaced(replaced(niti, "E: 60.0e9", "E: 1e308"), "outer_diameter: 2.8e-3", "outer_diameter: 900")),
             "tube 1, section 1: EI = E pi (OD^4 - ID^4) / 64 is inf, not a finite number > 0");
  EXPECT_HAS(error_of(replaced(t, "limits: [0.0, 0.050]", "limits: [0.0, " + big + "]")),
             "joints.translations[1] limits upper: must be a finite number");
  EXPECT_HAS(error_of(replaced(t, "length: 0.150", "length: 1e308")), "tube 1, section 1");
}

// Defect 8: an alias bomb in name: took 77 s and 3.4 GB before a MemoryError traceback.
TEST(RobotFile, AliasBombsAreRefusedFast) {
  std::string bomb = "[&a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]";
  char prev = 'a';
  for (char c = 'b'; c <= 'i'; ++c) {
    bomb += std::string(", &") + c + " [";
    for (int k = 0; k < 9; ++k) bomb += std::string(k ? "," : "") + "*" + prev;
    bomb += "]";
    prev = c;
  }
  bomb += "]";
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_HAS(error_of(replaced(dupont_text(), "name: dupont2010", "name: " + bomb)),
             "robot.yaml: name: must be a string, got [['lol', 'lol', 'lol',");
  // The same bomb where a list is allowed: the walk's value budget stops it.
  std::string sections = "[&s {length: 0.001, relative_EI: 1.0}";
  for (int k = 0; k < 150000; ++k) sections += ", *s";
  sections += "]";
  EXPECT_HAS(error_of(replaced(dupont_text(), "sections:\n      - {length: 0.150, radius: 0.242, relative_EI: 1.0}",
                               "sections: " + sections)),
             "robot.yaml: more than 100000 YAML values: the file is too large or its aliases expand too far");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("two alias bombs refused in %.3f s\n", seconds);  // a figure, not an assertion
}

TEST(RobotFile, HostileTextIsRefused) {
  const std::string& t = dupont_text();
  EXPECT_HAS(error_of(replaced(t, "name: dupont2010", "name: " + std::string(100000, '['))), "robot.yaml: invalid YAML: line ");
  EXPECT_HAS(error_of(replaced(t, "name: dupont2010", "name: " + std::string(3000, '[') + std::string(3000, ']'))),
             "invalid YAML");
  EXPECT_HAS(error_of(std::string("name: a\xff\xfe\ntubes: []\n")), "robot.yaml: not UTF-8 text (byte 7)");
  EXPECT_HAS(error_of(std::string("\xff\xfe\x00", 3)), "robot.yaml: not UTF-8 text (byte 0)");
  EXPECT_HAS(error_of(replaced(t, "name: dupont2010", std::string("name: dup\0ont", 13))),
             "robot.yaml: invalid YAML: line 5, column 10: control character U+0000 is not allowed");
  EXPECT_HAS(error_of("tubes: [\n  - {length: 1\n"), "robot.yaml: invalid YAML: line ");
  EXPECT_HAS(error_of(""), "robot.yaml: the file is empty");
  EXPECT_HAS(error_of("# nothing\n"), "robot.yaml: the file is empty");
  EXPECT_HAS(error_of(t + "---\n" + t), "robot.yaml: invalid YAML: expected a single document, found 2");
  EXPECT_HAS(error_of(replaced(t, "name: dupont2010", "name: &x dupont2010\ndescription: *y")), "invalid YAML");
  // yaml-cpp 0.8's LoadAll loops forever, allocating, on a stray comma (found by the fuzz test below).
  EXPECT_HAS(error_of(","), "robot.yaml: the file is empty");
  EXPECT_HAS(error_of(",\n,\n"), "robot.yaml: the file is empty");
  EXPECT_EQ(error_of(t + "---\n,"), "(no error)");  // an empty second document: the first is read
}

TEST(RobotFile, OnlyRegularFilesOfBoundedSizeAreRead) {
  EXPECT_HAS(file_error_of("/nonexistent/robot.yaml"), "/nonexistent/robot.yaml: cannot read: No such file or directory");
  EXPECT_HAS(file_error_of("/dev/zero"), "/dev/zero: cannot read: a character device, not a regular file");
  EXPECT_HAS(file_error_of(::testing::TempDir()), "cannot read: a directory, not a regular file");
  const std::string fifo = ::testing::TempDir() + "ctrkit_robot_fifo_" + std::to_string(::getpid());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string message = file_error_of(fifo);  // would wait for a writer forever
  ::unlink(fifo.c_str());
  EXPECT_HAS(message, "cannot read: a FIFO, not a regular file");
  const std::string big = temp_file("big.yaml", dupont_text() + "# " + std::string(kMaxRobotFileBytes, 'x') + "\n");
  EXPECT_HAS(file_error_of(big), "big.yaml: is 1049");
  EXPECT_HAS(file_error_of(big), "bytes; a robot file is at most 1 MiB");
  ::unlink(big.c_str());
  const std::string good = temp_file("good.yaml", dupont_text());
  EXPECT_EQ(load_robot_file(good).hash, load_robot_file(shipped("dupont2010")).hash);
  ::unlink(good.c_str());
}

// Defect 11: numbers must not depend on the locale.
TEST(RobotFileLocale, NumbersDoNotDependOnTheLocale) {
  const RobotFile reference = load_robot_file(shipped("dupont2010"));
  const std::string message = error_of(replaced(dupont_text(), "poisson_ratio: 0.3", "poisson_ratio: 0.7"));
  ctrkit::testing::CommaLocale comma;
  if (!comma.active()) GTEST_SKIP() << comma.reason();
  ASSERT_TRUE(ctrkit::testing::CommaLocale::decimal_comma());
  const RobotFile r = load_robot_file(shipped("dupont2010"));
  EXPECT_EQ(r.canonical_json, reference.canonical_json);
  EXPECT_EQ(r.hash, reference.hash);
  EXPECT_EQ(r.description.tubes[2].sections[1].curvature, reference.description.tubes[2].sections[1].curvature);
  EXPECT_EQ(error_of(replaced(dupont_text(), "poisson_ratio: 0.3", "poisson_ratio: 0.7")), message);
}

namespace {

// Random damage to robot YAML: bytes, YAML syntax, hostile numbers, anchors and aliases.
std::string damage(const std::string& text, std::mt19937& rng) {
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  static const char* tokens[] = {"[", "]", "{", "}", ":", ",", "-", "&a", "*a", "!!str", "!!float", "'", "\"",
                                 "\n", " ", "#", "~", "null", "yes", "1e400", "-1e308", "1e-400", ".inf",
                                 "-.inf", ".nan", "0", "-0.0", "99999999999999999999", "2.7", "0x10", "1_000",
                                 "&b [*a, *a, *a, *a]", "? ", "|\n", ">\n", "\t", "\xc3\xa9", "\xff", "%YAML 1.2\n",
                                 "---\n", "...\n", "<<: *a"};
  std::string s = text;
  const size_t edits = 1 + pick(4);
  for (size_t e = 0; e < edits; ++e) {
    if (s.empty()) s = "x";
    const size_t at = pick(s.size());
    switch (pick(4)) {
      case 0: s[at] = static_cast<char>(rng()); break;
      case 1: s.insert(at, tokens[pick(sizeof tokens / sizeof *tokens)]); break;
      case 2: s.erase(at, 1 + pick(8)); break;
      case 3: {  // a number replaced by a hostile one
        size_t d = s.find_first_of("0123456789", at);
        if (d == std::string::npos) break;
        size_t end = d;
        while (end < s.size() && (std::isdigit(static_cast<unsigned char>(s[end])) || s[end] == '.' || s[end] == 'e' || s[end] == '-'))
          ++end;
        s.replace(d, end - d, tokens[18 + pick(10)]);
        break;
      }
    }
  }
  return s;
}

}  // namespace

// Every damaged file is either read or refused with a RobotFileError; nothing else escapes.
TEST(RobotFileFuzz, DamagedFilesNeverEscapeAsOtherErrors) {
  std::mt19937 rng(11);
  const std::vector<std::string> seeds = {dupont_text(), read_text(shipped("niti4")), read_text(shipped("twotube"))};
  std::map<std::string, int> outcomes;
  const int trials = 20000;
  for (int trial = 0; trial < trials; ++trial) {
    const std::string text = damage(seeds[static_cast<size_t>(trial) % seeds.size()], rng);
    try {
      const RobotFile r = parse_robot_yaml(text, "f");
      Robot robot(r.description);  // what the reader returns is always a valid robot
      EXPECT_EQ(robot_from_canonical_json(r.canonical_json, "c").hash, r.hash);
      ++outcomes["read"];
    } catch (const RobotFileError& e) {
      // The kind of refusal: the message without the file name, quoted text and numbers.
      const std::string what = std::string(e.what()).substr(3);
      std::string kind;
      bool quoted = false;
      for (char c : what.substr(0, what.find(", got"))) {
        if (c == '\'') quoted = !quoted;
        if (quoted || c == '\'') continue;
        if (std::isdigit(static_cast<unsigned char>(c))) {
          if (kind.empty() || kind.back() != 'N') kind += 'N';
        } else {
          kind += c;
        }
      }
      ++outcomes[kind.substr(0, 70)];
    }
  }
  std::string summary;
  for (const auto& [what, n] : outcomes)
    if (n >= 100) summary += "  " + std::to_string(n) + "  " + what + "\n";
  std::printf("%d damaged robot files (kinds of outcome seen 100 times or more):\n%s%zu kinds in all\n", trials, summary.c_str(),
              outcomes.size());
  EXPECT_GT(outcomes["read"], 100);
  EXPECT_GT(outcomes.size(), 20u);
}
