#include "ctrkit/anatomy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "ctrkit/parallel_rows.hpp"
#include "number_text.hpp"

namespace ctrkit {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A triangle whose area is below this fraction of the mesh's extent squared is
// degenerate (its corners are collinear to rounding).
constexpr double kDegenerateArea = 1e-12;
// Leaves of the hierarchy hold at most this many triangles.
constexpr int kLeafSize = 4;
// Deepest traversal: median splits keep the tree balanced (depth ~ log2 of the
// triangles, 20 for the largest mesh allowed); the stack is far deeper than that.
constexpr int kStackDepth = 128;
// Fine cells per brick side, fine nodes per brick.
constexpr int kBrickCells = 8;
constexpr int kBrickSide = kBrickCells + 1;
constexpr int kBrickNodes = kBrickSide * kBrickSide * kBrickSide;
// The grid's memory is capped (a huge box at a fine spacing is a settings mistake).
constexpr double kMaxGridBytes = 1.5e9;

// Closest-point regions of a triangle (corners A, B, C = 0, 1, 2).
enum Feature { kFace = 0, kVertexA, kVertexB, kVertexC, kEdgeAB, kEdgeBC, kEdgeCA };

// The closest point of triangle abc to p and its region (Ericson, Real-Time
// Collision Detection, 5.1.5: Voronoi regions by barycentric tests).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int& feature) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    feature = kVertexA;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    feature = kVertexB;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    feature = kEdgeAB;
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    feature = kVertexC;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    feature = kEdgeCA;
    return a + (d2 / (d2 - d6)) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
    feature = kEdgeBC;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  feature = kFace;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double box_distance2(const Vec3& x, const double* lo, const double* hi) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double e = std::max(std::max(lo[a] - x[a], x[a] - hi[a]), 0.0);
    d2 += e * e;
  }
  return d2;
}

std::string mm(const Vec3& v) {
  return "(" + detail::format_g(v.x() * 1e3, 6) + ", " + detail::format_g(v.y() * 1e3, 6) + ", " +
         detail::format_g(v.z() * 1e3, 6) + ") mm";
}

}  // namespace

struct AnatomyMesh::Node {
  double lo[3], hi[3];
  int a = 0;  // inner: left child; leaf: first triangle (leaf order)
  int b = 0;  // inner: right child; leaf: -count
};

