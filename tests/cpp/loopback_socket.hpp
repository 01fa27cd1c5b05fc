// A UDP peer on loopback for the network tests (the teleop master's client, the
// actuator driver): sends datagrams to a port and waits for the answers.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>

namespace ctrkit::testing {

class LoopbackSocket {
 public:
  explicit LoopbackSocket(int port) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    to_.sin_family = AF_INET;
    to_.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &to_.sin_addr);
  }
  ~LoopbackSocket() {
    if (fd_ >= 0) close(fd_);
  }
  LoopbackSocket(const LoopbackSocket&) = delete;
  LoopbackSocket& operator=(const LoopbackSocket&) = delete;

  bool ok() const { return fd_ >= 0; }
  /// Bytes sent (-1 on error).
  ssize_t send(const unsigned char* p, std::size_t n) {
    return sendto(fd_, p, n, 0, reinterpret_cast<const sockaddr*>(&to_), sizeof to_);
  }
  /// One datagram into buf, waiting up to timeout_ms; its size, or -1 when none came.
  ssize_t receive(unsigned char* buf, std::size_t size, int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return -1;
    return recv(fd_, buf, size, 0);
  }

 private:
  int fd_ = -1;
  sockaddr_in to_{};
};

}  // namespace ctrkit::testing
