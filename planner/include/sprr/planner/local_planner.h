#pragma once
// One replan of a drone (paper section IV, DESIGN.md section 3 step 5): from the current
// state toward the strategy's goal, a Hybrid-A* front end inside the drone's SPRR gives a
// dynamically feasible path, and MINCO turns it into a smooth trajectory that stays in the
// SPRR. The result is checked densely before anyone flies it; when no safe plan toward the
// goal exists the planner brakes to a hover inside the region instead.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/voxel_map.h"
#include "sprr/planner/hybrid_astar.h"
#include "sprr/planner/minco.h"
#include "sprr/planner/sprr.h"
#include "sprr/planner/trajectory.h"

namespace sprr::planner {

struct LocalPlannerConfig {
  HybridAStarConfig front_end;
  TrajectoryOptimizerConfig back_end;
  bool use_front_end = true;
  /// A trajectory is flown only if, sampled every check_dt_s, it stays within this of every
  /// halfspace of the region (or, for a drone that starts outside, no farther out than it
  /// starts, plus kStartViolationSlackM) and within the fractions below of v_max and a_max.
  /// The planner hands these to its back end as TrajectoryOptimizerConfig::feasible_*
  /// (overriding back_end's), so that MINCO's kInfeasible means "would not be flown".
  double max_violation_m = 0.01;
  double speed_tolerance = 0.02;
  double accel_tolerance = 0.05;
  double check_dt_s = 0.005;
  double path_sample_dt_s = 0.1;  ///< front-end path sampling for MINCO's warm start
};

enum class LocalPlanStatus : std::uint8_t {
  kOk,       ///< a checked trajectory toward the goal
  kBraking,  ///< no safe trajectory toward the goal: a checked one that stops in the region
  kFailed,   ///< neither: keep what you were flying, or hover
};
const char* ToString(LocalPlanStatus status);

struct LocalPlan {
  LocalPlanStatus status = LocalPlanStatus::kFailed;
  Trajectory trajectory;
  /// Where the trajectory stops: the goal clamped into the region (and then inside MINCO's
  /// margin from the region's faces).
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  HybridAStarStatus front_end = HybridAStarStatus::kInvalidInput;
  OptimizerStatus back_end = OptimizerStatus::kBadInput;
  int iterations = 0;
  TrajectoryCheck check;
  double front_end_ms = 0.0;
  double back_end_ms = 0.0;
};

class LocalPlanner {
 public:
  /// voxels (may be null: no front end) must outlive the planner; the region's halfspaces are
  /// the front end's corridor, so the grid only needs to tell free space apart. Throws
  /// std::invalid_argument on an invalid config.
  LocalPlanner(const perception::VoxelMap* voxels, const LocalPlannerConfig& config);

  const LocalPlannerConfig& config() const { return config_; }

  /// Plans from (p, v, a) toward goal inside region (which must be usable). Never throws.
  const LocalPlan& Plan(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                        const Eigen::Vector3d& a, const Eigen::Vector3d& goal,
                        const Region& region);

 private:
  bool Acceptable(const OptimizerResult& result, TrajectoryCheck* check) const;
  double allowed_violation_m_ = 0.0;  // for the plan being made
  bool Solve(const TrajectoryWarmStart* warm);

  const perception::VoxelMap* voxels_;
  LocalPlannerConfig config_;
  HybridAStar front_end_;
  TrajectoryOptimizer back_end_;
  HybridAStarResult search_;
  TrajectoryRequest request_;
  std::vector<Eigen::Vector3d> samples_;
  LocalPlan plan_;
};

}  // namespace sprr::planner
