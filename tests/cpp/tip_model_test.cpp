#include "ctrkit/tip_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "ctrkit/inverse_kinematics.hpp"
#include "detail/cpu_levels.hpp"
#include "detail/tip_model_kernel.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

TranslationBasis spline(std::vector<std::vector<double>> pieces) {
  TranslationBasis b;
  b.kind = TranslationBasis::Kind::kSpline;
  b.pieces = std::move(pieces);
  return b;
}

TranslationBasis fourier(int order, double wavelength, double origin) {
  TranslationBasis b;
  b.kind = TranslationBasis::Kind::kFourier;
  b.order = order;
  b.wavelength = wavelength;
  b.origin = origin;
  return b;
}

// A model of `spec` with small random coefficients (seeded).
TipModel model_with(const Robot& robot, TipModelSpec spec, unsigned seed) {
  long size = 1, blocks = 1;
  for (int q : spec.angle_orders) size *= 2 * q + 1;
  for (const auto& b : spec.translations) blocks *= b.num_blocks();
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 0.01);
  std::vector<double> c(static_cast<size_t>(blocks * size * kModelOutputs), 0.0);
  for (double& v : c) v = N(rng);
  // A dominant constant tangent component keeps |t~| away from zero.
  for (long b = 0; b < blocks; ++b) c[static_cast<size_t>(b * size * kModelOutputs + 5)] += 1.0;
  return TipModel(robot, std::move(spec), std::move(c));
}

TipModel random_model(const Robot& robot, std::vector<int> orders,
                          std::vector<TranslationBasis> bases, unsigned seed) {
  return model_with(robot, TipModelSpec{std::move(orders), std::move(bases)}, seed);
}

// d out / d x by central differences, for a function of `count` inputs.
template <class F>
std::vector<double> numeric_jacobian(F&& f, std::vector<double> x) {
  const size_t n = x.size();
  std::vector<double> jac(6 * n);
  for (size_t i = 0; i < n; ++i) {
    const double h = 1e-6;
    double a[6], b[6];
    x[i] += h;
    f(x.data(), a);
    x[i] -= 2 * h;
    f(x.data(), b);
    x[i] += h;
    for (int o = 0; o < 6; ++o) jac[o * n + i] = (a[o] - b[o]) / (2 * h);
  }
  return jac;
}

void expect_jacobians_match(const std::vector<double>& analytic, const std::vector<double>& numeric) {
  double scale = 0.0;
  for (double v : numeric) scale = std::max(scale, std::fabs(v));
  for (size_t k = 0; k < analytic.size(); ++k)
    EXPECT_NEAR(analytic[k], numeric[k], 1e-6 * scale) << k;
}

}  // namespace

TEST(TipModel, ReducedJacobianMatchesCentralDifferences) {
  Robot r = dupont2010();
  TipModel m = random_model(r, {3, 4}, {spline({{-0.075, -0.06, -0.045, -0.036}, {-0.036, -0.027, -0.018}})}, 1);
  TipModelEvaluator ev(m);
  std::vector<double> x = {0.7, -2.1, -0.05};
  double out[6];
  std::vector<double> jac(18);
  ev.reduced(x.data(), x.data() + 2, out, jac.data());
  auto f = [&](const double* v, double* o) { ev.reduced(v, v + 2, o, nullptr); };
  expect_jacobians_match(jac, numeric_jacobian(f, x));
  EXPECT_NEAR(std::sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5]), 1.0, 1e-15);
}

TEST(TipModel, JointJacobianMatchesCentralDifferences) {
  for (const Robot& r : {dupont2010(), niti4()}) {
    const int nf = r.num_free_translations();
    std::vector<TranslationBasis> bases;
    for (int t = 0; t < nf; ++t) bases.push_back(t == 0 ? fourier(2, 0.1, -0.1) : spline({{-0.12, -0.1, -0.06, -0.03}}));
    std::vector<int> orders(static_cast<size_t>(r.num_tubes() - 1), 2);
    TipModel m = random_model(r, orders, bases, 7);
    TipModelEvaluator ev(m);
    std::vector<double> q(static_cast<size_t>(r.num_joints()));
    for (size_t j = 0; j < q.size(); ++j) q[j] = j < static_cast<size_t>(r.num_tubes()) ? 0.3 + 0.7 * j : -0.04 + 0.005 * j;
    double out[6];
    std::vector<double> jac(6 * q.size());
    ev.joints(q.data(), out, jac.data());
    auto f = [&](const double* v, double* o) { ev.joints(v, o, nullptr); };
    expect_jacobians_match(jac, numeric_jacobian(f, q));
  }
}

