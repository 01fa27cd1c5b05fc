#include "ctrkit/robot_file.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "ctrkit/robot_json.hpp"
#include "file_input.hpp"
#include "number_text.hpp"
#include "sha256.hpp"
#include "yaml_input.hpp"

namespace ctrkit {
namespace {

using detail::format_g;
using detail::ReaderError;
using detail::YamlReader;

constexpr double kPi = 3.14159265358979323846;

// Path(source).stem, as the default robot name.
std::string stem(const std::string& source) {
  std::string base = source.substr(source.find_last_of('/') == std::string::npos ? 0 : source.find_last_of('/') + 1);
  const size_t dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base.erase(dot);
  return base;
}

std::string tube_where(size_t i) { return "tube " + std::to_string(i + 1); }

struct Stiffness {
  double ei = 0.0, gj = 0.0;
  bool relative = false;
};

class RobotReader {
 public:
  explicit RobotReader(std::string source) : source_(std::move(source)) {}

  RobotFile read(const YAML::Node& top) {
    y_.require_keys(top, {"name", "description", "poisson_ratio", "ik_gamma", "front_plate", "tubes", "joints"},
                    "");
    const YAML::Node tubes = y_.member(top, "tubes");
    if (!tubes.IsDefined()) YamlReader::fail("", "missing key 'tubes'");
    RobotFile out;
    RobotDescription& d = out.description;
    const YAML::Node name = y_.member(top, "name");
    d.name = name.IsDefined() ? y_.string(name, "name") : (source_.empty() ? "robot" : stem(source_));
    const YAML::Node text = y_.member(top, "description");
    out.description_text = text.IsDefined() ? y_.string(text, "description") : "";
    const YAML::Node nu_node = y_.member(top, "poisson_ratio");
    nu_ = nu_node.IsDefined() ? y_.number(nu_node, "poisson_ratio") : kDefaultPoissonRatio;
    if (!(nu_ > -1.0 && nu_ <= 0.5)) YamlReader::fail("poisson_ratio", "must be in (-1, 0.5], got " + format_g(nu_));
    out.poisson_ratio = nu_;
    const YAML::Node gamma = y_.member(top, "ik_gamma");
    d.ik_gamma = gamma.IsDefined() ? y_.number(gamma, "ik_gamma") : 0.0;
    if (d.ik_gamma < 0.0) YamlReader::fail("ik_gamma", "must be >= 0 (m/rad), got " + format_g(d.ik_gamma));
    const YAML::Node plate = y_.member(top, "front_plate");
    d.front_plate = plate.IsDefined() && y_.boolean(plate, "front_plate");

    y_.visit();
    if (!tubes.IsSequence() || tubes.size() == 0)
      YamlReader::fail("tubes", "must be a non-empty list of tubes, got " + YamlReader::show(tubes));
    if (tubes.size() > static_cast<size_t>(kMaxTubes))
      YamlReader::fail("tubes", "at most " + std::to_string(kMaxTubes) + " tubes are supported, got " +
                                    std::to_string(tubes.size()));
    size_t i = 0;
    for (const auto& tube : tubes) d.tubes.push_back(read_tube(tube, i++));
    read_joints(y_.member(top, "joints"), d);
    d.relative_stiffness = relative_style_;  // ratios only (relative_EI): no external loads
    return out;
  }

