#include "ctrkit/model_file.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include <Eigen/LU>

#include "ctrkit/crc32.hpp"
#include "file_input.hpp"
#include "json_input.hpp"
#include "number_text.hpp"
#include "robot_json_detail.hpp"

namespace ctrkit {
namespace {

using detail::ReaderError;
using detail::Json;
using detail::JsonReader;

constexpr char kMagic[8] = {'C', 'T', 'R', 'K', 'M', 'O', 'D', 'L'};
constexpr std::size_t kPrefix = 32;  // magic, version, flags, two lengths
constexpr std::uint64_t kMaxPayloadBytes = static_cast<std::uint64_t>(kMaxModelCoefficients) * 8;
constexpr int kMaxOrder = 64;

template <class T>
T read_le(const std::string& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof v);  // the supported hosts are little-endian
  return v;
}

std::string item(const char* list, size_t i) { return std::string(list) + "[" + std::to_string(i + 1) + "]"; }

// One translation basis as a header entry gives it (`w` names the entry in errors).
TranslationBasis basis_from_json(const Json& t, const std::string& w, std::int64_t version) {
  TranslationBasis b;
  const std::string kind = JsonReader::string(JsonReader::member(t, "basis", w), w + ".basis");
  if (kind == "fourier") {
    b.kind = TranslationBasis::Kind::kFourier;
    b.order = static_cast<int>(JsonReader::integer(JsonReader::member(t, "order", w), w + ".order", 0, kMaxOrder));
    b.wavelength = JsonReader::number(JsonReader::member(t, "wavelength", w), w + ".wavelength");
    b.origin = JsonReader::number(JsonReader::member(t, "origin", w), w + ".origin");
  } else if (kind == "spline" || kind == "linear") {
    if (kind == "linear" && version < 2)
      JsonReader::fail(w + ".basis", "the linear basis needs model format version 2, the file says " +
                                         std::to_string(version));
    b.kind = kind == "linear" ? TranslationBasis::Kind::kLinear : TranslationBasis::Kind::kSpline;
    const Json& pieces = JsonReader::array(JsonReader::member(t, "pieces", w), w + ".pieces");
    for (size_t p = 0; p < pieces.size(); ++p) {
      const std::string wp = w + ".pieces[" + std::to_string(p + 1) + "]";
      std::vector<double> nodes;
      for (const Json& x : JsonReader::array(pieces[p], wp)) nodes.push_back(JsonReader::number(x, wp));
      b.pieces.push_back(std::move(nodes));
    }
  } else {
    JsonReader::fail(w + ".basis", "unknown translation basis '" + kind + "' (fourier, spline or linear)");
  }
  return b;
}

// The basis as the header gives it; every integer is checked as an integer in
// range (a double cast to int is undefined beyond int's range, and 2.7 is no order).
TipModelSpec spec_from_header(const Json& h, const Robot& robot, std::int64_t version) {
  TipModelSpec spec;
  const Json& angles = JsonReader::array(JsonReader::member(h, "angles", "header"), "angles");
  if (angles.size() != static_cast<size_t>(robot.num_tubes() - 1))
    JsonReader::fail("angles", "lists " + std::to_string(angles.size()) + " angles, the robot has " +
                                   std::to_string(robot.num_tubes() - 1));
  for (size_t i = 0; i < angles.size(); ++i) {
    const std::string w = item("angles", i);
    const std::string joint = JsonReader::string(JsonReader::member(angles[i], "joint", w), w + ".joint");
    if (joint != robot.joint_name(static_cast<int>(i) + 1))
      JsonReader::fail(w, "is for joint '" + joint + "', the robot's is '" + robot.joint_name(static_cast<int>(i) + 1) + "'");
    spec.angle_orders.push_back(
        static_cast<int>(JsonReader::integer(JsonReader::member(angles[i], "order", w), w + ".order", 0, kMaxOrder)));
  }
  const auto& free = robot.free_translations();
  const size_t nt = free.size();
  // Version 3: the translation map u = A (d - d0) (docs/model-format.md); the
  // bases and the domain are then over u, each input named by its label.
  std::vector<std::string> labels;
  for (size_t k = 0; k < nt; ++k) labels.push_back(robot.joint_name(robot.num_tubes() + free[k]));
  if (version < 3 && JsonReader::find(h, "translation_map") != nullptr)
    JsonReader::fail("translation_map", "needs model format version 3, the file says " + std::to_string(version));
  if (version >= 3) {
    const Json& map = JsonReader::member(h, "translation_map", "header");
    JsonReader::require_keys(map, {"matrix", "origin", "rigid", "inputs"}, {}, "translation_map");
    const Json& rows = JsonReader::array(JsonReader::member(map, "matrix", "translation_map"), "translation_map.matrix");
    if (rows.size() != nt)
      JsonReader::fail("translation_map.matrix", "has " + std::to_string(rows.size()) + " rows, the robot has " +
                                                     std::to_string(nt) + " free translations");
    for (size_t r = 0; r < nt; ++r) {
      const std::string w = "translation_map.matrix[" + std::to_string(r + 1) + "]";
      const Json& row = JsonReader::array(rows[r], w);
      if (row.size() != nt)
        JsonReader::fail(w, "has " + std::to_string(row.size()) + " values, the robot has " + std::to_string(nt) +
                                " free translations");
      for (const Json& v : row) spec.translation_matrix.push_back(JsonReader::number(v, w));
    }
    const Json& origin = JsonReader::array(JsonReader::member(map, "origin", "translation_map"), "translation_map.origin");
    if (origin.size() != nt)
      JsonReader::fail("translation_map.origin", "has " + std::to_string(origin.size()) + " values, the robot has " +
                                                     std::to_string(nt) + " free translations");
    for (const Json& v : origin) spec.translation_origin.push_back(JsonReader::number(v, "translation_map.origin"));
    const Json& rigid = JsonReader::array(JsonReader::member(map, "rigid", "translation_map"), "translation_map.rigid");
    if (rigid.size() != nt)
      JsonReader::fail("translation_map.rigid", "has " + std::to_string(rigid.size()) + " flags, the robot has " +
                                                    std::to_string(nt) + " free translations");
    for (const Json& v : rigid) spec.translation_rigid.push_back(JsonReader::boolean(v, "translation_map.rigid") ? 1 : 0);
    const Json& inputs = JsonReader::array(JsonReader::member(map, "inputs", "translation_map"), "translation_map.inputs");
    if (inputs.size() != nt)
      JsonReader::fail("translation_map.inputs", "has " + std::to_string(inputs.size()) + " names, the robot has " +
                                                     std::to_string(nt) + " free translations");
    for (size_t k = 0; k < nt; ++k) {
      labels[k] = JsonReader::string(inputs[k], item("translation_map.inputs", k));
      if (labels[k].empty()) JsonReader::fail(item("translation_map.inputs", k), "must not be empty");
    }
    try {
      validate_translation_map(spec, nt);
    } catch (const std::invalid_argument& e) {
      JsonReader::fail("translation_map", std::string(e.what()).substr(std::string("translation map: ").size()));
    }
  }
  const Json& translations = JsonReader::array(JsonReader::member(h, "translations", "header"), "translations");
  if (translations.size() != free.size())
    JsonReader::fail("translations", "lists " + std::to_string(translations.size()) +
                                         " translation bases, the robot has " + std::to_string(free.size()) +
                                         " free translations");
  for (size_t k = 0; k < translations.size(); ++k) {
    const std::string w = item("translations", k);
    const Json& t = translations[k];
    const std::string joint = JsonReader::string(JsonReader::member(t, "joint", w), w + ".joint");
    const std::string& expected = labels[k];
    if (joint != expected)
      JsonReader::fail(w, "is for " + std::string(version >= 3 ? "input '" : "joint '") + joint + "', the " +
                              (version >= 3 ? "translation map's is '" : "robot's is '") + expected + "'");
    TranslationBasis b = basis_from_json(t, w, version);
    spec.translations.push_back(std::move(b));
  }
  // Version 2: the box of translation offsets the model was fitted on (version 1:
  // the nodes' range, implied).
  if (version >= 2) {
    const Json& domain = JsonReader::array(JsonReader::member(h, "domain", "header"), "domain");
    if (domain.size() != free.size())
      JsonReader::fail("domain", "lists " + std::to_string(domain.size()) + " translations, the robot has " +
                                     std::to_string(free.size()) + " free translations");
    for (size_t k = 0; k < domain.size(); ++k) {
      const std::string w = item("domain", k);
      const std::string joint = JsonReader::string(JsonReader::member(domain[k], "joint", w), w + ".joint");
      const std::string& expected = labels[k];
      if (joint != expected)
        JsonReader::fail(w, "is for " + std::string(version >= 3 ? "input '" : "joint '") + joint + "', the " +
                                (version >= 3 ? "translation map's is '" : "robot's is '") + expected + "'");
      const double lo = JsonReader::number(JsonReader::member(domain[k], "lower", w), w + ".lower");
      const double hi = JsonReader::number(JsonReader::member(domain[k], "upper", w), w + ".upper");
      if (!(lo <= hi)) JsonReader::fail(w, "lower bound above the upper bound");
      spec.domain_lower.push_back(lo);
      spec.domain_upper.push_back(hi);
    }
  }
  return spec;
}

// A model that cannot give a usable tip, whatever the joints. Evaluated through
// the joints as every caller evaluates it, at two sets of angles: on the corners
// and the centre of its domain, the tip and its Jacobian must be finite and the
// tangent a unit vector; on the corners and the centre of the free translations'
// joint limits (where a user evaluates, inside the domain or not), finite.
// Coefficients, a translation map or an origin out of range (1e308), or an empty
// payload, fail here. "" when it is usable.
std::string unusable(const TipModel& model) {
  const Robot& robot = model.robot();
  const int nj = robot.num_joints(), n = robot.num_tubes();
  const size_t nt = model.free_joints().size();
  TipModelEvaluator eval(model);
  std::vector<double> q(static_cast<size_t>(nj)), out(6), jac(static_cast<size_t>(6 * nj));
  auto text = [](const char* name, const std::vector<double>& v) {
    std::string s = std::string(name) + " = (";
    for (size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + detail::format_g(v[k]);
    return s + ") m";
  };
  // Corners (bit k of c: upper side of coordinate k), then the centre; an unbounded
  // side (a Fourier basis of a version 1 file, a joint without limits) is taken at 0.
  auto points = [nt](const std::vector<double>& lo, const std::vector<double>& hi) {
    auto side = [](double v) { return std::isfinite(v) ? v : 0.0; };
    std::vector<std::vector<double>> p;
    for (size_t c = 0; c <= (size_t{1} << nt); ++c) {
      std::vector<double> x(nt);
      for (size_t k = 0; k < nt; ++k)
        x[k] = c == (size_t{1} << nt) ? 0.5 * (side(lo[k]) + side(hi[k])) : side((c >> k) & 1u ? hi[k] : lo[k]);
      p.push_back(x);
    }
    return p;
  };
  // Evaluates at free translations d (the base translation at 0: the offsets are the joints).
  auto evaluate = [&](const std::vector<double>& d, const std::string& at, bool unit) -> std::string {
    std::fill(q.begin(), q.end(), 0.0);
    for (size_t k = 0; k < nt; ++k) q[static_cast<size_t>(model.free_joints()[k])] = d[k];
    for (int angles = 0; angles < 2; ++angles) {
      for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = angles * (i + 1.0);
      eval.joints(q.data(), out.data(), jac.data());
      bool finite = true;
      for (double v : out) finite = finite && std::isfinite(v);
      for (double v : jac) finite = finite && std::isfinite(v);
      if (!finite)
        return "it evaluates to a non-finite tip or Jacobian at " + at +
               ": the coefficients, the translation map or its origin are out of range (it can only give NaN)";
      const double t = std::sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5]);
      if (unit && !(std::fabs(t - 1.0) < 1e-6))
        return "its tangent at " + at + " has length " + detail::format_g(t) +
               ", not 1 (the coefficients give no direction, e.g. all zero)";
    }
    return "";
  };
  // The domain is a box in the inputs u = A (d - d0): back to offsets d = d0 + A^-1 u
  // (the map's matrix is checked invertible; the identity without a map).
  Eigen::MatrixXd A(nt, nt);
  for (size_t r = 0; r < nt; ++r)
    for (size_t c = 0; c < nt; ++c) A(r, c) = model.translation_matrix()[r * nt + c];
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
  for (const std::vector<double>& u : points(model.domain_lower(), model.domain_upper())) {
    Eigen::VectorXd rhs(nt);
    for (size_t k = 0; k < nt; ++k) rhs[k] = u[k];
    const Eigen::VectorXd step = nt > 0 ? Eigen::VectorXd(lu.solve(rhs)) : Eigen::VectorXd();
    std::vector<double> d(nt);
    for (size_t k = 0; k < nt; ++k) {
      d[k] = model.translation_origin()[k] + step[k];
      if (!(std::fabs(d[k]) <= kMaxTranslation))
        return "its domain's point " + text("u", u) + " is at a translation of " + detail::format_g(d[k]) +
               " m, beyond any robot (|value| <= 1000 m): the translation map or its origin is out of range";
    }
    const std::string problem = evaluate(d, "its domain's point " + text("u", u), true);
    if (!problem.empty()) return problem;
  }
  std::vector<double> lo(nt), hi(nt);
  for (size_t k = 0; k < nt; ++k) {
    const TranslationJoint& j = robot.description().translations[static_cast<size_t>(model.free_joints()[k] - n)];
    lo[k] = j.lower;
    hi[k] = j.upper;
  }
  for (const std::vector<double>& d : points(lo, hi)) {
    const std::string problem = evaluate(d, "the joint limits' point " + text("d", d), false);
    if (!problem.empty()) return problem;
  }
  return "";
}

}  // namespace

