#include "ctrkit/control/udp_master.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "ctrkit/control/teleop_protocol.hpp"
#include "ctrkit/input_error.hpp"
#include "udp_socket.hpp"

namespace ctrkit::control {

SessionFilter::Verdict SessionFilter::check(std::uint32_t session, std::uint32_t sequence, double now) {
  const bool silent = now - last_time_ > timeout_s_;
  if (session_ == 0 || (session != session_ && silent)) {
    session_ = session;
    last_sequence_ = sequence;
    last_time_ = now;
    return Verdict::kAdopt;
  }
  if (session != session_) return Verdict::kForeign;
  const std::uint32_t step = sequence - last_sequence_;  // modulo 2^32
  if (!silent && (step == 0 || step >= kWindow)) return Verdict::kStale;
  last_sequence_ = sequence;
  last_time_ = now;
  return Verdict::kAccept;
}

UdpMaster::UdpMaster(ControlLoop& loop, const std::string& address, int port, bool allow_remote,
                     double session_timeout_s)
    : loop_(loop), sessions_filter_(session_timeout_s) {
  if (!(session_timeout_s > 0) || !std::isfinite(session_timeout_s))
    throw InputError("session timeout must be finite and > 0 s");
  fd_ = bind_udp_socket("", address, port, allow_remote, port_);
}

UdpMaster::~UdpMaster() {
  stop();
  if (fd_ >= 0) close(fd_);
}

void UdpMaster::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  sessions_filter_.reset();
  thread_ = std::thread([this] { run(); });
}

void UdpMaster::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

UdpMasterStats UdpMaster::stats() const {
  UdpMasterStats s;
  s.received = received_.load();
  s.accepted = accepted_.load();
  s.malformed = malformed_.load();
  s.corrupted = corrupted_.load();
  s.stale = stale_.load();
  s.not_finite = not_finite_.load();
  s.clutched = clutched_.load();
  s.foreign_session = foreign_.load();
  s.sessions = sessions_.load();
  s.feedback_sent = sent_.load();
  return s;
}

void UdpMaster::run() {
  unsigned char buf[2048];  // larger than any valid packet: oversized ones are seen whole, then refused
  while (!stop_.load()) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    sockaddr_in from{};
    socklen_t flen = sizeof from;
    const ssize_t n = recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &flen);
    if (n < 0) continue;
    received_.fetch_add(1);
    teleop::PosePacket pose;
    switch (teleop::decode(buf, static_cast<std::size_t>(n), pose)) {
      case teleop::DecodeResult::kOk: break;
      case teleop::DecodeResult::kBadChecksum: corrupted_.fetch_add(1); continue;
      case teleop::DecodeResult::kNotFinite: not_finite_.fetch_add(1); continue;
      default: malformed_.fetch_add(1); continue;
    }
    // One session at a time; within it, increasing sequence numbers (wrap-around aware).
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    switch (sessions_filter_.check(pose.session, pose.sequence, ts.tv_sec + 1e-9 * ts.tv_nsec)) {
      case SessionFilter::Verdict::kAccept: break;
      case SessionFilter::Verdict::kAdopt: sessions_.fetch_add(1); break;
      case SessionFilter::Verdict::kStale: stale_.fetch_add(1); continue;
      case SessionFilter::Verdict::kForeign: foreign_.fetch_add(1); continue;
    }
    if (pose.flags & 1u) {
      clutched_.fetch_add(1);  // clutch: no command; the loop's watchdog holds the robot
    } else {
      loop_.command(pose.position, pose.tangent);
      accepted_.fetch_add(1);
    }
    teleop::FeedbackPacket fb;
    fb.session = pose.session;
    fb.sequence = pose.sequence;
    fb.timestamp_ns = pose.timestamp_ns;
    loop_.feedback(fb.force, fb.slave_position, fb.status);
    fb.cycles = static_cast<std::uint32_t>(loop_.cycles());
    unsigned char out[teleop::kFeedbackSize];
    teleop::encode(fb, out);
    if (sendto(fd_, out, sizeof out, 0, reinterpret_cast<sockaddr*>(&from), flen) == static_cast<ssize_t>(sizeof out))
      sent_.fetch_add(1);
  }
}

}  // namespace ctrkit::control
