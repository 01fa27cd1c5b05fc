#include "ctrkit/control/plant_file.hpp"

#include <gtest/gtest.h>

#include <string>
#include "../error_message.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

namespace {

const std::string kDefault = std::string(CTRKIT_ROBOTS_DIR) + "/../plants/default.yaml";

std::string error_of(const std::string& text) {
  return ctrkit::testing::message_of<PlantFileError>([&] { parse_plant_yaml(text, "plant.yaml"); });
}

}  // namespace

TEST(PlantFile, TheShippedFileGivesTheDefaults) {
  const PlantSettings p = load_plant_file(kDefault), d;
  EXPECT_EQ(p.rotation.kp, d.rotation.kp);
  EXPECT_EQ(p.rotation.encoder_resolution, d.rotation.encoder_resolution);
  EXPECT_EQ(p.translation.max_velocity, d.translation.max_velocity);
  EXPECT_EQ(p.translation.coulomb, d.translation.coulomb);
}

TEST(PlantFile, MissingKeysKeepTheDefaults) {
  const PlantSettings p = parse_plant_yaml("rotation: {kp: 100}\n", "p");
  EXPECT_EQ(p.rotation.kp, 100.0);
  EXPECT_EQ(p.rotation.kd, PlantSettings().rotation.kd);
  EXPECT_EQ(p.translation.kp, PlantSettings().translation.kp);
}

// Gains the 1 kHz loop cannot sample are refused by the settings' one validation,
// which the file reader applies (kp = 1e300 ran with flags 0, the beads 16 mm off).
TEST(PlantFile, GainsBeyondWhatTheLoopSamplesAreRefused) {
  EXPECT_EQ(error_of("rotation: {kp: 1e300}\n"),
            "plant.yaml: rotation.kp must be at most 1e+06 1/s^2 (the loop samples it at 1 kHz), got 1e+300");
  EXPECT_EQ(error_of("translation: {kd: 2000}\n"),
            "plant.yaml: translation.kd must be at most 1000 1/s (the loop samples it at 1 kHz), got 2000");
  EXPECT_EQ(error_of("rotation: {ki: 1e10}\n"),
            "plant.yaml: rotation.ki must be at most 1e+09 1/s^3 (the loop samples it at 1 kHz), got 1e+10");
  PlantSettings p;
  p.translation.viscous = 1e300;
  EXPECT_THROW(validate(p), InputError);
  EXPECT_NO_THROW(parse_plant_yaml("rotation: {kp: 1e6, ki: 1e9, kd: 1000, viscous: 1000}\n", "p"));
}

TEST(PlantFile, ErrorsNameFileKeyAndValue) {
  EXPECT_EQ(error_of("rotation: {kp: -1}\n"), "plant.yaml: rotation.kp: must be a finite number >= 0 (> 0 for limits), got -1");
  EXPECT_EQ(error_of("translation: {max_velocity: 0}\n"),
            "plant.yaml: translation.max_velocity: must be a finite number >= 0 (> 0 for limits), got 0");
  EXPECT_EQ(error_of("rotation: {kp: .inf}\n"), "plant.yaml: rotation.kp: must be a finite number, got .inf");
  EXPECT_EQ(error_of("rotation: {kp: 1" + std::string(400, '0') + "}\n").substr(0, 50),
            "plant.yaml: rotation.kp: must be a finite number, ");
  EXPECT_EQ(error_of("rotation: {gain: 1}\n").substr(0, 43), "plant.yaml: rotation: unknown key 'gain' (a");
  EXPECT_EQ(error_of("stages: {}\n"),
            "plant.yaml: needs the mappings 'rotation' and 'translation' only (and an optional 'load'), got "
            "{'stages': {}}");
  EXPECT_EQ(error_of("rotation: 5\n"), "plant.yaml: rotation: must be a mapping of keys to values, got 5");
  EXPECT_EQ(error_of(""), "plant.yaml: the file is empty");
  EXPECT_EQ(error_of("rotation: &a {kp: 1}\ntranslation: *a\nrotation: {}\n"), "plant.yaml: key 'rotation' is given twice");
  try {
    load_plant_file("/dev/zero");
    FAIL();
  } catch (const PlantFileError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/zero: cannot read: a character device, not a regular file");
  }
}
