#include "ctrkit/robot.hpp"

#include "ctrkit/small_qp.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>

#include "number_text.hpp"

namespace ctrkit {
namespace {

std::string num(double v) { return detail::format_g(v, 10); }  // %.10g, in any locale

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InputError(where + ": " + what);
}

void require_positive(const std::string& where, const char* field, double v) {
  if (!(std::isfinite(v) && v > 0.0))
    fail(where, std::string(field) + " must be a finite number > 0, got " + num(v));
}

std::string tube_label(size_t i) { return "tube " + std::to_string(i + 1); }

void require_range(const std::string& where, const char* field, double v, double lo, double hi,
                   const char* unit) {
  require_positive(where, field, v);
  if (v < lo || v > hi)
    fail(where, std::string(field) + " " + num(v) + unit + " is outside the range the solvers handle [" +
                    num(lo) + ", " + num(hi) + "]" + unit);
}

void validate_tube(const Tube& tube, size_t i) {
  const std::string where = tube_label(i);
  if (tube.sections.empty()) fail(where, "has no sections");
  for (size_t k = 0; k < tube.sections.size(); ++k) {
    const Section& s = tube.sections[k];
    const std::string w = where + ", section " + std::to_string(k + 1);
    require_range(w, "length", s.length, kMinSectionLength, kMaxSectionLength, " m");
    if (!std::isfinite(s.curvature)) fail(w, "curvature must be finite, got " + num(s.curvature));
    if (std::fabs(s.curvature) > kMaxCurvature)
      fail(w, "curvature " + num(s.curvature) + " 1/m is beyond any tube (|curvature| <= " +
                  num(kMaxCurvature) + " 1/m, a radius of " + num(1e3 / kMaxCurvature) + " mm)");
    require_range(w, "bending stiffness", s.bending_stiffness, kMinStiffness, kMaxStiffness, "");
    require_range(w, "torsional stiffness", s.torsional_stiffness, kMinStiffness, kMaxStiffness, "");
  }
  const double od = tube.outer_diameter, id = tube.inner_diameter;
  if (!(std::isfinite(od) && od >= 0.0))
    fail(where, "outer diameter must be a finite number >= 0, got " + num(od));
  if (!(std::isfinite(id) && id >= 0.0))
    fail(where, "inner diameter must be a finite number >= 0, got " + num(id));
  if (id > 0.0 && od == 0.0) fail(where, "inner diameter given without an outer diameter");
  if (od > 0.0 && id >= od)
    fail(where, "inner diameter " + num(id) + " m must be smaller than outer diameter " + num(od) +
                    " m");
}

// Stiffnesses many orders of magnitude apart make the torsion equations stiff
// beyond any step size, and no robot has them.
void validate_stiffness_ratio(const std::vector<Tube>& tubes) {
  double lo = INFINITY, hi = 0.0;
  std::string lo_at, hi_at;
  for (size_t i = 0; i < tubes.size(); ++i)
    for (size_t k = 0; k < tubes[i].sections.size(); ++k)
      for (double v : {tubes[i].sections[k].bending_stiffness, tubes[i].sections[k].torsional_stiffness}) {
        const std::string at = tube_label(i) + ", section " + std::to_string(k + 1);
        if (v < lo) lo = v, lo_at = at;
        if (v > hi) hi = v, hi_at = at;
      }
  if (hi > kMaxStiffnessRatio * lo)
    fail("tubes", "stiffnesses span more than a factor " + num(kMaxStiffnessRatio) + ": " + num(hi) +
                      " (" + hi_at + ") and " + num(lo) + " (" + lo_at + ")");
}

}  // namespace

double Tube::length() const {
  double sum = 0.0;
  for (const Section& s : sections) sum += s.length;
  return sum;
}

