// Meshes for the anatomy and clearance tests: a box, a sphere, a straight lumen
// (a closed cylinder along z), a tube around a polyline and a lumen around a
// robot's backbone, as vertex and triangle arrays; the clearance by brute force.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "ctrkit/anatomy.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/shape.hpp"

namespace ctrkit::testing {

struct MeshData {
  std::vector<double> v;  // x, y, z per vertex
  std::vector<long> t;    // three indices per triangle
  long nv() const { return static_cast<long>(v.size() / 3); }
  long nt() const { return static_cast<long>(t.size() / 3); }
  long add(double x, double y, double z) {
    v.insert(v.end(), {x, y, z});
    return nv() - 1;
  }
  void tri(long a, long b, long c) { t.insert(t.end(), {a, b, c}); }
  std::shared_ptr<AnatomyMesh> build(AnatomySide side, const std::string& name = "mesh") const {
    return std::make_shared<AnatomyMesh>(name, v.data(), nv(), t.data(), nt(), side);
  }
};

/// The box [lo, hi] (outward winding).
inline MeshData box_mesh(const double lo[3], const double hi[3]) {
  MeshData m;
  for (int k = 0; k < 8; ++k) m.add(k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]);
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    m.tri(q[0], q[1], q[2]);
    m.tri(q[0], q[2], q[3]);
  }
  return m;
}

/// A closed cylinder of radius r along z from z0 to z1, `segments` around and
/// `rings` along it, centred on (cx, cy); caps are fans (outward winding).
inline MeshData lumen_mesh(double r, double z0, double z1, int segments, int rings, double cx = 0.0,
                           double cy = 0.0) {
  MeshData m;
  const double pi = 3.14159265358979323846;
  for (int k = 0; k <= rings; ++k)
    for (int j = 0; j < segments; ++j) {
      const double a = 2 * pi * j / segments;
      m.add(cx + r * std::cos(a), cy + r * std::sin(a), z0 + (z1 - z0) * k / rings);
    }
  for (int k = 0; k < rings; ++k)
    for (int j = 0; j < segments; ++j) {
      const long a = k * segments + j, b = k * segments + (j + 1) % segments;
      m.tri(a, b, b + segments);
      m.tri(a, b + segments, a + segments);
    }
  const long c0 = m.add(cx, cy, z0), c1 = m.add(cx, cy, z1);
  for (int j = 0; j < segments; ++j) {
    m.tri(c0, (j + 1) % segments, j);
    m.tri(c1, rings * segments + j, rings * segments + (j + 1) % segments);
  }
  return m;
}

