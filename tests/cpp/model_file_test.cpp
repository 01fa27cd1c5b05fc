#include "ctrkit/model_file.hpp"
#include "ctrkit/crc32.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "comma_locale.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/robot_json.hpp"
#include "error_message.hpp"

using namespace ctrkit;

namespace {

// Two constant-curvature tubes, tube 2 translated relative to tube 1.
const char* kRobot = R"({"name": "t", "description": "", "poisson_ratio": 0.3, "ik_gamma": 0.0,
  "tubes": [{"name": "a", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.1, "curvature": 5.0, "EI": 1.0, "GJ": 0.7692307692307692}]},
            {"name": "b", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.15, "curvature": 8.0, "EI": 0.5, "GJ": 0.38}]}],
  "joints": {"rotations": [{"name": "theta1", "limits": ["-inf", "inf"]},
                           {"name": "theta2", "limits": ["-inf", "inf"]}],
             "translations": [{"name": "l2", "tubes": [2], "relative_to_tube1": true,
                               "limits": [-0.04, 0.0]}]}})";
const char* kBasis = R"("angles": [{"joint": "theta2", "order": 1}],
 "translations": [{"joint": "l2", "basis": "spline", "pieces": [[-0.04, -0.02, 0.0]]}],
 "coefficients": {"count": 108})";

// Three tubes, tubes 2 and 3 each on a carriage relative to tube 1: two free translations.
const char* kRobot3 = R"({"name": "t3", "description": "", "poisson_ratio": 0.3, "ik_gamma": 0.0,
  "tubes": [{"name": "a", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.1, "curvature": 5.0, "EI": 1.0, "GJ": 0.7}]},
            {"name": "b", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.15, "curvature": 8.0, "EI": 0.5, "GJ": 0.38}]},
            {"name": "c", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.2, "curvature": 9.0, "EI": 0.2, "GJ": 0.15}]}],
  "joints": {"rotations": [{"name": "theta1", "limits": ["-inf", "inf"]},
                           {"name": "theta2", "limits": ["-inf", "inf"]},
                           {"name": "theta3", "limits": ["-inf", "inf"]}],
             "translations": [{"name": "l2", "tubes": [2], "relative_to_tube1": true, "limits": [-0.04, 0.0]},
                              {"name": "l3", "tubes": [3], "relative_to_tube1": true, "limits": [-0.08, -0.04]}]}})";

// The hash the writer records ("none" for a robot the reader refuses: the loader must say why).
std::string robot_hash(const std::string& robot_json) {
  try {
    return robot_from_canonical_json(robot_json, "").hash;
  } catch (const RobotFileError&) {
    return "none";
  }
}

std::string header_for(const std::string& robot_json, const std::string& basis) {
  return R"({"format": "ctrkit-model", "version": 1, "robot": )" + robot_json + R"(, "robot_hash": ")" +
         robot_hash(robot_json) + "\",\n " + basis + "}";
}

const std::string& default_header() {
  static const std::string h = header_for(kRobot, kBasis);
  return h;
}

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}

// A model file as the Python writer lays it out (docs/model-format.md), with a valid CRC.
std::string file_bytes(const std::string& header, const std::vector<double>& coefficients, std::uint32_t version) {
  std::string payload;
  for (double c : coefficients) put(payload, c);
  std::string b("CTRKMODL", 8);
  put(b, version);
  put(b, std::uint32_t{0});
  put(b, static_cast<std::uint64_t>(header.size()));
  put(b, static_cast<std::uint64_t>(payload.size()));
  b += header + payload;
  put(b, crc32(reinterpret_cast<const unsigned char*>(b.data()), b.size()));
  return b;
}

// ... with `count` coefficients: small, and t_z = 1 (a usable model).
std::string model_bytes(const std::string& header, int count = 108, std::uint32_t version = 1) {
  std::vector<double> c;
  for (int k = 0; k < count; ++k) c.push_back(k % 6 == 5 ? 1.0 : 0.001 * k);
  return file_bytes(header, c, version);
}

