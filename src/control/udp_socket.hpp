// Internal (not installed). The UDP socket of the loop's two network ends (the master's pose stream and the
// actuator driver's), bound and checked the same way.
#pragma once

#include <string>

namespace ctrkit::control {

/// A UDP socket bound to `address`:`port` (an IPv4 address, loopback only unless
/// `allow_remote`; port 0: any free one); returns its descriptor and sets
/// `bound_port`. Every message starts with `who` (e.g. "external plant: ", or ""):
/// InputError for a bad address or port, std::runtime_error when the system
/// refuses the socket or the bind (a port in use).
int bind_udp_socket(const std::string& who, const std::string& address, int port, bool allow_remote,
                    int& bound_port);

}  // namespace ctrkit::control