TEST(TipModel, MatchesADirectSumOfTheTensorProduct) {
  Robot r = dupont2010();
  TipModel m = random_model(r, {2, 3}, {fourier(2, 0.114, -0.075)}, 3);
  TipModelEvaluator ev(m);
  const double a2 = 0.4, a3 = -1.3, d = -0.05;
  double out[6];
  ev.reduced(std::vector<double>{a2, a3}.data(), &d, out, nullptr);
  auto basis = [](double x, int q) {
    std::vector<double> f = {1.0};
    for (int k = 1; k <= q; ++k) {
      f.push_back(std::cos(k * x));
      f.push_back(std::sin(k * x));
    }
    return f;
  };
  const auto f2 = basis(a2, 2), f3 = basis(a3, 3), fl = basis(2 * M_PI * (d + 0.075) / 0.114, 2);
  double raw[6] = {};
  const auto& c = m.coefficients();
  for (size_t b = 0; b < fl.size(); ++b)
    for (size_t i = 0; i < f2.size(); ++i)
      for (size_t j = 0; j < f3.size(); ++j)
        for (int o = 0; o < 6; ++o)
          raw[o] += fl[b] * f2[i] * f3[j] * c[((b * f2.size() + i) * f3.size() + j) * kModelOutputs + o];
  const double tn = std::sqrt(raw[3] * raw[3] + raw[4] * raw[4] + raw[5] * raw[5]);
  for (int o = 0; o < 3; ++o) {
    EXPECT_NEAR(out[o], raw[o], 1e-14);
    EXPECT_NEAR(out[3 + o], raw[3 + o] / tn, 1e-14);
  }
}

// Each build of the inner kernel the CPU runs (AVX2 + FMA, baseline) gives the same
// values and Jacobians, to rounding: the tests above see only the best one.
TEST(TipModel, EveryKernelBuildGivesTheSameModel) {
  const std::vector<const char*> variants = detail::model_kernel_variants();
  ASSERT_FALSE(variants.empty());
  EXPECT_STREQ(detail::model_kernel(), variants.front());
  EXPECT_FALSE(detail::use_model_kernel("x86-64-v9"));
#if CTRKIT_X86_LEVELS
  EXPECT_STREQ(variants.back(), "baseline");
#endif
  Robot r = dupont2010();
  TipModel m = random_model(r, {5, 6}, {fourier(3, 0.114, -0.075)}, 3);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  std::vector<std::vector<double>> points;
  for (int k = 0; k < 20; ++k) points.push_back({U(rng), U(rng), -0.07 + 0.05 * (U(rng) + 3.0) / 6.0});
  std::vector<std::vector<double>> first;
  for (const char* v : variants) {
    ASSERT_TRUE(detail::use_model_kernel(v)) << v;
    EXPECT_STREQ(detail::model_kernel(), v);
    TipModelEvaluator ev(m);
    for (size_t k = 0; k < points.size(); ++k) {
      double out[6], jac[6 * 3];
      ev.reduced(points[k].data(), &points[k][2], out, jac);
      std::vector<double> all(out, out + 6);
      all.insert(all.end(), jac, jac + 18);
      if (first.size() < points.size()) {
        first.push_back(all);
        continue;
      }
      for (size_t i = 0; i < all.size(); ++i)
        EXPECT_NEAR(all[i], first[k][i], 1e-13 * std::max(1.0, std::fabs(first[k][i]))) << v << " point " << k << " entry " << i;
    }
  }
  ASSERT_TRUE(detail::use_model_kernel(variants.front()));
}

TEST(TipModel, SplineBasisInterpolatesAndIsContinuousAtKnots) {
  const TranslationBasis b = spline({{0.0, 0.1, 0.2}, {0.2, 0.3}});
  int block[4];
  double w[4], dw[4];
  // At a node only its value block has weight (1).
  for (double x : {0.0, 0.1, 0.2, 0.3}) {
    const int k = b.active(x, block, w, dw);
    double total = 0;
    for (int i = 0; i < k; ++i)
      if (block[i] < 3 || (block[i] >= 6 && block[i] < 8)) total += w[i];
    EXPECT_NEAR(total, 1.0, 1e-15) << x;
  }
  EXPECT_EQ(b.num_blocks(), 10);
  // Just left and right of the knot 0.2 the value weights meet.
  b.active(0.2 - 1e-12, block, w, dw);
  EXPECT_EQ(block[1], 2);
  EXPECT_NEAR(w[1], 1.0, 1e-10);
  b.active(0.2 + 1e-12, block, w, dw);
  EXPECT_EQ(block[0], 6);
  EXPECT_NEAR(w[0], 1.0, 1e-10);
}

