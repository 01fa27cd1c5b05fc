#include "ctrkit/robot_json.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "json_input.hpp"
#include "robot_json_detail.hpp"
#include "sha256.hpp"

namespace ctrkit {
namespace {

using detail::Json;
using detail::JsonReader;

Json limit_value(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";  // JSON has no infinity
  return v;
}

Json limits(double lower, double upper) { return Json::array({limit_value(lower), limit_value(upper)}); }

std::pair<double, double> read_limits(const Json& v, const std::string& where, bool allow_infinity) {
  const Json& a = JsonReader::array(v, where);
  if (a.size() != 2) JsonReader::fail(where, "must be [lower, upper], got " + JsonReader::show(v));
  return {JsonReader::number(a[0], where + "[1]", allow_infinity),
          JsonReader::number(a[1], where + "[2]", allow_infinity)};
}

std::string item(const std::string& where, size_t i) { return where + "[" + std::to_string(i + 1) + "]"; }

}  // namespace

std::string canonical_robot_json(const RobotDescription& d, const std::string& description_text,
                                 double poisson_ratio) {
  Json tubes = Json::array();
  for (const Tube& t : d.tubes) {
    Json sections = Json::array();
    for (const Section& s : t.sections)
      sections.push_back({{"length", s.length},
                          {"curvature", s.curvature},
                          {"EI", s.bending_stiffness},
                          {"GJ", s.torsional_stiffness}});
    tubes.push_back({{"name", t.name},
                     {"outer_diameter", t.outer_diameter},
                     {"inner_diameter", t.inner_diameter},
                     {"sections", sections}});
  }
  Json rotations = Json::array();
  for (const RotationJoint& r : d.rotations) rotations.push_back({{"name", r.name}, {"limits", limits(r.lower, r.upper)}});
  Json translations = Json::array();
  for (const TranslationJoint& t : d.translations) {
    Json numbers = Json::array();
    for (int tube : t.tubes) numbers.push_back(tube + 1);  // tube numbers from 1, as the files give them
    translations.push_back({{"name", t.name},
                            {"tubes", numbers},
                            {"relative_to_tube1", t.relative_to_tube1},
                            {"limits", limits(t.lower, t.upper)}});
  }
  Json joints = {{"rotations", rotations}, {"translations", translations}};
  Json coupled = Json::object();
  if (!std::isnan(d.coupled.carriage_spacing)) coupled["carriage_spacing"] = d.coupled.carriage_spacing;
  if (!std::isnan(d.coupled.distal_extension)) coupled["distal_extension"] = d.coupled.distal_extension;
  if (!coupled.empty()) joints["coupled"] = coupled;
  Json c = {{"name", d.name},
            {"description", description_text},
            {"poisson_ratio", poisson_ratio},
            {"ik_gamma", d.ik_gamma},
            {"tubes", tubes},
            {"joints", joints}};
  if (d.front_plate) c["front_plate"] = true;
  // Stiffnesses that are ratios to tube 1 (relative_EI), not N m^2: the same
  // numbers as an absolute robot's would be another robot under a load.
  if (d.relative_stiffness) c["relative_stiffness"] = true;
  return detail::python_json_text(c);
}

namespace detail {

RobotFile robot_from_canonical(const Json& c, const std::string& where) {
  JsonReader::require_keys(c, {"name", "description", "poisson_ratio", "ik_gamma", "tubes", "joints"},
                           {"front_plate", "relative_stiffness"}, where);
  RobotFile out;
  RobotDescription& d = out.description;
  d.name = JsonReader::string(c["name"], where + ".name");
  out.description_text = JsonReader::string(c["description"], where + ".description");
  out.poisson_ratio = JsonReader::number(c["poisson_ratio"], where + ".poisson_ratio");
  d.ik_gamma = JsonReader::number(c["ik_gamma"], where + ".ik_gamma");
  if (const Json* plate = JsonReader::find(c, "front_plate"))
    d.front_plate = JsonReader::boolean(*plate, where + ".front_plate");
  if (const Json* relative = JsonReader::find(c, "relative_stiffness"))
    d.relative_stiffness = JsonReader::boolean(*relative, where + ".relative_stiffness");
  const std::string tw = where + ".tubes";
  const Json& tubes = JsonReader::array(c["tubes"], tw);
  if (tubes.size() > static_cast<size_t>(kMaxTubes))
    JsonReader::fail(tw, "at most " + std::to_string(kMaxTubes) + " tubes are supported, got " +
                             std::to_string(tubes.size()));
  for (size_t i = 0; i < tubes.size(); ++i) {
    const std::string w = item(tw, i);
    const Json& tj = tubes[i];
    JsonReader::require_keys(tj, {"name", "outer_diameter", "inner_diameter", "sections"}, {}, w);
    Tube t;
    t.name = JsonReader::string(tj["name"], w + ".name");
    t.outer_diameter = JsonReader::number(tj["outer_diameter"], w + ".outer_diameter");
    t.inner_diameter = JsonReader::number(tj["inner_diameter"], w + ".inner_diameter");
    const Json& secs = JsonReader::array(tj["sections"], w + ".sections");
    for (size_t k = 0; k < secs.size(); ++k) {
      const std::string ws = item(w + ".sections", k);
      JsonReader::require_keys(secs[k], {"length", "curvature", "EI", "GJ"}, {}, ws);
      Section s;
      s.length = JsonReader::number(secs[k]["length"], ws + ".length");
      s.curvature = JsonReader::number(secs[k]["curvature"], ws + ".curvature");
      s.bending_stiffness = JsonReader::number(secs[k]["EI"], ws + ".EI");
      s.torsional_stiffness = JsonReader::number(secs[k]["GJ"], ws + ".GJ");
      t.sections.push_back(s);
    }
    d.tubes.push_back(std::move(t));
  }
  const std::string jw = where + ".joints";
  const Json& joints = c["joints"];
  JsonReader::require_keys(joints, {"rotations", "translations"}, {"coupled"}, jw);
  const Json& rotations = JsonReader::array(joints["rotations"], jw + ".rotations");
  for (size_t i = 0; i < rotations.size(); ++i) {
    const std::string w = item(jw + ".rotations", i);
    JsonReader::require_keys(rotations[i], {"name", "limits"}, {}, w);
    RotationJoint r;
    r.name = JsonReader::string(rotations[i]["name"], w + ".name");
    std::tie(r.lower, r.upper) = read_limits(rotations[i]["limits"], w + ".limits", true);
    d.rotations.push_back(r);
  }
  const Json& translations = JsonReader::array(joints["translations"], jw + ".translations");
  for (size_t i = 0; i < translations.size(); ++i) {
    const std::string w = item(jw + ".translations", i);
    const Json& tj = translations[i];
    JsonReader::require_keys(tj, {"name", "tubes", "relative_to_tube1", "limits"}, {}, w);
    TranslationJoint t;
    t.name = JsonReader::string(tj["name"], w + ".name");
    const Json& numbers = JsonReader::array(tj["tubes"], w + ".tubes");
    for (size_t k = 0; k < numbers.size(); ++k)
      t.tubes.push_back(static_cast<int>(JsonReader::integer(numbers[k], item(w + ".tubes", k), 1, kMaxTubes)) - 1);
    t.relative_to_tube1 = JsonReader::boolean(tj["relative_to_tube1"], w + ".relative_to_tube1");
    std::tie(t.lower, t.upper) = read_limits(tj["limits"], w + ".limits", false);
    d.translations.push_back(t);
  }
  if (const Json* coupled = JsonReader::find(joints, "coupled")) {
    const std::string w = jw + ".coupled";
    JsonReader::require_keys(*coupled, {}, {"carriage_spacing", "distal_extension"}, w);
    if (const Json* v = JsonReader::find(*coupled, "carriage_spacing"))
      d.coupled.carriage_spacing = JsonReader::number(*v, w + ".carriage_spacing");
    if (const Json* v = JsonReader::find(*coupled, "distal_extension"))
      d.coupled.distal_extension = JsonReader::number(*v, w + ".distal_extension");
  }
  d = Robot(std::move(d)).description();  // InputError for a robot that cannot exist
  out.canonical_json = canonical_robot_json(d, out.description_text, out.poisson_ratio);
  out.hash = sha256_hex(out.canonical_json);
  return out;
}

}  // namespace detail

RobotFile robot_from_canonical_json(const std::string& json_text, const std::string& source) {
  const std::string prefix = source.empty() ? "" : source + ": ";
  try {
    RobotFile out = detail::robot_from_canonical(detail::parse_json(json_text), "robot");
    out.source = source;
    return out;
  } catch (const detail::ReaderError& e) {
    throw RobotFileError(prefix + e.what());
  } catch (const std::invalid_argument& e) {
    throw RobotFileError(prefix + e.what());
  }
}

bool same_robot(const RobotDescription& a, const RobotDescription& b) {
  if (a.tubes.size() != b.tubes.size() || a.translations.size() != b.translations.size() ||
      a.rotations.size() != b.rotations.size() || a.front_plate != b.front_plate ||
      a.relative_stiffness != b.relative_stiffness)
    return false;
  // NaN (not enforced) equals NaN here.
  auto same = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  if (!same(a.coupled.carriage_spacing, b.coupled.carriage_spacing) ||
      !same(a.coupled.distal_extension, b.coupled.distal_extension))
    return false;
  for (size_t i = 0; i < a.tubes.size(); ++i) {
    const Tube &x = a.tubes[i], &y = b.tubes[i];
    if (x.sections.size() != y.sections.size()) return false;
    for (size_t k = 0; k < x.sections.size(); ++k) {
      const Section &s = x.sections[k], &t = y.sections[k];
      if (s.length != t.length || s.curvature != t.curvature || s.bending_stiffness != t.bending_stiffness ||
          s.torsional_stiffness != t.torsional_stiffness)
        return false;
    }
  }
  for (size_t j = 0; j < a.translations.size(); ++j) {
    const TranslationJoint &x = a.translations[j], &y = b.translations[j];
    if (x.tubes != y.tubes || x.relative_to_tube1 != y.relative_to_tube1 || x.lower != y.lower || x.upper != y.upper)
      return false;
  }
  for (size_t j = 0; j < a.rotations.size(); ++j)
    if (a.rotations[j].lower != b.rotations[j].lower || a.rotations[j].upper != b.rotations[j].upper) return false;
  return true;
}

}  // namespace ctrkit