// kRobot3 (l2, l3 relative to tube 1) in u = (l2, l2 - l3) about d0 = (0, -0.04), version 3.
std::string v3_header(const std::string& map) {
  return R"({"format": "ctrkit-model", "version": 3, "robot": )" + std::string(kRobot3) + R"(, "robot_hash": ")" +
         robot_hash(kRobot3) + R"(",
 "angles": [{"joint": "theta2", "order": 0}, {"joint": "theta3", "order": 0}],
 "translations": [{"joint": "l2", "basis": "linear", "pieces": [[-0.04, 0.0]]},
                  {"joint": "l2 - l3", "basis": "linear", "pieces": [[0.0, 0.02, 0.04]]}],
 "domain": [{"joint": "l2", "lower": -0.04, "upper": 0.0}, {"joint": "l2 - l3", "lower": 0.0, "upper": 0.04}],
 "coefficients": {"count": 36}, "translation_map": )" + map + "}";
}

const char* kGoodMap = R"({"matrix": [[1, 0], [1, -1]], "origin": [0, -0.04], "rigid": [false, false],
                            "inputs": ["l2", "l2 - l3"]})";

std::string error_of(const std::string& bytes) {
  return ctrkit::testing::message_of<ModelFileError>([&] { load_model_bytes(bytes, "m.ctrkmodel"); }, "");
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  if (at == std::string::npos) throw std::logic_error("test header lacks " + from);
  return s.replace(at, from.size(), to);
}

#define EXPECT_HAS(haystack, needle) EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

}  // namespace

TEST(ModelFile, Crc32MatchesZlib) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const unsigned char*>(s.data()), s.size()), 0xCBF43926u);
}

TEST(ModelFile, LoadsAValidFile) {
  const LoadedModel m = load_model_bytes(model_bytes(default_header()), "m");
  EXPECT_EQ(m.model.robot().num_tubes(), 2);
  EXPECT_EQ(m.model.angle_basis_size(), 3);
  EXPECT_EQ(m.model.num_blocks(), 6);
  EXPECT_EQ(m.header_json, default_header());
  EXPECT_EQ(m.robot.hash, robot_hash(kRobot));
  EXPECT_EQ(m.robot.description.tubes[1].sections[0].curvature, 8.0);
  TipModelEvaluator ev(m.model);
  const double q[3] = {0.1, 0.2, -0.01};
  double out[6];
  ev.joints(q, out, nullptr);
  EXPECT_TRUE(std::isfinite(out[0]));
  // Through a real file too.
  const std::string path = ::testing::TempDir() + "ctrkit_model_test.ctrkmodel";
  std::ofstream(path, std::ios::binary) << model_bytes(default_header());
  EXPECT_EQ(load_model_file(path).model.num_blocks(), 6);
}

TEST(ModelFile, EachDamageHasItsOwnError) {
  const std::string good = model_bytes(default_header());
  std::string bad = good;
  bad[0] = 'X';
  EXPECT_HAS(error_of(bad), "m.ctrkmodel: not a ctrkit model file");
  EXPECT_HAS(error_of(model_bytes(default_header(), 108, 4)),
             "model format version 4 is not supported (this ctrkit reads versions 1 to 3; a newer ctrkit wrote it");
  EXPECT_HAS(error_of(model_bytes(default_header(), 108, 0)), "model format version 0 is not supported");
  EXPECT_HAS(error_of(model_bytes(default_header(), 108, 2)), "header version does not match the file version");
  EXPECT_HAS(error_of(good.substr(0, good.size() - 100)), "truncated");
  EXPECT_HAS(error_of(good + "x"), "truncated or damaged");
  EXPECT_HAS(error_of(good.substr(0, 20)), "not a ctrkit model file");
  bad = good;
  bad[good.size() / 2] ^= 0x10;
  EXPECT_HAS(error_of(bad), "checksum mismatch");
  EXPECT_HAS(error_of(model_bytes(std::string(default_header()).replace(1, 0, " \"x\": ,"))), "bad header");
  EXPECT_HAS(error_of(model_bytes(replaced(default_header(), "\"count\": 108", "\"count\": 107"))),
             "header lists 107 coefficients");
  // A changed robot no longer matches its recorded hash.
  EXPECT_HAS(error_of(model_bytes(replaced(default_header(), "\"curvature\": 8.0", "\"curvature\": 8.5"))),
             "the embedded robot does not match its recorded hash");
  const std::string negative = replaced(kRobot, "\"length\": 0.1", "\"length\": -1.0");
  EXPECT_HAS(error_of(model_bytes(header_for(negative, kBasis))), "inconsistent model: tube 1, section 1: length");
  EXPECT_HAS(error_of(model_bytes(default_header(), 102)), "header lists 108 coefficients, payload holds 102");
  // Order 2 needs 5 x 6 x 6 values.
  EXPECT_HAS(error_of(model_bytes(replaced(default_header(), "\"order\": 1", "\"order\": 2"))),
             "inconsistent model: model needs");
  EXPECT_HAS(error_of(model_bytes(default_header()).replace(32, 8, "{\"a\": 1,")), "checksum");
  try {
    load_model_file("/nonexistent/x.ctrkmodel");
    FAIL();
  } catch (const ModelFileError& e) {
    EXPECT_HAS(e.what(), "/nonexistent/x.ctrkmodel: cannot read: No such file");
  }
}