TEST(TipModel, RejectsInconsistentSpecs) {
  Robot r = dupont2010();
  EXPECT_THROW(random_model(r, {2}, {fourier(1, 0.1, 0)}, 1), std::invalid_argument);
  EXPECT_THROW(random_model(r, {2, 2}, {}, 1), std::invalid_argument);
  EXPECT_THROW(random_model(r, {2, 2}, {spline({{0.0}})}, 1), std::invalid_argument);
  EXPECT_THROW(random_model(r, {2, 2}, {spline({{0.0, 0.1}, {0.2, 0.3}})}, 1), std::invalid_argument);
  EXPECT_THROW(random_model(r, {2, 2}, {fourier(1, -0.1, 0)}, 1), std::invalid_argument);
  TipModelSpec spec{{1, 1}, {fourier(1, 0.1, 0)}};
  EXPECT_THROW(TipModel(r, spec, std::vector<double>(10, 0.0)), std::invalid_argument);
  std::vector<double> c(3 * 9 * kModelOutputs, 0.0);
  c[4] = NAN;
  EXPECT_THROW(TipModel(r, spec, c), std::invalid_argument);
}

namespace {
TranslationBasis linear(std::vector<std::vector<double>> pieces) {
  TranslationBasis b;
  b.kind = TranslationBasis::Kind::kLinear;
  b.pieces = std::move(pieces);
  return b;
}
}  // namespace

TEST(TipModel, LinearBasisInterpolatesLinearlyBetweenNodes) {
  const TranslationBasis b = linear({{0.0, 0.1, 0.2}, {0.2, 0.35}});
  EXPECT_EQ(b.num_blocks(), 4);  // the shared node 0.2 once
  EXPECT_EQ(b.max_active(), 2);
  EXPECT_EQ(b.nodes(), (std::vector<double>{0.0, 0.1, 0.2, 0.35}));
  int block[2];
  double w[2], dw[2];
  const double nodes[] = {0.0, 0.1, 0.2, 0.35};
  for (int k = 0; k < 4; ++k) {  // at a node: its block, weight 1
    b.active(nodes[k], block, w, dw);
    double at = 0.0;
    for (int i = 0; i < 2; ++i)
      if (block[i] == k) at += w[i];
    EXPECT_NEAR(at, 1.0, 1e-15) << k;
  }
  // Between 0.2 and 0.35 (the second piece): blocks 2 and 3, weights linear.
  EXPECT_EQ(b.active(0.26, block, w, dw), 2);
  EXPECT_EQ(block[0], 2);
  EXPECT_EQ(block[1], 3);
  EXPECT_NEAR(w[1], 0.4, 1e-14);
  EXPECT_NEAR(dw[1], 1.0 / 0.15, 1e-10);
  EXPECT_NEAR(w[0] + w[1], 1.0, 1e-15);
  // The node operator is the identity.
  const auto op = b.node_operator();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_EQ(op[static_cast<size_t>(r * 4 + c)], r == c ? 1.0 : 0.0);
}

TEST(TipModel, SplineNodeOperatorIsExactForCubics) {
  // Not-a-knot splines reproduce cubics: second derivatives 12 x - 2 of 2x^3 - x^2 + x/2 + 1.
  const std::vector<double> x = {0.0, 0.1, 0.25, 0.3, 0.45, 0.6};
  const TranslationBasis b = spline({x});
  const auto op = b.node_operator();
  ASSERT_EQ(op.size(), 12u * 6u);
  for (size_t r = 0; r < 6; ++r) {
    double v = 0.0, m = 0.0;
    for (size_t c = 0; c < 6; ++c) {
      const double y = 2 * x[c] * x[c] * x[c] - x[c] * x[c] + 0.5 * x[c] + 1;
      v += op[r * 6 + c] * y;
      m += op[(6 + r) * 6 + c] * y;
    }
    EXPECT_NEAR(v, 2 * x[r] * x[r] * x[r] - x[r] * x[r] + 0.5 * x[r] + 1, 1e-14);
    EXPECT_NEAR(m, 12 * x[r] - 2, 1e-9);
  }
  EXPECT_THROW(fourier(1, 0.1, 0).node_operator(), std::invalid_argument);
}

