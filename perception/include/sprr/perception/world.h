#pragma once
// The simulated world: the box Q with random obstacles (pillars, boxes, walls) drawn from a
// seed and sampled on their surfaces into a point cloud, the way a depth sensor and a
// mapping system would report them (paper section V, Fig. 3).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/geometry.h"

namespace sprr::perception {

/// Obstacle points, world frame, metres. float storage: 0.1 m voxels need no more.
using PointCloud = std::vector<Eigen::Vector3f>;

/// float32 has a 24-bit significand: below 2^14 m its spacing is at most 2^-9 m, so a
/// coordinate rounds by at most 0.98 mm. Q (and so every map point) must lie within +-this of
/// the origin; a map at UTM-like coordinates must be shifted near Q's origin first (at
/// 4e6 m float32 rounds by up to 0.25 m, more than the planning margin).
inline constexpr double kMaxExactCoordinateM = 16384.0;

/// Parameters of a generated world. Sizes are in metres.
struct WorldConfig {
  Box bounds = Box::DefaultWorld();  ///< Q
  std::uint64_t seed = 1;            ///< the map is a pure function of the config
  double resolution_m = 0.1;         ///< surface sampling step (voxel size)
  int num_pillars = 18;              ///< vertical floor-to-ceiling columns
  int num_boxes = 10;                ///< boxes standing on the floor
  int num_walls = 6;                 ///< thin vertical walls with room to pass around them
  double free_margin_m = 1.0;        ///< obstacles keep this far from the sides of Q
  double min_gap_m = 1.5;            ///< footprints of two obstacles keep this far apart
};

/// One generated obstacle, for tests and start-state sampling; the planner sees only points.
struct Obstacle {
  enum class Shape : std::uint8_t { kPillar, kBox, kWall };
  Shape shape = Shape::kBox;
  Box extent;  ///< axis-aligned bounds; a pillar is a cylinder inscribed in its extent (x-y)
};

struct World {
  Box bounds;
  std::vector<Obstacle> obstacles;  ///< empty for maps read from a file
  PointCloud points;

  /// True if p lies inside a generated obstacle's solid (not only near its surface).
  bool InsideObstacle(const Eigen::Vector3d& p) const;
};

/// Deterministic for a given config, on every platform (own PRNG, no std distributions).
/// Obstacles are placed on the lattice of pitch resolution_m anchored at bounds.min; the points
/// are the lattice cells on the surface of the union of the solids (one point per cell; faces
/// resting on the floor or ceiling of Q give none). An obstacle that finds no free place after
/// a fixed number of draws is left out. Throws std::invalid_argument on a bad config.
World GenerateWorld(const WorldConfig& config);

}  // namespace sprr::perception