// Every file error is the core's input error, and names the file once: a refusal from
// inside the loader's checks is not wrapped again as an "inconsistent model".
TEST(ModelFile, ErrorsAreInputErrorsNamingTheFileOnce) {
  try {
    load_model_bytes(model_bytes(default_header(), 102), "m.ctrkmodel");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "m.ctrkmodel: header lists 108 coefficients, payload holds 102");
  }
  EXPECT_THROW(load_robot_file("/nonexistent/robot.yaml"), InputError);
}

// Random damage to a valid file never crashes the loader, and is always caught:
// a file is accepted exactly when it is byte for byte the good one (every
// byte is under the CRC-32 or the sizes), with an error naming the source.
TEST(ModelFile, FuzzDamagedFiles) {
  const std::string good = model_bytes(default_header());
  unsigned state = 99;
  int refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string b = good;
    state = state * 1103515245u + 12345u;
    const int flips = 1 + static_cast<int>(state % 4);
    for (int f = 0; f < flips; ++f) {
      state = state * 1103515245u + 12345u;
      b[(state >> 8) % b.size()] = static_cast<char>(state >> 24);
    }
    if (trial % 3 == 0) b.resize((state >> 4) % b.size());
    try {
      load_model_bytes(b, "fuzz");
      EXPECT_EQ(b, good) << "trial " << trial << ": a damaged file was accepted";
    } catch (const ModelFileError& e) {
      ++refused;
      EXPECT_NE(b, good) << "trial " << trial << ": the good file was refused: " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("fuzz: ", 0), 0u) << e.what();
    }
  }
  EXPECT_GT(refused, 2900);
}

// Defect: 65536 x 65536 spline blocks wrapped to 0 in int, so a model with no
// coefficients passed the size check and eval read far outside the payload.
TEST(ModelFileHardening, BlockCountOverflowIsRefused) {
  std::string nodes;
  for (int k = 0; k < 32768; ++k) nodes += (k ? "," : "") + std::to_string(-0.04 + 0.04 * k / 32767.0);
  const std::string basis = R"("angles": [{"joint": "theta2", "order": 0}, {"joint": "theta3", "order": 0}],
    "translations": [{"joint": "l2", "basis": "spline", "pieces": [[)" + nodes + R"(]]},
                     {"joint": "l3", "basis": "spline", "pieces": [[)" + nodes + R"(]]}],
    "coefficients": {"count": 0})";
  const std::string message = error_of(model_bytes(header_for(kRobot3, basis), 0));
  EXPECT_HAS(message, "inconsistent model: the model would have more than 268435456 coefficients");
}

