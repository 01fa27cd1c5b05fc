// A network master input for the control loop: receives PosePackets over UDP
// (docs/teleop-protocol.md), hands the valid, in-order ones to the loop, and
// answers each with a FeedbackPacket. Bad packets are dropped and counted.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "ctrkit/control/control_loop.hpp"

namespace ctrkit::control {

/// Which pose packets the slave follows (docs/teleop-protocol.md, "Sessions").
/// One session at a time: its sequence numbers must increase, by less than
/// kWindow per packet. A packet of another session is refused while the
/// followed one is live, and adopted once that one has been silent for
/// `timeout_s` (a master that restarted, with a new random session, reconnects
/// so; the same session after such a silence re-synchronises its sequence).
/// Pure: the caller passes the time (tests use a fake clock).
class SessionFilter {
 public:
  enum class Verdict { kAccept, kAdopt, kStale, kForeign };
  static constexpr std::uint32_t kWindow = 1u << 16;
  explicit SessionFilter(double timeout_s = 0.2) : timeout_s_(timeout_s) {}
  Verdict check(std::uint32_t session, std::uint32_t sequence, double now_s);
  std::uint32_t session() const { return session_; }
  void reset() { session_ = 0; }

 private:
  double timeout_s_;
  std::uint32_t session_ = 0, last_sequence_ = 0;
  double last_time_ = 0.0;
};

struct UdpMasterStats {
  std::uint64_t received = 0;     ///< datagrams read
  std::uint64_t accepted = 0;     ///< handed to the loop
  std::uint64_t malformed = 0;    ///< wrong size, magic, version or type
  std::uint64_t corrupted = 0;    ///< checksum mismatch
  std::uint64_t stale = 0;        ///< sequence not above the last accepted (late, reordered) or far beyond it
  std::uint64_t foreign_session = 0;  ///< another session while the followed one is live
  std::uint64_t sessions = 0;     ///< sessions adopted (the first master, then each reconnection)
  std::uint64_t not_finite = 0;   ///< NaN or infinite values
  std::uint64_t clutched = 0;     ///< clutch pressed: acknowledged, not applied
  std::uint64_t feedback_sent = 0;
};

class UdpMaster {
 public:
  /// Binds `address:port` (port 0: any free port). Only loopback addresses are
  /// accepted unless `allow_remote`. Throws std::runtime_error when binding fails.
  UdpMaster(ControlLoop& loop, const std::string& address = "127.0.0.1", int port = 0,
            bool allow_remote = false, double session_timeout_s = 0.2);
  ~UdpMaster();
  int port() const { return port_; }
  void start();
  void stop();
  UdpMasterStats stats() const;

 private:
  void run();
  ControlLoop& loop_;
  int fd_ = -1, port_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  // Written by the receiver thread only; the counters are read by any thread.
  std::atomic<std::uint64_t> received_{0}, accepted_{0}, malformed_{0}, corrupted_{0}, stale_{0},
      not_finite_{0}, clutched_{0}, sent_{0}, foreign_{0}, sessions_{0};
  SessionFilter sessions_filter_;
};

}  // namespace ctrkit::control
