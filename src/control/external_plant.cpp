#include "ctrkit/control/external_plant.hpp"
#include "ctrkit/input_error.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <random>
#include <stdexcept>

#include "ctrkit/control/realtime_thread.hpp"
#include "../number_text.hpp"
#include "udp_socket.hpp"

namespace ctrkit::control {

ExternalPlant::ExternalPlant(const Robot& robot, ExternalPlantSettings settings)
    : n_(robot.num_joints()), settings_(std::move(settings)) {
  if (n_ > actuator::kMaxJointsInPacket) throw InputError("the actuator protocol carries at most 16 joints");
  if (!(settings_.lost_after_s > 0) || !std::isfinite(settings_.lost_after_s))
    throw InputError("external plant: lost_after_s must be finite and > 0 s, got " +
                                detail::format_g(settings_.lost_after_s, 10));
  while (settings_.secret == 0) {  // 64 bits from the system's entropy source
    std::random_device rd;
    settings_.secret = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  }
  fd_ = bind_udp_socket("external plant: ", settings_.address, settings_.port, settings_.allow_remote,
                                port_);
}

ExternalPlant::~ExternalPlant() {
  if (fd_ >= 0) close(fd_);
}

ExternalPlantStats ExternalPlant::stats() const {
  ExternalPlantStats s;
  s.received = received_.load();
  s.accepted = accepted_.load();
  s.malformed = malformed_.load();
  s.corrupted = corrupted_.load();
  s.not_finite = not_finite_.load();
  s.stale = stale_.load();
  s.foreign_session = foreign_.load();
  s.unauthenticated = unauthenticated_.load();
  s.faults = faults_.load();
  s.commands_sent = sent_.load();
  s.lost = lost_count_.load();
  return s;
}

// One datagram, if any (non-blocking). `adopt`: take the sender's session and
// address (prepare()).
ExternalPlant::Received ExternalPlant::receive_one(bool adopt) {
  unsigned char buf[actuator::kPacketSize + 64];  // oversized packets are seen whole, then refused
  sockaddr_in from{};
  socklen_t flen = sizeof from;
  const ssize_t n = recvfrom(fd_, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &flen);
  if (n < 0) return Received::kNothing;
  received_.fetch_add(1, std::memory_order_relaxed);
  actuator::StatePacket s;
  switch (actuator::decode(buf, static_cast<std::size_t>(n), s, n_)) {
    case actuator::DecodeResult::kOk: break;
    case actuator::DecodeResult::kBadChecksum: corrupted_.fetch_add(1, std::memory_order_relaxed); return Received::kRefused;
    case actuator::DecodeResult::kNotFinite: not_finite_.fetch_add(1, std::memory_order_relaxed); return Received::kRefused;
    default: malformed_.fetch_add(1, std::memory_order_relaxed); return Received::kRefused;
  }
  if (s.session == 0) {
    malformed_.fetch_add(1, std::memory_order_relaxed);
    return Received::kRefused;
  }
  if (s.key != settings_.secret) {  // before anything is adopted from it
    unauthenticated_.fetch_add(1, std::memory_order_relaxed);
    return Received::kRefused;
  }
  if (adopt && !have_driver_) {
    have_driver_ = true;
    session_ = s.session;
    driver_ = from;
  } else if (s.session != session_ || from.sin_addr.s_addr != driver_.sin_addr.s_addr ||
             from.sin_port != driver_.sin_port) {
    foreign_.fetch_add(1, std::memory_order_relaxed);
    return Received::kRefused;
  } else if (static_cast<std::int32_t>(s.sequence - last_sequence_) <= 0) {
    stale_.fetch_add(1, std::memory_order_relaxed);
    return Received::kRefused;
  }
  last_sequence_ = s.sequence;
  latest_ = s;
  accepted_.fetch_add(1, std::memory_order_relaxed);
  if (s.flags & actuator::kStateFault) faults_.fetch_add(1, std::memory_order_relaxed);
  return Received::kAccepted;
}

void ExternalPlant::prepare(const double*, double timeout_s, double* q_now) {
  have_driver_ = false;
  lost_ = false;
  fresh_ = false;
  command_sequence_ = 0;
  last_rx_time_ = 0.0;  // loop time 0 is just after prepare()
  // Drop whatever queued up before this start (an old driver's packets).
  while (receive_one(false) != Received::kNothing) {
  }
  const long long deadline = RealtimeThread::clock_ns() + static_cast<long long>(timeout_s * 1e9);
  while (!have_driver_) {
    const long long left_ms = (deadline - RealtimeThread::clock_ns()) / 1000000;
    if (left_ms <= 0)
      throw std::runtime_error("external plant: no actuator driver sent a valid state packet to " +
                               settings_.address + ":" + std::to_string(port_) + " within " +
                               detail::format_g(timeout_s, 10) + " s (docs/actuator-protocol.md)");
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(std::min<long long>(left_ms, 50))) > 0) {
      while (receive_one(true) != Received::kNothing) {
      }
    }
  }
  if (latest_.flags & actuator::kStateFault)
    throw std::runtime_error("external plant: the actuator driver reports a fault");
  for (int j = 0; j < n_; ++j) q_now[j] = latest_.position[j];
  fresh_ = true;
}

void ExternalPlant::read(double time, PlantState& out) {
  // Everything that arrived since the last cycle, bounded so a flood cannot stall the loop.
  for (int k = 0; k < 64; ++k) {
    const Received r = receive_one(false);
    if (r == Received::kNothing) break;
    if (r == Received::kAccepted) {
      last_rx_time_ = time;
      fresh_ = true;
    }
  }
  const double age = time - last_rx_time_;
  if (!lost_ && (age > settings_.lost_after_s || (latest_.flags & actuator::kStateFault))) {
    lost_ = true;  // latched until the next start
    lost_count_.fetch_add(1, std::memory_order_relaxed);
  }
  for (int j = 0; j < n_; ++j) {
    out.q[j] = latest_.position[j];
    out.v[j] = latest_.velocity[j];
  }
  out.valid = have_driver_ && !lost_;
  out.age_s = age;
  out.sample_time_s = static_cast<double>(latest_.timestamp_ns) * 1e-9;
  out.fresh = fresh_;
  fresh_ = false;
}

void ExternalPlant::write(double, double dt, const ActuatorCommand& command) {
  if (!have_driver_) return;
  actuator::CommandPacket c;
  c.num_joints = static_cast<std::uint8_t>(n_);
  c.session = session_;
  c.sequence = ++command_sequence_;
  c.flags = (command.hold || lost_) ? actuator::kCommandHold : 0u;
  c.safety = command.safety;
  c.timestamp_ns = latest_.timestamp_ns;
  for (int j = 0; j < n_; ++j) {
    c.q_desired[j] = command.q_desired[j];
    c.acceleration[j] = command.acceleration[j];
  }
  c.dt = dt;
  unsigned char out[actuator::kPacketSize];
  actuator::encode(c, out);
  if (sendto(fd_, out, sizeof out, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&driver_), sizeof driver_) ==
      static_cast<ssize_t>(sizeof out))
    sent_.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace ctrkit::control
