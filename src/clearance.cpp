#include "ctrkit/clearance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "number_text.hpp"

namespace ctrkit {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Nodes of the backbone inside a closed-form segment (a helix): cubic Hermite
// interpolation between nodes this far apart is within 3e-7 m of the helix for
// curvatures up to 20 1/m (docs/clearance.md; the tests check 1e-7 m on niti6).
constexpr double kNodeSpacing = 8e-3;
// Lipschitz constants of the clearance along s (|dp/ds| = 1 on the model, to the
// interpolation's 1e-6 relative): the exact distance is 1-Lipschitz, its trilinear
// interpolation sqrt(3)-Lipschitz (each partial derivative at most 1); with room.
constexpr double kLipschitzExact = 1.01;
constexpr double kLipschitzGrid = 1.75;

static_assert(kMaxClearanceMinima <= kMaxBackbonePoints, "one derivative pass takes every minimum");

}  // namespace

struct BackboneClearance::Work final : ShapeRecorder {
  struct Node {
    double s;
    Vec3 p, t;
  };
  struct Sample {
    double s, f;
  };
  // The recorded pass, from the tip down, and the nodes ascending in s.
  std::vector<double> rec_s;
  std::vector<Transform> rec_G;
  std::vector<Node> nodes;
  std::vector<Sample> samples;
  TipSolution sol;
  int n = 0;
  double start[kMaxTubes] = {}, end[kMaxTubes] = {}, radius[kMaxTubes] = {};
  double breaks[2 * kMaxTubes] = {};
  int num_breaks = 0;
  double s_max = 0.0;
  size_t cursor = 0;  // the node interval of the last lookup

  void record(double s, const Transform& G, const double*) override {
    rec_s.push_back(s);
    rec_G.push_back(G);
  }
  double node_spacing() const override { return kNodeSpacing; }
};

BackboneClearance::BackboneClearance(const Robot& robot, std::shared_ptr<const Anatomy> anatomy,
                                     ClearanceSettings settings)
    : robot_(&robot), anatomy_(std::move(anatomy)), settings_(settings), work_(new Work) {
  if (!anatomy_ || anatomy_->num_meshes() == 0) throw std::invalid_argument("clearance: no anatomy");
  if (!settings_.exact && !anatomy_->field_info().built)
    throw std::invalid_argument("clearance: the anatomy has no distance grid (Anatomy::build_field), "
                                "or ask for exact distances");
  if (!(settings_.sample_spacing >= 1e-5 && settings_.sample_spacing <= settings_.coarse_spacing &&
        settings_.coarse_spacing <= 0.05))
    throw std::invalid_argument("clearance: need 0.01 mm <= sample_spacing <= coarse_spacing <= 50 mm, got " +
                                detail::format_g(settings_.sample_spacing * 1e3) + " and " +
                                detail::format_g(settings_.coarse_spacing * 1e3) + " mm");
  Work& W = *work_;
  W.n = robot.num_tubes();
  double longest = 0.0;
  for (int i = 0; i < W.n; ++i) {
    const Tube& t = robot.tube(i);
    if (!(t.outer_diameter > 0.0))
      throw std::invalid_argument("robot '" + robot.name() + "': tube '" + t.name +
                                  "' has no outer_diameter; the clearance needs every tube's");
    W.radius[i] = 0.5 * t.outer_diameter;
    longest += t.length();
  }
  lipschitz_ = settings_.exact ? kLipschitzExact : kLipschitzGrid;
  // Capacity: the backbone is at most every tube end to end (s_max <= sum of the
  // lengths); a pass records one node per step and per node spacing.
  const size_t nodes = static_cast<size_t>(longest / kNodeSpacing) + 64 * static_cast<size_t>(W.n) + 256;
  W.rec_s.reserve(nodes);
  W.rec_G.reserve(nodes);
  W.nodes.reserve(nodes);
  W.samples.reserve(static_cast<size_t>(longest / settings_.sample_spacing + longest / settings_.coarse_spacing) +
                    4 * static_cast<size_t>(W.n) + 16);
}

