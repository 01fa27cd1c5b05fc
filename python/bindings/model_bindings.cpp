#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>

#include "arrays.hpp"
#include "checks.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/crc32.hpp"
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

// The spec from Python: the orders, the bases' JSON objects (as in a model header) and
// optionally the domain's lower and upper bounds (empty: implied by the nodes).
// With a translation map: A row-major (nt x nt), d0, and the rigid flags (all empty: none).
TipModelSpec spec_from(std::vector<int> orders, const std::vector<std::string>& bases, std::vector<double> lower,
                       std::vector<double> upper, std::vector<double> matrix = {}, std::vector<double> origin = {},
                       const std::vector<bool>& rigid = {}) {
  TipModelSpec spec;
  spec.angle_orders = std::move(orders);
  for (const std::string& b : bases) spec.translations.push_back(translation_basis_from_json(b));
  spec.domain_lower = std::move(lower);
  spec.domain_upper = std::move(upper);
  spec.translation_matrix = std::move(matrix);
  spec.translation_origin = std::move(origin);
  for (bool r : rigid) spec.translation_rigid.push_back(r ? 1 : 0);
  return spec;
}

// Rows of the design matrix: the angle part only, or the full row.
nb::ndarray<nb::numpy, double> design(TipBasis& basis, InMatrix alpha, const InMatrix* translations) {
  require_columns(alpha, static_cast<size_t>(basis.num_angles()), "angle array");
  const size_t rows = alpha.shape(0);
  if (translations != nullptr) {
    require_columns(*translations, static_cast<size_t>(basis.num_translations()), "translation array");
    if (translations->shape(0) != rows) throw InputError("angle and translation arrays must have the same rows");
  }
  const size_t width = static_cast<size_t>(basis.angle_basis_size()) *
                       (translations != nullptr ? static_cast<size_t>(basis.num_blocks()) : 1);
  if (rows * width > (size_t{1} << 28))
    throw InputError("the design matrix would have more than 2^28 entries: ask for fewer rows");
  OutArray out = new_array({rows, width});
  {
    nb::gil_scoped_release release;
    const size_t ca = alpha.shape(1);
    for (size_t r = 0; r < rows; ++r) {
      if (translations != nullptr)
        basis.design_row(alpha.data() + r * ca, translations->data() + r * translations->shape(1),
                         out.data() + r * width);
      else
        basis.angle_row(alpha.data() + r * ca, out.data() + r * width);
    }
  }
  return out;
}

