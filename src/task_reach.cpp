#include "ctrkit/task_reach.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "detail/levenberg_marquardt.hpp"

namespace ctrkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

double now_us() {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The IK of the target's own tangent (the robot's gamma, the reach tolerances), or the
// loose one of cones and position-only targets: the tangent weighted less and any
// tangent accepted once the position is within tolerance (the cone is judged after).
ExactIKSettings ik_settings(ExactIKSettings s, const ReachSettings& r, const Robot& robot, bool loose) {
  s.gamma = detail::ik_gamma(s, robot) * (loose ? r.cone_gamma_scale : 1.0);
  s.min_stability = r.stability_margin;
  s.position_tolerance = r.position_tolerance;
  s.angle_tolerance = loose ? kPi : r.angle_tolerance;
  return s;
}

double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

}  // namespace

// An equilibrium of the survey: joints (theta_1 = 0), its twists (the branch), its tip.
struct TaskReach::Seed {
  double q[kMaxJoints];
  double twist[kMaxTubes];
  Vec3 p, t;
};

TaskReach::TaskReach(const Robot& robot, ReachSettings settings)
    : robot_(&robot),
      settings_(settings),
      axis_(robot, ik_settings(settings.ik, settings, robot, false)),
      loose_(robot, ik_settings(settings.ik, settings, robot, true)),
      tips_(robot, settings.ik.fk.integration) {
  const ReachSettings& s = settings_;
  if (!(s.stability_margin >= 0.0 && s.stability_margin < 1.0))
    throw std::invalid_argument("reach stability_margin must be in [0, 1)");
  if (!(s.position_tolerance > 0.0) || !(s.angle_tolerance > 0.0))
    throw std::invalid_argument("reach tolerances must be > 0");
  if (s.seeds_per_target < 1 || s.seeds_per_target > 1000)
    throw std::invalid_argument("reach seeds_per_target must be in [1, 1000]");
  if (!(s.cone_gamma_scale > 0.0 && s.cone_gamma_scale <= 1.0))
    throw std::invalid_argument("reach cone_gamma_scale must be in (0, 1]");
}

TaskReach::~TaskReach() = default;

const StabilitySurvey& TaskReach::survey(const double* translations, int num_translations, const double* psi,
                                         int num_psi) {
  const double start = now_us();
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints(), nt = nj - n;
  if (num_translations < 0 || num_psi < 1) throw std::invalid_argument("survey needs distal-angle points");
  survey_ = StabilitySurvey();
  seeds_.clear();
  seeds_.reserve(static_cast<size_t>(num_translations) * static_cast<size_t>(num_psi));
  TipSolution sol;
  TubePlacement place;
  double q[kMaxJoints] = {}, full[kMaxTubes] = {};
  for (int k = 0; k < num_translations; ++k) {
    for (int j = 0; j < nt; ++j) q[n + j] = translations[k * nt + j];
    const std::string err = robot.check_joints(q, nj, true);
    if (!err.empty()) throw std::invalid_argument("translation sample " + std::to_string(k) + ": " + err);
    robot.place(q, place);
    tips_.set_offsets(place.offset);
    for (int p = 0; p < num_psi; ++p) {
      for (int i = 1; i < n; ++i) full[i] = psi[p * (n - 1) + i - 1];
      tips_.solve(full, kTipShape | kTipStability, sol);
      ++survey_.equilibria;
      const bool finite = std::isfinite(sol.stability) && sol.tip.p.allFinite() && sol.tip.R.allFinite();
      // A pass that is not finite is no equilibrium to trust: it counts as the worst.
      survey_.min_stability = std::min(survey_.min_stability, finite ? sol.stability : -1.0);
      if (!finite || sol.stability < settings_.stability_margin) continue;
      Seed s;
      for (int i = 0; i < n; ++i) {
        s.q[i] = sol.alpha[i];
        s.twist[i] = sol.proximal[i] - full[i];
      }
      for (int j = n; j < nj; ++j) s.q[j] = q[j];
      s.p = sol.tip.p + Vec3(0.0, 0.0, place.l1);
      s.t = sol.tip.R.col(2);
      seeds_.push_back(s);
    }
  }
  survey_.seeds = static_cast<int>(seeds_.size());
  survey_.microseconds = now_us() - start;
  return survey_;
}

bool TaskReach::accept(const ReachTarget& target, const IKResult& r) const {
  if (r.status == IKStatus::kInvalid || !(r.position_error <= settings_.position_tolerance)) return false;
  if (target.cone >= kPi) return true;
  const double limit = std::isnan(target.cone) ? settings_.angle_tolerance : target.cone;
  return r.angle_error <= limit;
}

