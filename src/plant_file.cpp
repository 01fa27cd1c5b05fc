#include "ctrkit/plant_file.hpp"

#include "file_input.hpp"
#include "yaml_input.hpp"

namespace ctrkit {
namespace {

using detail::YamlReader;

// Every key of one actuator group, in the order the format documents them.
struct Field {
  const char* key;
  double ActuatorSettings::*value;
  bool limit;  // a limit must be > 0, the rest >= 0
};
constexpr Field kFields[] = {
    {"max_velocity", &ActuatorSettings::max_velocity, true},
    {"max_acceleration", &ActuatorSettings::max_acceleration, true},
    {"viscous", &ActuatorSettings::viscous, false},
    {"coulomb", &ActuatorSettings::coulomb, false},
    {"encoder_resolution", &ActuatorSettings::encoder_resolution, false},
    {"kp", &ActuatorSettings::kp, false},
    {"ki", &ActuatorSettings::ki, false},
    {"kd", &ActuatorSettings::kd, false},
};

void read_group(YamlReader& y, const YAML::Node& node, const std::string& group, ActuatorSettings& out) {
  if (YamlReader::missing(node)) return;
  y.require_keys(node, {"max_velocity", "max_acceleration", "viscous", "coulomb", "encoder_resolution", "kp", "ki", "kd"},
                 group);
  for (const Field& f : kFields) {
    const YAML::Node v = y.member(node, f.key);
    if (!v.IsDefined()) continue;
    const std::string where = group + "." + f.key;
    const double x = y.number(v, where);
    if (x < 0.0 || (f.limit && x == 0.0))
      YamlReader::fail(where, "must be a finite number >= 0 (> 0 for limits), got " + YamlReader::show(v));
    out.*f.value = x;
  }
}

}  // namespace

PlantSettings parse_plant_yaml(const std::string& text, const std::string& source_name) {
  const std::string prefix = source_name.empty() ? "" : source_name + ": ";
  PlantSettings plant;
  try {
    const YAML::Node top = detail::parse_yaml_document(text);
    YamlReader y;
    y.visit();
    bool only_groups = top.IsMap();
    if (only_groups)
      for (const auto& kv : top)
        only_groups = only_groups && kv.first.IsScalar() &&
                      (kv.first.Scalar() == "rotation" || kv.first.Scalar() == "translation");
    if (!only_groups)
      YamlReader::fail("", "needs the mappings 'rotation' and 'translation' only, got " + YamlReader::show(top));
    y.require_keys(top, {"rotation", "translation"}, "");  // each at most once
    read_group(y, y.member(top, "rotation"), "rotation", plant.rotation);
    read_group(y, y.member(top, "translation"), "translation", plant.translation);
  } catch (const detail::InputError& e) {
    throw PlantFileError(prefix + e.what());
  }
  return plant;
}

PlantSettings load_plant_file(const std::string& path) {
  std::string text;
  try {
    text = detail::read_regular_file(path, detail::kMaxYamlFileBytes, "plant file");
  } catch (const detail::FileInputError& e) {
    throw PlantFileError(path + ": " + e.what());
  }
  return parse_plant_yaml(text, path);
}

}  // namespace ctrkit
