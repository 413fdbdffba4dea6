#pragma once
// Where the drones of a mission start: a seeded random draw in the map's free space (the
// simulator's trials and a scenario's start.seed), the same for every process that computes it.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/free_space.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"

namespace sprr::agents {

/// Initial positions; pursuer k gets drone id k, the evader id num_pursuers.
struct StartConfig {
  std::vector<Eigen::Vector3d> pursuers;
  Eigen::Vector3d evader = Eigen::Vector3d::Zero();
};

/// What a sampled start keeps. The defaults are the floors a scenario's radii can only raise
/// (StartSamplingFor in config/scenario.h), so that default runs keep their starts.
struct StartSampling {
  double min_clearance_m = 1.0;    ///< from every obstacle point and from the walls of Q
  double min_pursuer_gap_m = 2.0;  ///< between pursuers
  double min_evader_gap_m = 4.0;   ///< between the evader and every pursuer
  int max_attempts = 100000;
  /// When set, every drone also starts in the map's main free space (free_space.h), never
  /// inside a closed obstacle. Must outlive the call.
  const perception::FreeSpace* free_space = nullptr;
};

/// A seeded random start in the free space of world: drones placed one by one (pursuers by id,
/// then the evader), each at a uniform draw inside Q shrunk by min_clearance_m that keeps its
/// clearance and gaps. Throws std::invalid_argument when Q is too small for the clearance, and
/// std::runtime_error saying how many drones found a place, and under which constraints, when
/// max_attempts draws do not place them all.
StartConfig SampleStart(const perception::World& world, const perception::KdTree& map,
                        int num_pursuers, std::uint64_t seed, const StartSampling& sampling = {});

}  // namespace sprr::agents