LoadedModel load_model_bytes(const std::string& b, const std::string& name) {
  auto fail = [&](const std::string& what) -> ModelFileError { return ModelFileError(name + ": " + what); };
  if (b.size() < kPrefix + 4 || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0)
    throw fail("not a ctrkit model file (no CTRKMODL signature)");
  const auto version = read_le<std::uint32_t>(b, 8);
  if (version < kOldestModelFormatVersion || version > kModelFormatVersion)
    throw fail("model format version " + std::to_string(version) + " is not supported (this ctrkit reads versions " +
               std::to_string(kOldestModelFormatVersion) + " to " + std::to_string(kModelFormatVersion) +
               (version > kModelFormatVersion ? "; a newer ctrkit wrote it: upgrade ctrkit)" : ")"));
  // Both lengths are at most the file size (< 2^63), so the sum cannot wrap.
  const auto hlen = read_le<std::uint64_t>(b, 16), plen = read_le<std::uint64_t>(b, 24);
  if (hlen > b.size() || plen > b.size() || kPrefix + hlen + plen + 4 != b.size())
    throw fail("truncated or damaged: the header says " +
               (hlen > b.size() || plen > b.size() ? std::string("more") : std::to_string(kPrefix + hlen + plen + 4)) +
               " bytes, the file has " + std::to_string(b.size()));
  const auto stored = read_le<std::uint32_t>(b, b.size() - 4);
  const auto* bytes = reinterpret_cast<const unsigned char*>(b.data());
  if (crc32(bytes, b.size() - 4) != stored) throw fail("checksum mismatch: the file is corrupted");
  if (hlen > kMaxModelHeaderBytes)
    throw fail("the header is " + std::to_string(hlen) + " bytes, more than the " +
               detail::byte_size_text(kMaxModelHeaderBytes) + " allowed");
  if (plen > kMaxPayloadBytes)
    throw fail("the payload is " + std::to_string(plen) + " bytes, more than the " +
               detail::byte_size_text(kMaxPayloadBytes) + " allowed");
  if (plen % 8 != 0) throw fail("payload is not a whole number of float64 values");
  std::string header_text = b.substr(kPrefix, hlen);
  try {
    const Json header = detail::parse_json(header_text);
    if (!header.is_object()) JsonReader::fail("", "must be a JSON object");
    if (JsonReader::string(JsonReader::member(header, "format", "header"), "format") != "ctrkit-model")
      throw fail("header format is not 'ctrkit-model'");
    if (JsonReader::integer(JsonReader::member(header, "version", "header"), "version", 0, 1 << 30) != version)
      throw fail("header version does not match the file version");
    RobotFile robot = detail::robot_from_canonical(JsonReader::member(header, "robot", "header"), "robot");
    const std::string recorded = JsonReader::string(JsonReader::member(header, "robot_hash", "header"), "robot_hash");
    if (recorded != robot.hash) throw fail("the embedded robot does not match its recorded hash");
    Robot model_robot(robot.description);
    TipModelSpec spec = spec_from_header(header, model_robot, version);
    const std::uint64_t values = plen / 8;
    const Json& coefficients = JsonReader::member(header, "coefficients", "header");
    const std::int64_t count =
        JsonReader::integer(JsonReader::member(coefficients, "count", "coefficients"), "coefficients.count", 0,
                            kMaxModelCoefficients);
    if (static_cast<std::uint64_t>(count) != values)
      throw fail("header lists " + std::to_string(count) + " coefficients, payload holds " + std::to_string(values));
    if (values % kModelOutputs != 0) throw fail("payload is not a whole number of 6-output entries");
    std::vector<double> coef(values);
    // (memcpy from or to a null pointer is undefined even for 0 bytes: an empty
    // payload, refused below by the basis, must not get there; UBSan found it.)
    if (values > 0) std::memcpy(coef.data(), b.data() + kPrefix + hlen, values * sizeof(double));
    TipModel model(std::move(model_robot), std::move(spec), std::move(coef));
    // The optional shape entries, when written, must agree with the model.
    if (const Json* blocks = JsonReader::find(coefficients, "blocks"))
      if (JsonReader::integer(*blocks, "coefficients.blocks", 0, kMaxModelCoefficients) != model.num_blocks())
        throw fail("header lists " + JsonReader::show(*blocks) + " blocks, the basis has " +
                   std::to_string(model.num_blocks()));
    if (const Json* size = JsonReader::find(coefficients, "angle_basis_size"))
      if (JsonReader::integer(*size, "coefficients.angle_basis_size", 0, kMaxModelCoefficients) !=
          model.angle_basis_size())
        throw fail("header lists an angle basis of " + JsonReader::show(*size) + " functions, the basis has " +
                   std::to_string(model.angle_basis_size()));
    const std::string problem = unusable(model);
    if (!problem.empty()) throw fail("unusable model: " + problem);
    return LoadedModel{std::move(model), std::move(robot), std::move(header_text)};
  } catch (const ReaderError& e) {
    throw fail(std::string("bad header: ") + e.what());
  } catch (const ModelFileError&) {
    throw;  // already names the file (an InputError too, so before the next clause)
  } catch (const std::invalid_argument& e) {
    throw fail(std::string("inconsistent model: ") + e.what());
  }
}

LoadedModel load_model_file(const std::string& path) {
  std::string bytes;
  try {
    bytes = detail::read_regular_file(path, kPrefix + kMaxModelHeaderBytes + kMaxPayloadBytes + 4, "model file");
  } catch (const detail::FileInputError& e) {
    throw ModelFileError(path + ": " + e.what());
  }
  return load_model_bytes(bytes, path);
}

TranslationBasis translation_basis_from_json(const std::string& json) {
  Json t;
  try {
    t = detail::parse_json(json);
  } catch (const std::exception& e) {
    throw InputError(std::string("translation basis: ") + e.what());
  }
  try {
    if (!t.is_object()) JsonReader::fail("translation basis", "must be a JSON object");
    return basis_from_json(t, "translation basis", kModelFormatVersion);
  } catch (const ReaderError& e) {
    throw InputError(e.what());  // names the field: "translation basis.order ..."
  }
}

}  // namespace ctrkit
