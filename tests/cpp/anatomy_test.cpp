#include "ctrkit/anatomy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "test_meshes.hpp"
#include "error_message.hpp"

using namespace ctrkit;
using ctrkit::testing::box_mesh;
using ctrkit::testing::lumen_mesh;
using ctrkit::testing::MeshData;
using ctrkit::testing::sphere_mesh;

namespace {

const double kLo[3] = {-0.01, -0.02, 0.0}, kHi[3] = {0.01, 0.02, 0.05};

// The signed distance to the box, positive outside.
double box_outward(const Vec3& x) {
  Vec3 q;
  for (int a = 0; a < 3; ++a) {
    const double c = 0.5 * (kLo[a] + kHi[a]), h = 0.5 * (kHi[a] - kLo[a]);
    q[a] = std::fabs(x[a] - c) - h;
  }
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

std::string error_of(const MeshData& m, AnatomySide side, const MeshLimits& limits = {}) {
  return ctrkit::testing::message_of<AnatomyError>(
      [&] { AnatomyMesh mesh("vessel.stl", m.v.data(), m.nv(), m.t.data(), m.nt(), side, limits); });
}

// An STL-like copy: three vertices of its own per triangle (welded on reading).
MeshData unshared(const MeshData& m) {
  MeshData u;
  for (long t = 0; t < m.nt(); ++t) {
    long c[3];
    for (int j = 0; j < 3; ++j) {
      const long i = m.t[static_cast<size_t>(3 * t + j)];
      c[j] = u.add(m.v[static_cast<size_t>(3 * i)], m.v[static_cast<size_t>(3 * i + 1)], m.v[static_cast<size_t>(3 * i + 2)]);
    }
    u.tri(c[0], c[1], c[2]);
  }
  return u;
}

Vec3 random_point(std::mt19937& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return Vec3(u(rng), u(rng), u(rng));
}

}  // namespace

TEST(AnatomyMesh, BoxDistanceIsExactWithItsSign) {
  const auto obstacle = box_mesh(kLo, kHi).build(AnatomySide::kOutside);
  const auto lumen = box_mesh(kLo, kHi).build(AnatomySide::kInside);
  EXPECT_TRUE(obstacle->closed());
  EXPECT_NEAR(obstacle->volume(), 0.02 * 0.04 * 0.05, 1e-15);
  std::mt19937 rng(3);
  for (int k = 0; k < 2000; ++k) {
    const Vec3 x = random_point(rng, -0.04, 0.08);
    SurfacePoint a, b;
    ASSERT_TRUE(obstacle->closest(x, a));
    ASSERT_TRUE(lumen->closest(x, b));
    EXPECT_NEAR(a.distance, box_outward(x), 1e-14) << x.transpose();
    EXPECT_NEAR(b.distance, -box_outward(x), 1e-14);
    // The normal is the distance's gradient: a small move along it adds its length.
    const Vec3 y = x + 1e-7 * a.normal;
    EXPECT_NEAR(box_outward(y) - box_outward(x), 1e-7, 1e-12);
    EXPECT_NEAR((b.normal + a.normal).norm(), 0.0, 1e-12);
  }
}

TEST(AnatomyMesh, HierarchyFindsWhatEveryTriangleFinds) {
  const double c[3] = {0.001, -0.002, 0.03};
  const auto sphere = sphere_mesh(0.012, c, 3).build(AnatomySide::kOutside);
  const auto lumen = lumen_mesh(0.004, -0.01, 0.2, 24, 40).build(AnatomySide::kInside);
  std::mt19937 rng(5);
  for (const auto* mesh : {sphere.get(), lumen.get()}) {
    for (int k = 0; k < 3000; ++k) {
      const Vec3 x = random_point(rng, -0.03, 0.22);
      SurfacePoint a;
      ASSERT_TRUE(mesh->closest(x, a));
      const SurfacePoint b = mesh->closest_brute_force(x);
      EXPECT_NEAR(a.distance, b.distance, 1e-15);
      EXPECT_NEAR((a.point - b.point).norm(), 0.0, 1e-12);
      // Within a bound: the same point when it is within, none when not.
      SurfacePoint c1;
      EXPECT_TRUE(mesh->closest(x, c1, std::fabs(b.distance) * 1.0001 + 1e-12));
      EXPECT_NEAR(c1.distance, b.distance, 1e-15);
      EXPECT_FALSE(mesh->closest(x, c1, std::fabs(b.distance) * 0.999));
    }
  }
}

TEST(AnatomyMesh, SignInsideTheLumenAndOnItsAxis) {
  const auto lumen = lumen_mesh(0.004, -0.01, 0.2, 32, 50).build(AnatomySide::kInside);
  SurfacePoint sp;
  ASSERT_TRUE(lumen->closest(Vec3(0, 0, 0.1), sp));
  // On the axis the nearest points are the facets' midlines: r cos(pi / 32).
  EXPECT_NEAR(sp.distance, 0.004 * std::cos(3.14159265358979323846 / 32), 1e-12);
  ASSERT_TRUE(lumen->closest(Vec3(0.005, 0, 0.1), sp));
  EXPECT_LT(sp.distance, 0.0);  // through the wall
  ASSERT_TRUE(lumen->closest(Vec3(0, 0, -0.02), sp));
  EXPECT_NEAR(sp.distance, -0.01, 1e-12);  // beyond the entrance cap
  // On vertices and edges too (the pseudonormals): points just inside and outside a vertex.
  const Vec3 v(0.004, 0.0, 0.0168);  // ring 6 of 50 at z = 0.0168, segment 0
  ASSERT_TRUE(lumen->closest(v * 0.99, sp));
  EXPECT_GT(sp.distance, 0.0);
  ASSERT_TRUE(lumen->closest(Vec3(v.x() * 1.01, v.y(), v.z()), sp));
  EXPECT_LT(sp.distance, 0.0);
}

TEST(AnatomyMesh, WeldsRepeatedVerticesAndTurnsInwardWindingOutward) {
  const MeshData box = box_mesh(kLo, kHi);
  MeshData inward = unshared(box);
  for (long t = 0; t < inward.nt(); ++t) std::swap(inward.t[static_cast<size_t>(3 * t + 1)], inward.t[static_cast<size_t>(3 * t + 2)]);
  const auto m = inward.build(AnatomySide::kOutside);
  EXPECT_EQ(m->num_vertices(), 8);
  EXPECT_TRUE(m->closed());
  EXPECT_NEAR(m->volume(), 0.02 * 0.04 * 0.05, 1e-15);
  SurfacePoint sp;
  ASSERT_TRUE(m->closest(Vec3(0, 0, 0.06), sp));
  EXPECT_NEAR(sp.distance, 0.01, 1e-15);
}

TEST(AnatomyMesh, RefusesBadMeshesInOneLine) {
  const MeshData box = box_mesh(kLo, kHi);
  EXPECT_EQ(error_of(box, AnatomySide::kInside), "(no error)");
  MeshData open = box;
  open.t.resize(open.t.size() - 3);
  EXPECT_NE(error_of(open, AnatomySide::kInside).find("vessel.stl: the surface is open: 3 edges belong to one triangle only"),
            std::string::npos)
      << error_of(open, AnatomySide::kInside);
  EXPECT_NE(error_of(open, AnatomySide::kInside).find("side: inside needs a closed surface"), std::string::npos);
  MeshData nan = box;
  nan.v[4] = std::nan("");
  EXPECT_EQ(error_of(nan, AnatomySide::kOutside), "vessel.stl: vertex 1 has a non-finite coordinate (nan)");
  MeshData repeated = box;
  repeated.t[2] = repeated.t[1];
  EXPECT_NE(error_of(repeated, AnatomySide::kOutside).find("vessel.stl: triangle 0 is degenerate (two of its corners"),
            std::string::npos);
  MeshData collinear = box;
  const long a = collinear.add(0.0, 0.0, 0.1), b = collinear.add(0.0, 0.0, 0.2), c = collinear.add(0.0, 0.0, 0.3);
  collinear.tri(a, b, c);
  EXPECT_NE(error_of(collinear, AnatomySide::kOutside).find("triangle 12 is degenerate (zero area"), std::string::npos);
  MeshData flipped = box;
  std::swap(flipped.t[1], flipped.t[2]);
  EXPECT_NE(error_of(flipped, AnatomySide::kOutside).find("not consistently oriented"), std::string::npos);
  MeshData outside = box;
  outside.t[5] = 99;
  EXPECT_EQ(error_of(outside, AnatomySide::kOutside), "vessel.stl: triangle 1 refers to vertex 99, but there are 8");
  MeshLimits budget;
  budget.max_triangles = 11;
  EXPECT_EQ(error_of(box, AnatomySide::kOutside, budget),
            "vessel.stl: 12 triangles, more than the budget of 11 (simplify the mesh, e.g. decimate it)");
  // Units: a 50 mm box written in mm but read as m is 50 m across; read as um, 50 um.
  MeshData metres = box, microns = box;
  for (double& x : metres.v) x *= 1e3;
  for (double& x : microns.v) x *= 1e-3;
  EXPECT_NE(error_of(metres, AnatomySide::kInside).find("the mesh is 5e+04 mm across"), std::string::npos)
      << error_of(metres, AnatomySide::kInside);
  EXPECT_NE(error_of(microns, AnatomySide::kInside).find("check its units (m or mm)"), std::string::npos);
  MeshData empty;
  EXPECT_EQ(error_of(empty, AnatomySide::kInside), "vessel.stl: the mesh has no triangles");
}

TEST(AnatomyMesh, AnOpenObstacleHasAnUnsignedDistance) {
  MeshData open = box_mesh(kLo, kHi);
  open.t.resize(open.t.size() - 6);  // one face off: a box open at one side
  const auto m = open.build(AnatomySide::kOutside);
  EXPECT_FALSE(m->closed());
  SurfacePoint sp;
  ASSERT_TRUE(m->closest(Vec3(0, 0, 0.025), sp));
  EXPECT_GT(sp.distance, 0.0);
}

TEST(Anatomy, SeveralMeshesTakeTheSmallest) {
  Anatomy a;
  a.add(lumen_mesh(0.01, -0.01, 0.2, 32, 40).build(AnatomySide::kInside, "lumen"));
  const double c[3] = {0.0, 0.0, 0.1};
  a.add(sphere_mesh(0.003, c, 2).build(AnatomySide::kOutside, "post"));
  SurfacePoint sp = a.exact(Vec3(0.0, 0.0, 0.106));
  EXPECT_EQ(sp.mesh, 1);
  EXPECT_NEAR(sp.distance, 0.003, 2e-4);
  sp = a.exact(Vec3(0.0095, 0.0, 0.05));
  EXPECT_EQ(sp.mesh, 0);
  EXPECT_GT(sp.distance, 0.0);
  EXPECT_LT(sp.distance, 6e-4);
  EXPECT_TRUE(std::isnan(a.exact(Vec3(NAN, 0, 0)).distance));
}

TEST(Anatomy, GridIsWithinItsBoundOfTheExactDistance) {
  Anatomy a;
  a.add(lumen_mesh(0.005, -0.01, 0.1, 24, 30).build(AnatomySide::kInside, "lumen"));
  const double c[3] = {0.0, 0.003, 0.05};
  a.add(sphere_mesh(0.0015, c, 2).build(AnatomySide::kOutside, "post"));
  AnatomyFieldSettings s;
  s.spacing = 5e-4;
  s.band = 3e-3;
  s.threads = 1;
  a.build_field(s);
  const AnatomyFieldInfo& info = a.field_info();
  EXPECT_TRUE(info.built);
  EXPECT_GT(info.fine_bricks, 0);
  EXPECT_LE(info.fine_bricks, info.bricks);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 x(-0.008 + 0.016 * u(rng), -0.008 + 0.016 * u(rng), -0.015 + 0.12 * u(rng));
    const double e = a.exact(x).distance;
    Vec3 g;
    const double f = a.field(x, &g);
    // Trilinear interpolation of a 1-Lipschitz function: within sqrt(3)/2 h.
    const double bound = std::sqrt(3.0) / 2 * s.spacing;
    if (e > s.band || e < -s.spacing) {
      // Beyond the band the grid keeps the sign and is at most that bound inside it.
      if (e > s.band) EXPECT_GT(f, s.band - bound);
      if (e < -s.spacing) EXPECT_LT(f, 0.0);
      continue;
    }
    EXPECT_NEAR(f, e, bound) << x.transpose();
    worst = std::max(worst, f - e);
    EXPECT_LE(g.norm(), std::sqrt(3.0) * (1 + 1e-6));
  }
  // Above the exact distance (the unsafe way) by far less than the bound: where two
  // surfaces' distances meet the minimum is concave and the grid below it.
  EXPECT_LT(worst, 0.1 * s.spacing) << worst;
  // Outside the grid's box in a scene with a lumen: the exact (negative) distance.
  const Vec3 far(0.0, 0.0, 0.5);
  Vec3 g;
  EXPECT_NEAR(a.field(far, &g), a.exact(far).distance, 1e-15);
  EXPECT_LT(g.z(), 0.0);
  EXPECT_TRUE(std::isnan(a.field(Vec3(0, NAN, 0))));
}