Robot::Robot(RobotDescription description) : desc_(std::move(description)) {
  const size_t n = desc_.tubes.size();
  if (n == 0) fail("tubes", "a robot needs at least one tube");
  if (n > static_cast<size_t>(kMaxTubes))
    fail("tubes", "at most " + std::to_string(kMaxTubes) + " tubes are supported, got " +
                      std::to_string(n));
  for (size_t i = 0; i < n; ++i) validate_tube(desc_.tubes[i], i);
  validate_stiffness_ratio(desc_.tubes);
  for (size_t i = 0; i + 1 < n; ++i) {
    const Tube& outer = desc_.tubes[i];
    const Tube& inner = desc_.tubes[i + 1];
    if (outer.inner_diameter > 0.0 && inner.outer_diameter > outer.inner_diameter)
      fail(tube_label(i + 1), "outer diameter " + num(inner.outer_diameter) +
                                  " m does not fit inside " + tube_label(i) +
                                  " (inner diameter " + num(outer.inner_diameter) + " m)");
  }

  if (desc_.rotations.empty()) desc_.rotations.resize(n);
  if (desc_.rotations.size() != n)
    fail("joints.rotations", "needs one entry per tube (" + std::to_string(n) + "), got " +
                                 std::to_string(desc_.rotations.size()));
  std::set<std::string> names;
  auto add_name = [&](std::string& name, const std::string& fallback, const std::string& where) {
    if (name.empty()) name = fallback;
    if (!names.insert(name).second) fail(where, "joint name '" + name + "' is used twice");
  };
  for (size_t i = 0; i < n; ++i) {
    RotationJoint& r = desc_.rotations[i];
    const std::string where = "joints.rotations[" + std::to_string(i + 1) + "]";
    add_name(r.name, "theta" + std::to_string(i + 1), where);
    if (std::isnan(r.lower) || std::isnan(r.upper)) fail(where, "limits must not be NaN");
    if (r.lower > r.upper)
      fail(where, "lower limit " + num(r.lower) + " is above upper limit " + num(r.upper));
  }

  tube_translation_.assign(n, -1);
  for (size_t j = 0; j < desc_.translations.size(); ++j) {
    TranslationJoint& t = desc_.translations[j];
    const std::string where = "joints.translations[" + std::to_string(j + 1) + "]";
    if (t.tubes.empty()) fail(where, "moves no tube");
    // Named after the first tube it moves, as the files do (dupont2010: l1, l3).
    add_name(t.name, "l" + std::to_string(t.tubes[0] + 1), where);
    for (int tube : t.tubes) {
      if (tube < 0 || tube >= static_cast<int>(n))
        fail(where, "tube " + std::to_string(tube + 1) + " does not exist (the robot has " +
                        std::to_string(n) + " tubes)");
      if (tube_translation_[static_cast<size_t>(tube)] >= 0)
        fail(where, tube_label(static_cast<size_t>(tube)) +
                        " is already moved by another translation joint");
      tube_translation_[static_cast<size_t>(tube)] = static_cast<int>(j);
    }
    if (!(std::fabs(t.lower) <= kMaxTranslation && std::fabs(t.upper) <= kMaxTranslation))
      fail(where, "limits must be finite and within +-" + num(kMaxTranslation) + " m, got [" +
                      num(t.lower) + ", " + num(t.upper) + "]");
    if (t.lower > t.upper)
      fail(where, "lower limit " + num(t.lower) + " is above upper limit " + num(t.upper));
    const bool moves_tube1 = tube_translation_[0] == static_cast<int>(j);
    if (moves_tube1 && t.relative_to_tube1)
      fail(where, "moves tube 1, so it cannot be relative to tube 1");
    if (desc_.front_plate && t.relative_to_tube1)
      fail(where, "with front_plate: true every translation is measured from the plate; "
                  "relative_to_tube1 cannot be used");
    if (desc_.front_plate && t.upper > 0.0)
      fail(where, "with front_plate: true a translation is the position of the tubes' proximal "
                  "end measured from the plate, which lies behind it (<= 0); upper limit " +
                      num(t.upper) + " m is in front of the plate");
    // With a plate no translation is a rigid motion: tube 1's is free like the others.
    if (moves_tube1 && !desc_.front_plate)
      base_translation_ = static_cast<int>(j);
    else
      free_translations_.push_back(static_cast<int>(j));
  }
  if (!(std::isfinite(desc_.ik_gamma) && desc_.ik_gamma >= 0.0))
    fail("ik_gamma", "must be a finite number >= 0, got " + num(desc_.ik_gamma));
  if (desc_.front_plate) {
    // Some tube must reach out of the plate in every configuration: the tip is the
    // furthest distal end, at least max_i (lowest l_i + L_i).
    double reach = -INFINITY;
    for (size_t i = 0; i < n; ++i) {
      const int j = tube_translation_[i];
      const double lo = j < 0 ? 0.0 : desc_.translations[static_cast<size_t>(j)].lower;
      reach = std::max(reach, lo + desc_.tubes[i].length());
    }
    if (!(reach > 0.0))
      fail("joints.translations", "with front_plate: true every tube can be retracted behind the "
                                  "plate at the lower translation limits (the furthest distal end "
                                  "reaches s = " + num(reach) + " m); the tip must stay in front of it");
  }
  build_coupled();
}

