// DroneLogic's motion layer: the same for every pursuer method (goal lookahead, planning past
// the evader's bisector, the endgame's points kept exact).

#include "sprr/agents/core/drone_logic.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "sprr/perception/kdtree.h"
#include "support/scenes.h"

namespace sprr::agents {
namespace {

using planner::AgentPosition;
using planner::GoalKind;
using planner::PursuerMethod;
using planner::Role;

const perception::KdTree kEmptyMap;

DroneConfig PursuerConfig(PursuerMethod method, double lookahead_m, bool past_evader) {
  DroneConfig c;
  c.id = 0;
  c.role = Role::kPursuer;
  c.method = method;
  c.sprr.r_plan_m = 0.36;
  c.goal_lookahead_m = lookahead_m;
  c.plan_past_evader = past_evader;
  c.pursuit = planner::EndgameParams(0.36, 0.4);
  return c;
}

// Pursuer 0 at the origin side, a teammate far off, the evader 2 m away along +x.
const Eigen::Vector3d kSelf(10.0, 12.5, 2.5);
const std::vector<AgentPosition> kPeers = {{1, Role::kPursuer, {10.0, 20.0, 2.5}},
                                           {2, Role::kEvader, {12.0, 12.5, 2.5}}};

TEST(DroneLogicTest, PlansPastTheEvadersBisectorButNotPastATeammates) {
  // GIVEN a pursuer that plans past the evader's bisector
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 1.0, true), &kEmptyMap);
  logic.Decide(kSelf, kPeers);
  const Eigen::Vector3d beyond_bisector(11.5, 12.5, 2.5);  // the bisector is x = 11
  // THEN its SPRR stops at the bisector (the paper's region, published and used for eq. 13) ...
  EXPECT_FALSE(logic.own_region().polytope.Contains(beyond_bisector));
  // ... while the region it flies in reaches toward the evader
  EXPECT_TRUE(logic.motion_region().usable());
  EXPECT_TRUE(logic.motion_region().polytope.Contains(beyond_bisector));
  // AND both keep the teammate's buffered bisector (y = 16.25 - r_plan): safety is unchanged
  const Eigen::Vector3d toward_mate(10.0, 16.0, 2.5);
  EXPECT_FALSE(logic.motion_region().polytope.Contains(toward_mate));
  EXPECT_FALSE(logic.own_region().polytope.Contains(toward_mate));
  // AND without the option the two regions are the same
  DroneLogic plain(PursuerConfig(PursuerMethod::kSprr, 1.0, false), &kEmptyMap);
  plain.Decide(kSelf, kPeers);
  EXPECT_EQ(&plain.motion_region(), &plain.own_region());
}

TEST(DroneLogicTest, TheMotionRegionDropsOnlyTheEvadersBisector) {
  // GIVEN a map with a wall of points beside the pursuer and a teammate whose sample is stale
  const perception::PointCloud wall = test::WallAtX(9.0, 10.0, 15.0);
  const perception::KdTree map(wall);
  std::vector<AgentPosition> peers = kPeers;
  peers[0].uncertainty_m = 0.4;
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 1.0, true), &map);
  logic.Decide(kSelf, peers);
  // THEN the halfspaces of the region it flies in are its SPRR's, the same planes (obstacle,
  // walls, sensing box, the stale teammate's grown bisector), less the one against the evader
  std::vector<std::pair<sprr::FaceLabel, double>> expected, flown;
  for (const sprr::Halfspace& h : logic.own_region().halfspaces)
    if (!(h.label == sprr::FaceLabel{sprr::FaceKind::kPeer, 2}))
      expected.emplace_back(h.label, h.offset);
  for (const sprr::Halfspace& h : logic.motion_region().halfspaces)
    flown.emplace_back(h.label, h.offset);
  ASSERT_EQ(flown.size(), expected.size());
  ASSERT_EQ(expected.size() + 1, logic.own_region().halfspaces.size());
  for (std::size_t i = 0; i < flown.size(); ++i) {
    EXPECT_TRUE(flown[i].first == expected[i].first) << i;
    EXPECT_DOUBLE_EQ(flown[i].second, expected[i].second) << i;
  }
  bool has_obstacle = false;
  for (const auto& [label, offset] : flown) has_obstacle |= label.kind == sprr::FaceKind::kObstacle;
  EXPECT_TRUE(has_obstacle);
}

TEST(DroneLogicTest, LookaheadMovesEveryMethodsGoalTheSameWay) {
  for (const PursuerMethod method : {PursuerMethod::kSprr, PursuerMethod::kBvcG}) {
    SCOPED_TRACE(planner::ToString(method));
    // GIVEN the same pursuer with and without a 3 m lookahead
    DroneLogic near(PursuerConfig(method, 0.0, true), &kEmptyMap);
    DroneLogic far(PursuerConfig(method, 3.0, true), &kEmptyMap);
    const planner::Goal g0 = near.Decide(kSelf, kPeers).goal;
    const planner::Goal g1 = far.Decide(kSelf, kPeers).goal;
    // THEN the method's goal (on the bisector, 1-2 m away) moves out to 3 m along its direction
    ASSERT_LT((g0.point - kSelf).norm(), 2.0);
    EXPECT_NEAR((g1.point - kSelf).norm(), 3.0, 1e-9);
    EXPECT_NEAR((g1.point - kSelf).normalized().dot((g0.point - kSelf).normalized()), 1.0, 1e-12);
  }
}

TEST(DroneLogicTest, EndgamePointsAreNotMovedByTheLookahead) {
  // GIVEN a pursuer 0.3 m from the evader, nearer than anyone else, with a 1 m lookahead
  const std::vector<AgentPosition> peers = {{1, Role::kPursuer, {10.0, 20.0, 2.5}},
                                            {2, Role::kEvader, {10.3, 12.5, 2.5}}};
  for (const PursuerMethod method :
       {PursuerMethod::kSprr, PursuerMethod::kBvcG, PursuerMethod::kBEcbvc}) {
    DroneLogic logic(PursuerConfig(method, 1.0, true), &kEmptyMap);
    const planner::Goal g = logic.Decide(kSelf, peers).goal;
    // THEN every method strikes at the evader itself, not 1 m past it
    EXPECT_EQ(g.kind, GoalKind::kStrike) << planner::ToString(method);
    EXPECT_EQ(g.point, peers[1].position) << planner::ToString(method);
  }
  // AND a holder's point stays where the endgame put it (0.5 m out), not 1 m from the holder
  const std::vector<AgentPosition> ring = {{1, Role::kPursuer, {10.3, 12.5, 2.1}},
                                           {2, Role::kEvader, {10.3, 12.5, 2.5}}};
  const Eigen::Vector3d holder(10.3, 12.5, 2.95);
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 1.0, true), &kEmptyMap);
  const planner::Goal g = logic.Decide(holder, ring).goal;
  EXPECT_EQ(g.kind, GoalKind::kMakeRoom);
  EXPECT_LT((g.point - ring[1].position).norm(), 0.5);
}

}  // namespace
}  // namespace sprr::agents