// Defect: angle orders were static_cast<int> of JSON doubles: 2.7 became 2 and
// 1e300 was undefined behaviour.
TEST(ModelFileHardening, IntegerFieldsMustBeIntegersInRange) {
  const std::string h = default_header();
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": 1.0"))),
             "bad header: angles[1].order: must be an integer in [0, 64], got 1.0");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": 2.7"))), "got 2.7");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": 1e300"))), "angles[1].order");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": -1"))), "angles[1].order");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": 4294967297"))), "angles[1].order");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"order\": 1", "\"order\": \"1\""))), "angles[1].order");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"count\": 108", "\"count\": 108.5"))), "coefficients.count");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"count\": 108", "\"count\": 18446744073709551724"))),
             "coefficients.count");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"count\": 108", "\"count\": -108"))), "coefficients.count");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"version\": 1", "\"version\": 1.5"))), "version");
  // The tube numbers of the embedded robot (the hash is computed before the change
  // would be noticed, so it is the integer check that speaks).
  const std::string robot = replaced(kRobot, "\"tubes\": [2]", "\"tubes\": [2.5]");
  EXPECT_HAS(error_of(model_bytes(R"({"format": "ctrkit-model", "version": 1, "robot": )" + robot +
                                  R"(, "robot_hash": "x", )" + kBasis + "}")),
             "bad header: robot.joints.translations[1].tubes[1]: must be an integer in [1, 8], got 2.5");
  // A Fourier translation order like an angle order.
  const std::string fourier = R"("angles": [{"joint": "theta2", "order": 1}],
   "translations": [{"joint": "l2", "basis": "fourier", "order": 1.5, "wavelength": 0.08, "origin": -0.04}],
   "coefficients": {"count": 54})";
  EXPECT_HAS(error_of(model_bytes(header_for(kRobot, fourier), 54)), "translations[1].order: must be an integer");
}

// Defect: sizes that do not match the payload or the robot.
TEST(ModelFileHardening, SizesMustMatchTheRobotAndThePayload) {
  const std::string h = default_header();
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"count\": 108", "\"count\": 108, \"blocks\": 7"))),
             "header lists 7 blocks, the basis has 6");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"count\": 108", "\"count\": 108, \"angle_basis_size\": 5"))),
             "angle basis of 5 functions");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "{\"joint\": \"theta2\", \"order\": 1}",
                                           "{\"joint\": \"theta2\", \"order\": 1}, {\"joint\": \"theta3\", \"order\": 1}"))),
             "angles: lists 2 angles, the robot has 1");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"joint\": \"l2\"", "\"joint\": \"l9\""))),
             "translations[1]: is for joint 'l9', the robot's is 'l2'");
  EXPECT_HAS(error_of(model_bytes(replaced(h, "\"spline\"", "\"wavelet\""))), "unknown translation basis 'wavelet'");
  // An angle basis too large for the evaluator's scratch memory: 129^3 functions.
  const std::string big = R"("angles": [{"joint": "theta2", "order": 64}, {"joint": "theta3", "order": 64}],
    "translations": [{"joint": "l2", "basis": "fourier", "order": 64, "wavelength": 1, "origin": 0},
                     {"joint": "l3", "basis": "fourier", "order": 64, "wavelength": 1, "origin": 0}],
    "coefficients": {"count": 0})";
  EXPECT_HAS(error_of(model_bytes(header_for(kRobot3, big), 0)), "inconsistent model: the model would have more than");
}

TEST(ModelFileHardening, HostileHeadersAreRefused) {
  EXPECT_HAS(error_of(model_bytes(std::string(100000, '[') + std::string(100000, ']'))),
             "bad header: nested deeper than 64 levels");
  EXPECT_HAS(error_of(model_bytes("[1, 2]")), "bad header: must be a JSON object");
  EXPECT_HAS(error_of(model_bytes(replaced(default_header(), "\"length\": 0.1", "\"length\": 1e400"))), "bad header");
  EXPECT_HAS(error_of(model_bytes(replaced(default_header(), "\"length\": 0.1", "\"length\": NaN"))), "bad header");
  std::string header_bomb = default_header();
  header_bomb.insert(1, "\"pad\": \"" + std::string(std::size_t{17} << 20, 'x') + "\", ");
  EXPECT_HAS(error_of(model_bytes(header_bomb)), "the header is 17826");
}

TEST(ModelFileHardening, OnlyRegularFilesAreRead) {
  EXPECT_HAS([] {
    try {
      load_model_file("/dev/zero");
    } catch (const ModelFileError& e) {
      return std::string(e.what());
    }
    return std::string();
  }(), "/dev/zero: cannot read: a character device, not a regular file");
  const std::string fifo = ::testing::TempDir() + "ctrkit_model_fifo_" + std::to_string(::getpid());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string message;
  try {
    load_model_file(fifo);  // would block forever waiting for a writer
  } catch (const ModelFileError& e) {
    message = e.what();
  }
  ::unlink(fifo.c_str());
  EXPECT_HAS(message, "a FIFO, not a regular file");
  try {
    load_model_file(::testing::TempDir());
    FAIL();
  } catch (const ModelFileError& e) {
    EXPECT_HAS(e.what(), "a directory");
  }
}