AnatomyMesh::AnatomyMesh(std::string name, const double* vertices, long num_vertices,
                         const long* triangles, long num_triangles, AnatomySide side,
                         const MeshLimits& limits)
    : name_(std::move(name)), side_(side) {
  auto fail = [&](const std::string& what) { throw AnatomyError(name_ + ": " + what); };
  if (num_triangles <= 0 || num_vertices <= 0) fail("the mesh has no triangles");
  if (num_triangles > limits.max_triangles)
    fail(std::to_string(num_triangles) + " triangles, more than the budget of " +
         std::to_string(limits.max_triangles) + " (simplify the mesh, e.g. decimate it)");
  for (long v = 0; v < num_vertices; ++v)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(vertices[3 * v + a]))
        fail("vertex " + std::to_string(v) + " has a non-finite coordinate (" +
             detail::format_g(vertices[3 * v + a]) + ")");
  for (long t = 0; t < num_triangles; ++t)
    for (int j = 0; j < 3; ++j) {
      const long i = triangles[3 * t + j];
      if (i < 0 || i >= num_vertices)
        fail("triangle " + std::to_string(t) + " refers to vertex " + std::to_string(i) + ", but there are " +
             std::to_string(num_vertices));
    }
  // The extent: only the vertices the triangles use.
  lo_ = Vec3::Constant(kInf);
  hi_ = Vec3::Constant(-kInf);
  for (long t = 0; t < 3 * num_triangles; ++t) {
    const double* v = vertices + 3 * triangles[t];
    for (int a = 0; a < 3; ++a) {
      lo_[a] = std::min(lo_[a], v[a]);
      hi_[a] = std::max(hi_[a], v[a]);
    }
  }
  const double extent = (hi_ - lo_).maxCoeff();
  if (!(extent >= limits.min_extent && extent <= limits.max_extent))
    fail("the mesh is " + detail::format_g(extent * 1e3, 4) + " mm across (its largest bounding-box side), " +
         "outside the " + detail::format_g(limits.min_extent * 1e3, 4) + " mm to " +
         detail::format_g(limits.max_extent, 4) + " m of any robot's anatomy: check its units (m or mm)");

  // Weld vertices with identical coordinates (the order of first use is kept).
  std::vector<long> by_coord(static_cast<size_t>(num_vertices));
  std::iota(by_coord.begin(), by_coord.end(), 0L);
  auto key_less = [&](long i, long j) {
    const double *u = vertices + 3 * i, *w = vertices + 3 * j;
    if (u[0] != w[0]) return u[0] < w[0];
    if (u[1] != w[1]) return u[1] < w[1];
    if (u[2] != w[2]) return u[2] < w[2];
    return i < j;
  };
  std::sort(by_coord.begin(), by_coord.end(), key_less);
  std::vector<long> canonical(static_cast<size_t>(num_vertices));
  for (size_t k = 0; k < by_coord.size(); ++k) {
    const long i = by_coord[k];
    const bool same = k > 0 && vertices[3 * i] == vertices[3 * by_coord[k - 1]] &&
                      vertices[3 * i + 1] == vertices[3 * by_coord[k - 1] + 1] &&
                      vertices[3 * i + 2] == vertices[3 * by_coord[k - 1] + 2];
    canonical[static_cast<size_t>(i)] = same ? canonical[static_cast<size_t>(by_coord[k - 1])] : i;
  }
  std::vector<int> new_index(static_cast<size_t>(num_vertices), -1);
  tri_.reserve(static_cast<size_t>(num_triangles));
  input_index_.reserve(static_cast<size_t>(num_triangles));
  const double min_area2 = std::pow(kDegenerateArea * extent * extent, 2);
  for (long t = 0; t < num_triangles; ++t) {
    std::array<int, 3> tri;
    for (int j = 0; j < 3; ++j) {
      const long c = canonical[static_cast<size_t>(triangles[3 * t + j])];
      int& ni = new_index[static_cast<size_t>(c)];
      if (ni < 0) {
        ni = static_cast<int>(vertex_.size());
        vertex_.emplace_back(vertices[3 * c], vertices[3 * c + 1], vertices[3 * c + 2]);
      }
      tri[j] = ni;
    }
    const Vec3 &a = vertex_[static_cast<size_t>(tri[0])], &b = vertex_[static_cast<size_t>(tri[1])],
               &c = vertex_[static_cast<size_t>(tri[2])];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0])
      fail("triangle " + std::to_string(t) + " is degenerate (two of its corners are the point " +
           mm(tri[0] == tri[1] || tri[0] == tri[2] ? a : b) + ")");
    if ((b - a).cross(c - a).squaredNorm() / 4.0 <= min_area2)
      fail("triangle " + std::to_string(t) + " is degenerate (zero area: its corners " + mm(a) + ", " + mm(b) +
           ", " + mm(c) + " are collinear)");
    tri_.push_back(tri);
    input_index_.push_back(t);
  }

  // Edges: every directed edge (corner j -> j + 1), sorted by its undirected key.
  struct Edge {
    int lo, hi;     // vertex indices, lo < hi
    bool forward;   // lo -> hi in its triangle
    int tri, corner;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * tri_.size());
  for (size_t t = 0; t < tri_.size(); ++t)
    for (int j = 0; j < 3; ++j) {
      const int u = tri_[t][static_cast<size_t>(j)], w = tri_[t][static_cast<size_t>((j + 1) % 3)];
      edges.push_back({std::min(u, w), std::max(u, w), u < w, static_cast<int>(t), j});
    }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi != y.hi ? x.hi < y.hi : x.tri < y.tri;
  });
  long boundary = 0, shared_many = 0, misoriented = 0;
  size_t first_boundary = 0, first_many = 0, first_misoriented = 0;
  for (size_t k = 0; k < edges.size();) {
    size_t e = k + 1;
    while (e < edges.size() && edges[e].lo == edges[k].lo && edges[e].hi == edges[k].hi) ++e;
    const size_t count = e - k;
    if (count == 1) {
      if (boundary++ == 0) first_boundary = k;
    } else if (count > 2) {
      if (shared_many++ == 0) first_many = k;
    } else if (edges[k].forward == edges[k + 1].forward) {
      if (misoriented++ == 0) first_misoriented = k;
    }
    k = e;
  }
  auto edge_text = [&](size_t k) {
    return "the edge from " + mm(vertex_[static_cast<size_t>(edges[k].lo)]) + " to " +
           mm(vertex_[static_cast<size_t>(edges[k].hi)]);
  };
  closed_ = boundary == 0 && shared_many == 0;
  if (side_ == AnatomySide::kInside && boundary > 0)
    fail("the surface is open: " + std::to_string(boundary) + " edges belong to one triangle only, e.g. " +
         edge_text(first_boundary) + "; side: inside needs a closed surface");
  if (side_ == AnatomySide::kInside && shared_many > 0)
    fail("the surface is not a manifold: " + std::to_string(shared_many) +
         " edges are shared by more than two triangles, e.g. " + edge_text(first_many) +
         "; side: inside needs a closed surface");
  if (closed_ && misoriented > 0)
    fail("the triangles are not consistently oriented: " + std::to_string(misoriented) +
         " edges are run the same way by both their triangles, e.g. " + edge_text(first_misoriented));

  if (closed_) {
    // Divergence theorem; turn the surface outward when the file winds it inward.
    double six_v = 0.0;
    for (const auto& t : tri_)
      six_v += vertex_[static_cast<size_t>(t[0])].dot(
          vertex_[static_cast<size_t>(t[1])].cross(vertex_[static_cast<size_t>(t[2])]));
    volume_ = six_v / 6.0;
    if (!(std::fabs(volume_) > 1e-9 * extent * extent * extent))
      fail("the closed surface encloses no volume (" + detail::format_g(volume_ * 1e9, 4) + " mm^3)");
    if (volume_ < 0.0) {
      volume_ = -volume_;
      for (auto& t : tri_) std::swap(t[1], t[2]);
      for (auto& e : edges) {
        // corner j -> j + 1 of the flipped triangle: (0,1)->(0,2), (1,2)->(2,1), (2,0)->(1,0)
        e.forward = !e.forward;
        e.corner = e.corner == 0 ? 2 : e.corner == 1 ? 1 : 0;
      }
    }
    // Pseudonormals: faces, edges (sum of the two faces), vertices (angle-weighted).
    face_normal_.resize(tri_.size());
    vertex_normal_.assign(vertex_.size(), Vec3::Zero());
    edge_normal_.resize(tri_.size());
    for (size_t t = 0; t < tri_.size(); ++t) {
      const Vec3* v[3] = {&vertex_[static_cast<size_t>(tri_[t][0])], &vertex_[static_cast<size_t>(tri_[t][1])],
                          &vertex_[static_cast<size_t>(tri_[t][2])]};
      face_normal_[t] = (*v[1] - *v[0]).cross(*v[2] - *v[0]).normalized();
      for (int j = 0; j < 3; ++j) {
        const Vec3 e1 = (*v[(j + 1) % 3] - *v[j]).normalized(), e2 = (*v[(j + 2) % 3] - *v[j]).normalized();
        const double angle = std::acos(std::min(1.0, std::max(-1.0, e1.dot(e2))));
        vertex_normal_[static_cast<size_t>(tri_[t][static_cast<size_t>(j)])] += angle * face_normal_[t];
      }
    }
    for (size_t k = 0; k < edges.size(); k += 2) {
      const Vec3 sum = face_normal_[static_cast<size_t>(edges[k].tri)] + face_normal_[static_cast<size_t>(edges[k + 1].tri)];
      edge_normal_[static_cast<size_t>(edges[k].tri)][static_cast<size_t>(edges[k].corner)] = sum;
      edge_normal_[static_cast<size_t>(edges[k + 1].tri)][static_cast<size_t>(edges[k + 1].corner)] = sum;
    }
  }
  build_hierarchy();
}

