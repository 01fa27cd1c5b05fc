// Fixed-size C++ records (telemetry, the follower's simulated cycles, path tips)
// handed to numpy as they are: an (n, sizeof(T)) byte array and, declared once
// here, each field's name, offset, numpy format and shape. Python views the
// bytes as a structured array (ctrkit/control/records.py) whose per-joint and
// per-tube fields take the robot's counts from the fixed capacities.
#pragma once

#include <cstddef>
#include <cstring>
#include <type_traits>
#include <vector>

#include "arrays.hpp"

namespace ctrkit::py {

/// A field's shape: a scalar, 3 values, or one value per joint or per tube.
enum class Extent { kScalar, kThree, kJoints, kTubes };

struct RecordField {
  const char* name;
  std::size_t offset;
  const char* format;  ///< numpy: "<f8", "<u8", "<i4", "<u4", "?"
  Extent extent;
};

/// {"itemsize": sizeof(T), "fields": [(name, offset, format, extent), ...]}, extent
/// one of "scalar", "3", "joints", "tubes".
inline nb::dict record_layout(std::size_t itemsize, const std::vector<RecordField>& fields) {
  nb::list out;
  for (const RecordField& f : fields) {
    const char* extent = f.extent == Extent::kScalar ? "scalar"
                         : f.extent == Extent::kThree ? "3"
                         : f.extent == Extent::kJoints ? "joints"
                                                       : "tubes";
    out.append(nb::make_tuple(f.name, f.offset, f.format, extent));
  }
  return dict_of("itemsize", itemsize, "fields", out);
}

/// n records as an (n, sizeof(T)) uint8 array (a copy).
template <class T>
nb::ndarray<nb::numpy, std::uint8_t> record_bytes(const T* records, std::size_t n) {
  static_assert(std::is_trivially_copyable_v<T>, "records are copied as bytes");
  auto out = new_array_of<std::uint8_t>({n, sizeof(T)});
  if (n > 0) std::memcpy(out.data(), records, n * sizeof(T));
  return out;
}

}  // namespace ctrkit::py
