// A master trajectory evaluated inside the loop (the scripted operator):
// waypoints joined by minimum-jerk segments (point-to-point moves) or linearly
// (densely recorded trajectories), or a sinusoid about a centre. Built only
// through the validating factories; sampling is O(1) amortised for increasing
// times through a cursor that the caller (the loop) keeps.
#pragma once

#include <cstddef>
#include <vector>

namespace ctrkit::control {

class MasterTrajectory {
 public:
  /// No trajectory (the loop follows its mailbox).
  MasterTrajectory() = default;
  /// Waypoint k reached at times[k] (finite, strictly increasing, >= 0);
  /// positions and tangents: 3 values per waypoint, finite, tangents non-zero
  /// (normalised here). Throws std::invalid_argument naming the waypoint.
  static MasterTrajectory waypoints(std::vector<double> times, std::vector<double> positions,
                                    std::vector<double> tangents, bool linear);
  /// center + amplitude sin(2 pi frequency t) direction, tangent fixed, for
  /// `duration` s. Throws std::invalid_argument naming the bad value.
  static MasterTrajectory sinusoid(const double* center, const double* tangent, const double* direction,
                                   double amplitude, double frequency, double duration);

  bool empty() const noexcept { return kind_ == Kind::kNone; }
  double duration() const noexcept;
  std::size_t size() const noexcept { return times_.size(); }

  /// The command at time t into p and tan; false after the end (or empty).
  /// `cursor` (start it at 0) is the waypoint segment of the previous call:
  /// for increasing t each call costs O(1) amortised; a time before the
  /// cursor's segment is found by bisection. Allocates nothing.
  bool sample(double t, std::size_t& cursor, double* p, double* tan) const noexcept;

 private:
  enum class Kind { kNone, kWaypoints, kSinusoid };
  Kind kind_ = Kind::kNone;
  bool linear_ = false;
  std::vector<double> times_, positions_, tangents_;
  double center_[3] = {}, tangent_[3] = {0, 0, 1}, direction_[3] = {1, 0, 0};
  double amplitude_ = 0.0, frequency_ = 0.0, duration_ = 0.0;
};

}  // namespace ctrkit::control