AnatomyMesh::~AnatomyMesh() = default;

void AnatomyMesh::build_hierarchy() {
  const size_t nt = tri_.size();
  order_.resize(nt);
  std::iota(order_.begin(), order_.end(), 0);
  std::vector<Vec3> centroid(nt);
  for (size_t t = 0; t < nt; ++t)
    centroid[t] = (vertex_[static_cast<size_t>(tri_[t][0])] + vertex_[static_cast<size_t>(tri_[t][1])] +
                   vertex_[static_cast<size_t>(tri_[t][2])]) / 3.0;
  node_.clear();
  node_.reserve(2 * nt / kLeafSize + 2);
  // Iterative build: (node, begin, end) ranges of order_.
  struct Range {
    int node, begin, end;
  };
  std::vector<Range> todo;
  node_.emplace_back();
  todo.push_back({0, 0, static_cast<int>(nt)});
  while (!todo.empty()) {
    const Range r = todo.back();
    todo.pop_back();
    Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf), clo = lo, chi = hi;
    for (int k = r.begin; k < r.end; ++k) {
      const auto& t = tri_[static_cast<size_t>(order_[static_cast<size_t>(k)])];
      for (int j = 0; j < 3; ++j) {
        lo = lo.cwiseMin(vertex_[static_cast<size_t>(t[static_cast<size_t>(j)])]);
        hi = hi.cwiseMax(vertex_[static_cast<size_t>(t[static_cast<size_t>(j)])]);
      }
      clo = clo.cwiseMin(centroid[static_cast<size_t>(order_[static_cast<size_t>(k)])]);
      chi = chi.cwiseMax(centroid[static_cast<size_t>(order_[static_cast<size_t>(k)])]);
    }
    Node& nd = node_[static_cast<size_t>(r.node)];
    for (int a = 0; a < 3; ++a) {
      nd.lo[a] = lo[a];
      nd.hi[a] = hi[a];
    }
    if (r.end - r.begin <= kLeafSize) {
      nd.a = r.begin;
      nd.b = -(r.end - r.begin);
      continue;
    }
    int axis = 0;
    const Vec3 span = chi - clo;
    if (span[1] > span[axis]) axis = 1;
    if (span[2] > span[axis]) axis = 2;
    const int mid = (r.begin + r.end) / 2;
    std::nth_element(order_.begin() + r.begin, order_.begin() + mid, order_.begin() + r.end,
                     [&](int i, int j) { return centroid[static_cast<size_t>(i)][axis] < centroid[static_cast<size_t>(j)][axis]; });
    const int left = static_cast<int>(node_.size());
    node_.emplace_back();
    node_.emplace_back();
    node_[static_cast<size_t>(r.node)].a = left;
    node_[static_cast<size_t>(r.node)].b = left + 1;
    todo.push_back({left, r.begin, mid});
    todo.push_back({left + 1, mid, r.end});
  }
  corner_.resize(nt);
  leaf_of_input_.assign(static_cast<size_t>(input_index_.back() + 1), -1);
  for (size_t k = 0; k < nt; ++k) leaf_of_input_[static_cast<size_t>(input_index_[static_cast<size_t>(order_[k])])] = static_cast<int>(k);
  for (size_t k = 0; k < nt; ++k) {
    const auto& t = tri_[static_cast<size_t>(order_[k])];
    corner_[k] = {vertex_[static_cast<size_t>(t[0])], vertex_[static_cast<size_t>(t[1])], vertex_[static_cast<size_t>(t[2])]};
  }
}