/// An icosphere of radius r about c, subdivided `level` times (outward winding).
inline MeshData sphere_mesh(double r, const double c[3], int level) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  std::vector<std::array<double, 3>> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                                          {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  std::vector<std::array<long, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                        {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                        {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                        {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& x : v) {
    const double n = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (double& e : x) e /= n;
  }
  for (int l = 0; l < level; ++l) {
    std::vector<std::array<long, 3>> g;
    auto mid = [&](long a, long b) {
      std::array<double, 3> m{};
      for (int k = 0; k < 3; ++k) m[k] = v[a][k] + v[b][k];
      const double n = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
      for (double& e : m) e /= n;
      for (size_t i = 0; i < v.size(); ++i)
        if (v[i] == m) return static_cast<long>(i);
      v.push_back(m);
      return static_cast<long>(v.size() - 1);
    };
    for (const auto& t : f) {
      const long a = mid(t[0], t[1]), b = mid(t[1], t[2]), c2 = mid(t[2], t[0]);
      g.push_back({t[0], a, c2});
      g.push_back({t[1], b, a});
      g.push_back({t[2], c2, b});
      g.push_back({a, b, c2});
    }
    f = g;
  }
  MeshData m;
  for (const auto& x : v) m.add(c[0] + r * x[0], c[1] + r * x[1], c[2] + r * x[2]);
  for (const auto& t : f) m.tri(t[0], t[1], t[2]);
  return m;
}

/// A closed tube of radius r around a polyline (its frames by parallel transport),
/// `segments` around, capped by fans (outward winding).
inline MeshData tube_mesh(const std::vector<Vec3>& centre, double r, int segments) {
  MeshData m;
  const size_t nc = centre.size();
  Vec3 normal = Vec3::Zero();
  for (size_t k = 0; k < nc; ++k) {
    const Vec3 t = (centre[std::min(k + 1, nc - 1)] - centre[k == 0 ? 0 : k - 1]).normalized();
    if (k == 0) normal = (std::fabs(t.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(t).normalized();
    normal = (normal - normal.dot(t) * t).normalized();
    const Vec3 binormal = t.cross(normal);
    for (int j = 0; j < segments; ++j) {
      const double a = 2 * 3.14159265358979323846 * j / segments;
      const Vec3 p = centre[k] + r * (std::cos(a) * normal + std::sin(a) * binormal);
      m.add(p.x(), p.y(), p.z());
    }
  }
  for (size_t k = 0; k + 1 < nc; ++k)
    for (int j = 0; j < segments; ++j) {
      const long a = static_cast<long>(k) * segments + j, b = static_cast<long>(k) * segments + (j + 1) % segments;
      m.tri(a, b + segments, b);
      m.tri(a, a + segments, b + segments);
    }
  const long c0 = m.add(centre.front().x(), centre.front().y(), centre.front().z());
  const long c1 = m.add(centre.back().x(), centre.back().y(), centre.back().z());
  const long last = static_cast<long>(nc - 1) * segments;
  for (int j = 0; j < segments; ++j) {
    m.tri(c0, j, (j + 1) % segments);
    m.tri(c1, last + (j + 1) % segments, last + j);
  }
  return m;
}

/// A lumen of radius r around the robot's backbone at joints q (from 10 mm before
/// its first point to 10 mm past the tip, along the end tangents): the robot fits
/// in it at q.
inline std::shared_ptr<AnatomyMesh> robot_lumen(const Robot& robot, const double* q, double r) {
  ForwardKinematics fk(robot);
  fk.solve(q);
  const double s_max = fk.tip_solver().segments().s_max();
  std::vector<double> s;
  for (int k = 0; k <= 100; ++k) s.push_back(s_max * k / 100);
  const std::vector<BackboneFrame> f = backbone_shape(fk, q, s);
  std::vector<Vec3> centre;
  for (int k = 5; k >= 1; --k) centre.push_back(f.front().frame.p - 2e-3 * k * f.front().frame.R.col(2));
  for (const BackboneFrame& b : f) centre.push_back(b.frame.p);
  for (int k = 1; k <= 5; ++k) centre.push_back(f.back().frame.p + 2e-3 * k * f.back().frame.R.col(2));
  return tube_mesh(centre, r, 48).build(AnatomySide::kInside, "lumen");
}

/// niti6's joints with its tubes turned against each other: the backbone the tests'
/// lumen follows, whose tip the robot also reaches with joints that leave the lumen.
inline constexpr double kNiti6LumenJoints[6] = {0.0, 2.0, -1.0, -0.16, -0.2, -0.25};

/// niti6 (`robot`) in a 4 mm lumen around its backbone at kNiti6LumenJoints; with
/// `field`, its distance grid built (one thread), as the loop needs it.
inline std::shared_ptr<Anatomy> niti6_lumen(const Robot& robot, bool field) {
  auto a = std::make_shared<Anatomy>();
  a->add(robot_lumen(robot, kNiti6LumenJoints, 0.004));
  if (field) {
    AnatomyFieldSettings fs;
    fs.threads = 1;
    a->build_field(fs);
  }
  return a;
}

/// The clearance by brute force: the exact backbone every `ds` (backbone_shape),
/// every triangle of every mesh, the outermost present tube's radius.
inline double brute_force_clearance(const Robot& r, const Anatomy& a, const ForwardKinematics& fk, const double* q,
                                    double ds) {
  const double s_max = fk.tip_solver().segments().s_max();
  std::vector<double> s;
  for (int k = 0; k * ds < s_max; ++k) s.push_back(k * ds);
  s.push_back(s_max);
  double best = INFINITY;
  for (const BackboneFrame& f : backbone_shape(fk, q, s)) {
    double radius = 0.0;
    for (int i = 0; i < r.num_tubes(); ++i)
      if (f.present & (1u << i)) radius = std::max(radius, 0.5 * r.tube(i).outer_diameter);
    double d = INFINITY;
    for (int m = 0; m < a.num_meshes(); ++m) d = std::min(d, a.mesh(m).closest_brute_force(f.frame.p).distance);
    best = std::min(best, d - radius);
  }
  return best;
}

}  // namespace ctrkit::testing