void Robot::build_coupled() {
  coupled_.clear();
  const int n = num_tubes(), nj = num_joints();
  const CoupledLimits& c = desc_.coupled;
  if (std::isnan(c.carriage_spacing) && std::isnan(c.distal_extension)) return;
  // l_i(q) is linear in q (place() is): read its coefficients off unit vectors.
  std::vector<std::vector<double>> coef(static_cast<size_t>(n), std::vector<double>(static_cast<size_t>(nj), 0.0));
  std::vector<double> e(static_cast<size_t>(nj), 0.0);
  for (int j = n; j < nj; ++j) {
    e[static_cast<size_t>(j)] = 1.0;
    TubePlacement p;
    place(e.data(), p);
    for (int i = 0; i < n; ++i) coef[static_cast<size_t>(i)][static_cast<size_t>(j)] = p.l1 + p.offset[i];
    e[static_cast<size_t>(j)] = 0.0;
  }
  for (int i = 0; i + 1 < n; ++i) {
    if (tube_translation_[static_cast<size_t>(i)] == tube_translation_[static_cast<size_t>(i) + 1]) continue;
    const double li = desc_.tubes[static_cast<size_t>(i)].length();
    const double lk = desc_.tubes[static_cast<size_t>(i) + 1].length();
    for (int kind = 0; kind < 2; ++kind) {
      const double limit = kind == 0 ? c.carriage_spacing : c.distal_extension;
      if (std::isnan(limit)) continue;
      // spacing: l_i - l_{i+1} >= cs; extension: l_{i+1} - l_i >= de + L_i - L_{i+1}.
      const double sign = kind == 0 ? 1.0 : -1.0;
      CoupledConstraint k;
      k.outer_tube = i;
      k.spacing = kind == 0;
      k.bound = kind == 0 ? limit : limit + li - lk;
      for (int j = n; j < nj; ++j) {
        const double v = sign * (coef[static_cast<size_t>(i)][static_cast<size_t>(j)] -
                                 coef[static_cast<size_t>(i) + 1][static_cast<size_t>(j)]);
        if (v != 0.0 && k.count < 4) {
          k.joint[k.count] = j;
          k.coef[k.count] = v;
          ++k.count;
        }
      }
      if (k.count == 0) continue;  // both tubes fixed: nothing moves
      coupled_.push_back(k);
    }
  }
  if (coupled_.empty()) return;
  // The limits must admit some joint vector: project the middle of the box.
  std::vector<double> q(static_cast<size_t>(nj), 0.0);
  for (int j = n; j < nj; ++j) {
    const TranslationJoint& t = desc_.translations[static_cast<size_t>(j - n)];
    q[static_cast<size_t>(j)] = 0.5 * (t.lower + t.upper);
  }
  if (!project_joints(q.data())) {
    std::string rows;
    for (size_t k = 0; k < coupled_.size(); ++k) rows += (k ? "; " : "") + describe_constraint(static_cast<int>(k));
    std::string box;
    for (int j = n; j < nj; ++j) {
      const TranslationJoint& t = desc_.translations[static_cast<size_t>(j - n)];
      box += (j > n ? ", " : "") + t.name + " in [" + num(t.lower) + ", " + num(t.upper) + "]";
    }
    fail("joints.coupled", "the coupled limits contradict the translation limits: no joint vector "
                           "satisfies " + rows + " with " + box);
  }
}