// Defect 11: with a comma locale the old reader's strtod read "0.1234" as 0.
TEST(ModelFileLocale, NumbersDoNotDependOnTheLocale) {
  const std::string bytes =
      model_bytes(header_for(replaced(kRobot, "\"length\": 0.1,", "\"length\": 0.1234,"), kBasis));
  const LoadedModel reference = load_model_bytes(bytes, "m");
  ctrkit::testing::CommaLocale comma;
  if (!comma.active()) GTEST_SKIP() << comma.reason();
  ASSERT_TRUE(ctrkit::testing::CommaLocale::decimal_comma());
  const LoadedModel m = load_model_bytes(bytes, "m");
  EXPECT_EQ(m.model.robot().tube(0).sections[0].length, 0.1234);
  EXPECT_EQ(m.model.robot().tube(0).sections[0].length, reference.model.robot().tube(0).sections[0].length);
  EXPECT_EQ(m.model.spec().translations[0].pieces, reference.model.spec().translations[0].pieces);
  EXPECT_EQ(m.robot.canonical_json, reference.robot.canonical_json);
}

namespace {

// Damage that keeps the checksum valid: the header text is changed token by
// token, then the lengths and the CRC are recomputed, so the header checks (not
// the checksum) meet every input. Returns the bytes of the damaged file.
class Damage {
 public:
  explicit Damage(unsigned seed) : rng_(seed) {}

  std::string operator()(const std::string& header, int count) {
    std::string h = header;
    int payload = count;
    const int edits = 1 + pick(4);
    for (int e = 0; e < edits; ++e) {
      switch (pick(7)) {
        case 0: h = replace_number(h); break;
        case 1: h = replace_number(h); break;
        case 2:  // one byte anywhere
          if (!h.empty()) h[pick(static_cast<int>(h.size()))] = static_cast<char>(pick(256));
          break;
        case 3: {  // cut a span out
          if (h.size() < 2) break;
          const size_t a = pick(static_cast<int>(h.size())), len = 1 + pick(12);
          h.erase(a, len);
          break;
        }
        case 4: {  // duplicate a span (more array items, repeated keys)
          if (h.size() < 2) break;
          const size_t a = pick(static_cast<int>(h.size())), len = 1 + pick(40);
          h.insert(a, h.substr(a, len));
          break;
        }
        case 5:  // another payload size, with the count to match or not
          payload = std::max(0, count + (pick(3) - 1) * 6 * (1 + pick(20)));
          if (pick(2)) h = set_count(h, payload);
          break;
        case 6: h = replace_keyword(h); break;
      }
    }
    return model_bytes(h, payload);
  }

 private:
  int pick(int n) { return static_cast<int>(rng_() % static_cast<unsigned>(n)); }

  std::string replace_number(const std::string& h) {
    static const char* values[] = {"0", "-1", "1", "2.7", "1.0", "64", "65", "65536", "4294967296",
                                   "9223372036854775807", "18446744073709551616", "1e308", "-1e308", "1e-320",
                                   "1e400", "-0.0", "3", "100000", "0.5", "\"inf\"", "null", "[]", "{}", "true"};
    std::vector<size_t> starts;
    for (size_t i = 0; i < h.size(); ++i)
      if ((std::isdigit(static_cast<unsigned char>(h[i])) || h[i] == '-') &&
          (i == 0 || !(std::isalnum(static_cast<unsigned char>(h[i - 1])) || h[i - 1] == '.' || h[i - 1] == '-')))
        starts.push_back(i);
    if (starts.empty()) return h;
    const size_t a = starts[pick(static_cast<int>(starts.size()))];
    size_t b = a + 1;
    while (b < h.size() && (std::isalnum(static_cast<unsigned char>(h[b])) || h[b] == '.' || h[b] == '-' || h[b] == '+'))
      ++b;
    std::string out = h;
    return out.replace(a, b - a, values[pick(sizeof values / sizeof *values)]);
  }