BackboneClearance::~BackboneClearance() = default;

void BackboneClearance::backbone_at(double s, Vec3& position, Vec3& tangent) const {
  const std::vector<Work::Node>& nd = work_->nodes;
  if (nd.empty()) throw std::logic_error("BackboneClearance::backbone_at before evaluate");
  if (s <= nd.front().s) {
    position = nd.front().p;
    tangent = nd.front().t;
    return;
  }
  if (s >= nd.back().s) {
    position = nd.back().p;
    tangent = nd.back().t;
    return;
  }
  // The node interval holding s: the last one or its successor (samples come in
  // order), else a binary search; then cubic Hermite.
  size_t lo = work_->cursor, hi = lo + 1;
  if (!(hi < nd.size() && nd[lo].s <= s && s <= nd[hi].s)) {
    if (hi + 1 < nd.size() && nd[hi].s <= s && s <= nd[hi + 1].s) {
      lo = hi;
      hi = lo + 1;
    } else {
      lo = 0;
      hi = nd.size() - 1;
      while (hi - lo > 1) {
        const size_t mid = (lo + hi) / 2;
        (nd[mid].s <= s ? lo : hi) = mid;
      }
    }
  }
  work_->cursor = lo;
  const Work::Node &a = nd[lo], &b = nd[hi];
  const double h = b.s - a.s, u = (s - a.s) / h, u2 = u * u, u3 = u2 * u;
  position = (2 * u3 - 3 * u2 + 1) * a.p + (h * (u3 - 2 * u2 + u)) * a.t + (3 * u2 - 2 * u3) * b.p +
             (h * (u3 - u2)) * b.t;
  const double inv = 1.0 / h;
  tangent = (6 * u2 - 6 * u) * inv * a.p + (3 * u2 - 4 * u + 1) * a.t + (6 * u - 6 * u2) * inv * b.p +
            (3 * u2 - 2 * u) * b.t;
  tangent.normalize();
}

void BackboneClearance::radius_at(double s, double& radius, int& tube) const {
  const Work& W = *work_;
  radius = 0.0;
  tube = -1;
  for (int i = 0; i < W.n; ++i)  // outermost first: the first present tube is the widest
    if (s >= W.start[i] - 1e-12 && s <= W.end[i] + 1e-12 && W.radius[i] > radius) {
      radius = W.radius[i];
      tube = i;
    }
}

double BackboneClearance::distance(const Vec3& x, Vec3& normal, ClearancePoint* detail) const {
  double d;
  if (settings_.exact) {
    const SurfacePoint sp = anatomy_->exact(x);
    d = sp.distance;
    normal = sp.normal;
    if (detail != nullptr) {
      detail->anatomy_point = sp.point;
      detail->mesh = sp.mesh;
    }
  } else {
    d = anatomy_->field(x, &normal);
    const double len = normal.norm();
    if (len > 0.0) normal /= len;
    if (detail != nullptr) {
      detail->anatomy_point = x - d * normal;
      detail->mesh = -1;
    }
  }
  return d;
}

double BackboneClearance::sample(double s, ClearancePoint* detail) {
  Vec3 p, t, normal;
  backbone_at(s, p, t);
  double r;
  int tube;
  radius_at(s, r, tube);
  const double f = distance(p, normal, detail) - r;
  ++result_.samples;
  if (detail != nullptr) {
    detail->clearance = f;
    detail->s = s;
    detail->tube = tube;
    detail->radius = r;
    detail->point = p;
    detail->normal = normal;
    detail->surface_point = p - r * normal;
  }
  return f;
}

