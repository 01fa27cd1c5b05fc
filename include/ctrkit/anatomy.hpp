// The anatomy a robot works in (docs/clearance.md): triangle meshes in the base
// frame (m), each checked once when it is built, with two distance functions:
//
// - exact: the signed distance to the mesh, by a bounding-volume hierarchy of its
//   triangles (axis-aligned boxes, median splits) and the closest point on each
//   candidate triangle; the sign from the angle-weighted pseudonormal of the
//   closest feature (face, edge or vertex: Baerentzen and Aanaes, IEEE TVCG 2005),
//   which is exact on a closed, consistently oriented surface.
// - field: a sparse signed-distance grid built once from the exact distance, read
//   by trilinear interpolation (no allocation, no branch on the mesh size): the
//   loop's. Fine bricks cover a band around the surfaces, a coarse grid the rest;
//   its error bound is in docs/clearance.md.
//
// Signs: the signed distance is > 0 on the robot's side of a surface: inside a
// closed surface with side kInside (a lumen: the robot works inside it), outside
// one with side kOutside (an obstacle). An open surface is allowed only as an
// obstacle, and its distance is unsigned. Several meshes: the minimum of theirs.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ctrkit/lie_group.hpp"

namespace ctrkit {

/// A mesh that cannot be used; the message names the mesh and what is wrong.
class AnatomyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class AnatomySide {
  kInside,   ///< the robot works inside this closed surface (a lumen, a chamber)
  kOutside,  ///< the mesh is an obstacle
};

/// What a mesh may be.
struct MeshLimits {
  /// Triangles of one mesh (the whole scene is checked by its reader too).
  long max_triangles = 1000000;
  /// The mesh's largest bounding-box side must lie in [min_extent, max_extent] m:
  /// a 0.05 mm or a 50 m vessel is a units mistake (mm read as m, or m as mm).
  double min_extent = 1e-3;
  double max_extent = 2.0;
};

/// The closest point of a surface to a query point.
struct SurfacePoint {
  /// Signed distance, m: > 0 on the robot's side (unsigned for an open obstacle).
  double distance = std::numeric_limits<double>::infinity();
  Vec3 point = Vec3::Zero();   ///< the closest point on the mesh
  /// Unit gradient of the signed distance at the query point: toward the robot's side.
  Vec3 normal = Vec3::Zero();
  long triangle = -1;          ///< in the mesh's input numbering
  int mesh = -1;               ///< which mesh of an Anatomy
};

/// One checked mesh with its bounding-volume hierarchy.
class AnatomyMesh {
 public:
  /// Vertices: `num_vertices` x 3 (m, base frame, row-major); triangles:
  /// `num_triangles` x 3 vertex indices. Vertices with identical coordinates are
  /// one vertex (an STL file repeats them per triangle). Throws AnatomyError, the
  /// message starting with `name`, when: a coordinate is not finite; an index is
  /// out of range; a triangle is degenerate (a repeated vertex, or an area below
  /// 1e-12 of the extent squared); there are no triangles or more than the limit;
  /// the extent is outside the limits; the surface is not closed (an edge not
  /// shared by exactly two triangles) or not consistently oriented when `side` is
  /// kInside (an obstacle may be open). A closed surface is turned outward
  /// (positive enclosed volume) whichever way its file winds it.
  AnatomyMesh(std::string name, const double* vertices, long num_vertices, const long* triangles,
              long num_triangles, AnatomySide side, const MeshLimits& limits = {});
  ~AnatomyMesh();
  AnatomyMesh(const AnatomyMesh&) = delete;
  AnatomyMesh& operator=(const AnatomyMesh&) = delete;

  const std::string& name() const { return name_; }
  AnatomySide side() const { return side_; }
  bool closed() const { return closed_; }
  long num_triangles() const { return static_cast<long>(tri_.size()); }
  long num_vertices() const { return static_cast<long>(vertex_.size()); }
  const Vec3& lower() const { return lo_; }
  const Vec3& upper() const { return hi_; }
  /// Enclosed volume, m^3 (0 for an open surface).
  double volume() const { return volume_; }
  /// The welded vertices and the (outward) triangles, for drawing.
  const std::vector<Vec3>& vertices() const { return vertex_; }
  const std::vector<std::array<int, 3>>& triangles() const { return tri_; }