  std::string replace_keyword(const std::string& h) {
    static const char* words[] = {"\"spline\"", "\"fourier\"", "\"order\"", "\"pieces\"", "\"count\"",
                                  "\"angles\"", "\"translations\"", "\"tubes\"", "\"joint\"", "\"robot_hash\""};
    const std::string from = words[pick(sizeof words / sizeof *words)];
    const std::string to = words[pick(sizeof words / sizeof *words)];
    const size_t at = h.find(from);
    if (at == std::string::npos) return h;
    std::string out = h;
    return out.replace(at, from.size(), to);
  }

  static std::string set_count(const std::string& h, int count) {
    const size_t at = h.find("\"count\": ");
    if (at == std::string::npos) return h;
    size_t end = at + 9;
    while (end < h.size() && std::isdigit(static_cast<unsigned char>(h[end]))) ++end;
    std::string out = h;
    return out.replace(at + 9, end - at - 9, std::to_string(count));
  }

  std::mt19937 rng_;
};

}  // namespace

// Randomized damage with valid checksums: the loader either refuses with a
// ModelFileError or gives a model that evaluates and solves without crashing.
TEST(ModelFileFuzz, DamagedHeadersWithValidChecksums) {
  const std::string fourier = R"("angles": [{"joint": "theta2", "order": 1}],
   "translations": [{"joint": "l2", "basis": "fourier", "order": 1, "wavelength": 0.08, "origin": -0.04}],
   "coefficients": {"count": 54, "blocks": 3, "angle_basis_size": 3})";
  const std::vector<std::pair<std::string, int>> seeds = {{default_header(), 108}, {header_for(kRobot, fourier), 54}};
  Damage damage(2024);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-10, 10), offset(-0.2, 0.2);
  std::map<std::string, int> outcomes;
  const int trials = 20000;
  int loaded = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const auto& [header, count] = seeds[static_cast<size_t>(trial) % seeds.size()];
    const std::string bytes = damage(header, count);
    try {
      const LoadedModel m = load_model_bytes(bytes, "fuzz");
      ++loaded;
      TipModelEvaluator ev(m.model);
      const int nj = m.model.robot().num_joints();
      std::vector<double> q(static_cast<size_t>(nj)), jac(static_cast<size_t>(6 * nj));
      double out[6];
      for (int k = 0; k < 3; ++k) {
        for (int j = 0; j < nj; ++j) q[static_cast<size_t>(j)] = j < m.model.robot().num_tubes() ? angle(rng) : offset(rng);
        ev.joints(q.data(), out, jac.data());
      }
      InverseKinematics ik(m.model);
      ik.solve(Vec3(0.01, 0.0, 0.1), Vec3(0.0, 0.0, 1.0), q.data());
      ++outcomes["loaded, evaluated and solved"];
    } catch (const ModelFileError& e) {
      // The kind of refusal: the message up to its first colon, numbers as N.
      std::string what = std::string(e.what()).substr(6), kind;  // without "fuzz: "
      what = what.substr(0, what.find(':'));
      for (size_t i = 0; i < what.size(); ++i)
        if (!std::isdigit(static_cast<unsigned char>(what[i])))
          kind += what[i];
        else if (kind.empty() || kind.back() != 'N')
          kind += 'N';
      ++outcomes[kind];
    }
  }
  EXPECT_GT(loaded, 0);
  EXPECT_GT(outcomes.size(), 5u);  // the damage reached many different checks
  std::string summary;
  for (const auto& [what, n] : outcomes) summary += "  " + std::to_string(n) + "  " + what + "\n";
  std::printf("%d damaged files with valid checksums:\n%s", trials, summary.c_str());
}

