#pragma once
// A dense occupancy grid of the obstacle point cloud, inflated by the safety radius r_s, for
// the collision checks of the Hybrid-A* front end (paper section IV-A, DESIGN.md section 6).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/perception/world.h"

namespace sprr::perception {

/// Occupancy grid over a box, one byte per voxel, with a conservative inflation by r_s.
///
/// Grid: voxel (i, j, k) is the closed cube bounds.min + resolution * ([i, i+1] x [j, j+1] x
/// [k, k+1]); there are ceil(size / resolution) voxels per axis, so the grid covers the box
/// (the last layer may stick out of it). h = sqrt(3) / 2 * resolution is half a voxel
/// diagonal, R = r_s + h.
///
/// Rule: voxel v is occupied iff some obstacle point o lies in a voxel u (u may be outside the
/// grid) with dist(centre(v), cube(u)) <= R. Since o is in cube(u), this marks at least every
/// voxel whose centre is within R of a point, so a free voxel has its centre > R from every
/// point and every position in it (the closed cube) is > r_s from every point.
/// Conversely a position farther than r_s + 4 h = r_s + 2 sqrt(3) resolution from every
/// point is always free (the rule over-approximates by at most one voxel diagonal).
///
/// Inflation applies a stencil of x-runs precomputed from this rule to each distinct
/// voxel that holds a point, so building costs O(distinct voxels * stencil rows).
class VoxelMap {
 public:
  static constexpr double kDefaultResolutionM = 0.1;
  /// Grids above this many voxels are refused (1 GB of bytes).
  static constexpr std::int64_t kMaxVoxels = std::int64_t{1} << 30;

  /// Builds the grid. Throws std::invalid_argument if bounds is not a valid finite box,
  /// resolution_m is not finite and > 0, r_safe_m is not finite and >= 0, a point is not
  /// finite, or the grid would exceed kMaxVoxels. Points outside bounds still inflate the
  /// voxels near them.
  VoxelMap(const PointCloud& points, const Box& bounds, double r_safe_m,
           double resolution_m = kDefaultResolutionM);

  /// True iff p is finite, inside bounds (closed) and its voxel is free; then p is > r_s
  /// from every obstacle point.
  bool IsFree(const Eigen::Vector3d& p) const {
    // The comparisons are false for NaN, so non-finite positions are not free.
    for (int axis = 0; axis < 3; ++axis) {
      if (!(p[axis] >= bounds_.min[axis] && p[axis] <= bounds_.max[axis])) return false;
    }
    const Eigen::Vector3i index = VoxelIndex(p);
    return occupied_[static_cast<std::size_t>(Linear(index.x(), index.y(), index.z()))] == 0;
  }

  /// True iff every voxel the segment [a, b] passes through is free (exact 3-D voxel
  /// traversal, not sampling) and both ends are inside bounds; then every point of the
  /// segment is > r_s from every obstacle point.
  bool IsSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

  /// Occupancy of voxel (i, j, k); indices outside the grid count as occupied.
  bool IsOccupiedVoxel(int i, int j, int k) const;
  /// The voxel holding p (clamped into the grid for p on the upper faces of the box).
  /// p must be finite and inside bounds.
  Eigen::Vector3i VoxelIndex(const Eigen::Vector3d& p) const {
    // p is inside bounds, so the offsets are >= 0 and truncation is floor.
    Eigen::Vector3i index;
    for (int axis = 0; axis < 3; ++axis) {
      const int i = static_cast<int>((p[axis] - bounds_.min[axis]) * inv_resolution_);
      index[axis] = i < 0 ? 0 : (i >= dims_[axis] ? dims_[axis] - 1 : i);
    }
    return index;
  }
  Eigen::Vector3d VoxelCenter(int i, int j, int k) const;

  const Box& bounds() const { return bounds_; }
  double resolution_m() const { return resolution_m_; }
  double r_safe_m() const { return r_safe_m_; }
  const Eigen::Vector3i& dims() const { return dims_; }
  std::int64_t num_voxels() const { return static_cast<std::int64_t>(occupied_.size()); }
  std::int64_t num_occupied() const { return num_occupied_; }

 private:
  std::int64_t Linear(int i, int j, int k) const {
    return (static_cast<std::int64_t>(k) * dims_.y() + j) * dims_.x() + i;
  }

  Box bounds_;
  double resolution_m_;
  double inv_resolution_;
  double r_safe_m_;
  Eigen::Vector3i dims_;
  std::vector<std::uint8_t> occupied_;  // 1 = occupied, x fastest
  std::int64_t num_occupied_ = 0;
};

}  // namespace sprr::perception
