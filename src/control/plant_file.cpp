#include "ctrkit/control/plant_file.hpp"

#include <cmath>

#include "../file_input.hpp"
#include "../yaml_input.hpp"

namespace ctrkit::control {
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

Vec3 vector3(YamlReader& y, const YAML::Node& v, const std::string& where) {
  y.visit();
  if (!v.IsSequence() || v.size() != 3)
    YamlReader::fail(where, "must be a list of three numbers [x, y, z], got " + YamlReader::show(v));
  return Vec3(y.number(v[0], where + " x"), y.number(v[1], where + " y"), y.number(v[2], where + " z"));
}

// The `load:` section (docs/plant-format.md, "Tip load").
void read_load(YamlReader& y, const YAML::Node& node, TipLoadSettings& out) {
  if (YamlReader::missing(node)) return;
  y.require_keys(node, {"force", "contact", "stiffness_unit", "feedback", "feedback_scale"}, "load");
  if (const YAML::Node v = y.member(node, "force"); v.IsDefined()) out.force = vector3(y, v, "load.force");
  if (const YAML::Node c = y.member(node, "contact"); !YamlReader::missing(c)) {
    y.require_keys(c, {"point", "normal", "stiffness"}, "load.contact");
    const YAML::Node point = y.member(c, "point"), normal = y.member(c, "normal"), k = y.member(c, "stiffness");
    if (!point.IsDefined() || !normal.IsDefined() || !k.IsDefined())
      YamlReader::fail("load.contact", "needs point, normal and stiffness");
    out.contact = true;
    out.plane_point = vector3(y, point, "load.contact.point");
    const Vec3 n = vector3(y, normal, "load.contact.normal");
    const double len = n.norm();
    if (!(len > 1e-12) || !std::isfinite(len))
      YamlReader::fail("load.contact.normal", "must be a non-zero vector, got " + YamlReader::show(normal));
    out.plane_normal = n / len;
    out.stiffness = y.positive(k, "load.contact.stiffness");
  }
  if (const YAML::Node v = y.member(node, "stiffness_unit"); v.IsDefined())
    out.stiffness_unit = y.positive(v, "load.stiffness_unit");
  if (const YAML::Node v = y.member(node, "feedback"); v.IsDefined()) {
    const std::string mode = y.string(v, "load.feedback");
    if (!force_feedback_from_name(mode, out.feedback))
      YamlReader::fail("load.feedback", "must be position_error, tip_load or both, got " + YamlReader::show(v));
  }
  if (const YAML::Node v = y.member(node, "feedback_scale"); v.IsDefined()) {
    out.feedback_scale = y.number(v, "load.feedback_scale");
    if (out.feedback_scale < 0) YamlReader::fail("load.feedback_scale", "must be >= 0, got " + YamlReader::show(v));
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
                      (kv.first.Scalar() == "rotation" || kv.first.Scalar() == "translation" ||
                       kv.first.Scalar() == "load");
    if (!only_groups)
      YamlReader::fail("", "needs the mappings 'rotation' and 'translation' only (and an optional 'load'), got " +
                               YamlReader::show(top));
    y.require_keys(top, {"rotation", "translation", "load"}, "");  // each at most once
    read_group(y, y.member(top, "rotation"), "rotation", plant.rotation);
    read_group(y, y.member(top, "translation"), "translation", plant.translation);
    read_load(y, y.member(top, "load"), plant.load);
  } catch (const detail::ReaderError& e) {
    throw PlantFileError(prefix + e.what());
  }
  try {
    validate(plant);  // the settings' own checks (simulated_plant.hpp): magnitudes the loop can use
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    throw PlantFileError(prefix + (what.rfind("plant: ", 0) == 0 ? what.substr(7) : what));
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

}  // namespace ctrkit::control
