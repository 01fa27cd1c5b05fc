#include "ctrkit/robot_json.hpp"

#include <string>

namespace ctrkit {

RobotDescription robot_description_from_json(const json::Value& c) {
  RobotDescription d;
  d.name = c.at("name", "robot").string("robot name");
  d.ik_gamma = c.at("ik_gamma", "robot").number("robot ik_gamma");
  const auto& tubes = c.at("tubes", "robot").array("robot tubes");
  for (size_t i = 0; i < tubes.size(); ++i) {
    const std::string w = "robot tube " + std::to_string(i + 1);
    Tube t;
    t.name = tubes[i].at("name", w).string(w + " name");
    t.outer_diameter = tubes[i].at("outer_diameter", w).number(w + " outer_diameter");
    t.inner_diameter = tubes[i].at("inner_diameter", w).number(w + " inner_diameter");
    const auto& secs = tubes[i].at("sections", w).array(w + " sections");
    for (size_t k = 0; k < secs.size(); ++k) {
      const std::string ws = w + ", section " + std::to_string(k + 1);
      Section s;
      s.length = secs[k].at("length", ws).number(ws + " length");
      s.curvature = secs[k].at("curvature", ws).number(ws + " curvature");
      s.bending_stiffness = secs[k].at("EI", ws).number(ws + " EI");
      s.torsional_stiffness = secs[k].at("GJ", ws).number(ws + " GJ");
      t.sections.push_back(s);
    }
    d.tubes.push_back(std::move(t));
  }
  const json::Value& joints = c.at("joints", "robot");
  for (const json::Value& r : joints.at("rotations", "robot joints").array("rotations")) {
    RotationJoint j;
    j.name = r.at("name", "rotation").string("rotation name");
    const auto& lim = r.at("limits", "rotation").array("rotation limits");
    if (lim.size() != 2) throw json::JsonError("rotation limits must have 2 values");
    j.lower = json::number_or_infinity(lim[0], "rotation lower limit");
    j.upper = json::number_or_infinity(lim[1], "rotation upper limit");
    d.rotations.push_back(j);
  }
  for (const json::Value& t : joints.at("translations", "robot joints").array("translations")) {
    TranslationJoint j;
    j.name = t.at("name", "translation").string("translation name");
    for (const json::Value& tube : t.at("tubes", "translation").array("translation tubes"))
      j.tubes.push_back(static_cast<int>(tube.number("translation tube")) - 1);
    j.relative_to_tube1 = t.at("relative_to_tube1", "translation").boolean("relative_to_tube1");
    const auto& lim = t.at("limits", "translation").array("translation limits");
    if (lim.size() != 2) throw json::JsonError("translation limits must have 2 values");
    j.lower = lim[0].number("translation lower limit");
    j.upper = lim[1].number("translation upper limit");
    d.translations.push_back(j);
  }
  return d;
}

bool same_robot(const RobotDescription& a, const RobotDescription& b) {
  if (a.tubes.size() != b.tubes.size() || a.translations.size() != b.translations.size() ||
      a.rotations.size() != b.rotations.size())
    return false;
  for (size_t i = 0; i < a.tubes.size(); ++i) {
    const Tube &x = a.tubes[i], &y = b.tubes[i];
    if (x.sections.size() != y.sections.size()) return false;
    for (size_t k = 0; k < x.sections.size(); ++k) {
      const Section &s = x.sections[k], &t = y.sections[k];
      if (s.length != t.length || s.curvature != t.curvature ||
          s.bending_stiffness != t.bending_stiffness ||
          s.torsional_stiffness != t.torsional_stiffness)
        return false;
    }
  }
  for (size_t j = 0; j < a.translations.size(); ++j) {
    const TranslationJoint &x = a.translations[j], &y = b.translations[j];
    if (x.tubes != y.tubes || x.relative_to_tube1 != y.relative_to_tube1 || x.lower != y.lower ||
        x.upper != y.upper)
      return false;
  }
  for (size_t j = 0; j < a.rotations.size(); ++j)
    if (a.rotations[j].lower != b.rotations[j].lower || a.rotations[j].upper != b.rotations[j].upper)
      return false;
  return true;
}

}  // namespace ctrkit