TEST(TipModel, DesignRowsReproduceTheEvaluatorToRoundOff) {
  // One basis implementation: row . coefficients is the evaluator's output (before
  // the tangent is normalised), for every kind of translation basis.
  Robot r = niti4();
  std::vector<TranslationBasis> bases = {linear({{-0.04, -0.03, -0.02, -0.01}}),
                                         spline({{-0.075, -0.065, -0.055}, {-0.055, -0.045}}),
                                         fourier(2, 0.08, -0.075)};
  TipModel m = random_model(r, {2, 1, 3}, bases, 11);
  TipBasis basis(m.spec());
  ASSERT_EQ(basis.num_blocks(), m.num_blocks());
  ASSERT_EQ(basis.angle_basis_size(), m.angle_basis_size());
  TipModelEvaluator ev(m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-3.0, 3.0), T(0.0, 1.0);
  std::vector<double> row(static_cast<size_t>(basis.num_blocks()) * basis.angle_basis_size());
  for (int trial = 0; trial < 50; ++trial) {
    const double alpha[3] = {U(rng), U(rng), U(rng)};
    const double d[3] = {-0.045 + 0.04 * T(rng), -0.08 + 0.04 * T(rng), -0.075 + 0.03 * T(rng)};
    basis.design_row(alpha, d, row.data());
    double raw[6] = {};
    for (size_t k = 0; k < row.size(); ++k)
      for (int o = 0; o < 6; ++o) raw[o] += row[k] * m.coefficients()[k * kModelOutputs + o];
    double out[6];
    ev.reduced(alpha, d, out, nullptr);
    const double tn = std::sqrt(raw[3] * raw[3] + raw[4] * raw[4] + raw[5] * raw[5]);
    for (int o = 0; o < 3; ++o) {
      EXPECT_NEAR(out[o], raw[o], 1e-13);
      EXPECT_NEAR(out[3 + o], raw[3 + o] / tn, 1e-13);
    }
  }
}

TEST(TipModel, TheDomainIsTheNodesRangeOrTheGivenBox) {
  Robot r = dupont2010();
  TipModel a = random_model(r, {1, 1}, {spline({{-0.075, -0.05, -0.036}, {-0.036, -0.018}})}, 2);
  EXPECT_EQ(a.domain_lower(), std::vector<double>{-0.075});
  EXPECT_EQ(a.domain_upper(), std::vector<double>{-0.018});
  double q[5] = {0.1, 0.2, 0.3, 0.01, -0.05};
  EXPECT_TRUE(a.in_domain(q));
  q[4] = -0.0179;
  EXPECT_FALSE(a.in_domain(q));
  TipModelSpec spec = a.spec();
  spec.domain_lower = {-0.06};
  spec.domain_upper = {-0.04};
  TipModel b(r, spec, a.coefficients());
  q[4] = -0.05;
  EXPECT_TRUE(b.in_domain(q));
  q[4] = -0.065;
  EXPECT_FALSE(b.in_domain(q));
  spec.domain_upper = {-0.07};  // below the lower bound
  EXPECT_THROW(TipModel(r, spec, a.coefficients()), std::invalid_argument);
  spec.domain_upper = {};
  EXPECT_THROW(TipModel(r, spec, a.coefficients()), std::invalid_argument);
}

namespace {

// niti6 in the coordinates its fit uses: u = (l1, l1 - l2, l2 - l3) about an origin,
// l1 rigid (a constant basis), cubic splines with a knot in the two differences.
TipModelSpec mapped_niti6_spec() {
  TipModelSpec spec;
  spec.angle_orders = {2, 3};
  spec.translations = {fourier(0, 0.16, -0.2), spline({{0.02, 0.03, 0.04, 0.05}, {0.05, 0.055, 0.06}}),
                       spline({{0.02, 0.035, 0.045, 0.055}, {0.055, 0.0575, 0.06}})};
  spec.translation_matrix = {1, 0, 0, 1, -1, 0, 0, 1, -1};
  spec.translation_origin = {0.001, -0.002, 0.003};
  spec.translation_rigid = {1, 0, 0};
  spec.domain_lower = {-0.2, 0.02, 0.02};
  spec.domain_upper = {-0.12, 0.06, 0.06};
  return spec;
}

}  // namespace

