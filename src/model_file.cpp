#include "ctrkit/model_file.hpp"

#include <array>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "ctrkit/robot_json.hpp"

namespace ctrkit {
namespace {

constexpr char kMagic[8] = {'C', 'T', 'R', 'K', 'M', 'O', 'D', 'L'};
constexpr std::size_t kPrefix = 32;  // magic, version, flags, two lengths

template <class T>
T read_le(const std::string& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof v);  // the supported hosts are little-endian
  return v;
}

TipModelSpec spec_from_header(const json::Value& h) {
  TipModelSpec spec;
  for (const json::Value& a : h.at("angles", "header").array("angles"))
    spec.angle_orders.push_back(static_cast<int>(a.at("order", "angle").number("angle order")));
  for (const json::Value& t : h.at("translations", "header").array("translations")) {
    TranslationBasis b;
    const std::string& kind = t.at("basis", "translation").string("translation basis");
    if (kind == "fourier") {
      b.kind = TranslationBasis::Kind::kFourier;
      b.order = static_cast<int>(t.at("order", "translation").number("translation order"));
      b.wavelength = t.at("wavelength", "translation").number("wavelength");
      b.origin = t.at("origin", "translation").number("origin");
    } else if (kind == "spline") {
      b.kind = TranslationBasis::Kind::kSpline;
      for (const json::Value& piece : t.at("pieces", "translation").array("spline pieces")) {
        std::vector<double> nodes;
        for (const json::Value& x : piece.array("spline piece")) nodes.push_back(x.number("node"));
        b.pieces.push_back(std::move(nodes));
      }
    } else {
      throw json::JsonError("unknown translation basis '" + kind + "'");
    }
    spec.translations.push_back(std::move(b));
  }
  return spec;
}

}  // namespace

std::uint32_t crc32(const unsigned char* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

LoadedModel load_model_bytes(const std::string& b, const std::string& name) {
  auto fail = [&](const std::string& what) -> ModelFileError {
    return ModelFileError(name + ": " + what);
  };
  if (b.size() < kPrefix + 4 || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0)
    throw fail("not a ctrkit model file (no CTRKMODL signature)");
  const auto version = read_le<std::uint32_t>(b, 8);
  if (version != kModelFormatVersion)
    throw fail("model format version " + std::to_string(version) + " is not supported (this ctrkit reads version " +
               std::to_string(kModelFormatVersion) + ")");
  const auto hlen = read_le<std::uint64_t>(b, 16), plen = read_le<std::uint64_t>(b, 24);
  if (hlen > b.size() || plen > b.size() || kPrefix + hlen + plen + 4 != b.size())
    throw fail("truncated or damaged: the header says " + std::to_string(kPrefix + hlen + plen + 4) +
               " bytes, the file has " + std::to_string(b.size()));
  const auto stored = read_le<std::uint32_t>(b, b.size() - 4);
  const auto* bytes = reinterpret_cast<const unsigned char*>(b.data());
  if (crc32(bytes, b.size() - 4) != stored) throw fail("checksum mismatch: the file is corrupted");
  if (plen % 8 != 0) throw fail("payload is not a whole number of float64 values");
  try {
    json::Value header = json::parse(b.substr(kPrefix, hlen));
    if (header.at("format", "header").string("format") != "ctrkit-model")
      throw fail("header format is not 'ctrkit-model'");
    if (header.at("version", "header").number("version") != kModelFormatVersion)
      throw fail("header version does not match the file version");
    Robot robot(robot_description_from_json(header.at("robot", "header")));
    TipModelSpec spec = spec_from_header(header);
    const std::size_t values = plen / 8;
    const double count = header.at("coefficients", "header").at("count", "coefficients").number("count");
    if (count != static_cast<double>(values))
      throw fail("header lists " + std::to_string(static_cast<long long>(count)) + " coefficients, payload holds " +
                 std::to_string(values));
    if (values % kModelOutputs != 0) throw fail("payload is not a whole number of 6-output entries");
    std::vector<double> coef(values);
    std::memcpy(coef.data(), b.data() + kPrefix + hlen, values * sizeof(double));
    return LoadedModel{TipModel(std::move(robot), std::move(spec), std::move(coef)),
                       std::move(header)};
  } catch (const json::JsonError& e) {
    throw fail(std::string("bad header: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw fail(std::string("inconsistent model: ") + e.what());
  }
}

LoadedModel load_model_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelFileError(path + ": cannot open");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ModelFileError(path + ": read error");
  return load_model_bytes(bytes, path);
}

}  // namespace ctrkit
