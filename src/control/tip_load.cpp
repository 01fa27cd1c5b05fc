#include "ctrkit/control/tip_load.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "ctrkit/control/safety.hpp"
#include "../number_text.hpp"

namespace ctrkit::control {
namespace {

std::string show(double v) { return detail::format_g(v); }

void finite3(const Vec3& v, const char* name) {
  if (!v.allFinite())
    throw InputError(std::string("plant: ") + name + " must be three finite numbers");
}

// |v| <= limit along v's direction (v finite).
Vec3 saturate(const Vec3& v, double limit) {
  const double n = v.norm();
  return n > limit ? Vec3(v * (limit / n)) : v;
}

}  // namespace

void validate(const TipLoadSettings& s) {
  finite3(s.force, "load.force");
  if (s.contact) {
    finite3(s.plane_point, "load.contact.point");
    finite3(s.plane_normal, "load.contact.normal");
    if (!(std::fabs(s.plane_normal.norm() - 1.0) <= 1e-9))
      throw InputError("plant: load.contact.normal must be a unit vector, got length " +
                                  show(s.plane_normal.norm()));
    if (!std::isfinite(s.stiffness) || !(s.stiffness > 0.0))
      throw InputError("plant: load.contact.stiffness must be a finite number > 0 (N/m), got " +
                                  show(s.stiffness));
  }
  if (!std::isfinite(s.stiffness_unit) || s.stiffness_unit < 0.0)
    throw InputError("plant: load.stiffness_unit must be a finite number >= 0 (N m^2), got " +
                                show(s.stiffness_unit));
  if (!std::isfinite(s.feedback_scale) || s.feedback_scale < 0.0)
    throw InputError("plant: load.feedback_scale must be a finite number >= 0, got " +
                                show(s.feedback_scale));
  if (s.feedback != ForceFeedback::kPositionError && s.feedback != ForceFeedback::kTipLoad &&
      s.feedback != ForceFeedback::kBoth)
    throw InputError("plant: load.feedback must be position_error, tip_load or both");
}

RobotDescription loaded_description(const Robot& robot, const TipLoadSettings& s) {
  RobotDescription d = robot.description();
  if (!d.relative_stiffness) {
    if (s.stiffness_unit != 0.0)
      throw InputError("plant: load.stiffness_unit is only for robots with relative stiffness; " +
                                  robot.name() + " gives its stiffness in N m^2 (remove the key)");
    return d;
  }
  if (!(s.stiffness_unit > 0.0))
    throw InputError(
        "plant: a tip load on " + robot.name() +
        " needs load.stiffness_unit (N m^2 per unit of relative stiffness, e.g. tube 1's E I): its robot file "
        "gives the stiffnesses as ratios (relative_EI), and the deflection under a force depends on them in N m^2");
  for (Tube& t : d.tubes)
    for (Section& sec : t.sections) {
      sec.bending_stiffness *= s.stiffness_unit;
      sec.torsional_stiffness *= s.stiffness_unit;
    }
  d.relative_stiffness = false;
  return d;
}

TipLoadModel::TipLoadModel(const Robot& robot, const TipLoadSettings& settings, LoadedFKSettings fk_settings)
    : settings_((validate(settings), settings)),
      robot_(std::make_unique<Robot>(loaded_description(robot, settings))),
      fk_(*robot_, fk_settings) {
  TipWrench constant;
  constant.force = settings_.force;
  check_tip_load(*robot_, constant);  // as every loaded solve checks its load: 1e300 N is a mistake
}

// The measure of the last loaded solve, when it is the converged answer: the loop
// must not follow joints whose loaded equilibrium is unstable (it snaps).
void TipLoadModel::measure_stability(Result& r) {
  if (!r.converged) return;
  fk_.derivatives(kStability, derivatives_);
  r.stability = derivatives_.stability;
}

const TipLoadModel::Result& TipLoadModel::solve(const double* q, bool warm) {
  Result& r = result_;
  r = Result();
  const TipLoadSettings& s = settings_;
  const Vec3 n = s.plane_normal;
  const double k = s.stiffness;
  // The force at contact force f along the normal, and one loaded solve there.
  const LoadedFKResult* last = nullptr;
  auto solve_at = [&](double f) -> bool {
    TipWrench w;
    w.force = s.contact ? Vec3(s.force + f * n) : s.force;
    const bool use_warm = warm || r.solves > 0;
    last = &fk_.solve(q, w, use_warm ? &fk_.last() : nullptr);
    ++r.solves;
    return last->converged && last->tip.p.allFinite() && last->tip.R.allFinite();
  };
  try {
    if (!s.contact) {
      r.loaded_converged = solve_at(0.0);
      r.converged = r.loaded_converged;
      r.force = s.force;
      r.tip = last;
      measure_stability(r);
      return r;
    }
    // g(f) = f - k max(0, delta(f)), delta the penetration under the force. For a
    // stable configuration delta is non-increasing in f (the translational
    // compliance is positive semi-definite), so g increases and has one root,
    // bracketed by [lo, hi]: Newton with g' = 1 + k n^T C n, bisection when a
    // step leaves the bracket.
    double f = warm ? last_contact_force_ : 0.0;
    double lo = 0.0, hi = std::numeric_limits<double>::infinity();
    const double tol = k * kContactTolerance + 1e-12;
    for (int it = 0; it < kMaxContactIterations; ++it) {
      if (!solve_at(f)) {
        r.loaded_converged = false;
        last_contact_force_ = 0.0;
        r.tip = last;
        return r;
      }
      r.loaded_converged = true;
      const double delta = (s.plane_point - last->tip.p).dot(n);
      const double g = f - k * std::max(0.0, delta);
      r.contact_force = f;
      r.penetration = delta;
      if (std::fabs(g) <= tol) {
        r.converged = true;
        break;
      }
      if (g < 0) lo = std::max(lo, f);
      else hi = std::min(hi, f);
      double slope = 1.0;
      if (delta > 0.0) {
        fk_.derivatives(kCompliance, derivatives_);
        double c = 0.0;  // n^T (dp/dF) n
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) c += n[a] * derivatives_.compliance[6 * a + b] * n[b];
        if (std::isfinite(c) && c > 0.0) slope += k * c;
      }
      double next = f - g / slope;
      if (!(next > lo && next < hi)) next = std::isfinite(hi) ? 0.5 * (lo + hi) : std::max(lo, next);
      if (!std::isfinite(next)) break;
      f = next;
    }
    r.force = s.force + r.contact_force * n;
    r.tip = last;
    last_contact_force_ = r.converged ? r.contact_force : 0.0;
    measure_stability(r);
  } catch (const std::invalid_argument&) {
    // Non-finite joints reach here only through a caller's bug: report, never throw.
    r = Result();
    last_contact_force_ = 0.0;
  }
  return r;
}