TipModel make_model(const Robot& robot, std::vector<int> orders, std::vector<std::string> bases,
                        In3 coefficients, std::vector<double> lower, std::vector<double> upper,
                        std::vector<double> matrix, std::vector<double> origin, const std::vector<bool>& rigid) {
  TipModelSpec spec = spec_from(std::move(orders), bases, std::move(lower), std::move(upper), std::move(matrix),
                                std::move(origin), rigid);
  if (coefficients.shape(2) != kModelOutputs)
    throw InputError("coefficients must have 6 outputs in the last axis");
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
    if (y.shape(0) != rows) throw InputError("angle and translation arrays must have the same rows");
  }
  for (size_t k = 0; k < x.size(); ++k)
    if (!std::isfinite(x.data()[k])) throw InputError("inputs must be finite");
  for (size_t k = 0; k < y.size(); ++k)
    if (!std::isfinite(y.data()[k])) throw InputError("inputs must be finite");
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

  nb::class_<TipBasis>(m, "TipBasis",
                       "The basis of a TipModel without coefficients: the rows of a fit's design matrix, "
                       "computed by the same C++ routines as the evaluation.")
      .def("__init__",
           [](TipBasis* self, std::vector<int> orders, std::vector<std::string> bases, std::vector<double> lower,
              std::vector<double> upper) {
             new (self) TipBasis(spec_from(std::move(orders), bases, std::move(lower), std::move(upper)));
           },
           nb::arg("angle_orders"), nb::arg("translation_bases"), nb::arg("domain_lower") = std::vector<double>{},
           nb::arg("domain_upper") = std::vector<double>{})
      .def_prop_ro("angle_basis_size", &TipBasis::angle_basis_size)
      .def_prop_ro("num_blocks", &TipBasis::num_blocks)
      .def_prop_ro("num_angles", &TipBasis::num_angles)
      .def_prop_ro("num_translations", &TipBasis::num_translations)
      .def("angle_design", [](TipBasis& b, InMatrix alpha) { return design(b, alpha, nullptr); }, nb::arg("alpha"),
           "(N, angle_basis_size): prod_i f_i(alpha_i), first angle slowest.")
      .def("design_matrix",
           [](TipBasis& b, InMatrix alpha, InMatrix translations) { return design(b, alpha, &translations); },
           nb::arg("alpha"), nb::arg("translations"),
           "(N, num_blocks * angle_basis_size), block-major: row . coefficients[:, :, o] is output o "
           "(the tangent before normalisation).");
  m.def(
      "translation_nodes", [](const std::string& basis) { return translation_basis_from_json(basis).nodes(); },
      nb::arg("basis"),
      "The nodes of an interpolatory translation basis (spline, linear; its JSON object, as in a model header), "
      "each shared node once.");
  m.def(
      "translation_node_operator",
      [](const std::string& basis) {
        TranslationBasis b = translation_basis_from_json(basis);
        b.validate("translation basis");
        const std::vector<double> op = b.node_operator();
        const size_t blocks = static_cast<size_t>(b.num_blocks()), n = op.size() / blocks;
        OutArray out = new_array({blocks, n});
        std::copy(op.begin(), op.end(), out.data());
        return out;
      },
      nb::arg("basis"),
      "(blocks, nodes): an interpolatory basis's block coefficients from values at its nodes.");

  nb::class_<TipModel>(m, "TipModel")
      .def("__init__",
           [](TipModel* self, const Robot& robot, std::vector<int> orders,
              std::vector<std::string> bases, In3 coefficients, std::vector<double> lower, std::vector<double> upper,
              std::vector<double> matrix, std::vector<double> origin, std::vector<bool> rigid) {
             new (self) TipModel(make_model(robot, std::move(orders), std::move(bases), coefficients,
                                            std::move(lower), std::move(upper), std::move(matrix),
                                            std::move(origin), rigid));
           },
           nb::arg("robot"), nb::arg("angle_orders"), nb::arg("translation_bases"),
           nb::arg("coefficients"), nb::arg("domain_lower") = std::vector<double>{},
           nb::arg("domain_upper") = std::vector<double>{}, nb::arg("translation_matrix") = std::vector<double>{},
           nb::arg("translation_origin") = std::vector<double>{}, nb::arg("translation_rigid") = std::vector<bool>{})
      .def_prop_ro("domain_lower", &TipModel::domain_lower)
      .def_prop_ro("domain_upper", &TipModel::domain_upper)
      .def_prop_ro("mapped", &TipModel::mapped)
      .def_prop_ro("translation_matrix", &TipModel::translation_matrix)
      .def_prop_ro("translation_origin", &TipModel::translation_origin)
      .def(
          "inputs",
          [](const TipModel& tm, InMatrix q) {
            require_columns(q, static_cast<size_t>(tm.robot().num_joints()), "joint array");
            const size_t rows = q.shape(0), nt = static_cast<size_t>(tm.num_translations());
            OutArray out = new_array({rows, nt});
            for (size_t r = 0; r < rows; ++r) tm.inputs(q.data() + r * q.shape(1), out.data() + r * nt);
            return out;
          },
          nb::arg("q"), "The model's translation inputs u = A (d - d0) of each row of joints.")
      .def(
          "in_domain",
          [](const TipModel& tm, InMatrix q) {
            require_columns(q, static_cast<size_t>(tm.robot().num_joints()), "joint array");
            const size_t rows = q.shape(0);
            auto out = new_array_of<bool>({rows});
            for (size_t r = 0; r < rows; ++r) out.data()[r] = tm.in_domain(q.data() + r * q.shape(1));
            return out;
          },
          nb::arg("q"), "Whether each row of joints lies in the fitted domain.")
      .def(
          "design_matrix",
          [](const TipModel& tm, InMatrix alpha, InMatrix translations) {
            TipBasis b(tm.spec());
            return design(b, alpha, &translations);
          },
          nb::arg("alpha"), nb::arg("translations"), "The design matrix of this model's basis (TipBasis.design_matrix).")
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
}

}  // namespace ctrkit::py
