#pragma once
// In-process closed loop at kinematic fidelity (paper eq. 1): every drone is a single
// integrator at v_max, stepped in lockstep at a fixed dt. Each step every drone decides from the
// same snapshot of positions, then moves toward its goal by at most v_max dt and is projected
// onto its own region. A region is convex and holds both ends of the step, so the whole
// straight segment between them is safe, not only its end points.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/agents/drone_logic.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"

namespace sprr::agents {

struct TrialConfig {
  int num_pursuers = 4;
  planner::PursuerMethod method = planner::PursuerMethod::kSprr;
  planner::EvaderPolicy policy = planner::EvaderPolicy::kMoveToCentroid;
  Box world = Box::DefaultWorld();
  double dt_s = 0.1;
  double t_limit_s = 120.0;
  double r_capture_m = 0.4;         ///< r_c
  double r_safe_m = 0.3;            ///< r_s, what safety is measured against
  double planning_margin_m = 0.01;  ///< regions are built with r_s + this
  double v_max_mps = 1.0;
  double sensing_range_m = 6.0;
  bool record_history = true;

  /// The radius regions and the voxel map are built with.
  double r_plan_m() const { return r_safe_m + planning_margin_m; }
};

/// Initial positions; pursuer k gets drone id k, the evader id num_pursuers.
struct StartConfig {
  std::vector<Eigen::Vector3d> pursuers;
  Eigen::Vector3d evader = Eigen::Vector3d::Zero();
};

struct StartSampling {
  double min_clearance_m = 1.0;    ///< from every obstacle point and from the walls of Q
  double min_pursuer_gap_m = 2.0;  ///< between pursuers
  double min_evader_gap_m = 4.0;   ///< between the evader and every pursuer
  int max_attempts = 100000;
};

/// A seeded random start in the free space of world. Throws std::runtime_error when no start
/// satisfying the constraints is found within max_attempts draws.
StartConfig SampleStart(const perception::World& world, const perception::KdTree& map,
                        int num_pursuers, std::uint64_t seed, const StartSampling& sampling = {});

struct TrialSample {
  double t_s = 0.0;
  double capture_distance_m = 0.0;        ///< min over pursuers of the distance to the evader
  double min_obstacle_clearance_m = 0.0;  ///< min over drones of the distance to the map
  double min_pursuer_separation_m = 0.0;  ///< min over pursuer pairs
  double evader_volume_m3 = 0.0;          ///< the evader's SPRR volume
};

struct TrialResult {
  bool captured = false;
  double capture_time_s = 0.0;  ///< time of capture, or of the end of the trial
  double min_pursuer_separation_m = 0.0;
  double min_obstacle_clearance_m = 0.0;
  int steps = 0;
  int unusable_regions = 0;          ///< drone-steps spent holding because a region was unusable
  std::vector<TrialSample> history;  ///< one per step, if recorded
  std::vector<std::vector<Eigen::Vector3d>> paths;  ///< per drone (pursuers, then evader)
};

/// The map as the drones use it: the KD-tree of the points and the occupancy grid the pursuers
/// route over. Build once per map and share between trials.
struct PlanningMap {
  explicit PlanningMap(const perception::PointCloud& points, const Box& world);
  perception::KdTree tree;
  /// Inflated by nothing beyond its rule's half voxel diagonal: routes are for topology, and a
  /// drone r_s from an obstacle must still find itself in free space (route.h).
  perception::VoxelMap route_voxels;
};

/// Plays one trial. Throws std::invalid_argument on an invalid config or start.
TrialResult RunKinematicTrial(const PlanningMap& map, const TrialConfig& config,
                              const StartConfig& start);

}  // namespace sprr::agents
