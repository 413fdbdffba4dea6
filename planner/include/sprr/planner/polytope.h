#pragma once
// A bounded convex polytope as a boundary representation with labelled faces, built by
// clipping a box with halfspaces (DESIGN.md section 4). It carries everything the SPRR
// strategy needs: vertices, faces with the label of the halfspace they lie on, volume, each
// face's area and area-weighted centroid, the cell's centroid, and the closest point of the
// polytope to a given point.

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "sprr/perception/geometry.h"

namespace sprr::planner {

/// One face: a convex polygon on the plane of `plane`, its vertex loop counter-clockwise seen
/// from outside (right-hand rule gives the outward normal).
struct FaceView {
  const Halfspace* plane;
  const int* loop;  ///< indices into Polytope::vertices()
  int size;
};

/// Convex polytope P = Q ∩ {y : n_k^T y <= b_k} as a B-rep: shared vertices and, per face, the
/// halfspace it lies on and a counter-clockwise (seen from outside) loop of vertex indices.
/// The B-rep is always closed (every edge is used by exactly two faces, once in each
/// direction, V - E + F = 2) or empty. Clip() does not allocate once its scratch buffers have
/// grown to the size of the polytopes clipped (after a few calls).
class Polytope {
 public:
  /// Tolerance (m) within which a vertex counts as lying on a clipping plane.
  static constexpr double kPlaneTolerance = 1e-9;

  Polytope() = default;

  /// Resets to the box, its faces labelled kind with ids 0..5 (order of Box::Halfspaces).
  /// Reuses the storage of earlier calls. An invalid box (see Box::Valid) gives an empty
  /// polytope.
  void SetBox(const Box& box, FaceKind kind = FaceKind::kWall);

  /// Intersects with {y : h.normal^T y <= h.offset}. A plane that leaves every vertex inside
  /// changes nothing; one that removes every vertex leaves the polytope empty. A face that
  /// lies on h keeps its earlier label. Returns !empty(). h.normal should be unit length.
  ///
  /// Exact convex clipping of the B-rep: each vertex's signed distance d = n^T v - b is
  /// computed once; |d| <= kPlaneTolerance counts as on the plane. Each cut edge (d < 0 at one
  /// end, d > 0 at the other) gets one new vertex, shared by its two faces; faces with a
  /// vertex outside and none strictly inside are dropped (a tiny face with every vertex on the
  /// plane is kept); the cap face on h is the loop of on-plane
  /// vertices, chained from the clipped faces' new edges, so it is counter-clockwise about n. A
  /// vertex left on only two faces (the middle of an edge) is removed, and with it a face reduced
  /// to a zero-area triangle. If no vertex is strictly inside (e.g. h is opposite to a face and
  /// leaves only a flat sliver), the polytope becomes empty. Vertices no face uses are removed.
  ///
  /// Degenerate input never throws: a non-unit normal is normalised (offset with it); a
  /// non-finite or zero normal, or a non-finite offset, is a no-op and returns !empty(). If
  /// rounding leaves the vertex signs topologically inconsistent (a face with two runs of
  /// outside vertices, seen about once in 10^5 adversarial clips of nearly coincident
  /// vertices), the clip is retried counting the on-plane vertices as outside, then as inside;
  /// then with a 100x and 10^4x larger tolerance; and skipped (no-op) if all fail, so the
  /// result is always a valid closed polytope.
  bool Clip(const Halfspace& h);

  /// Makes the polytope empty, keeping its storage.
  void Clear();
  bool empty() const { return faces_.empty(); }
  const std::vector<Eigen::Vector3d>& vertices() const { return vertices_; }
  int num_faces() const { return static_cast<int>(faces_.size()); }
  /// Face i, 0 <= i < num_faces(); an out-of-range i gives a view with plane == nullptr and
  /// size 0.
  FaceView face(int i) const;

  /// Index of the first face carrying label, or -1.
  int FindFace(const FaceLabel& label) const;

  /// Volume (m^3): sum over faces of the tetrahedra from an interior point (the vertex mean)
  /// to the face's triangle fan. 0 when empty.
  double Volume() const;
  /// Volume-weighted centroid; undefined (returns NaN) when empty.
  Eigen::Vector3d Centroid() const;
  /// Area (m^2) of face i from its triangle fan, projected on the face normal; 0 if i is out
  /// of range.
  double FaceArea(int i) const;
  /// Area-weighted centroid of face i (triangle fan); NaN if i is out of range.
  Eigen::Vector3d FaceCentroid(int i) const;

  /// True if p satisfies every face plane within tol_m. False when empty.
  bool Contains(const Eigen::Vector3d& p, double tol_m = 1e-9) const;
  /// The point of the (closed) polytope nearest to p; p itself when inside. Exact: the
  /// minimum over the faces whose plane p is outside of the closest point on the face
  /// polygon (the projection on the plane if it falls inside the polygon, else the closest
  /// point on the polygon's edges). NaN when empty.
  Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& p) const;

 private:
  struct Face {
    Halfspace plane;
    int begin;  // range in loops_
    int size;
  };
  struct CutEdge {
    int inside;   // old index of the end strictly inside the plane
    int outside;  // old index of the end strictly outside
    int vertex;   // new index of the intersection vertex
  };

  // One attempt at the general (cutting) case of Clip with on-plane tolerance tol_m, counting
  // on-plane vertices as on_side (0: on, 1: out, -1: in); the signed distances are in
  // scratch_distance_. Returns false, leaving *this unchanged, if the vertex signs are
  // topologically inconsistent.
  bool ClipCut(const Halfspace& h, double tol_m, int on_side);
  // Drops the vertices of the clipped scratch polytope that lie on only two faces, and faces
  // left with fewer than 3 vertices; false if that does not settle.
  bool RemoveEdgeMidpoints();

  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Face> faces_;
  std::vector<int> loops_;
  // Scratch storage for Clip(), kept so that clipping does not allocate once warm.
  std::vector<Eigen::Vector3d> scratch_vertices_;
  std::vector<Face> scratch_faces_;
  std::vector<int> scratch_loops_;
  std::vector<double> scratch_distance_;
  std::vector<signed char> scratch_side_;  // +1 out, -1 in, 0 on, per old vertex
  std::vector<int> scratch_map_;           // old vertex index -> new index, -1 if not (yet) kept
  std::vector<int> scratch_cap_;   // new vertex index -> its successor on the cap loop, or -1
  std::vector<int> scratch_uses_;  // new vertex index -> number of faces using it
  std::vector<CutEdge> scratch_cut_;
  std::vector<std::pair<int, int>> scratch_dropped_edges_;  // on-plane edges of dropped faces
};

}  // namespace sprr::planner