namespace {
// The joint combination sum c_t q_t of a coupled limit, written with a positive
// leading term (so "l1 - l2", not "-l1 + l2"); sign is -1 when that flipped it.
std::string constraint_expression(const CoupledConstraint& k, const Robot& r, double* sign) {
  *sign = (k.count > 0 && k.coef[0] < 0) ? -1.0 : 1.0;
  std::string text;
  for (int t = 0; t < k.count; ++t) {
    const double c = *sign * k.coef[t];
    if (t == 0)
      text += (c < 0 ? "-" : "");
    else
      text += c < 0 ? " - " : " + ";
    if (std::fabs(c) != 1.0) text += num(std::fabs(c)) + " ";
    text += r.joint_name(k.joint[t]);
  }
  return text;
}
}  // namespace

std::string Robot::describe_constraint(int index) const {
  const CoupledConstraint& k = coupled_[static_cast<size_t>(index)];
  double sign = 1.0;
  const std::string expr = constraint_expression(k, *this, &sign);
  return expr + (sign > 0 ? " >= " : " <= ") + num(sign * k.bound) + " m (" +
         (k.spacing ? "carriage_spacing" : "distal_extension") + ", tubes " +
         std::to_string(k.outer_tube + 1) + " and " + std::to_string(k.outer_tube + 2) + ")";
}

bool Robot::project_joints(double* q) const {
  const int n = num_tubes(), nj = num_joints();
  for (int i = 0; i < n; ++i) {
    const RotationJoint& r = desc_.rotations[static_cast<size_t>(i)];
    q[i] = std::min(std::max(q[i], r.lower), r.upper);
  }
  const int nt = nj - n;
  if (nt == 0) return true;
  // Least squares over the translations: H = I, g = -q.
  SmallQP qp;
  qp.reset(nt);
  double row[kMaxJoints];
  for (int j = 0; j < nt; ++j) {
    const TranslationJoint& t = desc_.translations[static_cast<size_t>(j)];
    qp.add_bound(j, t.lower, +1);
    qp.add_bound(j, t.upper, -1);
  }
  for (const CoupledConstraint& k : coupled_) {
    for (int j = 0; j < nt; ++j) row[j] = 0.0;
    for (int t = 0; t < k.count; ++t) row[k.joint[t] - n] += k.coef[t];
    qp.add_row(row, k.bound);
  }
  JointMatrix H = JointMatrix::Identity(nt, nt);
  double g[kMaxJoints] = {};  // only nt entries are read; zeroed for the compiler's flow analysis
  for (int j = 0; j < nt; ++j) g[j] = -q[n + j];
  if (qp.solve(H, g) != QPStatus::kSolved) return false;
  for (int j = 0; j < nt; ++j) {
    // Clamp rounding back into the box (the coupled rows hold to ~1e-15 m).
    const TranslationJoint& t = desc_.translations[static_cast<size_t>(j)];
    q[n + j] = std::min(std::max(qp.x[j], t.lower), t.upper);
  }
  return true;
}

std::string Robot::joint_name(int j) const {
  const int n = num_tubes();
  if (j < n) return desc_.rotations[static_cast<size_t>(j)].name;
  return desc_.translations[static_cast<size_t>(j - n)].name;
}