bool loop_feedback_force(ForceFeedback mode, const Vec3& slave, const Vec3& master, double gain,
                         const Vec3& tip_force, double feedback_scale, double limit, Vec3& force) noexcept {
  force.setZero();
  if (!std::isfinite(limit) || !tip_force.allFinite() || !std::isfinite(feedback_scale)) return false;
  Vec3 position = Vec3::Zero(), tip = Vec3::Zero();
  if (mode != ForceFeedback::kTipLoad && !feedback_force(slave, master, gain, limit, position)) return false;
  if (mode != ForceFeedback::kPositionError) {
    // Scale without overflow: saturate the tip force first in units of the limit.
    const double m = tip_force.cwiseAbs().maxCoeff();
    if (m > 0.0) {
      const Vec3 unit = tip_force / m;
      tip = feedback_scale * m <= limit ? Vec3(unit * (feedback_scale * m)) : Vec3(unit.normalized() * limit);
    }
  }
  force = saturate(position + tip, limit);
  if (!force.allFinite()) {
    force.setZero();
    return false;
  }
  return true;
}

const char* force_feedback_name(ForceFeedback mode) noexcept {
  switch (mode) {
    case ForceFeedback::kTipLoad: return "tip_load";
    case ForceFeedback::kBoth: return "both";
    default: return "position_error";
  }
}

bool force_feedback_from_name(const std::string& name, ForceFeedback& mode) noexcept {
  for (ForceFeedback f : {ForceFeedback::kPositionError, ForceFeedback::kTipLoad, ForceFeedback::kBoth})
    if (name == force_feedback_name(f)) {
      mode = f;
      return true;
    }
  return false;
}

}  // namespace ctrkit::control