void TaskReach::reach(const ReachTarget* targets, int count, ReachOutcome* out) {
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  const double gamma = axis_.gamma();
  for (int k = 0; k < count; ++k) {
    const double start = now_us();
    const ReachTarget& tg = targets[k];
    ReachOutcome& o = out[k];
    o = ReachOutcome();
    o.position_error = o.angle_error = std::numeric_limits<double>::quiet_NaN();
    const bool any_tangent = tg.cone >= kPi;
    const bool cone = !std::isnan(tg.cone) && !any_tangent;
    const Vec3 axis = tg.tangent.norm() > 0.0 ? Vec3(tg.tangent.normalized()) : Vec3::UnitZ();
    const double azimuth = std::atan2(tg.position.y(), tg.position.x());
    const bool on_axis = std::hypot(tg.position.x(), tg.position.y()) < 1e-9;
    // The seeds by their distance to the target once turned to its azimuth: position,
    // and gamma times the tangent's angle beyond what the target accepts.
    order_.clear();
    for (size_t s = 0; s < seeds_.size(); ++s) {
      const Seed& sd = seeds_[s];
      const double turn = on_axis ? 0.0 : azimuth - std::atan2(sd.p.y(), sd.p.x());
      const Mat3 R = rot_z(turn);
      double angle = any_tangent ? 0.0 : angle_between(R * sd.t, axis);
      angle = std::max(0.0, angle - (cone ? tg.cone : 0.0));
      const double d = (R * sd.p - tg.position).squaredNorm() + gamma * gamma * angle * angle;
      order_.emplace_back(d, static_cast<int>(s));
    }
    const size_t take = std::min(order_.size(), static_cast<size_t>(settings_.seeds_per_target));
    std::partial_sort(order_.begin(), order_.begin() + static_cast<std::ptrdiff_t>(take), order_.end());
    IKResult best;
    double best_score = std::numeric_limits<double>::infinity(), best_stability = 0.0;
    auto consider = [&](const IKResult& r, double stability) {
      ++o.tries;
      o.evaluations += r.evaluations;
      if (r.status == IKStatus::kInvalid || !std::isfinite(r.position_error)) return false;
      const bool ok = accept(tg, r);
      const double score = (ok ? -1.0 : 0.0) + r.position_error + gamma * r.angle_error;
      if (score < best_score) {
        best_score = score;
        best = r;
        best_stability = stability;
        o.reached = o.reached || ok;
      }
      return ok;
    };
    bool done = false;
    for (size_t c = 0; c < take && !done; ++c) {
      const Seed& sd = seeds_[static_cast<size_t>(order_[c].second)];
      const double turn = on_axis ? 0.0 : azimuth - std::atan2(sd.p.y(), sd.p.x());
      double q[kMaxJoints];
      for (int j = 0; j < nj; ++j) q[j] = sd.q[j] + (j < n ? turn : 0.0);
      const Vec3 seed_tangent = rot_z(turn) * sd.t;
      if (!any_tangent) {
        axis_.warm_start(q, sd.twist);
        const IKResult& r = axis_.solve(tg.position, axis, q);
        done = consider(r, axis_.last_stability());  // (its stability only once solved)
      }
      if (!done && (cone || any_tangent)) {
        loose_.warm_start(q, sd.twist);
        const IKResult& r = loose_.solve(tg.position, any_tangent ? seed_tangent : axis, q);
        done = consider(r, loose_.last_stability());
      }
    }
    if (seeds_.empty()) {  // no survey seed: the exact IK's own cold start from the home
      double home[kMaxJoints] = {};
      for (int j = n; j < nj; ++j) {
        const TranslationJoint& t = robot.description().translations[static_cast<size_t>(j - n)];
        home[j] = 0.5 * (t.lower + t.upper);
      }
      robot.project_joints(home);
      ExactIK& ik = any_tangent || cone ? loose_ : axis_;
      const IKResult& r = ik.solve_cold(tg.position, axis, home);
      consider(r, ik.last_stability());
    }
    if (std::isfinite(best_score)) {
      for (int j = 0; j < nj; ++j) o.q[j] = best.q[j];
      o.position_error = best.position_error;
      o.angle_error = best.angle_error;
      o.stability = best_stability;
    }
    o.microseconds = now_us() - start;
  }
}

}  // namespace ctrkit
