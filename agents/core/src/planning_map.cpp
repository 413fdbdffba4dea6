#include "sprr/agents/core/planning_map.h"

namespace sprr::agents {

PlanningMap::PlanningMap(const perception::PointCloud& points, const Box& world)
    : tree(points), route_voxels(points, world, 0.0) {}

}  // namespace sprr::agents
