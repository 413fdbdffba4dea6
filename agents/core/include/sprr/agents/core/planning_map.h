#pragma once
// The map as a drone uses it: the KD-tree of the points (obstacle halfspaces, clearance) and
// the occupancy grid pursuers route over. Built once per map; a simulator shares one between
// trials.

#include "sprr/perception/geometry.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/voxel_map.h"

namespace sprr::agents {

struct PlanningMap {
  PlanningMap(const perception::PointCloud& points, const Box& world);
  perception::KdTree tree;
  /// Inflated by nothing beyond its rule's half voxel diagonal: routes are for topology, and a
  /// drone r_s from an obstacle must still find itself in free space (route.h).
  perception::VoxelMap route_voxels;
};

}  // namespace sprr::agents