void AnatomyMesh::finish(const Vec3& x, long tri, const Vec3& c, int feature, SurfacePoint& out) const {
  const Vec3 d = x - c;
  const double dist = d.norm();
  out.point = c;
  out.triangle = input_index_[static_cast<size_t>(tri)];
  if (!closed_) {  // an open obstacle: unsigned
    out.distance = dist;
    out.normal = dist > 0.0 ? Vec3(d / dist) : Vec3::Zero();
    return;
  }
  const auto& t = tri_[static_cast<size_t>(tri)];
  Vec3 pn;
  switch (feature) {
    case kVertexA: pn = vertex_normal_[static_cast<size_t>(t[0])]; break;
    case kVertexB: pn = vertex_normal_[static_cast<size_t>(t[1])]; break;
    case kVertexC: pn = vertex_normal_[static_cast<size_t>(t[2])]; break;
    case kEdgeAB: pn = edge_normal_[static_cast<size_t>(tri)][0]; break;
    case kEdgeBC: pn = edge_normal_[static_cast<size_t>(tri)][1]; break;
    case kEdgeCA: pn = edge_normal_[static_cast<size_t>(tri)][2]; break;
    default: pn = face_normal_[static_cast<size_t>(tri)]; break;
  }
  const double outward = d.dot(pn) >= 0.0 ? 1.0 : -1.0;  // +: outside the closed surface
  const double side = side_ == AnatomySide::kOutside ? 1.0 : -1.0;  // the robot's side of it
  out.distance = side * outward * dist;
  out.normal = dist > 0.0 ? Vec3((side * outward / dist) * d) : Vec3(side * pn.normalized());
}

bool AnatomyMesh::closest(const Vec3& x, SurfacePoint& out, double bound) const {
  return closest_near(x, -1, out, bound);
}

