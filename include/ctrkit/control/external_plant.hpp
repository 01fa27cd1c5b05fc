// An external plant: a motor-driver process speaking the actuator protocol
// (docs/actuator-protocol.md) over UDP. The loop binds a socket; the driver
// sends state packets to it, the loop answers each cycle with a command packet
// to the driver's address. Packets are checked (size, magic, version, type,
// joint count, CRC, finite values, the run's key, session, increasing
// sequence); bad ones are dropped and counted. The key is this run's secret:
// a process that does not have it cannot take the session at start, nor feed
// measurements later. A driver silent for longer than the timeout, or
// reporting a fault, makes the plant lost: latched until the next start, the
// loop holds and flags plant_lost.
#pragma once

#include <netinet/in.h>

#include <atomic>
#include <cstdint>
#include <string>

#include "ctrkit/control/actuator_protocol.hpp"
#include "ctrkit/control/plant.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit::control {

struct ExternalPlantSettings {
  std::string address = "127.0.0.1";
  int port = 0;                 ///< 0: any free port (see ExternalPlant::port())
  bool allow_remote = false;    ///< listening off the loopback must be asked for
  double lost_after_s = 0.02;   ///< silence after which the plant is lost
  /// The run's secret the driver must send in every state packet; 0: a random
  /// one (ExternalPlant::secret() says which), to hand to the driver.
  std::uint64_t secret = 0;
};

struct ExternalPlantStats {
  std::uint64_t received = 0;         ///< datagrams read
  std::uint64_t accepted = 0;         ///< state packets taken
  std::uint64_t malformed = 0;        ///< size, magic, version, type or joint count
  std::uint64_t corrupted = 0;        ///< checksum mismatch
  std::uint64_t not_finite = 0;       ///< NaN or infinite values
  std::uint64_t stale = 0;            ///< sequence not above the last accepted
  std::uint64_t foreign_session = 0;  ///< not the session adopted at start
  std::uint64_t unauthenticated = 0;  ///< without the run's key
  std::uint64_t faults = 0;           ///< state packets with the driver's fault bit
  std::uint64_t commands_sent = 0;
  std::uint64_t lost = 0;             ///< times the plant was declared lost
};

class ExternalPlant final : public Plant {
 public:
  /// Binds address:port; throws std::invalid_argument for a bad or non-loopback
  /// address (unless allow_remote), std::runtime_error when binding fails.
  ExternalPlant(const Robot& robot, ExternalPlantSettings settings);
  ~ExternalPlant() override;
  ExternalPlant(const ExternalPlant&) = delete;
  ExternalPlant& operator=(const ExternalPlant&) = delete;

  int port() const { return port_; }
  /// The run's secret (ExternalPlantSettings::secret), for the driver.
  std::uint64_t secret() const { return settings_.secret; }
  int num_joints() const override { return n_; }
  /// Waits up to `timeout_s` for the driver's first valid state packet, adopts
  /// its session and address; q_now: where the driver is. Throws
  /// std::runtime_error naming the address when no driver answers.
  void prepare(const double* q0, double timeout_s, double* q_now) override;
  void read(double time, PlantState& out) override;
  void write(double time, double dt, const ActuatorCommand& command) override;
  ExternalPlantStats stats() const;

 private:
  enum class Received { kNothing, kRefused, kAccepted };
  Received receive_one(bool adopt);
  int n_;
  ExternalPlantSettings settings_;
  int fd_ = -1, port_ = 0;
  // Loop thread only (and prepare(), before the thread starts).
  sockaddr_in driver_{};
  bool have_driver_ = false, lost_ = false, fresh_ = false;
  std::uint32_t session_ = 0, last_sequence_ = 0, command_sequence_ = 0;
  std::uint64_t last_timestamp_ = 0;
  double last_rx_time_ = 0.0;
  actuator::StatePacket latest_;
  std::atomic<std::uint64_t> received_{0}, accepted_{0}, malformed_{0}, corrupted_{0}, not_finite_{0}, stale_{0},
      foreign_{0}, unauthenticated_{0}, faults_{0}, sent_{0}, lost_count_{0};
};

}  // namespace ctrkit::control