  /// The closest point within `bound` (m) of x: false when the mesh has none that
  /// near (out untouched). Allocation-free.
  bool closest(const Vec3& x, SurfacePoint& out,
               double bound = std::numeric_limits<double>::infinity()) const;
  /// The same, trying triangle `hint` (a SurfacePoint::triangle, e.g. a nearby
  /// point's) first: its distance bounds the search from the start.
  bool closest_near(const Vec3& x, long hint, SurfacePoint& out,
                    double bound = std::numeric_limits<double>::infinity()) const;
  /// The same by testing every triangle (for tests and checks of the hierarchy).
  SurfacePoint closest_brute_force(const Vec3& x) const;

 private:
  struct Node;
  void build_hierarchy();
  void finish(const Vec3& x, long tri, const Vec3& c, int feature, SurfacePoint& out) const;

  std::string name_;
  AnatomySide side_;
  bool closed_ = false;
  double volume_ = 0.0;
  Vec3 lo_, hi_;
  std::vector<Vec3> vertex_;
  std::vector<std::array<int, 3>> tri_;
  std::vector<long> input_index_;  // tri_[k] was input triangle input_index_[k]
  std::vector<int> leaf_of_input_;  // the leaf position of each input triangle (-1: none)
  // Pseudonormals (outward, not normalised where a sum): faces, each triangle's
  // three edges (edge j from corner j to j + 1), vertices (angle-weighted).
  std::vector<Vec3> face_normal_, vertex_normal_;
  std::vector<std::array<Vec3, 3>> edge_normal_;
  // The hierarchy: nodes, and the triangles in leaf order with their corners.
  std::vector<Node> node_;
  std::vector<int> order_;
  std::vector<std::array<Vec3, 3>> corner_;
};

/// How the distance grid is laid out (docs/clearance.md).
struct AnatomyFieldSettings {
  /// Fine node spacing, m.
  double spacing = 5e-4;
  /// Fine bricks cover every point within `band` (m) of a surface on the robot's
  /// side (and within a brick diagonal on the other); elsewhere a coarse grid of
  /// brick corners, which is never below `band` there.
  double band = 3e-3;
  /// Threads of the build (<= 0: all cores).
  int threads = 0;
};

/// Figures of a built grid.
struct AnatomyFieldInfo {
  bool built = false;
  double spacing = 0.0, band = 0.0;
  Vec3 lower = Vec3::Zero(), upper = Vec3::Zero();  ///< the grid's box, m
  long bricks = 0, fine_bricks = 0, fine_nodes = 0;
  double bytes = 0.0;     ///< memory of the grid
  double seconds = 0.0;   ///< build time (wall clock)
};

/// The meshes of a scene, their combined signed distance (the minimum of the
/// meshes'), exact or from the grid.
class Anatomy {
 public:
  Anatomy();
  ~Anatomy();
  Anatomy(const Anatomy&) = delete;
  Anatomy& operator=(const Anatomy&) = delete;

  /// Adds a mesh (drops a grid built before).
  void add(std::shared_ptr<const AnatomyMesh> mesh);
  int num_meshes() const { return static_cast<int>(meshes_.size()); }
  const AnatomyMesh& mesh(int k) const { return *meshes_[static_cast<size_t>(k)]; }
  long num_triangles() const;

  /// The exact signed distance at x and its closest point (the mesh attaining the
  /// minimum). Allocation-free. With no mesh: +infinity.
  SurfacePoint exact(const Vec3& x) const;

  /// Builds the distance grid (seconds for a lumen of 10^4 triangles; docs/clearance.md).
  void build_field(const AnatomyFieldSettings& settings = {});
  const AnatomyFieldInfo& field_info() const { return info_; }
  /// The grid's signed distance at x and its gradient (may be null). Inside the
  /// grid's box: trilinear interpolation, allocation-free and branch-light; outside
  /// it (farther than the band from every mesh): the exact distance when the scene
  /// has a lumen (x is then through its wall), else the distance to the nearest
  /// mesh's bounding box, a lower bound above the band, with zero gradient. Throws std::logic_error when
  /// no grid was built.
  double field(const Vec3& x, Vec3* gradient = nullptr) const;

 private:
  struct Grid;
  std::vector<std::shared_ptr<const AnatomyMesh>> meshes_;
  bool has_lumen_ = false;
  std::unique_ptr<Grid> grid_;
  AnatomyFieldInfo info_;
};

}  // namespace ctrkit
