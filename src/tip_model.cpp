#include "ctrkit/tip_model.hpp"

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"  // the 4-wide helpers are internal and inlined
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <utility>

#include <Eigen/Dense>

#include "ctrkit/fast_math.hpp"

#include "detail/cpu_levels.hpp"
#include "detail/tip_model_kernel.hpp"

namespace ctrkit {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// The innermost contraction: out0[i] = sum_b in[i][b] f[b] (and out1 with df when
// non-null), for `outer` rows i, each row `len` entries of 6 outputs. This pass
// reads every coefficient of a block once and dominates the cost, so it is
// written for the vector units: the 6 outputs are a 4-wide and a 2-wide vector,
// and the b loop is unrolled with independent accumulators to hide FMA latency.
typedef double v4 __attribute__((vector_size(32)));
typedef double v2 __attribute__((vector_size(16)));

// Always inlined: each build of the kernel compiles them for its own target.
#define CTRKIT_KERNEL_INLINE inline __attribute__((always_inline))
CTRKIT_KERNEL_INLINE v4 load4(const double* p) {
  v4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
CTRKIT_KERNEL_INLINE v2 load2(const double* p) {
  v2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// By reference: a 32-byte vector passed by value draws GCC's psABI note.
CTRKIT_KERNEL_INLINE void store4(double* p, const v4& v) { std::memcpy(p, &v, sizeof v); }
CTRKIT_KERNEL_INLINE void store2(double* p, const v2& v) { std::memcpy(p, &v, sizeof v); }

CTRKIT_KERNEL_INLINE void contract_last_body(const double* __restrict in, int outer, int len,
                                             const double* __restrict f, const double* __restrict df,
                                             double* __restrict out0, double* __restrict out1) {
  static_assert(kModelOutputs == 6, "a 4-wide and a 2-wide vector per entry");
  constexpr int S = kModelOutputs;
  for (int i = 0; i < outer; ++i) {
    const double* row = in + static_cast<long>(i) * len * S;
    v4 a0 = {0, 0, 0, 0}, b0 = a0, c0 = a0, d0 = a0;
    v2 a1 = {0, 0}, b1 = a1, c1 = a1, d1 = a1;
    int b = 0;
    if (df != nullptr) {
      for (; b + 1 < len; b += 2) {
        const double* c = row + b * S;
        const v4 x0 = load4(c), y0 = load4(c + S);
        const v2 x1 = load2(c + 4), y1 = load2(c + S + 4);
        a0 += f[b] * x0;
        a1 += f[b] * x1;
        b0 += f[b + 1] * y0;
        b1 += f[b + 1] * y1;
        c0 += df[b] * x0;
        c1 += df[b] * x1;
        d0 += df[b + 1] * y0;
        d1 += df[b + 1] * y1;
      }
      for (; b < len; ++b) {
        const double* c = row + b * S;
        const v4 x0 = load4(c);
        const v2 x1 = load2(c + 4);
        a0 += f[b] * x0;
        a1 += f[b] * x1;
        c0 += df[b] * x0;
        c1 += df[b] * x1;
      }
      store4(out1 + i * S, c0 + d0);
      store2(out1 + i * S + 4, c1 + d1);
    } else {
      for (; b + 3 < len; b += 4) {
        const double* c = row + b * S;
        a0 += f[b] * load4(c);
        a1 += f[b] * load2(c + 4);
        b0 += f[b + 1] * load4(c + S);
        b1 += f[b + 1] * load2(c + S + 4);
        c0 += f[b + 2] * load4(c + 2 * S);
        c1 += f[b + 2] * load2(c + 2 * S + 4);
        d0 += f[b + 3] * load4(c + 3 * S);
        d1 += f[b + 3] * load2(c + 3 * S + 4);
      }
      for (; b < len; ++b) {
        const double* c = row + b * S;
        a0 += f[b] * load4(c);
        a1 += f[b] * load2(c + 4);
      }
      a0 += c0 + d0;
      a1 += c1 + d1;
    }
    store4(out0 + i * S, a0 + b0);
    store2(out0 + i * S + 4, a1 + b1);
  }
}

// The kernel compiled for AVX2 + FMA (x86-64-v3) and for the baseline; the first the
// CPU runs is used (detail/cpu_levels.hpp), or another for the tests
// (use_model_kernel).
using ContractFn = void (*)(const double*, int, int, const double*, const double*, double*, double*);
#define CTRKIT_CONTRACT_LAST(ATTR, NAME)                                                               \
  ATTR void NAME(const double* __restrict in, int outer, int len, const double* __restrict f,         \
                 const double* __restrict df, double* __restrict out0, double* __restrict out1) {    \
    contract_last_body(in, outer, len, f, df, out0, out1);                                            \
  }
#if CTRKIT_X86_LEVELS
CTRKIT_CONTRACT_LAST(CTRKIT_TARGET_X86_64_V3, contract_last_v3)
CTRKIT_CONTRACT_LAST(, contract_last_baseline)
const ContractFn kContract[] = {contract_last_v3, contract_last_baseline};
constexpr detail::LevelBuild kContractBuilds[] = {{"x86-64-v3", 3}, {"baseline", 0}};
#else
CTRKIT_CONTRACT_LAST(, contract_last_portable)
const ContractFn kContract[] = {contract_last_portable};
constexpr detail::LevelBuild kContractBuilds[] = {{"portable", 0}};
#endif
#undef CTRKIT_CONTRACT_LAST
constexpr int kNumContract = static_cast<int>(sizeof kContract / sizeof kContract[0]);
static_assert(sizeof kContractBuilds / sizeof kContractBuilds[0] == kNumContract, "a name and level for each build");

// The build in use: the best, decided on first use (thread-safe); written again only by
// use_model_kernel (the tests, while no evaluation runs).
int& contract_index() {
  static int k = detail::best_build(kContractBuilds, kNumContract);
  return k;
}

// dst[k] += w * src[k].
inline void axpy(double* dst, const double* src, double w, int count) {
  for (int k = 0; k < count; ++k) dst[k] += w * src[k];
}

// Real Fourier basis [1, cos x, sin x, ..., cos qx, sin qx] and its derivative.
void fourier_basis(double x, int q, double* f, double* df) {
  double s1, c1;
  fast_sincos(x, s1, c1);
  f[0] = 1.0;
  df[0] = 0.0;
  double c = 1.0, s = 0.0;
  for (int k = 1; k <= q; ++k) {
    const double cn = c * c1 - s * s1;  // angle addition: exact to a few ulp for q <~ 50
    s = s * c1 + c * s1;
    c = cn;
    f[2 * k - 1] = c;
    f[2 * k] = s;
    df[2 * k - 1] = -k * s;
    df[2 * k] = k * c;
  }
}

// The angle basis row prod_i f_i(alpha_i), first angle slowest; `fb` holds 2 (2q+1)
// values per angle (scratch).
void angle_product(const std::vector<int>& orders, const double* alpha, double* fb, double* row) {
  row[0] = 1.0;
  long len = 1;
  for (size_t i = 0; i < orders.size(); ++i) {
    const int q = orders[i], n = 2 * q + 1;
    fourier_basis(alpha[i], q, fb, fb + n);
    // Expand in place from the back: new[r * n + c] = old[r] * f[c].
    for (long r = len; r-- > 0;) {
      const double v = row[r];
      for (int c = n; c-- > 0;) row[r * n + c] = v * fb[c];
    }
    len *= n;
  }
}

// Second derivatives at the nodes of the not-a-knot cubic spline through values at
// `x`, as a matrix S (m x m, row-major): M = S y.
std::vector<double> not_a_knot_operator(const std::vector<double>& x) {
  const int m = static_cast<int>(x.size());
  std::vector<double> out(static_cast<size_t>(m * m), 0.0);
  if (m == 2) return out;
  std::vector<double> h(static_cast<size_t>(m - 1));
  for (int i = 0; i + 1 < m; ++i) h[static_cast<size_t>(i)] = x[static_cast<size_t>(i + 1)] - x[static_cast<size_t>(i)];
  if (m == 3) {  // not-a-knot on three nodes: the interpolating parabola
    const double a = h[0], b = h[1];
    const double row[3] = {2.0 / (a * (a + b)), -2.0 / (a * b), 2.0 / (b * (a + b))};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[static_cast<size_t>(r * 3 + c)] = row[c];
    return out;
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m), B = Eigen::MatrixXd::Zero(m, m);
  for (int i = 1; i + 1 < m; ++i) {  // continuity of the first derivative
    const double hl = h[static_cast<size_t>(i - 1)], hr = h[static_cast<size_t>(i)];
    A(i, i - 1) = hl / 6.0;
    A(i, i) = (hl + hr) / 3.0;
    A(i, i + 1) = hr / 6.0;
    B(i, i - 1) = 1.0 / hl;
    B(i, i) = -1.0 / hl - 1.0 / hr;
    B(i, i + 1) = 1.0 / hr;
  }
  // not-a-knot: the third derivative is continuous at the second and last-but-one node
  A(0, 0) = 1.0 / h[0];
  A(0, 1) = -1.0 / h[0] - 1.0 / h[1];
  A(0, 2) = 1.0 / h[1];
  const double hp = h[static_cast<size_t>(m - 3)], hq = h[static_cast<size_t>(m - 2)];
  A(m - 1, m - 3) = 1.0 / hp;
  A(m - 1, m - 2) = -1.0 / hp - 1.0 / hq;
  A(m - 1, m - 1) = 1.0 / hq;
  const Eigen::MatrixXd S = A.partialPivLu().solve(B);
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < m; ++c) out[static_cast<size_t>(r * m + c)] = S(r, c);
  return out;
}

}  // namespace

int TranslationBasis::num_blocks() const {
  if (kind == Kind::kFourier) return 2 * order + 1;
  int total = 0;
  for (const auto& p : pieces) total += static_cast<int>(p.size());
  if (kind == Kind::kLinear) return total - static_cast<int>(pieces.size()) + 1;  // shared nodes once
  return 2 * total;
}

int TranslationBasis::max_active() const {
  switch (kind) {
    case Kind::kFourier: return 2 * order + 1;
    case Kind::kLinear: return 2;
    default: return 4;
  }
}

std::vector<double> TranslationBasis::nodes() const {
  if (!interpolatory()) throw InputError("a Fourier translation basis has no nodes");
  std::vector<double> out;
  for (size_t p = 0; p < pieces.size(); ++p)
    out.insert(out.end(), pieces[p].begin() + (p == 0 ? 0 : 1), pieces[p].end());
  return out;
}

std::vector<double> TranslationBasis::node_operator() const {
  const std::vector<double> all = nodes();
  const size_t n = all.size(), blocks = static_cast<size_t>(num_blocks());
  std::vector<double> op(blocks * n, 0.0);
  if (kind == Kind::kLinear) {
    for (size_t k = 0; k < n; ++k) op[k * n + k] = 1.0;
    return op;
  }
  size_t row = 0, start = 0;
  for (const auto& piece : pieces) {
    const size_t m = piece.size();
    for (size_t k = 0; k < m; ++k) op[(row + k) * n + start + k] = 1.0;  // the values
    const std::vector<double> S = not_a_knot_operator(piece);
    for (size_t r = 0; r < m; ++r)
      for (size_t c = 0; c < m; ++c) op[(row + m + r) * n + start + c] = S[r * m + c];
    row += 2 * m;
    start += m - 1;
  }
  return op;
}

void TranslationBasis::validate(const std::string& where) const {
  if (kind == Kind::kFourier) {
    if (order < 0 || order > 64) throw InputError(where + ": Fourier order must be in [0, 64]");
    if (!(std::isfinite(wavelength) && wavelength > 0.0))
      throw InputError(where + ": wavelength must be a finite number > 0");
    if (!std::isfinite(origin)) throw InputError(where + ": origin must be finite");
    return;
  }
  if (pieces.empty()) throw InputError(where + ": a spline needs at least one piece");
  const char* what = kind == Kind::kLinear ? "linear" : "spline";
  std::int64_t nodes_total = 0;
  for (const auto& nodes : pieces) nodes_total += static_cast<std::int64_t>(nodes.size());
  if (nodes_total > kMaxModelCoefficients / 2)
    throw InputError(where + ": a " + what + " basis with more than " +
                     std::to_string(kMaxModelCoefficients / 2) + " nodes");
  for (size_t p = 0; p < pieces.size(); ++p) {
    const auto& nodes = pieces[p];
    if (nodes.size() < 2)
      throw InputError(where + ": every " + what + " piece needs at least 2 nodes");
    for (size_t k = 0; k < nodes.size(); ++k) {
      if (!std::isfinite(nodes[k])) throw InputError(where + ": " + what + " nodes must be finite");
      if (k > 0 && !(nodes[k] > nodes[k - 1]))
        throw InputError(where + ": " + what + " nodes must increase");
    }
    if (p > 0 && pieces[p - 1].back() != nodes.front())
      throw InputError(where + ": consecutive " + what + " pieces must share their boundary node");
  }
}

int TranslationBasis::active(double x, int* block, double* w, double* dw) const {
  if (kind == Kind::kFourier) {
    const double omega = kTwoPi / wavelength;
    double s1, c1;
    fast_sincos(omega * (x - origin), s1, c1);
    block[0] = 0;
    w[0] = 1.0;
    dw[0] = 0.0;
    double c = 1.0, s = 0.0;
    for (int k = 1; k <= order; ++k) {
      const double cn = c * c1 - s * s1;
      s = s * c1 + c * s1;
      c = cn;
      block[2 * k - 1] = 2 * k - 1;
      block[2 * k] = 2 * k;
      w[2 * k - 1] = c;
      w[2 * k] = s;
      dw[2 * k - 1] = -k * omega * s;
      dw[2 * k] = k * omega * c;
    }
    return 2 * order + 1;
  }
  // Spline and linear: the piece containing x (the end pieces extrapolate), then the interval.
  const bool linear = kind == Kind::kLinear;
  size_t p = 0;
  int offset = 0;
  while (p + 1 < pieces.size() && x > pieces[p].back()) {
    offset += linear ? static_cast<int>(pieces[p].size()) - 1 : 2 * static_cast<int>(pieces[p].size());
    ++p;
  }
  const std::vector<double>& nodes = pieces[p];
  const int m = static_cast<int>(nodes.size());
  int k = static_cast<int>(std::upper_bound(nodes.begin(), nodes.end(), x) - nodes.begin()) - 1;
  k = std::min(std::max(k, 0), m - 2);
  const double h = nodes[static_cast<size_t>(k + 1)] - nodes[static_cast<size_t>(k)];
  const double t = (x - nodes[static_cast<size_t>(k)]) / h, u = 1.0 - t;
  if (linear) {  // s(x) = u y_k + t y_k+1
    block[0] = offset + k;
    block[1] = offset + k + 1;
    w[0] = u;
    w[1] = t;
    dw[0] = -1.0 / h;
    dw[1] = 1.0 / h;
    return 2;
  }
  // s(x) = u y_k + t y_k+1 + h^2/6 [(u^3 - u) M_k + (t^3 - t) M_k+1]
  block[0] = offset + k;
  block[1] = offset + k + 1;
  block[2] = offset + m + k;
  block[3] = offset + m + k + 1;
  w[0] = u;
  w[1] = t;
  w[2] = h * h / 6.0 * (u * u * u - u);
  w[3] = h * h / 6.0 * (t * t * t - t);
  dw[0] = -1.0 / h;
  dw[1] = 1.0 / h;
  dw[2] = -h / 6.0 * (3.0 * u * u - 1.0);
  dw[3] = h / 6.0 * (3.0 * t * t - 1.0);
  return 4;
}

TipModel::TipModel(Robot robot, TipModelSpec spec, std::vector<double> coefficients)
    : robot_(std::move(robot)), spec_(std::move(spec)), coef_(std::move(coefficients)) {
  const int n = robot_.num_tubes();
  if (static_cast<int>(spec_.angle_orders.size()) != n - 1)
    throw InputError("model has " + std::to_string(spec_.angle_orders.size()) +
                     " angle orders, the robot needs " + std::to_string(n - 1));
  if (static_cast<int>(spec_.translations.size()) != robot_.num_free_translations())
    throw InputError("model has " + std::to_string(spec_.translations.size()) +
                     " translation bases, the robot needs " +
                     std::to_string(robot_.num_free_translations()));
  // Sizes in 64 bits against the caps: a crafted file must not wrap a product
  // (65536 x 65536 blocks would be 0 in int) and pass the size check.
  std::int64_t angle_size = 1, blocks = 1;
  for (size_t i = 0; i < spec_.angle_orders.size(); ++i) {
    const int q = spec_.angle_orders[i];
    if (q < 0 || q > 64) throw InputError("angle order must be in [0, 64]");
    angle_size *= 2 * q + 1;
    if (angle_size > kMaxAngleBasisSize)
      throw InputError("the angle basis has more than " + std::to_string(kMaxAngleBasisSize) +
                       " functions (lower the angle orders)");
  }
  block_stride_.assign(spec_.translations.size(), 1);
  for (size_t t = spec_.translations.size(); t-- > 0;) {
    spec_.translations[t].validate("translation basis " + std::to_string(t + 1));
    block_stride_[t] = static_cast<int>(blocks);
    blocks *= spec_.translations[t].num_blocks();  // <= 2^28 * 2^28 here: no overflow
    if (blocks > kMaxModelCoefficients / (angle_size * kModelOutputs))
      throw InputError("the model would have more than " + std::to_string(kMaxModelCoefficients) +
                       " coefficients (lower the orders or the translation nodes)");
  }
  angle_size_ = static_cast<int>(angle_size);
  num_blocks_ = static_cast<int>(blocks);
  const size_t expected = static_cast<size_t>(blocks * angle_size * kModelOutputs);
  if (coef_.size() != expected)
    throw InputError("model needs " + std::to_string(expected) + " coefficients, got " +
                     std::to_string(coef_.size()));
  for (double c : coef_)
    if (!std::isfinite(c)) throw InputError("model coefficients must be finite");
  const size_t nt = spec_.translations.size();
  if (!spec_.domain_lower.empty() || !spec_.domain_upper.empty()) {
    if (spec_.domain_lower.size() != nt || spec_.domain_upper.size() != nt)
      throw InputError("the domain needs a lower and an upper bound for each of the " +
                       std::to_string(nt) + " free translations");
    for (size_t t = 0; t < nt; ++t)
      if (!(std::isfinite(spec_.domain_lower[t]) && std::isfinite(spec_.domain_upper[t]) &&
            spec_.domain_lower[t] <= spec_.domain_upper[t]))
        throw InputError("domain of translation basis " + std::to_string(t + 1) +
                         ": bounds must be finite and ordered");
    domain_lo_ = spec_.domain_lower;
    domain_hi_ = spec_.domain_upper;
  } else {
    for (const auto& b : spec_.translations) {
      if (b.interpolatory()) {
        domain_lo_.push_back(b.pieces.front().front());
        domain_hi_.push_back(b.pieces.back().back());
      } else {
        domain_lo_.push_back(-INFINITY);
        domain_hi_.push_back(INFINITY);
      }
    }
  }
  validate_translation_map(spec_, nt);
  mapped_ = has_translation_map(spec_);
  map_.assign(nt * nt, 0.0);
  origin_.assign(nt, 0.0);
  rigid_.assign(nt, 0);
  for (size_t t = 0; t < nt; ++t) map_[t * nt + t] = 1.0;
  if (!spec_.translation_matrix.empty()) map_ = spec_.translation_matrix;
  if (!spec_.translation_origin.empty()) origin_ = spec_.translation_origin;
  if (!spec_.translation_rigid.empty()) rigid_ = spec_.translation_rigid;
  const Robot& r = robot_;
  base_joint_ = r.base_translation() >= 0 ? r.num_tubes() + r.base_translation() : -1;
  for (int k : r.free_translations()) {
    free_joint_.push_back(r.num_tubes() + k);
    free_relative_.push_back(r.description().translations[static_cast<size_t>(k)].relative_to_tube1);
  }
}

void TipModel::offsets(const double* q, double* d) const {
  const double l1 = base_joint_ >= 0 ? q[base_joint_] : 0.0;
  for (size_t t = 0; t < free_joint_.size(); ++t)
    d[t] = free_relative_[t] ? q[free_joint_[t]] : q[free_joint_[t]] - l1;
}

void TipModel::inputs(const double* q, double* u) const {
  double d[kMaxTubes];
  offsets(q, d);
  const size_t nt = free_joint_.size();
  if (!mapped_) {
    for (size_t t = 0; t < nt; ++t) u[t] = d[t];
    return;
  }
  for (size_t k = 0; k < nt; ++k) {
    double v = 0.0;
    for (size_t t = 0; t < nt; ++t) v += map_[k * nt + t] * (d[t] - origin_[t]);
    u[k] = v;
  }
}

bool TipModel::in_domain(const double* q) const {
  double u[kMaxTubes];
  inputs(q, u);
  const size_t nt = free_joint_.size();
  for (size_t t = 0; t < nt; ++t)
    if (!(u[t] >= domain_lo_[t] - kDomainTolerance && u[t] <= domain_hi_[t] + kDomainTolerance)) return false;
  if (mapped_) {
    // A box in u is not a box in the joints: the joints' own limits bound it too.
    const auto& tr = robot_.description().translations;
    for (size_t t = 0; t < nt; ++t) {
      if (!(free_relative_[t] || base_joint_ < 0)) continue;
      const int j = free_joint_[t];
      const auto& lim = tr[static_cast<size_t>(j - robot_.num_tubes())];
      if (!(q[j] >= lim.lower - kDomainTolerance && q[j] <= lim.upper + kDomainTolerance)) return false;
    }
  }
  return true;
}

bool has_translation_map(const TipModelSpec& spec) {
  if (!spec.translation_matrix.empty() || !spec.translation_origin.empty()) return true;
  for (char c : spec.translation_rigid)
    if (c) return true;
  return false;
}

void validate_translation_map(const TipModelSpec& spec, size_t nt) {
  if (!spec.translation_matrix.empty()) {
    if (spec.translation_matrix.size() != nt * nt)
      throw InputError("translation map: the matrix needs " + std::to_string(nt) + " x " +
                       std::to_string(nt) + " values (one row per translation input), got " +
                       std::to_string(spec.translation_matrix.size()));
    Eigen::MatrixXd a(static_cast<Eigen::Index>(nt), static_cast<Eigen::Index>(nt));
    for (size_t r = 0; r < nt; ++r)
      for (size_t c = 0; c < nt; ++c) {
        const double v = spec.translation_matrix[r * nt + c];
        if (!std::isfinite(v)) throw InputError("translation map: the matrix must be finite");
        a(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = v;
      }
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a);
    const auto& sv = svd.singularValues();
    if (nt > 0 && !(sv(sv.size() - 1) > 1e-9 * sv(0)))
      throw InputError("translation map: the matrix is singular (condition number over 1e9)");
  }
  if (!spec.translation_origin.empty()) {
    if (spec.translation_origin.size() != nt)
      throw InputError("translation map: the origin needs " + std::to_string(nt) + " values, got " +
                       std::to_string(spec.translation_origin.size()));
    for (double v : spec.translation_origin)
      if (!std::isfinite(v)) throw InputError("translation map: the origin must be finite");
  }
  if (!spec.translation_rigid.empty() && spec.translation_rigid.size() != nt)
    throw InputError("translation map: rigid needs " + std::to_string(nt) + " flags, got " +
                     std::to_string(spec.translation_rigid.size()));
}

TipBasis::TipBasis(TipModelSpec spec) : spec_(std::move(spec)) {
  std::int64_t size = 1, blocks = 1;
  for (int q : spec_.angle_orders) {
    if (q < 0 || q > 64) throw InputError("angle order must be in [0, 64]");
    size *= 2 * q + 1;
    if (size > kMaxAngleBasisSize)
      throw InputError("the angle basis has more than " + std::to_string(kMaxAngleBasisSize) +
                       " functions (lower the angle orders)");
  }
  block_stride_.assign(spec_.translations.size(), 1);
  int act = 0;
  for (size_t t = spec_.translations.size(); t-- > 0;) {
    spec_.translations[t].validate("translation basis " + std::to_string(t + 1));
    block_stride_[t] = static_cast<int>(blocks);
    blocks *= spec_.translations[t].num_blocks();
    if (blocks > kMaxModelCoefficients / (size * kModelOutputs))
      throw InputError("the model would have more than " + std::to_string(kMaxModelCoefficients) +
                       " coefficients (lower the orders or the translation nodes)");
    act += spec_.translations[t].max_active();
  }
  angle_size_ = static_cast<int>(size);
  num_blocks_ = static_cast<int>(blocks);
  int fsize = 0;
  for (int q : spec_.angle_orders) fsize = std::max(fsize, 2 * (2 * q + 1));
  fourier_.assign(static_cast<size_t>(std::max(fsize, 2)), 0.0);
  active_.assign(static_cast<size_t>(std::max(act, 1)), 0);
  weights_.assign(active_.size(), 0.0);
  dweights_.assign(active_.size(), 0.0);
}

void TipBasis::angle_row(const double* alpha, double* row) {
  angle_product(spec_.angle_orders, alpha, fourier_.data(), row);
}

void TipBasis::design_row(const double* alpha, const double* translation, double* row) {
  const long size = angle_size_;
  std::fill(row, row + size * num_blocks_, 0.0);
  // The angle part once, in block 0's place; copied (weighted) to the active blocks below.
  std::vector<double>& angles = angles_;
  angles.resize(static_cast<size_t>(size));
  angle_row(alpha, angles.data());
  const int nt = num_translations();
  int counts[kMaxTubes] = {}, starts[kMaxTubes] = {};
  for (int t = 0, pos = 0; t < nt; ++t) {
    starts[t] = pos;
    counts[t] = spec_.translations[static_cast<size_t>(t)].active(
        translation[t], &active_[static_cast<size_t>(pos)], &weights_[static_cast<size_t>(pos)],
        &dweights_[static_cast<size_t>(pos)]);
    pos += counts[t];
  }
  int idx[kMaxTubes] = {};
  while (true) {
    long block = 0;
    double w = 1.0;
    for (int t = 0; t < nt; ++t) {
      const size_t a = static_cast<size_t>(starts[t] + idx[t]);
      block += static_cast<long>(active_[a]) * block_stride_[static_cast<size_t>(t)];
      w *= weights_[a];
    }
    double* dst = row + block * size;
    for (long k = 0; k < size; ++k) dst[k] += w * angles[static_cast<size_t>(k)];
    int t = nt - 1;
    while (t >= 0 && ++idx[t] == counts[t]) idx[t--] = 0;
    if (t < 0) break;
  }
}

TipModelEvaluator::TipModelEvaluator(const TipModel& model) : model_(&model) {
  const int na = model.num_angles(), nt = model.num_translations();
  const auto& orders = model.spec().angle_orders;
  const int inner = na > 0 ? 2 * orders.back() + 1 : 1;
  slot_len_ = model.angle_basis_size() / inner * kModelOutputs;
  slots_.assign(static_cast<size_t>((1 + na + nt) * slot_len_), 0.0);
  spare_.assign(slots_.size(), 0.0);
  big_.assign(static_cast<size_t>(2 * slot_len_), 0.0);
  int fsize = 0;
  for (int q : orders) fsize += 2 * (2 * q + 1);
  fourier_.assign(static_cast<size_t>(std::max(fsize, 1)), 0.0);
  int act = 0;
  for (const auto& b : model.spec().translations) act += b.max_active();
  active_block_.assign(static_cast<size_t>(std::max(act, 1)), 0);
  active_w_.assign(active_block_.size(), 0.0);
  active_dw_.assign(active_block_.size(), 0.0);
  jac_reduced_.assign(static_cast<size_t>(kModelOutputs * std::max(na + nt, 1)), 0.0);
}

// The tensor-product sum is contracted one angle at a time, last angle first:
// the first pass reads each active coefficient block once (with the basis and,
// for the Jacobian, its derivative); the translation weights then combine the
// small results, and the remaining angles contract those. Slots hold the value
// (0), d/d alpha_i (1 + i) and d/d translation t (1 + na + t).
void TipModelEvaluator::reduced(const double* alpha, const double* translation, double* out,
                               double* jac) {
  const TipModel& m = *model_;
  const int na = m.num_angles(), nt = m.num_translations(), ni = na + nt;
  const int size = m.angle_basis_size();
  const auto& orders = m.spec().angle_orders;
  const bool want_jac = jac != nullptr;
  const ContractFn contract = kContract[contract_index()];

  double* fb = fourier_.data();  // per angle: f (len), then f' (len)
  int offsets[kMaxTubes] = {}, lens[kMaxTubes] = {};
  for (int i = 0, at = 0; i < na; ++i) {
    lens[i] = 2 * orders[static_cast<size_t>(i)] + 1;
    offsets[i] = at;
    fourier_basis(alpha[i], orders[static_cast<size_t>(i)], fb + at, fb + at + lens[i]);
    at += 2 * lens[i];
  }
  const int inner = na > 0 ? lens[na - 1] : 1;
  const int outer = size / inner;
  const int nslots = want_jac ? 1 + ni : 1;
  std::fill(slots_.begin(), slots_.begin() + static_cast<long>(nslots) * slot_len_, 0.0);

  int counts[kMaxTubes] = {}, starts[kMaxTubes] = {};
  for (int t = 0, pos = 0; t < nt; ++t) {
    starts[t] = pos;
    counts[t] = m.spec().translations[static_cast<size_t>(t)].active(
        translation[t], &active_block_[static_cast<size_t>(pos)], &active_w_[static_cast<size_t>(pos)],
        &active_dw_[static_cast<size_t>(pos)]);
    pos += counts[t];
  }
  int idx[kMaxTubes] = {};
  const long block_len = static_cast<long>(size) * kModelOutputs;
  const double* coef = m.coefficients().data();
  while (true) {
    long block = 0;
    double w = 1.0;
    for (int t = 0; t < nt; ++t) {
      const size_t a = static_cast<size_t>(starts[t] + idx[t]);
      block += static_cast<long>(active_block_[a]) * m.block_strides()[static_cast<size_t>(t)];
      w *= active_w_[a];
    }
    const double* src = coef + block * block_len;
    const double* u0 = src;
    if (na > 0) {
      const double* f = fb + offsets[na - 1];
      contract(src, outer, inner, f, want_jac ? f + inner : nullptr, big_.data(), big_.data() + slot_len_);
      u0 = big_.data();
    }
    axpy(slots_.data(), u0, w, slot_len_);
    if (want_jac) {
      if (na > 0) axpy(slots_.data() + static_cast<long>(na) * slot_len_, big_.data() + slot_len_, w, slot_len_);
      for (int d = 0; d < nt; ++d) {
        double wd = 1.0;
        for (int t = 0; t < nt; ++t) {
          const size_t a = static_cast<size_t>(starts[t] + idx[t]);
          wd *= t == d ? active_dw_[a] : active_w_[a];
        }
        axpy(slots_.data() + static_cast<long>(1 + na + d) * slot_len_, u0, wd, slot_len_);
      }
    }
    int t = nt - 1;
    while (t >= 0 && ++idx[t] == counts[t]) idx[t--] = 0;
    if (t < 0) break;
  }

  // Remaining angles, last to first; the value slot also yields d/d alpha_k.
  int rows = outer;
  for (int k = na - 2; k >= 0; --k) {
    const double* f = fb + offsets[k];
    const int len = lens[k];
    rows /= len;
    for (int sl = 0; sl < nslots; ++sl) {
      if (want_jac && sl == 1 + k) continue;  // produced from the value slot below
      const double* in = slots_.data() + static_cast<long>(sl) * slot_len_;
      double* o0 = spare_.data() + static_cast<long>(sl) * slot_len_;
      const bool value = sl == 0 && want_jac;
      contract(in, rows, len, f, value ? f + len : nullptr, o0,
               value ? spare_.data() + static_cast<long>(1 + k) * slot_len_ : nullptr);
    }
    std::swap(slots_, spare_);
  }

  const double* raw = slots_.data();
  // Normalise the tangent; its Jacobian is projected: (I - t t^T) / |t~|.
  const double tn = std::sqrt(raw[3] * raw[3] + raw[4] * raw[4] + raw[5] * raw[5]);
  const double inv = tn > 0.0 ? 1.0 / tn : 0.0;
  for (int o = 0; o < 3; ++o) {
    out[o] = raw[o];
    out[3 + o] = raw[3 + o] * inv;
  }
  const bool rigid = m.mapped() && !m.spec().translation_rigid.empty();
  if (rigid)
    for (int t = 0; t < nt; ++t)
      if (m.spec().translation_rigid[static_cast<size_t>(t)]) out[2] += translation[t];
  if (!want_jac) return;
  for (int i = 0; i < ni; ++i) {
    const double* col = slots_.data() + static_cast<long>(1 + i) * slot_len_;
    const double dot = out[3] * col[3] + out[4] * col[4] + out[5] * col[5];
    for (int o = 0; o < 3; ++o) {
      jac[o * ni + i] = col[o];
      jac[(3 + o) * ni + i] = (col[3 + o] - out[3 + o] * dot) * inv;
    }
  }
  if (rigid)
    for (int t = 0; t < nt; ++t)
      if (m.spec().translation_rigid[static_cast<size_t>(t)]) jac[2 * ni + na + t] += 1.0;
}

void TipModelEvaluator::joints(const double* q, double* out, double* jac) {
  const TipModel& m = *model_;
  const Robot& r = m.robot();
  const int na = m.num_angles(), nt = m.num_translations(), ni = na + nt;
  const int nj = r.num_joints();
  double alpha[kMaxTubes], trans[kMaxTubes];
  for (int i = 0; i < na; ++i) alpha[i] = q[i + 1] - q[0];
  const int base_joint = m.base_joint();
  const std::vector<int>& free_joint = m.free_joints();
  const std::vector<char>& free_relative = m.free_relative();
  const double l1 = base_joint >= 0 ? q[base_joint] : 0.0;
  m.inputs(q, trans);
  double red[kModelOutputs];
  reduced(alpha, trans, red, jac != nullptr ? jac_reduced_.data() : nullptr);
  if (jac != nullptr && m.mapped()) {
    // Chain rule through u = A (d - d0): the translation columns become d out / d d = (d out / d u) A.
    double* jr = jac_reduced_.data();
    const double* a = m.translation_matrix().data();
    for (int o = 0; o < kModelOutputs; ++o) {
      double du[kMaxTubes];
      for (int k = 0; k < nt; ++k) du[k] = jr[o * ni + na + k];
      for (int t = 0; t < nt; ++t) {
        double v = 0.0;
        for (int k = 0; k < nt; ++k) v += du[k] * a[k * nt + t];
        jr[o * ni + na + t] = v;
      }
    }
  }
  // g0 = [Rz(theta_1), l_1 e_z] g1 (eq. 6).
  double s, c;
  fast_sincos(q[0], s, c);
  auto rot = [&](const double* v, double* o) {
    o[0] = c * v[0] - s * v[1];
    o[1] = s * v[0] + c * v[1];
    o[2] = v[2];
  };
  rot(red, out);
  out[2] += l1;
  rot(red + 3, out + 3);
  if (jac == nullptr) return;
  std::fill(jac, jac + kModelOutputs * nj, 0.0);
  const double* jr = jac_reduced_.data();
  for (int part = 0; part < 2; ++part) {  // position rows, then tangent rows
    const int r0 = 3 * part;
    // theta_1: rigid rotation (e_z x v) minus the shift of every alpha_i.
    const double* v = out + r0;
    double col[3] = {-v[1], v[0], 0.0};
    for (int i = 0; i < na; ++i) {
      double in[3] = {jr[(r0 + 0) * ni + i], jr[(r0 + 1) * ni + i], jr[(r0 + 2) * ni + i]}, o3[3];
      rot(in, o3);
      for (int k = 0; k < 3; ++k) {
        jac[(r0 + k) * nj + i + 1] = o3[k];
        col[k] -= o3[k];
      }
    }
    for (int k = 0; k < 3; ++k) jac[(r0 + k) * nj + 0] = col[k];
    double dl1[3] = {0.0, 0.0, part == 0 ? 1.0 : 0.0};
    for (int t = 0; t < nt; ++t) {
      double in[3] = {jr[(r0 + 0) * ni + na + t], jr[(r0 + 1) * ni + na + t],
                      jr[(r0 + 2) * ni + na + t]},
             o3[3];
      rot(in, o3);
      const int j = free_joint[static_cast<size_t>(t)];
      for (int k = 0; k < 3; ++k) {
        jac[(r0 + k) * nj + j] += o3[k];
        if (!free_relative[static_cast<size_t>(t)]) dl1[k] -= o3[k];
      }
    }
    if (base_joint >= 0)
      for (int k = 0; k < 3; ++k) jac[(r0 + k) * nj + base_joint] += dl1[k];
  }
}

namespace detail {

std::vector<const char*> model_kernel_variants() { return runnable_builds(kContractBuilds, kNumContract); }

const char* model_kernel() { return kContractBuilds[contract_index()].name; }

bool use_model_kernel(const std::string& name) {
  return choose_build(kContractBuilds, kNumContract, name, contract_index());
}

}  // namespace detail

}  // namespace ctrkit