const ClearanceResult& BackboneClearance::evaluate(const ForwardKinematics& fk, const double* q,
                                                   double threshold) {
  Work& W = *work_;
  ClearanceResult& res = result_;
  res = ClearanceResult();
  if (!fk.last().converged) return res;
  // The backbone's nodes: one shaped pass of the solution, recorded.
  W.rec_s.clear();
  W.rec_G.clear();
  const TipSolver& tips = fk.tip_solver();
  tips.solve(fk.psi(), kTipShape, W.sol, &W);
  // g(s) = base * bishop_tip * G(s)^-1, the rigid rotation c and l_1 (eq. 6) in base.
  TubePlacement place;
  robot_->place(q, place);
  Transform base;
  base.R = rot_z(fk.last().rotation);
  base.p = Vec3(0.0, 0.0, place.l1);
  const Transform B = base * W.sol.bishop_tip;
  W.nodes.clear();
  W.cursor = 0;
  for (size_t k = W.rec_s.size(); k-- > 0;) {
    if (!W.nodes.empty() && W.rec_s[k] - W.nodes.back().s <= 1e-12) continue;
    const Transform g = B * W.rec_G[k].inverse();
    W.nodes.push_back({W.rec_s[k], g.p, g.R.col(2)});
  }
  if (W.nodes.size() < 2) return res;
  for (const Work::Node& nd : W.nodes)
    if (!nd.p.allFinite() || !nd.t.allFinite()) return res;
  W.s_max = tips.segments().s_max();
  // Where each tube is present, and the arc lengths where the radius changes.
  W.num_breaks = 0;
  for (int i = 0; i < W.n; ++i) {
    W.start[i] = std::max(tips.offsets()[i], 0.0);
    W.end[i] = std::min(tips.offsets()[i] + robot_->tube(i).length(), W.s_max);
    if (W.start[i] > 0.0 && W.start[i] < W.s_max) W.breaks[W.num_breaks++] = W.start[i];
    if (W.end[i] > 0.0 && W.end[i] < W.s_max) W.breaks[W.num_breaks++] = W.end[i];
  }
  std::sort(W.breaks, W.breaks + W.num_breaks);

  // Screening samples (uniform, plus the breaks), then the fine samples of every
  // interval whose Lipschitz bound reaches below the threshold, all in s order.
  W.samples.clear();
  const double dc = settings_.coarse_spacing, df = settings_.sample_spacing;
  const int coarse = std::max(1, static_cast<int>(std::ceil(W.s_max / dc)));
  int next_break = 0;
  double sa = 0.0, fa = sample(0.0, nullptr);
  W.samples.push_back({sa, fa});
  for (int c = 1; c <= coarse; ++c) {
    const double target = c == coarse ? W.s_max : W.s_max * c / coarse;
    while (true) {
      double sb = target;
      const bool at_break = next_break < W.num_breaks && W.breaks[next_break] < target - 1e-12;
      if (at_break) sb = W.breaks[next_break++];
      if (sb - sa <= 1e-12) {
        if (!at_break) break;
        continue;
      }
      const double fb = sample(sb, nullptr);
      if (!std::isfinite(fb) || !std::isfinite(fa)) return res;
      if (0.5 * (fa + fb - lipschitz_ * (sb - sa)) < threshold) {
        const int pieces = static_cast<int>(std::ceil((sb - sa) / df));
        for (int k = 1; k < pieces; ++k) {
          const double s = sa + (sb - sa) * k / pieces;
          W.samples.push_back({s, sample(s, nullptr)});
        }
      }
      W.samples.push_back({sb, fb});
      sa = sb;
      fa = fb;
      if (!at_break) break;
    }
  }

  // Local minima below the threshold, each refined by the parabola through its
  // neighbours (not across a radius step); the smallest sample overall.
  const size_t ns = W.samples.size();
  size_t best = 0;
  for (size_t k = 1; k < ns; ++k)
    if (W.samples[k].f < W.samples[best].f) best = k;
  auto radius_of = [&](double s) {
    double r;
    int t;
    radius_at(s, r, t);
    return r;
  };
  auto refine = [&](size_t k, ClearancePoint& out) {
    double s = W.samples[k].s;
    if (k > 0 && k + 1 < ns) {
      const Work::Sample &a = W.samples[k - 1], &m = W.samples[k], &b = W.samples[k + 1];
      const double ra = radius_of(a.s), rm = radius_of(m.s), rb = radius_of(b.s);
      // Vertex of the parabola through the three samples.
      const double d1 = (m.f - a.f) / (m.s - a.s), d2 = (b.f - m.f) / (b.s - m.s);
      const double curv = (d2 - d1) / (b.s - a.s);
      if (ra == rm && rm == rb && curv > 0.0) {
        const double v = 0.5 * (a.s + m.s) - d1 / (2.0 * curv);
        if (v > a.s && v < b.s) s = v;
      }
    }
    sample(W.samples[k].s, &out);
    if (s != W.samples[k].s) {
      ClearancePoint p;
      sample(s, &p);
      if (p.clearance < out.clearance) out = p;
    }
  };
  for (size_t k = 0; k < ns; ++k) {
    const double f = W.samples[k].f;
    if (!(f < threshold)) continue;
    if ((k > 0 && W.samples[k - 1].f < f) || (k + 1 < ns && W.samples[k + 1].f < f)) continue;
    if (k > 0 && W.samples[k - 1].f == f) continue;  // a plateau counts once
    // Insert, smallest first, keeping at most kMaxClearanceMinima.
    int pos = res.num_minima;
    while (pos > 0 && res.minima[pos - 1].clearance > f) --pos;
    if (pos >= kMaxClearanceMinima) continue;
    ClearancePoint p;
    refine(k, p);
    const int last = std::min(res.num_minima, kMaxClearanceMinima - 1);
    for (int j = last; j > pos; --j) res.minima[j] = res.minima[j - 1];
    res.minima[pos] = p;
    res.num_minima = std::min(res.num_minima + 1, kMaxClearanceMinima);
  }
  if (res.num_minima > 0 && res.minima[0].clearance <= W.samples[best].f)
    res.closest = res.minima[0];
  else
    refine(best, res.closest);
  res.valid = std::isfinite(res.closest.clearance);
  return res;
}

