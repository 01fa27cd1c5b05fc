#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>

#include "arrays.hpp"
#include "checks.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/model_file.hpp"
#include "ctrkit/tip_grid.hpp"

namespace ctrkit::py {
namespace {

using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

nb::dict tip_ivp_grid(const Robot& robot, const IntegrationSettings& settings, InMatrix psi,
                      InMatrix translations, int threads, bool with_det) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  const size_t rows = check_tip_inputs(robot, psi, translations);
  OutArray alpha = new_array({rows, n - 1}), tip = new_array({rows, 6}), det = new_array({rows});
  TipGridOutput out{alpha.data(), tip.data(), with_det ? det.data() : nullptr};
  {
    nb::gil_scoped_release release;
    solve_tip_grid(robot, settings, psi.data(), translations.data(), static_cast<long>(rows), threads,
                   out);
  }
  nb::dict d;
  d["alpha"] = alpha;
  d["tip"] = tip;
  if (with_det) d["det"] = det;
  return d;
}

TranslationBasis basis_from_dict(const nb::dict& d) {
  TranslationBasis b;
  const std::string kind = nb::cast<std::string>(d["basis"]);
  if (kind == "fourier") {
    b.kind = TranslationBasis::Kind::kFourier;
    b.order = nb::cast<int>(d["order"]);
    b.wavelength = nb::cast<double>(d["wavelength"]);
    b.origin = nb::cast<double>(d["origin"]);
  } else if (kind == "spline") {
    b.kind = TranslationBasis::Kind::kSpline;
    b.pieces = nb::cast<std::vector<std::vector<double>>>(d["pieces"]);
  } else {
    throw std::invalid_argument("unknown translation basis '" + kind + "'");
  }
  return b;
}

TipModel make_model(const Robot& robot, std::vector<int> orders, std::vector<nb::dict> bases,
                        In3 coefficients) {
  TipModelSpec spec;
  spec.angle_orders = std::move(orders);
  for (const nb::dict& d : bases) spec.translations.push_back(basis_from_dict(d));
  if (coefficients.shape(2) != kModelOutputs)
    throw std::invalid_argument("coefficients must have 6 outputs in the last axis");
  const size_t blocks = coefficients.shape(0), size = coefficients.shape(1);
  const double* data = coefficients.data();
  return TipModel(robot, std::move(spec), std::vector<double>(data, data + blocks * size * kModelOutputs));
}

nb::ndarray<nb::numpy, double> coefficients_of(const TipModel& m) {
  const size_t blocks = static_cast<size_t>(m.num_blocks()), size = static_cast<size_t>(m.angle_basis_size());
  OutArray out = new_array({blocks, size, static_cast<size_t>(kModelOutputs)});
  std::copy(m.coefficients().begin(), m.coefficients().end(), out.data());
  return out;
}

nb::dict evaluate(const TipModel& m, InMatrix x, InMatrix y, bool joints, bool jacobian) {
  const size_t rows = x.shape(0);
  const size_t ni = static_cast<size_t>(joints ? m.robot().num_joints() : m.num_inputs());
  if (joints) {
    require_columns(x, ni, "joint array");
  } else {
    require_columns(x, static_cast<size_t>(m.num_angles()), "angle array");
    require_columns(y, static_cast<size_t>(m.num_translations()), "translation array");
    if (y.shape(0) != rows) throw std::invalid_argument("angle and translation arrays must have the same rows");
  }
  for (size_t k = 0; k < x.size(); ++k)
    if (!std::isfinite(x.data()[k])) throw std::invalid_argument("inputs must be finite");
  for (size_t k = 0; k < y.size(); ++k)
    if (!std::isfinite(y.data()[k])) throw std::invalid_argument("inputs must be finite");
  OutArray out = new_array({rows, 6});
  OutArray jac = new_array({jacobian ? rows : 0, 6, ni});
  double seconds = 0.0;
  {
    nb::gil_scoped_release release;
    TipModelEvaluator ev(m);
    const auto t0 = std::chrono::steady_clock::now();
    const size_t cx = x.shape(1), cy = y.shape(1);
    for (size_t r = 0; r < rows; ++r) {
      double* j = jacobian ? jac.data() + r * 6 * ni : nullptr;
      if (joints)
        ev.joints(x.data() + r * cx, out.data() + 6 * r, j);
      else
        ev.reduced(x.data() + r * cx, y.data() + r * cy, out.data() + 6 * r, j);
    }
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  nb::dict d;
  d["out"] = out;
  if (jacobian) d["jacobian"] = jac;
  d["seconds"] = seconds;
  return d;
}

}  // namespace

void bind_model(nb::module_& m) {
  m.def("tip_ivp_grid", &tip_ivp_grid, nb::arg("robot"), nb::arg("settings"), nb::arg("psi"),
        nb::arg("translations"), nb::arg("threads") = 0, nb::arg("with_det") = true,
        "Tip IVP for every row on all cores; alpha, tip (p, t) and det(d alpha/d psi).");

  nb::class_<TipModel>(m, "TipModel")
      .def("__init__",
           [](TipModel* self, const Robot& robot, std::vector<int> orders,
              std::vector<nb::dict> bases, In3 coefficients) {
             new (self) TipModel(make_model(robot, std::move(orders), std::move(bases), coefficients));
           },
           nb::arg("robot"), nb::arg("angle_orders"), nb::arg("translation_bases"),
           nb::arg("coefficients"))
      .def_prop_ro("robot", &TipModel::robot)
      .def_prop_ro("num_angles", &TipModel::num_angles)
      .def_prop_ro("num_translations", &TipModel::num_translations)
      .def_prop_ro("angle_basis_size", &TipModel::angle_basis_size)
      .def_prop_ro("num_blocks", &TipModel::num_blocks)
      .def_prop_ro("coefficients_per_output", &TipModel::coefficients_per_output)
      .def("get_coefficients", &coefficients_of, "(blocks, angle_basis_size, 6) array, a copy")
      .def("evaluate", &evaluate, nb::arg("x"), nb::arg("y"), nb::arg("joints"), nb::arg("jacobian"));

  // (model, embedded robot, header JSON text): every check is in C++ (src/model_file.cpp).
  auto parts = [](LoadedModel lm) {
    return nb::make_tuple(std::move(lm.model), std::move(lm.robot), std::move(lm.header_json));
  };
  m.def(
      "load_model_bytes",
      [parts](nb::bytes data, const std::string& name) {
        return parts(load_model_bytes(std::string(data.c_str(), data.size()), name));
      },
      nb::arg("data"), nb::arg("name"), "Checks and loads a model file's bytes (C++ loader).");
  m.def(
      "load_model_file",
      [parts](const std::string& path) {
        LoadedModel lm = [&] {
          nb::gil_scoped_release release;
          return load_model_file(path);
        }();
        return parts(std::move(lm));
      },
      nb::arg("path"), "Reads, checks and loads a model file (regular files only, sizes capped).");
  m.def("crc32", [](nb::bytes data) {
    return crc32(reinterpret_cast<const unsigned char*>(data.c_str()), data.size());
  });
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const ModelFileError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}

}  // namespace ctrkit::py
