// The loop's UDP socket setup (src/control/udp_socket): the address and port
// checks, each message prefixed with who asked, and a port in use said as such.
#include "control/udp_socket.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

#include "ctrkit/input_error.hpp"
#include "../error_message.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

namespace {

std::string message_of(const std::string& address, int port, bool remote) {
  int bound = -1;
  return ctrkit::testing::message_of<std::exception>(
      [&] { const int fd = bind_udp_socket("plant: ", address, port, remote, bound); close(fd); }, "");
}

}  // namespace

TEST(UdpSocket, BindsAnyFreeLoopbackPortAndSaysWhich) {
  int bound = -1;
  const int fd = bind_udp_socket("", "127.0.0.1", 0, false, bound);
  ASSERT_GE(fd, 0);
  EXPECT_GT(bound, 0);
  EXPECT_LE(bound, 65535);
  close(fd);
}

TEST(UdpSocket, BadAddressesAndPortsAreInputErrorsNamingTheCaller) {
  int bound = -1;
  EXPECT_THROW(bind_udp_socket("", "localhost", 0, false, bound), InputError);  // an address, not a name
  EXPECT_EQ(message_of("localhost", 0, false), "plant: not an IPv4 address: 'localhost'");
  EXPECT_EQ(message_of("10.1.2.3", 0, false).rfind("plant: refusing to listen on 10.1.2.3", 0), 0u);
  EXPECT_EQ(message_of("127.0.0.1", 70000, false), "plant: port must be in [0, 65535]");
  EXPECT_EQ(message_of("127.0.0.1", -1, false), "plant: port must be in [0, 65535]");
}

TEST(UdpSocket, APortInUseIsARuntimeErrorThatSaysCannotBind) {
  int bound = -1;
  const int fd = bind_udp_socket("", "127.0.0.1", 0, false, bound);
  ASSERT_GE(fd, 0);
  int again = -1;
  try {
    bind_udp_socket("", "127.0.0.1", bound, false, again);
    FAIL() << "a second bind of port " << bound << " succeeded";
  } catch (const InputError&) {
    FAIL() << "a port in use is the machine's state, not bad input";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot bind 127.0.0.1:" + std::to_string(bound), 0), 0u) << e.what();
  }
  close(fd);
}