TEST(TipModel, MappedJointJacobianMatchesCentralDifferences) {
  const Robot r(shipped_robot("niti6"));
  TipModel m = model_with(r, mapped_niti6_spec(), 11);
  EXPECT_TRUE(m.mapped());
  TipModelEvaluator ev(m);
  std::vector<double> q = {0.3, -1.2, 2.5, -0.15, -0.188, -0.231};  // l1 - l2 = 38 mm, l2 - l3 = 43 mm
  double out[6];
  std::vector<double> jac(36);
  ev.joints(q.data(), out, jac.data());
  auto f = [&](const double* v, double* o) { ev.joints(v, o, nullptr); };
  expect_jacobians_match(jac, numeric_jacobian(f, q));
  // The translation inputs are A (d - d0), and the rigid input adds itself to z.
  double u[3];
  m.inputs(q.data(), u);
  EXPECT_NEAR(u[0], -0.15 - 0.001, 1e-15);
  EXPECT_NEAR(u[1], (-0.15 - 0.001) - (-0.188 + 0.002), 1e-15);
  EXPECT_NEAR(u[2], (-0.188 + 0.002) - (-0.231 - 0.003), 1e-15);
  const double alpha[2] = {q[1] - q[0], q[2] - q[0]};
  double red[6], shifted[6];
  ev.reduced(alpha, u, red, nullptr);
  double u2[3] = {u[0] + 0.01, u[1], u[2]};
  ev.reduced(alpha, u2, shifted, nullptr);
  EXPECT_NEAR(shifted[2] - red[2], 0.01, 1e-15);
  for (int o : {0, 1, 3, 4, 5}) EXPECT_EQ(shifted[o], red[o]);
  EXPECT_NEAR(out[0], std::cos(q[0]) * red[0] - std::sin(q[0]) * red[1], 1e-15);
  EXPECT_NEAR(out[2], red[2], 1e-15);
}

TEST(TipModel, AnIdentityMapGivesTheSameModel) {
  const Robot r = niti4();
  const int nf = r.num_free_translations();
  TipModelSpec spec;
  spec.angle_orders.assign(static_cast<size_t>(r.num_tubes() - 1), 1);
  for (int t = 0; t < nf; ++t) spec.translations.push_back(spline({{-0.3, -0.2, -0.1, 0.0}}));
  TipModel plain = model_with(r, spec, 5);
  spec.translation_matrix.assign(static_cast<size_t>(nf * nf), 0.0);
  for (int t = 0; t < nf; ++t) spec.translation_matrix[static_cast<size_t>(t * nf + t)] = 1.0;
  spec.translation_origin.assign(static_cast<size_t>(nf), 0.0);
  TipModel mapped = model_with(r, spec, 5);
  TipModelEvaluator a(plain), b(mapped);
  std::vector<double> q(static_cast<size_t>(r.num_joints()));
  for (size_t j = 0; j < q.size(); ++j) q[j] = j < static_cast<size_t>(r.num_tubes()) ? 0.4 * j - 1 : -0.25 + 0.03 * j;
  double oa[6], ob[6];
  std::vector<double> ja(6 * q.size()), jb(6 * q.size());
  a.joints(q.data(), oa, ja.data());
  b.joints(q.data(), ob, jb.data());
  for (int o = 0; o < 6; ++o) EXPECT_EQ(oa[o], ob[o]);
  for (size_t k = 0; k < ja.size(); ++k) EXPECT_EQ(ja[k], jb[k]);
}

TEST(TipModel, MappedDomainIsTheBoxInUAndTheJointLimits) {
  const Robot r(shipped_robot("niti6"));
  TipModelSpec spec = mapped_niti6_spec();
  spec.translation_origin.clear();
  TipModel m = model_with(r, spec, 3);
  const double inside[6] = {0, 0, 0, -0.15, -0.19, -0.23};       // l1 - l2 = 40, l2 - l3 = 40 mm
  const double spacing[6] = {0, 0, 0, -0.15, -0.16, -0.23};      // l1 - l2 = 10 mm: outside the box in u
  const double beyond_l3[6] = {0, 0, 0, -0.121, -0.141, -0.161};  // in the box in u, l3 above its limit -0.18
  EXPECT_TRUE(m.in_domain(inside));
  EXPECT_FALSE(m.in_domain(spacing));
  EXPECT_FALSE(m.in_domain(beyond_l3));
}