void BackboneClearance::gradients(LoadedForwardKinematics& lfk, double* gradient, LoadedDerivatives* tip) {
  gradients_of(lfk, result_.minima, result_.num_minima, gradient, tip);
}

void BackboneClearance::gradients_of(LoadedForwardKinematics& lfk, const ClearancePoint* points, int count,
                                     double* gradient, LoadedDerivatives* tip) const {
  const int nj = robot_->num_joints();
  if (count < 0 || count > kMaxClearanceMinima)
    throw std::invalid_argument("clearance gradients: at most " + std::to_string(kMaxClearanceMinima) + " points");
  if (count == 0 && tip == nullptr) return;
  double s[kMaxClearanceMinima] = {};
  for (int r = 0; r < count; ++r) s[r] = points[r].s;
  double J[kMaxClearanceMinima * 3 * kMaxJoints];
  lfk.backbone_jacobians(s, count, J, tip);
  for (int r = 0; r < count; ++r) {
    const Vec3& n = points[r].normal;
    for (int j = 0; j < nj; ++j) {
      double g = 0.0;
      for (int k = 0; k < 3; ++k) g += n[k] * J[(3 * r + k) * nj + j];
      gradient[r * nj + j] = g;
    }
  }
}

const ClearanceResult* JointClearance::at(const double* q, double threshold) {
  if (!fk_.solve(q).converged) return nullptr;
  return &clearance_.evaluate(fk_, q, threshold);
}

void JointClearance::gradients(const double* q, double* gradient) {
  loaded_.solve(q, TipWrench{});
  clearance_.gradients(loaded_, gradient);
}

void JointClearance::smallest(const double* q, std::size_t rows, double* out) {
  const int nj = robot().num_joints();
  for (std::size_t r = 0; r < rows; ++r) {
    const ClearanceResult* c = at(q + r * nj, std::numeric_limits<double>::infinity());
    out[r] = c != nullptr ? c->closest.clearance : std::numeric_limits<double>::quiet_NaN();
  }
}

}  // namespace ctrkit