void Robot::place(const double* q, TubePlacement& out) const {
  const int n = num_tubes();
  if (desc_.front_plate) {
    // Positions measured from the plate (s = 0); no rigid translation.
    out.l1 = 0.0;
    for (int i = 0; i < n; ++i) {
      out.theta[i] = q[i];
      const int j = tube_translation_[static_cast<size_t>(i)];
      out.offset[i] = j < 0 ? 0.0 : q[n + j];
    }
    return;
  }
  const double l1 = base_translation_ >= 0 ? q[n + base_translation_] : 0.0;
  out.l1 = l1;
  for (int i = 0; i < n; ++i) {
    out.theta[i] = q[i];
    const int j = tube_translation_[static_cast<size_t>(i)];
    if (j < 0) {
      out.offset[i] = -l1;  // fixed to the base at l = 0
    } else if (desc_.translations[static_cast<size_t>(j)].relative_to_tube1) {
      out.offset[i] = q[n + j];
    } else {
      out.offset[i] = q[n + j] - l1;
    }
  }
  out.offset[0] = 0.0;
}

void Robot::reduced_offsets(const double* free_values, double* offset) const {
  const int n = num_tubes();
  for (int i = 0; i < n; ++i) offset[i] = 0.0;
  for (size_t k = 0; k < free_translations_.size(); ++k) {
    const TranslationJoint& t = desc_.translations[static_cast<size_t>(free_translations_[k])];
    for (int tube : t.tubes) offset[tube] = free_values[k];
  }
}

std::string Robot::check_joints(const double* q, int count, bool enforce_limits) const {
  if (count != num_joints())
    return "expected " + std::to_string(num_joints()) + " joint values, got " +
           std::to_string(count);
  for (int j = 0; j < count; ++j) {
    const double v = q[j];
    if (!std::isfinite(v)) return "joint " + joint_name(j) + " must be finite, got " + num(v);
    if (j >= num_tubes() && std::fabs(v) > kMaxTranslation)
      return "joint " + joint_name(j) + " = " + num(v) + " m is beyond any robot (|value| <= " +
             num(kMaxTranslation) + " m)";
    if (!enforce_limits) continue;
    double lo, hi;
    if (j < num_tubes()) {
      lo = desc_.rotations[static_cast<size_t>(j)].lower;
      hi = desc_.rotations[static_cast<size_t>(j)].upper;
    } else {
      lo = desc_.translations[static_cast<size_t>(j - num_tubes())].lower;
      hi = desc_.translations[static_cast<size_t>(j - num_tubes())].upper;
    }
    // A relative tolerance keeps values read back from decimal text inside. Only
    // finite limits set its scale: an infinite one would make it infinite and
    // switch the other limit off.
    const double tol = 1e-12 * (1.0 + (std::isfinite(lo) ? std::fabs(lo) : 0.0) +
                                (std::isfinite(hi) ? std::fabs(hi) : 0.0));
    if (v < lo - tol || v > hi + tol)
      return "joint " + joint_name(j) + " = " + num(v) + " is outside its limits [" + num(lo) +
             ", " + num(hi) + "]";
  }
  if (!enforce_limits) return {};
  for (size_t k = 0; k < coupled_.size(); ++k) {
    const CoupledConstraint& c = coupled_[k];
    const double v = c.value(q);
    if (v < c.bound - 1e-12 * (1.0 + std::fabs(c.bound))) {
      std::string joints;
      for (int t = 0; t < c.count; ++t)
        joints += (t ? ", " : "") + joint_name(c.joint[t]) + " = " + num(q[c.joint[t]]);
      double sign = 1.0;
      const std::string expr = constraint_expression(c, *this, &sign);
      return "joints " + joints + " violate the coupled limit " + describe_constraint(static_cast<int>(k)) +
             ": " + expr + " is " + num(sign * v) + " m";
    }
  }
  return {};
}

}  // namespace ctrkit