TEST(TipModel, MalformedTranslationMapsAreRefused) {
  const Robot r(shipped_robot("niti6"));
  auto error = [&](void (*change)(TipModelSpec&)) {
    TipModelSpec spec = mapped_niti6_spec();
    change(spec);
    try {
      model_with(r, spec, 1);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error([](TipModelSpec& s) { s.translation_matrix.pop_back(); }).find("the matrix needs 3 x 3"),
            std::string::npos);
  EXPECT_NE(error([](TipModelSpec& s) { s.translation_matrix = {1, 0, 0, 1, -1, 0, 2, -2, 0}; }).find("singular"),
            std::string::npos);
  EXPECT_NE(error([](TipModelSpec& s) { s.translation_matrix[4] = NAN; }).find("finite"), std::string::npos);
  EXPECT_NE(error([](TipModelSpec& s) { s.translation_origin = {0.0}; }).find("the origin needs 3"),
            std::string::npos);
  EXPECT_NE(error([](TipModelSpec& s) { s.translation_rigid = {1}; }).find("rigid needs 3"), std::string::npos);
}

TEST(TipModel, TheModelIKKeepsAMappedDomainThatIsNoBoxInTheJoints) {
  // A model of niti6 whose tip is (0, 0, l1 - l2) pointing along z, fitted on a box in u
  // narrower than the coupled limits (l1 - l2 and l2 - l3 in [30, 50] mm; no origin, l1 not
  // rigid). A target at z = 58 mm needs l1 - l2 = 58 mm, which the coupled limits allow but
  // the domain does not: the model IK stops on the domain's face (its faces are rows of
  // every step's QP); without them it converges outside.
  const Robot r(shipped_robot("niti6"));
  TipModelSpec spec = mapped_niti6_spec();
  spec.translation_origin.clear();
  spec.translation_rigid.clear();
  spec.domain_lower = {-0.2, 0.03, 0.03};
  spec.domain_upper = {-0.12, 0.05, 0.05};
  const std::vector<double> u2_nodes = {0.02, 0.03, 0.04, 0.05, 0.05, 0.055, 0.06};  // per piece
  auto value_block = [](int b, int& node) {  // pieces of 4 and 3 nodes: values, then M
    if (b < 4) return (node = b), true;
    if (b >= 8 && b < 11) return (node = 4 + b - 8), true;
    return false;
  };
  const int size = 5 * 7, blocks = 1 * 14 * 14;
  std::vector<double> c(static_cast<size_t>(blocks * size * kModelOutputs), 0.0);
  for (int b2 = 0; b2 < 14; ++b2)
    for (int b3 = 0; b3 < 14; ++b3) {
      int n2 = 0, n3 = 0;
      if (!value_block(b2, n2) || !value_block(b3, n3)) continue;
      double* entry = &c[static_cast<size_t>((b2 * 14 + b3) * size * kModelOutputs)];
      entry[2] = u2_nodes[static_cast<size_t>(n2)];  // z = l1 - l2 (linear: its M are 0)
      entry[5] = 1.0;                                // t = e_z
    }
  TipModel m(r, spec, c);
  TipModelEvaluator ev(m);
  const double probe[6] = {0.2, -0.4, 0.9, -0.15, -0.192, -0.232};
  double out[6];
  ev.joints(probe, out, nullptr);
  ASSERT_NEAR(out[2], 0.042, 1e-12);
  InverseKinematics ik(m);
  const double seed[6] = {0.2, -0.4, 0.9, -0.15, -0.19, -0.23};  // u = (-0.15, 0.04, 0.04)
  ASSERT_TRUE(m.in_domain(seed));
  const IKResult& res = ik.solve(Vec3(0.0, 0.0, 0.058), Vec3(0.0, 0.0, 1.0), seed);
  EXPECT_TRUE(m.in_domain(res.q)) << res.q[3] << " " << res.q[4] << " " << res.q[5];
  double u[3];
  m.inputs(res.q, u);
  EXPECT_NEAR(u[1], 0.05, 1e-9);  // on the face, as close as the domain allows
  EXPECT_NE(res.status, IKStatus::kConverged);
}