TEST(ModelFile, VersionTwoCarriesTheLinearBasisAndTheDomain) {
  auto v2 = [](const std::string& rest) {
    return R"({"format": "ctrkit-model", "version": 2, "robot": )" + std::string(kRobot) + R"(, "robot_hash": ")" +
           robot_hash(kRobot) + "\",\n " + rest + "}";
  };
  const std::string linear = R"("angles": [{"joint": "theta2", "order": 1}],
 "translations": [{"joint": "l2", "basis": "linear", "pieces": [[-0.04, -0.02, 0.0]]}],
 "coefficients": {"count": 54})";
  const std::string domain = R"(, "domain": [{"joint": "l2", "lower": -0.03, "upper": -0.01}])";
  LoadedModel m = load_model_bytes(model_bytes(v2(linear + domain), 54, 2), "m.ctrkmodel");
  EXPECT_EQ(m.model.num_blocks(), 3);
  EXPECT_EQ(m.model.domain_lower(), std::vector<double>{-0.03});
  EXPECT_EQ(m.model.domain_upper(), std::vector<double>{-0.01});
  const double inside[3] = {0.1, 0.2, -0.02}, outside[3] = {0.1, 0.2, -0.035};
  EXPECT_TRUE(m.model.in_domain(inside));
  EXPECT_FALSE(m.model.in_domain(outside));
  // Version 2 needs the domain; version 1 has no linear basis; the domain names the joints.
  EXPECT_HAS(error_of(model_bytes(v2(linear), 54, 2)), "bad header: header: missing key 'domain'");
  EXPECT_HAS(error_of(model_bytes(header_for(kRobot, linear), 54, 1)),
             "the linear basis needs model format version 2, the file says 1");
  EXPECT_HAS(error_of(model_bytes(v2(linear + R"(, "domain": [{"joint": "l3", "lower": 0, "upper": 1}])"), 54, 2)),
             "is for joint 'l3', the robot's is 'l2'");
  EXPECT_HAS(error_of(model_bytes(v2(linear + R"(, "domain": [{"joint": "l2", "lower": 0, "upper": -1}])"), 54, 2)),
             "lower bound above the upper bound");
  // A version 1 file still loads; its domain is its nodes' range.
  LoadedModel old = load_model_bytes(model_bytes(default_header()), "m.ctrkmodel");
  EXPECT_EQ(old.model.domain_lower(), std::vector<double>{-0.04});
  EXPECT_EQ(old.model.domain_upper(), std::vector<double>{0.0});
}

TEST(ModelFile, VersionThreeCarriesTheTranslationMap) {
  auto v3 = v3_header;
  const std::string good = kGoodMap;
  LoadedModel m = load_model_bytes(model_bytes(v3(good), 36, 3), "m.ctrkmodel");
  EXPECT_TRUE(m.model.mapped());
  EXPECT_EQ(m.model.translation_matrix(), (std::vector<double>{1, 0, 1, -1}));
  EXPECT_EQ(m.model.translation_origin(), (std::vector<double>{0, -0.04}));
  const double q[5] = {0, 0, 0, -0.01, -0.07};  // u = (-0.01, -0.01 - (-0.07 + 0.04)) = (-0.01, 0.02)
  double u[2];
  m.model.inputs(q, u);
  EXPECT_NEAR(u[0], -0.01, 1e-15);
  EXPECT_NEAR(u[1], 0.02, 1e-15);
  EXPECT_TRUE(m.model.in_domain(q));
  const double outside[5] = {0, 0, 0, -0.01, -0.03};  // u2 = -0.02 (and l3 beyond its limits)
  EXPECT_FALSE(m.model.in_domain(outside));
  // Each malformed part is refused naming its field: (text in the good header, its
  // replacement, what the error must say).
  const struct {
    const char* from;
    const char* to;
    const char* says;
  } bad[] = {
      {"[[1, 0], [1, -1]]", "[[1, 0]]", "bad header: translation_map.matrix: has 1 rows, the robot has 2 free translations"},
      {"[[1, 0], [1, -1]]", "[[1, 0], [1]]", "bad header: translation_map.matrix[2]: has 1 values"},
      {"[[1, 0], [1, -1]]", "[[1, 0], [2, 0]]", "bad header: translation_map: the matrix is singular"},
      {"[[1, 0], [1, -1]]", "[[1, 0], [\"x\", 0]]", "bad header: translation_map.matrix[2]"},
      {"[0, -0.04]", "[0]", "bad header: translation_map.origin: has 1 values"},
      {"[false, false]", "[false, 1]", "bad header: translation_map.rigid"},
      {R"(, "rigid": [false, false])", "", "bad header: translation_map: missing key 'rigid'"},
      {R"("l2 - l3"])", R"("l3"])", "bad header: translations[2]: is for input 'l2 - l3', the translation map's is 'l3'"},
  };
  for (const auto& b : bad) EXPECT_HAS(error_of(model_bytes(v3(replaced(good, b.from, b.to)), 36, 3)), b.says) << b.to;
  // Version 3 needs the map; version 2 cannot carry one (an older reader would ignore it).
  const std::string no_map = replaced(v3(good), R"(, "translation_map": )" + good, "");
  EXPECT_HAS(error_of(model_bytes(no_map, 36, 3)), "bad header: header: missing key 'translation_map'");
  const std::string as_v2 = replaced(v3(good), R"("version": 3)", R"("version": 2)");
  EXPECT_HAS(error_of(model_bytes(as_v2, 36, 2)),
             "bad header: translation_map: needs model format version 3, the file says 2");
}