 private:
  Tube read_tube(const YAML::Node& node, size_t ti) {
    const std::string tw = tube_where(ti);
    y_.require_keys(node, {"name", "outer_diameter", "inner_diameter", "E", "sections"}, tw);
    Tube t;
    const YAML::Node name = y_.member(node, "name");
    t.name = name.IsDefined() ? y_.string(name, tw + " name") : "tube" + std::to_string(ti + 1);
    const YAML::Node od = y_.member(node, "outer_diameter"), id = y_.member(node, "inner_diameter");
    t.outer_diameter = od.IsDefined() ? y_.number(od, tw + " outer_diameter") : 0.0;
    t.inner_diameter = id.IsDefined() ? y_.number(id, tw + " inner_diameter") : 0.0;
    if (t.outer_diameter < 0.0 || t.inner_diameter < 0.0)
      YamlReader::fail(tw, "diameters must be >= 0, got outer " + format_g(t.outer_diameter) + ", inner " +
                               format_g(t.inner_diameter));
    // No tube is wider than any robot is long; beyond that the drawing and the
    // stiffness from E (diameter^4) overflow.
    if (t.outer_diameter > kMaxTranslation || t.inner_diameter > kMaxTranslation)
      YamlReader::fail(tw, "diameters must be at most " + format_g(kMaxTranslation) + " m, got outer " +
                               format_g(t.outer_diameter) + ", inner " + format_g(t.inner_diameter));
    if (t.outer_diameter > 0.0 && t.inner_diameter >= t.outer_diameter)
      YamlReader::fail(tw, "inner_diameter " + format_g(t.inner_diameter) +
                               " m must be smaller than outer_diameter " + format_g(t.outer_diameter) + " m");
    const YAML::Node e = y_.member(node, "E");
    const bool has_e = e.IsDefined();
    const double tube_e = has_e ? y_.positive(e, tw + " E") : 0.0;
    const YAML::Node sections = y_.member(node, "sections");
    y_.visit();
    if (!sections.IsSequence() || sections.size() == 0)
      YamlReader::fail(tw, "'sections' must be a non-empty list, got " + YamlReader::show(sections));
    // (yaml-cpp counts a sequence's size anew at every call: iterate, do not index.)
    size_t si = 0;
    for (const auto& section : sections) t.sections.push_back(read_section(section, ti, si++, t, tube_e));
    return t;
  }

  Section read_section(const YAML::Node& node, size_t ti, size_t si, const Tube& tube, double tube_e) {
    const std::string sw = tube_where(ti) + ", section " + std::to_string(si + 1);
    y_.require_keys(node, {"length", "curvature", "radius", "EI", "relative_EI", "E", "GJ", "relative_GJ"}, sw);
    auto get = [&](const char* key) { return y_.member(node, key); };
    Section s;
    if (!get("length").IsDefined()) YamlReader::fail(sw, "missing key 'length'");
    s.length = y_.positive(get("length"), sw + " length");
    if (get("curvature").IsDefined() && get("radius").IsDefined())
      YamlReader::fail(sw, "give curvature or radius, not both");
    if (get("curvature").IsDefined())
      s.curvature = y_.number(get("curvature"), sw + " curvature");
    else if (get("radius").IsDefined())
      s.curvature = 1.0 / y_.positive(get("radius"), sw + " radius");

    std::string given;
    int count = 0;
    for (const char* k : {"EI", "relative_EI", "E"})
      if (get(k).IsDefined()) {
        given += (count++ ? ", " : "") + std::string(k);
      }
    if (count > 1) YamlReader::fail(sw, "give one bending stiffness, got " + given);
    const bool relative = given == "relative_EI";
    if (given == "EI") {
      s.bending_stiffness = y_.positive(get("EI"), sw + " EI");
    } else if (relative) {
      s.bending_stiffness = y_.positive(get("relative_EI"), sw + " relative_EI");
      if (ti == 0 && si == 0 && s.bending_stiffness != 1.0)
        YamlReader::fail(sw + " relative_EI",
                         "stiffnesses are relative to tube 1: must be 1, got " + format_g(s.bending_stiffness));
    } else {
      const double modulus = given == "E" ? y_.positive(get("E"), sw + " E") : tube_e;
      if (modulus == 0.0)
        YamlReader::fail(sw, "needs a bending stiffness: EI, relative_EI or E (here or on the tube)");
      if (tube.outer_diameter <= 0.0)
        YamlReader::fail(sw, "E needs the tube's outer_diameter (and inner_diameter)");
      const double od = tube.outer_diameter, id = tube.inner_diameter;
      // Evaluated in the order ctrkit always has (E * (pi (OD^4 - ID^4) / 64), pow for ^4):
      // another rounding would change the canonical numbers, and so the robot's hash.
      s.bending_stiffness = modulus * (kPi * (std::pow(od, 4.0) - std::pow(id, 4.0)) / 64.0);
      if (!(std::isfinite(s.bending_stiffness) && s.bending_stiffness > 0.0))
        YamlReader::fail(sw, "EI = E pi (OD^4 - ID^4) / 64 is " + format_g(s.bending_stiffness) +
                                 ", not a finite number > 0");
    }
    if (!style_set_) {
      relative_style_ = relative;
      style_set_ = true;
    } else if (relative_style_ != relative) {
      YamlReader::fail(sw, "mixes relative and absolute stiffnesses: use relative_EI everywhere or nowhere");
    }
    const bool gj = get("GJ").IsDefined(), rgj = get("relative_GJ").IsDefined();
    if (gj && rgj) YamlReader::fail(sw, "give GJ or relative_GJ, not both");
    if (gj) {
      if (relative) YamlReader::fail(sw, "GJ is absolute; with relative_EI use relative_GJ");
      s.torsional_stiffness = y_.positive(get("GJ"), sw + " GJ");
    } else if (rgj) {
      if (!relative) YamlReader::fail(sw, "relative_GJ needs relative_EI; with absolute stiffness use GJ");
      s.torsional_stiffness = y_.positive(get("relative_GJ"), sw + " relative_GJ");
    } else {
      s.torsional_stiffness = s.bending_stiffness / (1.0 + nu_);
    }
    return s;
  }

