#pragma once
// The default world (seed 1) and the maps the drones use over it, built once per test binary.
#include "sprr/agents/core/planning_map.h"
#include "sprr/perception/world.h"

namespace sprr::test {

struct DefaultMap {
  perception::World world = perception::GenerateWorld({});
  agents::PlanningMap map{world.points, world.bounds};
};

inline const DefaultMap& Map() {
  static const DefaultMap m;
  return m;
}

}  // namespace sprr::test