bool AnatomyMesh::closest_near(const Vec3& x, long hint, SurfacePoint& out, double bound) const {
  if (node_.empty() || !x.allFinite()) return false;
  double best2 = bound < kInf ? bound * bound : kInf;
  long best = -1;
  Vec3 best_c = Vec3::Zero();
  int best_feature = kFace;
  if (hint >= 0 && hint < static_cast<long>(leaf_of_input_.size()) && leaf_of_input_[static_cast<size_t>(hint)] >= 0) {
    const int k = leaf_of_input_[static_cast<size_t>(hint)];
    const auto& c = corner_[static_cast<size_t>(k)];
    const Vec3 p = closest_on_triangle(x, c[0], c[1], c[2], best_feature);
    const double d2 = (x - p).squaredNorm();
    if (d2 <= best2) {
      best2 = d2;
      best = order_[static_cast<size_t>(k)];
      best_c = p;
    }
  }
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[kStackDepth];
  int top = 0;
  const double root2 = box_distance2(x, node_[0].lo, node_[0].hi);
  if (root2 <= best2) stack[top++] = {0, root2};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 > best2) continue;
    const Node& nd = node_[static_cast<size_t>(e.node)];
    if (nd.b <= 0) {
      for (int k = nd.a; k < nd.a - nd.b; ++k) {
        const auto& c = corner_[static_cast<size_t>(k)];
        int feature;
        const Vec3 p = closest_on_triangle(x, c[0], c[1], c[2], feature);
        const double d2 = (x - p).squaredNorm();
        if (d2 < best2 || (best < 0 && d2 <= best2)) {
          best2 = d2;
          best = order_[static_cast<size_t>(k)];
          best_c = p;
          best_feature = feature;
        }
      }
      continue;
    }
    const Node &l = node_[static_cast<size_t>(nd.a)], &r = node_[static_cast<size_t>(nd.b)];
    const double dl = box_distance2(x, l.lo, l.hi), dr = box_distance2(x, r.lo, r.hi);
    // The nearer child is popped first; a child farther than the best is never pushed.
    const bool left_first = dl <= dr;
    const Entry near{left_first ? nd.a : nd.b, left_first ? dl : dr};
    const Entry far{left_first ? nd.b : nd.a, left_first ? dr : dl};
    if (far.d2 <= best2 && top < kStackDepth) stack[top++] = far;
    if (near.d2 <= best2 && top < kStackDepth) stack[top++] = near;
  }
  if (best < 0) return false;
  finish(x, best, best_c, best_feature, out);
  return true;
}

SurfacePoint AnatomyMesh::closest_brute_force(const Vec3& x) const {
  SurfacePoint out;
  double best2 = kInf;
  long best = -1;
  Vec3 best_c = Vec3::Zero();
  int best_feature = kFace;
  for (size_t t = 0; t < tri_.size(); ++t) {
    int feature;
    const Vec3 p = closest_on_triangle(x, vertex_[static_cast<size_t>(tri_[t][0])],
                                       vertex_[static_cast<size_t>(tri_[t][1])],
                                       vertex_[static_cast<size_t>(tri_[t][2])], feature);
    const double d2 = (x - p).squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      best = static_cast<long>(t);
      best_c = p;
      best_feature = feature;
    }
  }
  if (best >= 0) finish(x, best, best_c, best_feature, out);
  return out;
}

// ---------------------------------------------------------------------------
// The distance grid: bricks of kBrickCells^3 fine cells; each brick either holds
// its kBrickNodes fine values (floats) or is read from the coarse grid of brick
// corners. A brick is fine when its centre's signed distance c satisfies
// -(r + h) <= c <= band + r (r: half the brick diagonal), so that by the
// 1-Lipschitz property every coarse brick lies wholly above the band or below -h,
// and so does its coarse interpolation (a convex combination of its corners).
struct Anatomy::Grid {
  Vec3 origin = Vec3::Zero();
  double h = 0.0, H = 0.0, inv_h = 0.0, inv_H = 0.0;
  int nb[3] = {0, 0, 0};
  std::vector<float> coarse;  // (nb0+1)(nb1+1)(nb2+1) corners
  std::vector<int> brick;     // nb0 nb1 nb2: index into fine / kBrickNodes, or -1
  std::vector<float> fine;
  Vec3 lower = Vec3::Zero(), upper = Vec3::Zero();
};

Anatomy::Anatomy() = default;
Anatomy::~Anatomy() = default;

void Anatomy::add(std::shared_ptr<const AnatomyMesh> mesh) {
  if (!mesh) throw std::invalid_argument("Anatomy::add: no mesh");
  has_lumen_ = has_lumen_ || mesh->side() == AnatomySide::kInside;
  meshes_.push_back(std::move(mesh));
  grid_.reset();
  info_ = AnatomyFieldInfo();
}

