// The external plant against a driver played by the test over loopback UDP.
// Loop times are passed by the test (a fake clock): loss detection is exact.
#include "ctrkit/control/external_plant.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "fakes.hpp"
#include "../loopback_socket.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

constexpr std::uint64_t kSecret = 0x5EC2E7C0FFEE1234ull;

class Driver {
 public:
  explicit Driver(int port, std::uint64_t key = kSecret) : socket_(port), key_(key) {}
  void send(std::uint32_t session, std::uint32_t seq, const double* q, std::uint32_t flags = 0, int corrupt = -1,
            std::uint64_t timestamp_ns = 0) {
    actuator::StatePacket s;
    s.num_joints = 5;
    s.session = session;
    s.sequence = seq;
    s.flags = flags;
    s.key = key_;
    s.timestamp_ns = timestamp_ns;
    for (int j = 0; j < 5; ++j) s.position[j] = q[j];
    unsigned char buf[actuator::kPacketSize];
    actuator::encode(s, buf);
    if (corrupt >= 0) buf[corrupt] ^= 0x21;
    socket_.send(buf, sizeof buf);
  }
  bool receive(actuator::CommandPacket& c, int timeout_ms = 1000) {
    unsigned char buf[512];
    const ssize_t n = socket_.receive(buf, sizeof buf, timeout_ms);
    return n > 0 && actuator::decode(buf, static_cast<std::size_t>(n), c, 5) == actuator::DecodeResult::kOk;
  }
  void settle() { std::this_thread::sleep_for(std::chrono::milliseconds(20)); }  // loopback delivery

 private:
  LoopbackSocket socket_;
  std::uint64_t key_;
};

// prepare() drops what queued before it (an old driver's packets): announce after it began.
void prepare_with(ExternalPlant& plant, Driver& driver, std::uint32_t session) {
  std::thread announcer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    driver.send(session, 1, kQ0);
  });
  double q_now[5];
  plant.prepare(kQ0, 5.0, q_now);
  announcer.join();
}

ExternalPlantSettings loopback() {
  ExternalPlantSettings s;
  s.lost_after_s = 0.02;
  s.secret = kSecret;
  return s;
}

}  // namespace

TEST(ExternalPlant, AdoptsTheDriverThenExchangesStateAndCommands) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  Driver driver(plant.port());
  std::thread announcer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    driver.send(77, 1, kQ0);
  });
  double q_now[5];
  plant.prepare(kQ0, 5.0, q_now);
  announcer.join();
  EXPECT_EQ(q_now[1], kQ0[1]);
  PlantState st;
  plant.read(0.001, st);
  EXPECT_TRUE(st.valid);
  ActuatorCommand cmd;
  cmd.hold = false;
  cmd.q_desired[3] = 0.021;
  cmd.acceleration[3] = 1.5;
  plant.write(0.001, 0.001, cmd);
  actuator::CommandPacket got;
  ASSERT_TRUE(driver.receive(got));
  EXPECT_EQ(got.session, 77u);
  EXPECT_EQ(got.sequence, 1u);
  EXPECT_EQ(got.flags & actuator::kCommandHold, 0u);
  EXPECT_EQ(got.q_desired[3], 0.021);
  EXPECT_EQ(got.acceleration[3], 1.5);
  EXPECT_EQ(got.dt, 0.001);
  // A newer state is taken; a corrupted, a stale and a foreign one are counted and refused.
  double q2[5] = {0.1, 1.5, 2.5, 0.02, -0.05};
  driver.send(77, 2, q2);
  driver.send(77, 3, kQ0, 0, 50);  // corrupted
  driver.send(77, 2, kQ0);         // stale
  driver.send(78, 9, kQ0);         // another session
  driver.settle();
  plant.read(0.002, st);
  EXPECT_TRUE(st.valid);
  EXPECT_EQ(st.q[0], 0.1);
  const ExternalPlantStats s = plant.stats();
  EXPECT_EQ(s.corrupted, 1u);
  EXPECT_EQ(s.stale, 1u);
  EXPECT_EQ(s.foreign_session, 1u);
  EXPECT_EQ(s.accepted, 2u);
}

