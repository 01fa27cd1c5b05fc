#include "udp_socket.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "ctrkit/input_error.hpp"

namespace ctrkit::control {

int bind_udp_socket(const std::string& who, const std::string& address, int port, bool allow_remote,
                    int& bound_port) {
  in_addr addr{};
  if (inet_pton(AF_INET, address.c_str(), &addr) != 1)
    throw InputError(who + "not an IPv4 address: '" + address + "'");
  if ((ntohl(addr.s_addr) >> 24) != 127 && !allow_remote)
    throw InputError(who + "refusing to listen on " + address +
                     ": only loopback unless remote listening is allowed explicitly");
  if (port < 0 || port > 65535) throw InputError(who + "port must be in [0, 65535]");
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) throw std::runtime_error(who + "socket: " + std::strerror(errno));
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr = addr;
  sa.sin_port = htons(static_cast<uint16_t>(port));
  if (bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
    const std::string err = std::strerror(errno);
    close(fd);
    throw std::runtime_error(who + "cannot bind " + address + ":" + std::to_string(port) + ": " + err);
  }
  socklen_t len = sizeof sa;
  getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  bound_port = ntohs(sa.sin_port);
  return fd;
}

}  // namespace ctrkit::control
