// DroneLogic: the goal each role and method chooses (the paper's eq. 13 for SPRR, the
// evader's policy, hold without a usable region), and the motion layer, the same for every
// pursuer method (goal lookahead, planning past the evader's bisector, the endgame's points
// kept exact).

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

// Four pursuers around an evader in the middle of an empty Q, none close enough for the endgame.
const Eigen::Vector3d kEvaderAt(12.5, 12.5, 2.5);
std::vector<AgentPosition> Ring() {
  return {{0, Role::kPursuer, {7.5, 12.5, 2.5}},
          {1, Role::kPursuer, {17.5, 12.5, 2.5}},
          {2, Role::kPursuer, {12.5, 7.5, 2.5}},
          {3, Role::kPursuer, {12.5, 17.5, 2.5}},
          {4, Role::kEvader, kEvaderAt}};
}

TEST(DroneLogicTest, AnSprrPursuerHeadsForTheCentroidOfTheFaceItSharesWithTheEvader) {
  // GIVEN pursuer 0 of the ring, with the paper's goal (no lookahead)
  const std::vector<AgentPosition> ring = Ring();
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 0.0, false), &kEmptyMap);
  const std::vector<AgentPosition> others(ring.begin() + 1, ring.end());
  const Decision& d = logic.Decide(ring[0].position, others);
  // THEN (eq. 13) its goal is the centroid of its face of the evader's region: on the
  // bisector x = 10 between it and the evader, level with both
  ASSERT_EQ(d.goal.kind, GoalKind::kSharedFace);
  const planner::Polytope& evader = logic.evader_region().polytope;
  const int face = evader.FindFace({FaceKind::kPeer, 0});
  ASSERT_GE(face, 0);
  EXPECT_LT((d.goal.point - evader.FaceCentroid(face)).norm(), 1e-9);
  EXPECT_NEAR(d.goal.point.x(), 10.0, 1e-6);
  EXPECT_NEAR(d.goal.point.y(), 12.5, 1e-6);
  EXPECT_GT(d.evader_volume_m3, 0.0);
}

TEST(DroneLogicTest, APursuerWithoutASharedFaceChasesTheEvader) {
  // GIVEN pursuer 0 behind teammate 1 on the line to the evader: its cell does not touch the
  // evader's
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 0.0, false), &kEmptyMap);
  const std::vector<AgentPosition> peers = {{1, Role::kPursuer, {9.0, 12.5, 2.5}},
                                            {2, Role::kEvader, kEvaderAt}};
  const Decision& d = logic.Decide({4.0, 12.5, 2.5}, peers);
  // THEN it heads for the evader (projected into its own cell)
  EXPECT_EQ(d.goal.kind, GoalKind::kChaseEvader);
  EXPECT_GT(d.goal.point.x(), 4.0);
}

TEST(DroneLogicTest, AnMcpEvaderHeadsForItsRegionsCentroidAndABvcgPursuerForTheEvader) {
  const std::vector<AgentPosition> ring = Ring();
  // GIVEN the evader in the middle of the ring with the MCP policy
  DroneConfig ec;
  ec.id = 4;
  ec.role = Role::kEvader;
  ec.policy = planner::EvaderPolicy::kMoveToCentroid;
  ec.sprr.r_plan_m = 0.36;
  DroneLogic evader(ec, &kEmptyMap);
  const std::vector<AgentPosition> pursuers(ring.begin(), ring.begin() + 4);
  const Decision& e = evader.Decide(kEvaderAt, pursuers);
  // THEN its goal is the centroid of its own region
  EXPECT_EQ(e.goal.kind, GoalKind::kEvasion);
  EXPECT_LT((e.goal.point - evader.own_region().polytope.Centroid()).norm(), 1e-6);
  // AND a BVC-G pursuer aims at the point of its own cell closest to the evader
  DroneLogic bvcg(PursuerConfig(PursuerMethod::kBvcG, 0.0, false), &kEmptyMap);
  const std::vector<AgentPosition> others(ring.begin() + 1, ring.end());
  const Decision& b = bvcg.Decide(ring[0].position, others);
  EXPECT_EQ(b.goal.kind, GoalKind::kClosestToEvader);
  EXPECT_TRUE(bvcg.own_region().polytope.Contains(b.goal.point, 1e-6));
  EXPECT_LT(b.goal.point.x(), 10.0 + 1e-6);  // not past the bisector with the evader
  EXPECT_GT(b.goal.point.x(), 9.0);
}

TEST(DroneLogicTest, HoldsWhereItIsWithoutAUsableRegion) {
  // GIVEN a pursuer standing on a teammate (coincident peers: no region)
  DroneLogic logic(PursuerConfig(PursuerMethod::kSprr, 1.0, true), &kEmptyMap);
  const std::vector<AgentPosition> peers = {{1, Role::kPursuer, kSelf},
                                            {2, Role::kEvader, kEvaderAt}};
  const Decision& d = logic.Decide(kSelf, peers);
  // THEN it holds where it is
  EXPECT_FALSE(logic.own_region().usable());
  EXPECT_EQ(d.goal.kind, GoalKind::kHold);
  EXPECT_EQ(d.goal.point, kSelf);
}

}  // namespace
}  // namespace sprr::agents