TEST(ExternalPlant, SilenceBeyondTheTimeoutLosesThePlantForGood) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  Driver driver(plant.port());
  prepare_with(plant, driver, 5);
  PlantState st;
  for (int k = 1; k <= 20; ++k) {  // 20 ms of silence: still within the 20 ms timeout
    plant.read(k * 1e-3, st);
    EXPECT_TRUE(st.valid) << k;
  }
  plant.read(0.021, st);
  EXPECT_FALSE(st.valid);
  EXPECT_NEAR(st.age_s, 0.021, 1e-12);
  driver.send(5, 2, kQ0);  // the driver comes back: still lost until the next start
  driver.settle();
  plant.read(0.030, st);
  EXPECT_FALSE(st.valid);
  EXPECT_EQ(plant.stats().lost, 1u);
  ActuatorCommand cmd;
  cmd.hold = false;
  plant.write(0.030, 0.001, cmd);
  actuator::CommandPacket got;
  ASSERT_TRUE(driver.receive(got));
  EXPECT_EQ(got.flags & actuator::kCommandHold, actuator::kCommandHold);  // lost: told to hold
}

TEST(ExternalPlant, ADriverFaultLosesThePlant) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  Driver driver(plant.port());
  prepare_with(plant, driver, 5);
  driver.send(5, 2, kQ0, actuator::kStateFault);
  driver.settle();
  PlantState st;
  plant.read(0.001, st);
  EXPECT_FALSE(st.valid);
  EXPECT_EQ(plant.stats().faults, 1u);
}

TEST(ExternalPlant, NoDriverIsAClearErrorAndRemoteNeedsAsking) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  double q_now[5];
  try {
    plant.prepare(kQ0, 0.05, q_now);
    FAIL() << "no driver, yet prepared";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no actuator driver"), std::string::npos) << e.what();
  }
  ExternalPlantSettings remote;
  remote.address = "0.0.0.0";
  EXPECT_THROW(ExternalPlant(robot, remote), std::invalid_argument);
  remote.address = "not-an-address";
  EXPECT_THROW(ExternalPlant(robot, remote), std::invalid_argument);
}

TEST(ExternalPlant, OnlyADriverWithTheRunsSecretTakesTheSession) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  Driver stranger(plant.port(), kSecret ^ 1), driver(plant.port());
  // The stranger announces itself first, from joints of its own: refused, not adopted.
  const double elsewhere[5] = {2.0, 0.0, 0.0, 0.01, -0.05};
  std::thread announcer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    stranger.send(99, 1, elsewhere);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    driver.send(77, 1, kQ0);
  });
  double q_now[5];
  plant.prepare(kQ0, 5.0, q_now);
  announcer.join();
  EXPECT_EQ(q_now[0], kQ0[0]);  // the loop starts where the real driver is
  EXPECT_EQ(plant.stats().unauthenticated, 1u);
  // Later packets without the secret feed nothing either.
  stranger.send(77, 2, elsewhere);
  driver.settle();
  PlantState st;
  plant.read(0.001, st);
  EXPECT_EQ(st.q[0], kQ0[0]);
  EXPECT_EQ(plant.stats().unauthenticated, 2u);
}

TEST(ExternalPlant, AGeneratedSecretIsNonZeroAndDiffersBetweenPlants) {
  Robot robot = dupont2010();
  ExternalPlantSettings s;
  ExternalPlant a(robot, s), b(robot, s);
  EXPECT_NE(a.secret(), 0u);
  EXPECT_NE(a.secret(), b.secret());
}

TEST(ExternalPlant, MeasurementsCarryTheDriversSampleTimeAndFreshness) {
  Robot robot = dupont2010();
  ExternalPlant plant(robot, loopback());
  Driver driver(plant.port());
  prepare_with(plant, driver, 5);
  PlantState st;
  plant.read(0.0, st);
  EXPECT_TRUE(st.fresh);  // the announcing packet
  plant.read(0.001, st);
  EXPECT_FALSE(st.fresh);  // nothing new: the same measurement again
  driver.send(5, 2, kQ0, 0, -1, 2500000000ull);
  driver.settle();
  plant.read(0.002, st);
  EXPECT_TRUE(st.fresh);
  EXPECT_DOUBLE_EQ(st.sample_time_s, 2.5);
}
