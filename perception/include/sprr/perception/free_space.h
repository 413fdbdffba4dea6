#pragma once
// Where a drone can be at all: the connected pieces of a voxel map's free space. A point
// cloud shows an obstacle's surface, not its solid, so the inside of a closed obstacle (a
// hollow trunk, a box on the floor) looks like free space far from every point. Free voxels
// that the map's surfaces cut off from the rest are such insides (or sealed rooms), and no
// start may lie there (issue 13, case 10).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/voxel_map.h"

namespace sprr::perception {

/// The largest 6-connected set of free voxels of a VoxelMap (its "main free space").
///
/// Rule: a position is in the main free space iff it is inside the grid's box and its voxel is
/// free and 6-connected through free voxels to the largest such set; the grid's box (Q) closes
/// every set at its sides. Built over the map's own occupancy (VoxelMap with r_safe_m = 0, each
/// point marking the 3 x 3 x 3 voxels around it at the default 0.1 m), a surface sampled at
/// least every 0.3 m is closed, and what it encloses is not main free space. A sparser surface
/// leaves gaps the fill runs through: there the rule cannot tell an inside from the outside,
/// and the clearance check (r_s + margin from every point) is all that holds.
/// Memory: two bits per voxel plus the fill's frontier. Building is two breadth-first passes.
class FreeSpace {
 public:
  /// voxels must outlive this object.
  explicit FreeSpace(const VoxelMap& voxels);

  /// Whether p (finite, inside the grid's box) lies in the main free space.
  bool InMain(const Eigen::Vector3d& p) const;
  /// Voxels of the main free space (0 if the grid has no free voxel).
  std::int64_t main_voxels() const { return main_voxels_; }
  /// Free voxels outside the main free space (enclosed insides and pockets).
  std::int64_t enclosed_voxels() const { return enclosed_voxels_; }

 private:
  /// Marks the free component of voxel `seed` in `mark` and returns its size.
  std::int64_t Fill(std::int64_t seed, std::vector<bool>* mark,
                    std::vector<std::int64_t>* queue) const;

  const VoxelMap& voxels_;
  std::vector<bool> main_;
  std::int64_t main_voxels_ = 0;
  std::int64_t enclosed_voxels_ = 0;
};

}  // namespace sprr::perception