TEST(Anatomy, GridNodesHoldTheExactDistanceWithFarMeshesSkipped) {
  // At a fine node the grid is the exact distance (to float rounding). A brick skips
  // the meshes that cannot be nearest anywhere in it: here the lumen's bricks skip the
  // far sphere and the sphere's skip the lumen's far wall; the nodes must not notice.
  Anatomy a;
  a.add(lumen_mesh(0.005, -0.01, 0.06, 24, 20).build(AnatomySide::kInside, "lumen"));
  const double c[3] = {0.0, 0.002, 0.03}, far[3] = {0.03, 0.0, 0.03};
  a.add(sphere_mesh(0.0015, c, 2).build(AnatomySide::kOutside, "post"));
  a.add(sphere_mesh(0.004, far, 2).build(AnatomySide::kOutside, "far post"));
  AnatomyFieldSettings s;
  s.threads = 2;
  a.build_field(s);
  const AnatomyFieldInfo& info = a.field_info();
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> ui(0, 1000000);
  int checked = 0;
  for (int k = 0; k < 20000; ++k) {
    Vec3 x;
    for (int d = 0; d < 3; ++d) {
      const int cells = static_cast<int>(std::floor((info.upper[d] - info.lower[d]) / info.spacing + 1e-9));
      x[d] = info.lower[d] + info.spacing * (ui(rng) % cells);
    }
    const double e = a.exact(x).distance;
    if (!(std::fabs(e) < 0.5 * info.band)) continue;  // surely in a fine brick
    EXPECT_NEAR(a.field(x), e, 1e-9 + 1e-7 * std::fabs(e)) << x.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(Anatomy, GridGradientIsTheInterpolantsDerivative) {
  Anatomy a;
  const double c[3] = {0.0, 0.0, 0.0};
  a.add(sphere_mesh(0.01, c, 3).build(AnatomySide::kOutside));
  AnatomyFieldSettings s;
  s.threads = 1;
  a.build_field(s);
  std::mt19937 rng(2);
  for (int k = 0; k < 500; ++k) {
    const Vec3 x = random_point(rng, -0.014, 0.014);
    Vec3 g;
    a.field(x, &g);
    for (int d = 0; d < 3; ++d) {
      Vec3 e = Vec3::Zero();
      e[d] = 1e-8;
      // Central differences of a piecewise-trilinear function: exact inside a cell.
      const double fd = (a.field(x + e) - a.field(x - e)) / 2e-8;
      EXPECT_NEAR(g[d], fd, 1e-5) << x.transpose();
    }
  }
}

TEST(Anatomy, ObstacleSceneOutsideTheGridIsFar) {
  Anatomy a;
  const double c[3] = {0.0, 0.0, 0.05};
  a.add(sphere_mesh(0.003, c, 2).build(AnatomySide::kOutside));
  AnatomyFieldSettings s;
  s.threads = 1;
  a.build_field(s);
  Vec3 g;
  const double f = a.field(Vec3(0.0, 0.0, 0.2), &g);
  EXPECT_GT(f, s.band);
  EXPECT_LE(f, a.exact(Vec3(0.0, 0.0, 0.2)).distance + 1e-15);  // a lower bound
  EXPECT_EQ(g.norm(), 0.0);
  EXPECT_THROW(Anatomy().field(Vec3::Zero()), std::logic_error);
}
