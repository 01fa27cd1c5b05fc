// Model files (docs/model-format.md): a fitted TipModel with the robot it was
// fitted for, written by the Python package and read here without Python.
//
// Layout (little-endian): magic "CTRKMODL", uint32 version, uint32 flags,
// uint64 header length H, uint64 payload length P, H bytes of JSON header,
// P bytes of float64 coefficients, uint32 CRC-32 of everything before it.
#pragma once

#include <cstdint>
#include <string>

#include "ctrkit/input_error.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/tip_model.hpp"

namespace ctrkit {

/// The newest version; every version from kOldestModelFormatVersion is read
/// (version 2 adds the "linear" translation basis and the fitted "domain";
/// version 3 the "translation_map", required there). Python writes a model
/// without a translation map as version 2, so older readers still take it.
inline constexpr std::uint32_t kModelFormatVersion = 3;
inline constexpr std::uint32_t kOldestModelFormatVersion = 1;

/// Largest JSON header a model file may have (real ones are a few KB).
inline constexpr std::uint64_t kMaxModelHeaderBytes = std::uint64_t{16} << 20;

/// A model file that cannot be used; the message starts with the file name.
class ModelFileError : public InputError {
 public:
  using InputError::InputError;
};

struct LoadedModel {
  TipModel model;
  /// The embedded robot, checked like a robot file; its hash equals the header's robot_hash.
  RobotFile robot;
  /// The whole JSON header as stored (fit settings, validation figures).
  std::string header_json;
};

/// Reads and checks a model file: magic, version, sizes, checksum, header, robot
/// and its hash, basis, coefficients. Throws ModelFileError naming the problem.
/// Refuses non-regular files (FIFOs, devices) and files over the size caps.
LoadedModel load_model_file(const std::string& path);

/// Same, from bytes already in memory (`name` is used in messages).
LoadedModel load_model_bytes(const std::string& bytes, const std::string& name);

/// One translation basis from its JSON object as in a model header's `translations`
/// ({"basis": "fourier", "order", "wavelength", "origin"} or {"basis": "spline" |
/// "linear", "pieces"}; other keys ignored), with the file's checks: InputError
/// naming the field. For bases built outside a file (a fit in progress).
TranslationBasis translation_basis_from_json(const std::string& json);

}  // namespace ctrkit