long Anatomy::num_triangles() const {
  long n = 0;
  for (const auto& m : meshes_) n += m->num_triangles();
  return n;
}

SurfacePoint Anatomy::exact(const Vec3& x) const {
  SurfacePoint best;
  if (!x.allFinite()) {
    best.distance = std::numeric_limits<double>::quiet_NaN();
    return best;
  }
  for (int k = 0; k < num_meshes(); ++k) {
    SurfacePoint sp;
    if (meshes_[static_cast<size_t>(k)]->closest(x, sp) && sp.distance < best.distance) {
      best = sp;
      best.mesh = k;
    }
  }
  return best;
}

namespace {

// Exact signed distance at a sequence of nearby points: each mesh is searched only
// within its last distance plus the step (d is 1-Lipschitz), which prunes most of
// the hierarchy.
class Walker {
 public:
  explicit Walker(const std::vector<std::shared_ptr<const AnatomyMesh>>& meshes) : meshes_(meshes) {
    last_.assign(meshes.size(), kInf);
    hint_.assign(meshes.size(), -1);
    active_.assign(meshes.size(), 1);
  }
  // Only the meshes that can attain the minimum in a ball of radius r about c: one
  // whose distance at c less r exceeds the smallest distance at c plus r never does
  // (each distance is 1-Lipschitz), so a brick far from some meshes skips them.
  void restrict_to_ball(const Vec3& c, double r) {
    double d[64];
    const size_t n = std::min<size_t>(meshes_.size(), 64);
    double lowest = kInf;
    for (size_t k = 0; k < n; ++k) {
      SurfacePoint sp;
      meshes_[k]->closest(c, sp);
      d[k] = sp.distance;
      lowest = std::min(lowest, d[k]);
    }
    for (size_t k = 0; k < n; ++k) {
      const char on = d[k] - r <= lowest + r;
      if (!on) last_[k] = kInf;  // its next query is unbounded
      active_[k] = on;
    }
  }
  double at(const Vec3& x) {
    const double step = have_ ? (x - prev_).norm() : kInf;
    double best = kInf;
    for (size_t k = 0; k < meshes_.size(); ++k) {
      if (!active_[k]) continue;
      SurfacePoint sp;
      const double bound = last_[k] + step;
      if (!meshes_[k]->closest_near(x, hint_[k], sp, bound * (1.0 + 1e-12) + 1e-15)) meshes_[k]->closest(x, sp);
      last_[k] = std::fabs(sp.distance);
      hint_[k] = sp.triangle;
      best = std::min(best, sp.distance);
    }
    prev_ = x;
    have_ = true;
    return best;
  }

 private:
  const std::vector<std::shared_ptr<const AnatomyMesh>>& meshes_;
  std::vector<double> last_;
  std::vector<long> hint_;  // each mesh's closest triangle at the last point
  std::vector<char> active_;
  Vec3 prev_ = Vec3::Zero();
  bool have_ = false;
};

}  // namespace