// Defect: a model that can only give NaN (or no direction) loaded, and eval printed
// [null, null, null] with exit 0. The loader evaluates every model on its domain's
// corners and centre and refuses such a file, naming why.
TEST(ModelFile, AModelThatCanOnlyGiveNaNIsRefused) {
  std::vector<double> huge(108, 1e308), zero(108, 0.0);
  EXPECT_HAS(error_of(file_bytes(default_header(), huge, 1)),
             "m.ctrkmodel: unusable model: it evaluates to a non-finite tip or Jacobian at its domain's point "
             "u = (-0.04) m");
  EXPECT_HAS(error_of(file_bytes(default_header(), zero, 1)),
             "m.ctrkmodel: unusable model: its tangent at its domain's point u = (-0.04) m has length 0, not 1");
  const std::string big_matrix = replaced(kGoodMap, "[[1, 0], [1, -1]]", "[[1e308, 0], [0, 1e308]]");
  EXPECT_HAS(error_of(model_bytes(v3_header(big_matrix), 36, 3)), "unusable model: it evaluates to a non-finite");
  const std::string big_origin = replaced(kGoodMap, "[0, -0.04]", "[1e308, -0.04]");
  EXPECT_HAS(error_of(model_bytes(v3_header(big_origin), 36, 3)),
             "unusable model: its domain's point u = (-0.04, 0) m is at a translation of 1e+308 m, beyond any robot");
  EXPECT_NO_THROW(load_model_bytes(model_bytes(v3_header(kGoodMap), 36, 3), "m.ctrkmodel"));
}

TEST(ModelFile, ATranslationBasisReadsAsAFileEntryWithItsChecks) {
  const TranslationBasis f =
      translation_basis_from_json(R"({"basis": "fourier", "order": 3, "wavelength": 0.2, "origin": -0.1, "joint": "l2"})");
  EXPECT_EQ(f.kind, TranslationBasis::Kind::kFourier);
  EXPECT_EQ(f.order, 3);
  EXPECT_EQ(f.wavelength, 0.2);
  EXPECT_EQ(f.origin, -0.1);
  const TranslationBasis s = translation_basis_from_json(R"({"basis": "spline", "pieces": [[-0.1, -0.05, 0.0]]})");
  EXPECT_EQ(s.kind, TranslationBasis::Kind::kSpline);
  ASSERT_EQ(s.pieces.size(), 1u);
  EXPECT_EQ(s.pieces[0], (std::vector<double>{-0.1, -0.05, 0.0}));
  auto message = [](const std::string& json) {
    return ctrkit::testing::message_of<InputError>([&] { translation_basis_from_json(json); });
  };
  EXPECT_HAS(message(R"({"basis": "fourier", "order": 2.5, "wavelength": 0.2, "origin": 0})"), "translation basis.order");
  EXPECT_HAS(message(R"({"basis": "fourier", "order": 1000, "wavelength": 0.2, "origin": 0})"), "order");
  EXPECT_HAS(message(R"({"basis": "cubic"})"), "unknown translation basis 'cubic'");
  EXPECT_HAS(message(R"({"basis": "spline", "pieces": [[0, "x"]]})"), "pieces[1]");
  EXPECT_HAS(message("[1, 2]"), "must be a JSON object");
  EXPECT_HAS(message("{"), "translation basis");  // not JSON at all: still named
}
