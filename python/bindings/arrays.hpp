// numpy <-> C++ helpers shared by the binding files.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <utility>

#include "ctrkit/input_error.hpp"

namespace ctrkit::py {

namespace nb = nanobind;

using InMatrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using InVector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using OutArray = nb::ndarray<nb::numpy, double>;

/// A new C-contiguous float64 numpy array of the given shape, zero-filled.
inline OutArray new_array(std::initializer_list<size_t> shape) {
  size_t count = 1;
  for (size_t s : shape) count *= s;
  double* data = new double[count > 0 ? count : 1]();
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return OutArray(data, shape.size(), shape.begin(), owner);
}

/// A dict from key, value pairs: dict_of("position", p, "converged", true). One call for the
/// result dicts the batch functions return, so each lists its fields once.
inline void put_items(nb::dict&) {}
template <class V, class... Rest>
void put_items(nb::dict& d, const char* key, V&& value, Rest&&... rest) {
  d[key] = std::forward<V>(value);
  put_items(d, std::forward<Rest>(rest)...);
}
template <class... Items>
nb::dict dict_of(Items&&... items) {
  static_assert(sizeof...(Items) % 2 == 0, "dict_of takes key, value pairs");
  nb::dict d;
  put_items(d, std::forward<Items>(items)...);
  return d;
}

/// Same, for integer-valued outputs.
template <class T>
inline nb::ndarray<nb::numpy, T> new_array_of(std::initializer_list<size_t> shape) {
  size_t count = 1;
  for (size_t s : shape) count *= s;
  T* data = new T[count > 0 ? count : 1]();
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); });
  return nb::ndarray<nb::numpy, T>(data, shape.size(), shape.begin(), owner);
}

inline void require_columns(const InMatrix& a, size_t cols, const char* what) {
  if (a.shape(1) != cols)
    throw InputError(std::string(what) + " must have " + std::to_string(cols) +
                     " columns, got " + std::to_string(a.shape(1)));
}

}  // namespace ctrkit::py
