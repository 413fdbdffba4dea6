#include "sprr/agents/core/drone_logic.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sprr/agents/core/messages.h"
#include "sprr/planner/stopwatch.h"

namespace sprr::agents {
namespace {

using Clock = planner::StageClock;
using planner::MsSince;

}  // namespace

DroneLogic::DroneLogic(const DroneConfig& config, const perception::KdTree* map,
                       const perception::VoxelMap* voxels)
    : config_(config), builder_(map, config.sprr), voxels_(voxels) {
  if (config_.id < 0) throw std::invalid_argument("DroneLogic: drone id must be >= 0");
  if (voxels_ != nullptr && config_.role == planner::Role::kPursuer)
    router_ = std::make_unique<planner::GridRouter>(voxels_, config_.route);
  bounds_.reserve(2 * kMaxDrones);  // every peer live, and every peer's plane
}

bool DroneLogic::Blocked(const Eigen::Vector3d& self, const Eigen::Vector3d& aim) const {
  // Near its ends the segment is judged by the regions, not the grid: the drone and its aim
  // (an evader hugging a wall, a face centroid by an obstacle) may both lie within the grid's
  // conservative inflation, at most 4 half voxel diagonals beyond its radius.
  const double slack_m = 2.0 * std::sqrt(3.0) * voxels_->resolution_m();
  const double skip_start_m = slack_m, skip_end_m = slack_m + config_.sprr.r_plan_m;
  const Eigen::Vector3d d = aim - self;
  const double length = d.norm();
  if (!(length > skip_start_m + skip_end_m)) return false;
  const Eigen::Vector3d u = d / length;
  return !voxels_->IsSegmentFree(self + skip_start_m * u, aim - skip_end_m * u);
}

void DroneLogic::FollowRoute(const Eigen::Vector3d& self, planner::Goal* goal) {
  Decision& d = decision_;
  if (router_ == nullptr || goal->kind == planner::GoalKind::kHold || !Blocked(self, goal->aim)) {
    route_.clear();
    route_target_.setConstant(std::numeric_limits<double>::quiet_NaN());
    last_route_status_ = planner::RouteStatus::kOk;
    return;
  }
  const auto t0 = Clock::now();
  d.routed = true;
  const auto plan = [&] {
    last_route_status_ = router_->Plan(self, goal->aim, &route_);
    route_target_ = goal->aim;
  };
  // A cached route stays good while its target is near the aim (NaN compares false) and the
  // drone still sees a point of it.
  bool planned = false;
  if (!((route_target_ - goal->aim).norm() <= config_.route_replan_m)) {
    plan();
    planned = true;
  }
  Eigen::Vector3d carrot;
  // A lost route is planned again at once, but a route that could not be found is not retried
  // until its target has moved: a search that fails explores all it can reach, every cycle.
  if (!router_->Carrot(self, route_, &carrot) && !planned &&
      last_route_status_ == planner::RouteStatus::kOk && !route_.empty()) {
    plan();
    router_->Carrot(self, route_, &carrot);
  }
  d.route_status = last_route_status_;
  if (!route_.empty())
    goal->point = goal->projected ? motion_region().polytope.ClosestPoint(carrot) : carrot;
  d.timing.route_ms = MsSince(t0);
}

const Decision& DroneLogic::Decide(const Eigen::Vector3d& self,
                                   const std::vector<planner::AgentPosition>& peers,
                                   const Eigen::Vector3d& self_velocity,
                                   const std::vector<planner::AgentPosition>* out_of_sight) {
  using planner::Role;
  Decision& d = decision_;
  d.timing = {};
  d.routed = false;
  d.route_status = planner::RouteStatus::kOk;
  const planner::AgentPosition me{config_.id, config_.role, self};

  auto t0 = Clock::now();
  // What bounds the own region: every peer in sight, and the planes kept for those lost.
  const bool lost_any = out_of_sight != nullptr && !out_of_sight->empty();
  if (lost_any) {
    bounds_.assign(peers.begin(), peers.end());
    bounds_.insert(bounds_.end(), out_of_sight->begin(), out_of_sight->end());
  }
  const std::vector<planner::AgentPosition>& bounds = lost_any ? bounds_ : peers;
  d.own_status = builder_.Build(me, bounds, &own_);
  use_corridor_ = false;
  if (config_.plan_past_evader && config_.role == Role::kPursuer) {
    mates_.clear();
    for (const auto& p : bounds)
      if (p.role != Role::kEvader) mates_.push_back(p);
    if (mates_.size() != bounds.size()) {
      builder_.Build(me, mates_, &corridor_);
      use_corridor_ = true;
    }
  }
  d.timing.own_region_ms = MsSince(t0);

  if (config_.role == Role::kEvader) {
    t0 = Clock::now();
    planner::EvaderView view;
    view.self = self;
    view.self_velocity = self_velocity;
    view.own = &own_;
    view.pursuers = &peers;
    view.world = config_.sprr.world;
    view.voxels = voxels_;
    d.goal = planner::EvaderGoal(config_.policy, view, config_.evasion);
    d.evader_volume_m3 = own_.polytope.empty() ? 0.0 : own_.polytope.Volume();
    d.timing.strategy_ms = MsSince(t0);
    return d;
  }

  // A pursuer sees the evader's region as the evader would build it: against every pursuer.
  const planner::AgentPosition* evader = nullptr;
  team_.clear();
  team_.push_back(me);
  for (const auto& p : peers) {
    if (p.role == Role::kEvader) {
      evader = &p;
    } else {
      team_.push_back(p);
    }
  }
  std::sort(
      team_.begin(), team_.end(),
      [](const planner::AgentPosition& a, const planner::AgentPosition& b) { return a.id < b.id; });

  planner::PursuerView view;
  view.self_id = config_.id;
  view.self = self;
  view.world = config_.sprr.world;
  view.own = &own_;
  view.team = &team_;
  if (evader == nullptr) {
    d.goal = planner::Goal{self, planner::GoalKind::kHold, self, false};
    d.evader_volume_m3 = 0.0;
    return d;
  }
  view.evader = evader->position;

  if (config_.method == planner::PursuerMethod::kSprr) {
    t0 = Clock::now();
    builder_.Build(*evader, team_, &evader_);
    d.timing.evader_region_ms = MsSince(t0);
    view.evader_region = &evader_;
    d.evader_volume_m3 = evader_.polytope.empty() ? 0.0 : evader_.polytope.Volume();
  }
  t0 = Clock::now();
  d.goal = planner::PursuerGoal(config_.method, view, config_.pursuit);
  d.timing.strategy_ms = MsSince(t0);
  FollowRoute(self, &d.goal);
  // The motion layer is the same for every method: a goal nearer than the lookahead moves out
  // along its direction (the endgame's points are meant exactly and stay).
  const bool endgame =
      d.goal.kind == planner::GoalKind::kStrike || d.goal.kind == planner::GoalKind::kMakeRoom;
  if (config_.goal_lookahead_m > 0.0 && d.goal.kind != planner::GoalKind::kHold && !endgame &&
      !d.routed) {
    const Eigen::Vector3d delta = d.goal.point - self;
    const double dist = delta.norm();
    if (dist > 0.0 && dist < config_.goal_lookahead_m)
      d.goal.point = self + delta * (config_.goal_lookahead_m / dist);
  }
  return d;
}

}  // namespace sprr::agents