void Anatomy::build_field(const AnatomyFieldSettings& s) {
  const auto t0 = std::chrono::steady_clock::now();
  if (meshes_.empty()) throw std::invalid_argument("Anatomy::build_field: no mesh");
  if (!(s.spacing >= 1e-5 && s.spacing <= 1e-2))
    throw std::invalid_argument("anatomy grid spacing must be in [0.01, 10] mm, got " +
                                detail::format_g(s.spacing * 1e3) + " mm");
  if (!(s.band >= s.spacing && s.band <= 0.05))
    throw std::invalid_argument("anatomy grid band must be in [spacing, 50 mm], got " +
                                detail::format_g(s.band * 1e3) + " mm");
  auto g = std::make_unique<Grid>();
  g->h = s.spacing;
  g->H = kBrickCells * s.spacing;
  g->inv_h = 1.0 / g->h;
  g->inv_H = 1.0 / g->H;
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  for (const auto& m : meshes_) {
    lo = lo.cwiseMin(m->lower());
    hi = hi.cwiseMax(m->upper());
  }
  const double pad = s.band + g->H;
  double bricks = 1.0;
  for (int a = 0; a < 3; ++a) {
    g->nb[a] = static_cast<int>(std::ceil((hi[a] - lo[a] + 2.0 * pad) * g->inv_H));
    bricks *= g->nb[a];
  }
  g->origin = lo - Vec3::Constant(pad);
  g->lower = g->origin;
  for (int a = 0; a < 3; ++a) g->upper[a] = g->origin[a] + g->nb[a] * g->H;
  const double coarse_bytes = bricks * (4.0 + 4.0) + 4.0 * (g->nb[0] + 1.0) * (g->nb[1] + 1.0) * (g->nb[2] + 1.0);
  if (coarse_bytes > kMaxGridBytes)
    throw std::invalid_argument("the anatomy grid would need " + detail::format_g(coarse_bytes / 1e9, 3) +
                                " GB for its " + detail::format_g(bricks, 3) + " bricks: use a coarser spacing");
  const int n0 = g->nb[0], n1 = g->nb[1], n2 = g->nb[2];
  const long corners = static_cast<long>(n0 + 1) * (n1 + 1) * (n2 + 1);
  g->coarse.assign(static_cast<size_t>(corners), 0.0f);
  std::vector<float> centre(static_cast<size_t>(bricks));
  // A row below is a plane of the grid (or a brick): worth a thread alone.
  constexpr std::size_t kRowPerThread = 1;
  // Corners and centres, slab by slab (x index) on all threads.
  parallel_rows(static_cast<std::size_t>(n0 + 1), s.threads, [&](std::size_t first, std::size_t last) {
    const long begin = static_cast<long>(first), end = static_cast<long>(last);
    Walker w(meshes_);
    for (long i = begin; i < end; ++i)
      for (int j = 0; j <= n1; ++j)
        for (int k = 0; k <= n2; ++k) {
          const Vec3 x = g->origin + g->H * Vec3(static_cast<double>(i), j, k);
          g->coarse[static_cast<size_t>((i * (n1 + 1) + j) * (n2 + 1) + k)] = static_cast<float>(w.at(x));
        }
  }, kRowPerThread);
  parallel_rows(static_cast<std::size_t>(n0), s.threads, [&](std::size_t first, std::size_t last) {
    const long begin = static_cast<long>(first), end = static_cast<long>(last);
    Walker w(meshes_);
    for (long i = begin; i < end; ++i)
      for (int j = 0; j < n1; ++j)
        for (int k = 0; k < n2; ++k) {
          const Vec3 x = g->origin + g->H * Vec3(i + 0.5, j + 0.5, k + 0.5);
          centre[static_cast<size_t>((i * n1 + j) * n2 + k)] = static_cast<float>(w.at(x));
        }
  }, kRowPerThread);
  const double r = 0.5 * std::sqrt(3.0) * g->H;
  g->brick.assign(static_cast<size_t>(bricks), -1);
  std::vector<long> fine_bricks;
  for (long b = 0; b < static_cast<long>(bricks); ++b) {
    const double c = centre[static_cast<size_t>(b)];
    if (c >= -(r + g->h) && c <= s.band + r) {
      g->brick[static_cast<size_t>(b)] = static_cast<int>(fine_bricks.size());
      fine_bricks.push_back(b);
    }
  }
  const double fine_bytes = 4.0 * kBrickNodes * static_cast<double>(fine_bricks.size());
  if (coarse_bytes + fine_bytes > kMaxGridBytes)
    throw std::invalid_argument("the anatomy grid would need " + detail::format_g((coarse_bytes + fine_bytes) / 1e9, 3) +
                                " GB (" + std::to_string(fine_bricks.size()) +
                                " fine bricks): use a coarser spacing or a narrower band");
  g->fine.assign(fine_bricks.size() * kBrickNodes, 0.0f);
  parallel_rows(fine_bricks.size(), s.threads, [&](std::size_t first, std::size_t last) {
    const long begin = static_cast<long>(first), end = static_cast<long>(last);
    Walker w(meshes_);
    for (long f = begin; f < end; ++f) {
      const long b = fine_bricks[static_cast<size_t>(f)];
      const long bi = b / (static_cast<long>(n1) * n2), bj = (b / n2) % n1, bk = b % n2;
      const Vec3 base = g->origin + g->H * Vec3(static_cast<double>(bi), static_cast<double>(bj), static_cast<double>(bk));
      float* v = &g->fine[static_cast<size_t>(f) * kBrickNodes];
      w.restrict_to_ball(base + Vec3::Constant(0.5 * g->H), r);
      for (int i = 0; i < kBrickSide; ++i)
        for (int j = 0; j < kBrickSide; ++j)
          for (int k = 0; k < kBrickSide; ++k) {
            const int kk = (j & 1) ? kBrickCells - k : k;  // serpentine: neighbours stay adjacent
            v[(i * kBrickSide + j) * kBrickSide + kk] = static_cast<float>(w.at(base + g->h * Vec3(i, j, kk)));
          }
    }
  }, kRowPerThread);
  info_ = AnatomyFieldInfo();
  info_.built = true;
  info_.spacing = g->h;
  info_.band = s.band;
  info_.lower = g->lower;
  info_.upper = g->upper;
  info_.bricks = static_cast<long>(bricks);
  info_.fine_bricks = static_cast<long>(fine_bricks.size());
  info_.fine_nodes = static_cast<long>(fine_bricks.size()) * kBrickNodes;
  info_.bytes = coarse_bytes + fine_bytes;
  grid_ = std::move(g);
  info_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Anatomy::field(const Vec3& x, Vec3* gradient) const {
  if (!grid_) throw std::logic_error("Anatomy::field before build_field");
  const Grid& g = *grid_;
  double u[3];
  int b[3];
  bool inside = true;
  for (int a = 0; a < 3; ++a) {
    u[a] = (x[a] - g.origin[a]) * g.inv_H;
    inside = inside && u[a] >= 0.0 && u[a] < g.nb[a];  // false for NaN
  }
  if (!inside) {
    if (!x.allFinite()) {
      if (gradient != nullptr) gradient->setConstant(std::numeric_limits<double>::quiet_NaN());
      return std::numeric_limits<double>::quiet_NaN();
    }
    if (has_lumen_) {
      const SurfacePoint sp = exact(x);
      if (gradient != nullptr) *gradient = sp.normal;
      return sp.distance;
    }
    // Obstacles only: at least the distance to the nearest mesh's bounding box,
    // which is beyond the grid's padding (> band).
    double d2 = kInf;
    for (const auto& m : meshes_) d2 = std::min(d2, box_distance2(x, m->lower().data(), m->upper().data()));
    if (gradient != nullptr) gradient->setZero();
    return std::sqrt(d2);
  }
  for (int a = 0; a < 3; ++a) {
    b[a] = std::min(static_cast<int>(u[a]), g.nb[a] - 1);
    u[a] -= b[a];
  }
  const int fine = g.brick[static_cast<size_t>((static_cast<long>(b[0]) * g.nb[1] + b[1]) * g.nb[2] + b[2])];
  const float* v;
  long s0, s1;  // strides of the first two axes
  int c[3];
  double t[3], scale;
  if (fine >= 0) {
    v = &g.fine[static_cast<size_t>(fine) * kBrickNodes];
    s0 = kBrickSide * kBrickSide;
    s1 = kBrickSide;
    for (int a = 0; a < 3; ++a) {
      const double f = u[a] * kBrickCells;
      c[a] = std::min(static_cast<int>(f), kBrickCells - 1);
      t[a] = f - c[a];
    }
    scale = g.inv_h;
  } else {
    v = g.coarse.data();
    s1 = g.nb[2] + 1;
    s0 = static_cast<long>(g.nb[1] + 1) * s1;
    for (int a = 0; a < 3; ++a) {
      c[a] = b[a];
      t[a] = u[a];
    }
    scale = g.inv_H;
  }
  const float* p = v + c[0] * s0 + c[1] * s1 + c[2];
  const double v000 = p[0], v001 = p[1], v010 = p[s1], v011 = p[s1 + 1];
  const double v100 = p[s0], v101 = p[s0 + 1], v110 = p[s0 + s1], v111 = p[s0 + s1 + 1];
  const double tx = t[0], ty = t[1], tz = t[2];
  const double a00 = v000 + tz * (v001 - v000), a01 = v010 + tz * (v011 - v010);
  const double a10 = v100 + tz * (v101 - v100), a11 = v110 + tz * (v111 - v110);
  const double b0 = a00 + ty * (a01 - a00), b1 = a10 + ty * (a11 - a10);
  if (gradient != nullptr) {
    const double dz00 = v001 - v000, dz01 = v011 - v010, dz10 = v101 - v100, dz11 = v111 - v110;
    const double dz0 = dz00 + ty * (dz01 - dz00), dz1 = dz10 + ty * (dz11 - dz10);
    (*gradient)[0] = (b1 - b0) * scale;
    (*gradient)[1] = ((a01 - a00) + tx * ((a11 - a10) - (a01 - a00))) * scale;
    (*gradient)[2] = (dz0 + tx * (dz1 - dz0)) * scale;
  }
  return b0 + tx * (b1 - b0);
}

}  // namespace ctrkit