  std::pair<double, double> limits(const YAML::Node& v, const std::string& where, bool allow_inf) {
    y_.visit();
    if (!v.IsSequence() || v.size() != 2)
      YamlReader::fail(where, "must be a list [lower, upper], got " + YamlReader::show(v));
    const double lower = y_.number(v[0], where + " lower", allow_inf);
    const double upper = y_.number(v[1], where + " upper", allow_inf);
    if (lower > upper)
      YamlReader::fail(where, "lower limit " + format_g(lower) + " is above upper limit " + format_g(upper));
    return {lower, upper};
  }

  void read_joints(const YAML::Node& joints, RobotDescription& d) {
    const size_t n = d.tubes.size();
    if (YamlReader::missing(joints)) {
      d.rotations.resize(n);
      return;
    }
    y_.require_keys(joints, {"rotations", "translations", "coupled"}, "joints");
    const YAML::Node rotations = y_.member(joints, "rotations");
    if (YamlReader::missing(rotations)) {
      d.rotations.resize(n);
    } else {
      y_.visit();
      if (!rotations.IsSequence() || rotations.size() != n)
        YamlReader::fail("joints.rotations", "must list one rotation per tube (" + std::to_string(n) + "), got " +
                                                 YamlReader::show(rotations));
      size_t ri = 0;
      for (const auto& node : rotations) {
        const std::string rw = "joints.rotations[" + std::to_string(++ri) + "]";
        RotationJoint r;
        if (!YamlReader::missing(node)) {
          y_.require_keys(node, {"name", "limits"}, rw);
          const YAML::Node name = y_.member(node, "name"), lim = y_.member(node, "limits");
          if (name.IsDefined()) r.name = y_.string(name, rw + " name");
          if (lim.IsDefined()) std::tie(r.lower, r.upper) = limits(lim, rw + " limits", true);
        }
        d.rotations.push_back(r);
      }
    }
    const YAML::Node translations = y_.member(joints, "translations");
    if (!YamlReader::missing(translations)) {
      y_.visit();
      if (!translations.IsSequence())
        YamlReader::fail("joints.translations", "must be a list, got " + YamlReader::show(translations));
      size_t ji = 0;
      for (const auto& joint : translations) d.translations.push_back(read_translation(joint, ji++, n));
    }
    const YAML::Node coupled = y_.member(joints, "coupled");
    if (!YamlReader::missing(coupled)) {
      y_.require_keys(coupled, {"carriage_spacing", "distal_extension"}, "joints.coupled");
      const YAML::Node spacing = y_.member(coupled, "carriage_spacing"), ext = y_.member(coupled, "distal_extension");
      if (spacing.IsDefined()) {
        d.coupled.carriage_spacing = y_.number(spacing, "joints.coupled carriage_spacing");
        if (!(d.coupled.carriage_spacing >= 0.0 && d.coupled.carriage_spacing <= kMaxTranslation))
          YamlReader::fail("joints.coupled carriage_spacing",
                           "must be in [0, " + format_g(kMaxTranslation) + "] m, got " + YamlReader::show(spacing));
      }
      if (ext.IsDefined()) {
        d.coupled.distal_extension = y_.number(ext, "joints.coupled distal_extension");
        if (!(std::fabs(d.coupled.distal_extension) <= kMaxTranslation))
          YamlReader::fail("joints.coupled distal_extension",
                           "must be within +-" + format_g(kMaxTranslation) + " m, got " + YamlReader::show(ext));
      }
    }
  }

