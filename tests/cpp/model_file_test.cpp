#include "ctrkit/model_file.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

using namespace ctrkit;

namespace {

const char* kHeader = R"({"format": "ctrkit-model", "version": 1,
 "robot": {"name": "t", "description": "", "poisson_ratio": 0.3, "ik_gamma": 0.0,
  "tubes": [{"name": "a", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.1, "curvature": 5.0, "EI": 1.0, "GJ": 0.7692307692307692}]},
            {"name": "b", "outer_diameter": 0.0, "inner_diameter": 0.0,
             "sections": [{"length": 0.15, "curvature": 8.0, "EI": 0.5, "GJ": 0.38}]}],
  "joints": {"rotations": [{"name": "theta1", "limits": ["-inf", "inf"]},
                           {"name": "theta2", "limits": ["-inf", "inf"]}],
             "translations": [{"name": "l2", "tubes": [2], "relative_to_tube1": true,
                               "limits": [-0.04, 0.0]}]}},
 "angles": [{"joint": "theta2", "order": 1}],
 "translations": [{"joint": "l2", "basis": "spline", "pieces": [[-0.04, -0.02, 0.0]]}],
 "coefficients": {"count": 108}})";

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}

// A model file as the Python writer lays it out (docs/model-format.md).
std::string model_bytes(const std::string& header, int count = 108, std::uint32_t version = 1) {
  std::string payload;
  for (int k = 0; k < count; ++k) put(payload, k % 6 == 5 ? 1.0 : 0.001 * k);
  std::string b("CTRKMODL", 8);
  put(b, version);
  put(b, std::uint32_t{0});
  put(b, static_cast<std::uint64_t>(header.size()));
  put(b, static_cast<std::uint64_t>(payload.size()));
  b += header + payload;
  put(b, crc32(reinterpret_cast<const unsigned char*>(b.data()), b.size()));
  return b;
}

std::string error_of(const std::string& bytes) {
  try {
    load_model_bytes(bytes, "m.ctrkmodel");
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ModelFile, Crc32MatchesZlib) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const unsigned char*>(s.data()), s.size()), 0xCBF43926u);
}

TEST(ModelFile, LoadsAValidFile) {
  const LoadedModel m = load_model_bytes(model_bytes(kHeader), "m");
  EXPECT_EQ(m.model.robot().num_tubes(), 2);
  EXPECT_EQ(m.model.angle_basis_size(), 3);
  EXPECT_EQ(m.model.num_blocks(), 6);
  EXPECT_EQ(m.header.at("format", "h").string("f"), "ctrkit-model");
  TipModelEvaluator ev(m.model);
  const double q[3] = {0.1, 0.2, -0.01};
  double out[6];
  ev.joints(q, out, nullptr);
  EXPECT_TRUE(std::isfinite(out[0]));
  // Through a real file too.
  const std::string path = ::testing::TempDir() + "ctrkit_model_test.ctrkmodel";
  std::ofstream(path, std::ios::binary) << model_bytes(kHeader);
  EXPECT_EQ(load_model_file(path).model.num_blocks(), 6);
}

TEST(ModelFile, EachDamageHasItsOwnError) {
  const std::string good = model_bytes(kHeader);
  std::string bad = good;
  bad[0] = 'X';
  EXPECT_NE(error_of(bad).find("m.ctrkmodel: not a ctrkit model file"), std::string::npos);
  EXPECT_NE(error_of(model_bytes(kHeader, 108, 2)).find("model format version 2 is not supported"),
            std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.size() - 100)).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(good + "x").find("truncated or damaged"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, 20)).find("not a ctrkit model file"), std::string::npos);
  bad = good;
  bad[good.size() / 2] ^= 0x10;
  EXPECT_NE(error_of(bad).find("checksum mismatch"), std::string::npos);
  EXPECT_NE(error_of(model_bytes(std::string(kHeader).replace(1, 0, " \"x\": ,"))).find("bad header"),
            std::string::npos);
  std::string header = kHeader;
  header.replace(header.find("\"count\": 108"), 12, "\"count\": 107");
  EXPECT_NE(error_of(model_bytes(header)).find("header lists 107 coefficients"), std::string::npos);
  header = kHeader;
  header.replace(header.find("\"length\": 0.1"), 13, "\"length\": -1.0");
  EXPECT_NE(error_of(model_bytes(header)).find("inconsistent model: tube 1, section 1: length"),
            std::string::npos);
  EXPECT_NE(error_of(model_bytes(kHeader, 102)).find("header lists 108 coefficients, payload holds 102"),
            std::string::npos);
  header = kHeader;
  header.replace(header.find("\"order\": 1"), 10, "\"order\": 2");  // needs 5 x 6 x 6 values
  EXPECT_NE(error_of(model_bytes(header)).find("inconsistent model: model needs"), std::string::npos);
  EXPECT_NE(std::string(error_of(model_bytes(kHeader).replace(32, 8, "{\"a\": 1,"))).find("checksum"),
            std::string::npos);
  try {
    load_model_file("/nonexistent/x.ctrkmodel");
    FAIL();
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

// Random damage to a valid file never crashes the loader, and is always caught:
// a file is accepted exactly when it is byte for byte the good one (every
// byte is under the CRC-32 or the sizes), with an error naming the source.
TEST(ModelFile, FuzzDamagedFiles) {
  const std::string good = model_bytes(kHeader);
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
