// A network master input for the control loop: receives PosePackets over UDP
// (docs/teleop-protocol.md), hands the valid, in-order ones to the loop, and
// answers each with a FeedbackPacket. Bad packets are dropped and counted.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "ctrkit/control/control_loop.hpp"

namespace ctrkit {

struct UdpMasterStats {
  std::uint64_t received = 0;     ///< datagrams read
  std::uint64_t accepted = 0;     ///< handed to the loop
  std::uint64_t malformed = 0;    ///< wrong size, magic, version or type
  std::uint64_t corrupted = 0;    ///< checksum mismatch
  std::uint64_t stale = 0;        ///< sequence not above the last accepted (late or reordered)
  std::uint64_t not_finite = 0;   ///< NaN or infinite values
  std::uint64_t clutched = 0;     ///< clutch pressed: acknowledged, not applied
  std::uint64_t feedback_sent = 0;
};

class UdpMaster {
 public:
  /// Binds `address:port` (port 0: any free port). Only loopback addresses are
  /// accepted unless `allow_remote`. Throws std::runtime_error when binding fails.
  UdpMaster(ControlLoop& loop, const std::string& address = "127.0.0.1", int port = 0,
            bool allow_remote = false);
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
  std::atomic<std::uint64_t> received_{0}, accepted_{0}, malformed_{0}, corrupted_{0}, stale_{0},
      not_finite_{0}, clutched_{0}, sent_{0};
  bool have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
};

}  // namespace ctrkit
