#include "ctrkit/control/trajectory.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "ctrkit/lie_group.hpp"
#include "../number_text.hpp"

namespace ctrkit::control {
namespace {

// Minimum-jerk blend s(u) = 10u^3 - 15u^4 + 6u^5 for u in [0, 1].
double min_jerk(double u) {
  u = std::min(std::max(u, 0.0), 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

bool finite3(const double* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

MasterTrajectory MasterTrajectory::waypoints(std::vector<double> times, std::vector<double> positions,
                                             std::vector<double> tangents, bool linear) {
  const std::size_t n = times.size();
  if (n == 0) throw InputError("trajectory: needs at least one waypoint");
  if (positions.size() != 3 * n || tangents.size() != 3 * n)
    throw InputError("trajectory: needs 3 position and 3 tangent values per waypoint (" +
                                std::to_string(n) + " times, " + std::to_string(positions.size()) +
                                " position values, " + std::to_string(tangents.size()) + " tangent values)");
  for (std::size_t k = 0; k < n; ++k) {
    const std::string at = "trajectory: waypoint " + std::to_string(k) + ": ";
    if (!std::isfinite(times[k]) || times[k] < 0.0)
      throw InputError(at + "time must be finite and >= 0, got " + detail::format_g(times[k], 10));
    if (k > 0 && !(times[k] > times[k - 1]))
      throw InputError(at + "times must be increasing (" + detail::format_g(times[k - 1], 10) + " then " +
                                  detail::format_g(times[k], 10) + ")");
    if (!finite3(&positions[3 * k])) throw InputError(at + "position must be finite");
    double* t = &tangents[3 * k];
    const double len = norm3(t);
    if (!finite3(t) || !(len > 1e-9)) throw InputError(at + "tangent must be finite and non-zero");
    for (int c = 0; c < 3; ++c) t[c] /= len;
  }
  MasterTrajectory m;
  m.kind_ = Kind::kWaypoints;
  m.linear_ = linear;
  m.times_ = std::move(times);
  m.positions_ = std::move(positions);
  m.tangents_ = std::move(tangents);
  return m;
}

MasterTrajectory MasterTrajectory::sinusoid(const double* center, const double* tangent, const double* direction,
                                            double amplitude, double frequency, double duration) {
  if (!finite3(center)) throw InputError("sinusoid: center must be finite");
  if (!finite3(tangent) || !(norm3(tangent) > 1e-9))
    throw InputError("sinusoid: tangent must be finite and non-zero");
  if (!finite3(direction) || !(norm3(direction) > 1e-9))
    throw InputError("sinusoid: direction must be finite and non-zero");
  if (!std::isfinite(amplitude) || !(amplitude > 0))
    throw InputError("sinusoid: amplitude must be finite and > 0, got " + detail::format_g(amplitude, 10));
  if (!std::isfinite(frequency) || !(frequency > 0))
    throw InputError("sinusoid: frequency must be finite and > 0, got " + detail::format_g(frequency, 10));
  if (!std::isfinite(duration) || !(duration > 0))
    throw InputError("sinusoid: duration must be finite and > 0, got " + detail::format_g(duration, 10));
  MasterTrajectory m;
  m.kind_ = Kind::kSinusoid;
  const double lt = norm3(tangent), ld = norm3(direction);
  for (int k = 0; k < 3; ++k) {
    m.center_[k] = center[k];
    m.tangent_[k] = tangent[k] / lt;
    m.direction_[k] = direction[k] / ld;
  }
  m.amplitude_ = amplitude;
  m.frequency_ = frequency;
  m.duration_ = duration;
  return m;
}

double MasterTrajectory::duration() const noexcept {
  switch (kind_) {
    case Kind::kWaypoints: return times_.back();
    case Kind::kSinusoid: return duration_;
    default: return 0.0;
  }
}

bool MasterTrajectory::sample(double t, std::size_t& cursor, double* p, double* tan) const noexcept {
  if (kind_ == Kind::kNone || !(t <= duration())) return false;  // also false for NaN t
  if (kind_ == Kind::kSinusoid) {
    const double s = amplitude_ * std::sin(2.0 * M_PI * frequency_ * t);
    for (int k = 0; k < 3; ++k) {
      p[k] = center_[k] + s * direction_[k];
      tan[k] = tangent_[k];
    }
    return true;
  }
  const std::size_t n = times_.size();
  if (n == 1 || t <= times_[0]) {
    for (int c = 0; c < 3; ++c) {
      p[c] = positions_[c];
      tan[c] = tangents_[c];
    }
    return true;
  }
  // Segment k: times[k] < t <= times[k+1]. Forward from the cursor (amortised
  // O(1) while t increases); bisection when t went back.
  std::size_t k = cursor < n - 1 ? cursor : n - 2;
  if (t <= times_[k]) {
    k = static_cast<std::size_t>(std::lower_bound(times_.begin(), times_.end(), t) - times_.begin());
    k = k == 0 ? 0 : k - 1;
  }
  while (k + 2 < n && t > times_[k + 1]) ++k;
  cursor = k;
  const double u = (t - times_[k]) / (times_[k + 1] - times_[k]);
  const double s = linear_ ? std::min(std::max(u, 0.0), 1.0) : min_jerk(u);
  const Vec3 a = Eigen::Map<const Vec3>(&tangents_[3 * k]), b = Eigen::Map<const Vec3>(&tangents_[3 * k + 3]);
  // Tangent: slerp along the great circle, with the same blend.
  const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
  Vec3 t_now = a;
  if (angle > 1e-9) t_now = Eigen::AngleAxisd(s * angle, a.cross(b).normalized()) * a;
  for (int c = 0; c < 3; ++c) {
    p[c] = positions_[3 * k + c] + s * (positions_[3 * k + 3 + c] - positions_[3 * k + c]);
    tan[c] = t_now[c];
  }
  return true;
}

}  // namespace ctrkit::control
