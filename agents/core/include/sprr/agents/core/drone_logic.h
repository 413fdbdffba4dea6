#pragma once
// One drone's decision logic, free of any middleware (DESIGN.md section 2): given its own
// position and its peers' latest positions it builds its SPRR, and for a pursuer the evader's
// SPRR too, and picks a goal by its role's method. The DDS process and the in-process
// simulations run this same class.

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "sprr/perception/kdtree.h"
#include "sprr/perception/voxel_map.h"
#include "sprr/planner/route.h"
#include "sprr/planner/sprr.h"
#include "sprr/planner/strategy.h"

namespace sprr::agents {

struct DroneConfig {
  int id = 0;
  planner::Role role = planner::Role::kPursuer;
  planner::PursuerMethod method = planner::PursuerMethod::kSprr;          ///< pursuers
  planner::EvaderPolicy policy = planner::EvaderPolicy::kMoveToCentroid;  ///< the evader
  /// Regions are built with sprr.r_plan_m, the planning radius: r_s plus a margin for what
  /// the motion layer cannot guarantee exactly.
  planner::SprrParams sprr;
  planner::PursuitParams pursuit;
  planner::EvasionParams evasion;
  planner::RouteConfig route;
  /// A cached route is planned anew once its target has moved this far.
  double route_replan_m = 0.5;
  /// Motion layer, the same for every pursuer method: a goal nearer than this (m) is moved out
  /// to it along its direction (not the endgame's points, not a routed goal), so that a
  /// trajectory layer planning to rest at its goal does not brake short; the planner clamps
  /// it into the region. 0 keeps the method's goal as it is. MissionConfig (so every scenario) uses
  /// 1 m (README, "A fair comparison": 2 m hurt SPRR against the look-ahead evaders, 0 m left
  /// BVC-G's goal on the bisector, where it brakes).
  double goal_lookahead_m = 0.0;
  /// Motion layer, every pursuer method alike: plan and fly in the own region without the
  /// bisector against the evader (motion_region()). That bisector is no safety constraint
  /// (safety is between pursuers and against the map, paper eq. 3) and capture needs crossing
  /// it, but a trajectory planned to rest inside it brakes at half the distance to the evader.
  bool plan_past_evader = false;
};

/// Wall-clock cost of the stages of one Decide() call, in milliseconds.
struct DecisionTiming {
  double own_region_ms = 0.0;
  double evader_region_ms = 0.0;  ///< zero for the evader
  double strategy_ms = 0.0;
  double route_ms = 0.0;  ///< zero unless the way to the aim was blocked
};

struct Decision {
  planner::Goal goal;
  planner::SprrStatus own_status = planner::SprrStatus::kEmpty;
  double evader_volume_m3 = 0.0;  ///< volume of the evader's SPRR (pursuers: as they compute it)
  bool routed = false;  ///< the straight way to the aim was blocked; the goal follows a route
  planner::RouteStatus route_status = planner::RouteStatus::kOk;
  DecisionTiming timing;
};

class DroneLogic {
 public:
  /// map and voxels must outlive the logic. voxels, an occupancy grid of the map for routing
  /// (see route.h), lets a pursuer route around obstacles to an aim it cannot reach in a
  /// straight line; without it a pursuer heads straight for its aim. Throws std::invalid_argument
  /// on an invalid config.
  DroneLogic(const DroneConfig& config, const perception::KdTree* map,
             const perception::VoxelMap* voxels = nullptr);

  const DroneConfig& config() const { return config_; }

  /// peers: every other drone's latest position (the evader among them for a pursuer);
  /// self_velocity: the drone's own (look-ahead evaders keep their heading with it).
  /// out_of_sight: lost peers as bounds of the own region only (PeerTable::out_of_sight);
  /// they take no part in the evader's region or the strategy.
  /// Never throws; a drone that cannot build a usable region gets a kHold goal.
  const Decision& Decide(const Eigen::Vector3d& self,
                         const std::vector<planner::AgentPosition>& peers,
                         const Eigen::Vector3d& self_velocity = Eigen::Vector3d::Zero(),
                         const std::vector<planner::AgentPosition>* out_of_sight = nullptr);

  /// The last Decide()'s result.
  const Decision& decision() const { return decision_; }
  /// The regions of the last Decide(), valid until the next one.
  const planner::Region& own_region() const { return own_; }
  const planner::Region& evader_region() const { return evader_; }
  /// The region the drone plans and flies in: own_region(), or for a pursuer with
  /// plan_past_evader the same cell without the bisector against the evader.
  const planner::Region& motion_region() const { return use_corridor_ ? corridor_ : own_; }
  /// The route of the last routed Decide() (empty if none).
  const std::vector<Eigen::Vector3d>& route() const { return route_; }

 private:
  DroneConfig config_;
  planner::SprrBuilder builder_;
  planner::Region own_;
  planner::Region evader_;
  planner::Region corridor_;
  bool use_corridor_ = false;
  Decision decision_;
  const perception::VoxelMap* voxels_;
  std::unique_ptr<planner::GridRouter> router_;  // pursuers with a voxel map only
  std::vector<Eigen::Vector3d> route_;
  planner::RouteStatus last_route_status_ = planner::RouteStatus::kOk;
  Eigen::Vector3d route_target_ =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());

  bool Blocked(const Eigen::Vector3d& self, const Eigen::Vector3d& aim) const;
  void FollowRoute(const Eigen::Vector3d& self, planner::Goal* goal);
  // Working lists, kept to avoid allocating per cycle.
  std::vector<planner::AgentPosition> team_;
  std::vector<planner::AgentPosition> mates_;   // the peers but the evader
  std::vector<planner::AgentPosition> bounds_;  // the peers and the lost peers' planes
};

}  // namespace sprr::agents
