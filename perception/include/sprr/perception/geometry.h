#pragma once
// Geometric vocabulary shared by perception/ and planner/: axis-aligned boxes and labelled
// halfspaces. World frame throughout: metres, origin at a corner of Q, z up (DESIGN.md s.1).

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace sprr {

/// What a halfspace (and so a polytope face) comes from.
enum class FaceKind : std::uint8_t {
  kWall,      ///< a wall of the world box Q; id is the wall index (see Box::Halfspaces)
  kSensing,   ///< a wall of the drone's sensing box; id is the wall index
  kObstacle,  ///< an obstacle halfspace of paper Alg. 1 / eq. 8; id is its order of creation
  kPeer,      ///< a Voronoi bisector against another drone; id is that drone's id
};

struct FaceLabel {
  FaceKind kind = FaceKind::kWall;
  int id = 0;

  friend bool operator==(const FaceLabel& a, const FaceLabel& b) {
    return a.kind == b.kind && a.id == b.id;
  }
  friend bool operator!=(const FaceLabel& a, const FaceLabel& b) { return !(a == b); }
};

/// The closed halfspace { y : normal^T y <= offset } with a unit-length normal that points
/// out of the region it bounds.
struct Halfspace {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double offset = 0.0;
  FaceLabel label;

  /// Signed distance of y to the plane, positive outside.
  double SignedDistance(const Eigen::Vector3d& y) const { return normal.dot(y) - offset; }
  bool Contains(const Eigen::Vector3d& y, double tol_m = 0.0) const {
    return SignedDistance(y) <= tol_m;
  }
};

/// Axis-aligned box [min, max].
struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();

  Eigen::Vector3d Size() const { return max - min; }
  double Volume() const { return Size().prod(); }
  Eigen::Vector3d Center() const { return 0.5 * (min + max); }
  bool Valid() const {
    return (max.array() > min.array()).all() && min.allFinite() && max.allFinite();
  }
  bool Contains(const Eigen::Vector3d& p, double tol_m = 0.0) const {
    return (p.array() >= min.array() - tol_m).all() && (p.array() <= max.array() + tol_m).all();
  }
  /// Box grown by margin on every side (shrunk if margin < 0).
  Box Inflated(double margin_m) const {
    return Box{min.array() - margin_m, max.array() + margin_m};
  }
  /// Intersection with another box; may be invalid (empty).
  Box Intersected(const Box& o) const { return Box{min.cwiseMax(o.min), max.cwiseMin(o.max)}; }
  /// The six wall halfspaces in the order -x, +x, -y, +y, -z, +z, labelled kind with id 0..5.
  std::array<Halfspace, 6> Halfspaces(FaceKind kind) const {
    std::array<Halfspace, 6> h;
    for (int axis = 0; axis < 3; ++axis) {
      h[2 * axis].normal = -Eigen::Vector3d::Unit(axis);
      h[2 * axis].offset = -min[axis];
      h[2 * axis].label = {kind, 2 * axis};
      h[2 * axis + 1].normal = Eigen::Vector3d::Unit(axis);
      h[2 * axis + 1].offset = max[axis];
      h[2 * axis + 1].label = {kind, 2 * axis + 1};
    }
    return h;
  }
  /// The paper's default world Q: 25 m x 25 m x 5 m with the origin at a corner.
  static Box DefaultWorld() {
    return Box{Eigen::Vector3d::Zero(), Eigen::Vector3d(25.0, 25.0, 5.0)};
  }
};

}  // namespace sprr
