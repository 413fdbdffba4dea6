#include "sprr/planner/local_planner.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sprr/planner/stopwatch.h"

namespace sprr::planner {
namespace {

using Clock = StageClock;

// The back end judges its results by the planner's acceptance tolerances.
TrajectoryOptimizerConfig BackEndConfig(const LocalPlannerConfig& config) {
  TrajectoryOptimizerConfig back_end = config.back_end;
  back_end.feasible_violation_m = config.max_violation_m;
  back_end.feasible_speed_fraction = config.speed_tolerance;
  back_end.feasible_accel_fraction = config.accel_tolerance;
  return back_end;
}

}  // namespace

const char* ToString(LocalPlanStatus status) {
  switch (status) {
    case LocalPlanStatus::kOk:
      return "ok";
    case LocalPlanStatus::kBraking:
      return "braking";
    case LocalPlanStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

LocalPlanner::LocalPlanner(const perception::VoxelMap* voxels, const LocalPlannerConfig& config)
    : voxels_(voxels),
      config_(config),
      front_end_(config.front_end),
      back_end_(BackEndConfig(config)) {
  if (!(config_.max_violation_m >= 0.0) || !(config_.speed_tolerance >= 0.0) ||
      !(config_.accel_tolerance >= 0.0) || !(config_.check_dt_s > 0.0) ||
      !(config_.path_sample_dt_s > 0.0))
    throw std::invalid_argument("LocalPlanner: tolerances must be >= 0 and sampling steps > 0");
}

bool LocalPlanner::Acceptable(const OptimizerResult& result, TrajectoryCheck* check_out) const {
  if (result.status == OptimizerStatus::kInfeasible) {
    *check_out = result.check;
    return false;
  }
  if (result.status == OptimizerStatus::kBadInput || result.status == OptimizerStatus::kFailed ||
      result.trajectory.empty())
    return false;
  const TrajectoryCheck check =
      CheckTrajectory(result.trajectory, request_.halfspaces, config_.check_dt_s);
  *check_out = check;
  return check.max_violation_m <= allowed_violation_m_ &&
         check.max_speed_mps <= (1.0 + config_.speed_tolerance) * config_.back_end.v_max_mps &&
         check.max_accel_mps2 <= (1.0 + config_.accel_tolerance) * config_.back_end.a_max_mps2;
}

bool LocalPlanner::Solve(const TrajectoryWarmStart* warm) {
  const auto t0 = Clock::now();
  OptimizerResult result = back_end_.Solve(request_, warm);
  plan_.back_end_ms += MsSince(t0);
  plan_.back_end = result.status;
  plan_.iterations += result.iterations;
  if (!Acceptable(result, &plan_.check)) return false;
  plan_.trajectory = result.trajectory;
  // MINCO stops a little inside the region's faces (its margin), not on them.
  plan_.target = plan_.trajectory.Position(plan_.trajectory.Duration());
  return true;
}

const LocalPlan& LocalPlanner::Plan(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                    const Eigen::Vector3d& a, const Eigen::Vector3d& goal,
                                    const Region& region) {
  plan_.status = LocalPlanStatus::kFailed;
  plan_.trajectory.Clear();
  plan_.front_end = HybridAStarStatus::kInvalidInput;
  plan_.back_end = OptimizerStatus::kBadInput;
  plan_.iterations = 0;
  plan_.check = {};
  plan_.front_end_ms = plan_.back_end_ms = 0.0;
  if (region.polytope.empty() || !p.allFinite() || !v.allFinite() || !a.allFinite() ||
      !goal.allFinite())
    return plan_;

  plan_.target = region.polytope.ClosestPoint(goal);
  request_.start_p = p;
  request_.start_v = v;
  request_.start_a = a;
  request_.goal_p = plan_.target;
  request_.goal_v.setZero();
  request_.goal_a.setZero();
  request_.halfspaces = region.halfspaces;
  double start_violation_m = 0.0;
  for (const Halfspace& h : region.halfspaces)
    start_violation_m = std::max(start_violation_m, h.SignedDistance(p));
  allowed_violation_m_ =
      std::max(config_.max_violation_m, start_violation_m + kStartViolationSlackM);

  // Front end inside the region: its path seeds MINCO with a shape that respects the start
  // velocity. Without one MINCO starts from a straight line.
  TrajectoryWarmStart warm;
  if (config_.use_front_end && voxels_ != nullptr) {
    const auto t0 = Clock::now();
    plan_.front_end = front_end_.Search(*voxels_, p, v, plan_.target, region.halfspaces, &search_);
    plan_.front_end_ms = MsSince(t0);
    if (plan_.front_end == HybridAStarStatus::kSuccess) {
      search_.path.SamplePositions(config_.path_sample_dt_s, &samples_);
      warm = TrajectoryWarmStart::FromPath(samples_, config_.back_end.num_pieces,
                                           config_.back_end.v_max_mps,
                                           config_.back_end.min_initial_piece_s);
    }
  }
  if ((!warm.empty() && Solve(&warm)) || Solve(nullptr)) {
    plan_.status = LocalPlanStatus::kOk;
    return plan_;
  }

  // Brake: stop at the point the current velocity carries the drone to, inside the region.
  const double speed = v.norm();
  const Eigen::Vector3d stop = p + v * (speed / (2.0 * config_.back_end.a_max_mps2));
  plan_.target = region.polytope.ClosestPoint(stop);
  request_.goal_p = plan_.target;
  if (Solve(nullptr)) plan_.status = LocalPlanStatus::kBraking;
  return plan_;
}

}  // namespace sprr::planner
