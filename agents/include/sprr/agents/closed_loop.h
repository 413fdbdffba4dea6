#pragma once
// In-process closed loop, lockstep and deterministic: the trial's drones are agents::Agent
// (agent.h), the very class each sprr_agent process runs, exchanging their messages over an
// in-memory board instead of DDS. Three fidelities:
//   kinematic   every drone is a single integrator at v_max (paper eq. 1). Each step every
//               drone decides from the same snapshot of positions, then moves toward its goal
//               by at most v_max dt and is projected onto its own region. A region is convex
//               and holds both ends of the step, so the whole segment between them is safe.
//   trajectory  drones publish their state every 20 ms and replan every replan_period_s
//               (staggered by id, as the processes do) a Hybrid-A* + MINCO trajectory inside
//               their region (local_planner.h), which they then follow exactly.
//   full        as trajectory, but the drone is the rigid-body model under the tracking
//               controller at 500 Hz, and it replans from its measured state when it has
//               drifted from its reference.
// Safety and capture are measured at every step along the continuous motion. A trial is a
// pure function of its map, config and start: the same inputs give the same trial, bit for
// bit, on any thread (no wall-clock budget enters a decision).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/agents/drone_logic.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/perception/free_space.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"
#include "sprr/planner/local_planner.h"

namespace sprr::agents {

struct TrialConfig {
  dynamics::Fidelity fidelity = dynamics::Fidelity::kKinematic;
  int num_pursuers = 4;
  planner::PursuerMethod method = planner::PursuerMethod::kSprr;
  planner::EvaderPolicy policy = planner::EvaderPolicy::kMoveToCentroid;
  Box world = Box::DefaultWorld();
  double dt_s = 0.1;             ///< kinematic step
  double replan_period_s = 0.1;  ///< trajectory and full: 10 Hz replanning
  double sim_dt_s = 0.01;        ///< trajectory and full: motion and measurement step
  /// full: a replan starts from the reference being flown while the measured position is
  /// within this of it, from the measured state otherwise.
  double replan_from_measured_m = 0.1;
  /// The motion layer of the pursuers, every method alike: DroneConfig::goal_lookahead_m and
  /// DroneConfig::plan_past_evader.
  double goal_lookahead_m = 1.0;
  bool plan_past_evader = true;
  double t_limit_s = 120.0;
  double r_capture_m = 0.4;  ///< r_c
  double r_safe_m = 0.3;     ///< r_s, what safety is measured against
  /// Regions are built with r_s + this. It covers what the motion layer cannot promise
  /// exactly: rounding of kinematic steps, the residual violation a checked MINCO trajectory
  /// may keep, and tracking error at full fidelity. ForFidelity() sets it.
  double planning_margin_m = 0.01;
  double v_max_mps = 1.0;
  double sensing_range_m = 6.0;
  bool record_history = true;
  planner::LocalPlannerConfig local;
  dynamics::VehicleConfig vehicle;

  /// Defaults for a fidelity: its planning margin and step sizes.
  static TrialConfig ForFidelity(dynamics::Fidelity fidelity);

  /// The radius regions are built with.
  double r_plan_m() const { return r_safe_m + planning_margin_m; }
};

/// Initial positions; pursuer k gets drone id k, the evader id num_pursuers.
struct StartConfig {
  std::vector<Eigen::Vector3d> pursuers;
  Eigen::Vector3d evader = Eigen::Vector3d::Zero();
};

/// What a sampled start keeps. The defaults are the floors a scenario's radii can only raise
/// (StartSamplingFor in scenario.h), so that default runs keep their starts.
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
  int unusable_regions = 0;     ///< drone-decisions without a usable region (the drone holds)
  int failed_plans = 0;         ///< replans with no checked trajectory (the old one is kept)
  int braking_plans = 0;        ///< replans that could only brake
  int vehicle_faults = 0;       ///< vehicle steps that reported a non-ok status
  std::vector<double> plan_ms;  ///< per drone and replan: its whole cycle (decision + local plan)
  std::vector<TrialSample> history;                 ///< one per step, if recorded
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

/// Drone `id`'s logic settings in a trial (pursuers 0..n-1, the evader n).
DroneConfig DroneConfigFor(const TrialConfig& config, int id);
/// The drones of a trial as the closed loop builds them: pursuers 0..n-1, the evader n.
std::vector<DroneLogic> MakeDrones(const PlanningMap& map, const TrialConfig& config);
/// The local planner settings of a trial's drones (config.local with the trial's v_max).
planner::LocalPlannerConfig LocalPlannerFor(const TrialConfig& config);

/// Plays one trial. Throws std::invalid_argument on an invalid config or start.
TrialResult RunTrial(const PlanningMap& map, const TrialConfig& config, const StartConfig& start);

}  // namespace sprr::agents