  TranslationJoint read_translation(const YAML::Node& node, size_t ji, size_t n) {
    const std::string jw = "joints.translations[" + std::to_string(ji + 1) + "]";
    y_.require_keys(node, {"name", "tubes", "relative_to_tube1", "limits"}, jw);
    TranslationJoint t;
    const YAML::Node tubes = y_.member(node, "tubes");
    y_.visit();
    if (!tubes.IsSequence() || tubes.size() == 0)
      YamlReader::fail(jw, "'tubes' must be a non-empty list of tube numbers (1 = outermost), got " +
                               YamlReader::show(tubes));
    for (const auto& tube : tubes)
      t.tubes.push_back(static_cast<int>(y_.integer(tube, jw + " tubes", 1, static_cast<std::int64_t>(n),
                                                    "tube numbers run from 1 to " + std::to_string(n))) -
                        1);
    const YAML::Node lim = y_.member(node, "limits");
    if (!lim.IsDefined()) YamlReader::fail(jw, "missing key 'limits' ([lower, upper] in m)");
    std::tie(t.lower, t.upper) = limits(lim, jw + " limits", false);
    const YAML::Node relative = y_.member(node, "relative_to_tube1");
    t.relative_to_tube1 = relative.IsDefined() && y_.boolean(relative, jw + " relative_to_tube1");
    const YAML::Node name = y_.member(node, "name");
    t.name = name.IsDefined() ? y_.string(name, jw + " name") : "l" + std::to_string(t.tubes[0] + 1);
    return t;
  }

  std::string source_;
  YamlReader y_;
  double nu_ = kDefaultPoissonRatio;
  bool relative_style_ = false, style_set_ = false;
};

std::string prefix(const std::string& source) { return source.empty() ? "" : source + ": "; }

}  // namespace

RobotFile parse_robot_yaml(const std::string& text, const std::string& source_name) {
  RobotFile out;
  try {
    out = RobotReader(source_name).read(detail::parse_yaml_document(text));
  } catch (const ReaderError& e) {
    throw RobotFileError(prefix(source_name) + e.what());
  }
  try {
    out.description = Robot(std::move(out.description)).description();  // the geometry and joint checks
  } catch (const std::invalid_argument& e) {
    throw RobotFileError(prefix(source_name) + e.what());
  }
  out.canonical_json = canonical_robot_json(out.description, out.description_text, out.poisson_ratio);
  out.hash = detail::sha256_hex(out.canonical_json);
  out.source = source_name;
  return out;
}

RobotFile load_robot_file(const std::string& path) {
  std::string text;
  try {
    text = detail::read_regular_file(path, kMaxRobotFileBytes, "robot file");
  } catch (const detail::FileInputError& e) {
    throw RobotFileError(path + ": " + e.what());
  }
  return parse_robot_yaml(text, path);
}

}  // namespace ctrkit
