#include "sprr/planner/strategy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sprr/perception/kdtree.h"
#include "support/scenes.h"

namespace sprr::planner {
namespace {

using test::Others;

const Box kQ = Box::DefaultWorld();
const perception::KdTree kEmptyMap;

SprrParams WideSensing() {
  SprrParams p;
  p.sensing_range_m = 100.0;
  return p;
}

struct Scene {
  SprrBuilder builder{&kEmptyMap, WideSensing()};
  std::vector<AgentPosition> all;  // pursuers 0..n-1, evader n
  std::vector<Region> regions;
  Region evader_region;  // as the pursuers compute it

  explicit Scene(std::vector<AgentPosition> agents) : all(std::move(agents)), regions(all.size()) {
    for (std::size_t k = 0; k < all.size(); ++k) builder.Build(all[k], Others(all, k), &regions[k]);
    evader_region = regions.back();
  }
  std::vector<AgentPosition> Team() const { return {all.begin(), all.end() - 1}; }
  PursuerView View(std::size_t i, const std::vector<AgentPosition>* team) const {
    PursuerView v;
    v.self_id = all[i].id;
    v.self = all[i].position;
    v.own = &regions[i];
    v.evader_region = &evader_region;
    v.evader = all.back().position;
    v.team = team;
    return v;
  }
};

TEST(StrategyTest, SprrPursuerHeadsForSharedFaceCentroid) {
  // GIVEN one pursuer facing the evader across an open Q
  Scene s({{0, Role::kPursuer, {5, 12.5, 2.5}}, {1, Role::kEvader, {15, 12.5, 2.5}}});
  // WHEN it applies eq. 13
  const Goal g = SprrPursuerGoal(s.View(0, nullptr));
  // THEN it heads for the centre of the bisector plane x = 10, which spans Q's cross-section
  EXPECT_EQ(g.kind, GoalKind::kSharedFace);
  EXPECT_NEAR((g.point - Eigen::Vector3d(10, 12.5, 2.5)).norm(), 0.0, 1e-9);
  // AND moving that way shrinks the evader's region (negative directional derivative)
  const SharedFace face = FindSharedFace(s.evader_region, 0);
  const Eigen::Vector3d grad = VolumeGradient(face, s.all[0].position, s.all[1].position);
  EXPECT_LT(grad.dot(g.point - s.all[0].position), 0.0);
  EXPECT_NEAR(face.area_m2, 25.0 * 5.0, 1e-9);
}

TEST(StrategyTest, SprrPursuerWithoutSharedFaceChasesEvader) {
  // GIVEN pursuer 0 hidden behind pursuer 1 from the evader's point of view
  Scene s({{0, Role::kPursuer, {2, 12.5, 2.5}},
           {1, Role::kPursuer, {8, 12.5, 2.5}},
           {2, Role::kEvader, {10, 12.5, 2.5}}});
  ASSERT_FALSE(FindSharedFace(s.evader_region, 0).exists);
  const Goal g = SprrPursuerGoal(s.View(0, nullptr));
  EXPECT_EQ(g.kind, GoalKind::kChaseEvader);
  EXPECT_EQ(g.point, s.all[2].position);
}

TEST(StrategyTest, SprrClosingRuleSendsTheNearestInAndMakesRoom) {
  // GIVEN four pursuers closed evenly around the evader on a regular tetrahedron (edge
  // 0.73 m, so two buffered cells of r_plan 0.36 m touch), pursuer 2 a little nearer
  const Eigen::Vector3d e(12.5, 12.5, 2.5);
  const Eigen::Vector3d corners[4] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  std::vector<AgentPosition> agents;
  for (int k = 0; k < 4; ++k) {
    const double radius = k == 2 ? 0.44 : 0.45;
    agents.push_back({k, Role::kPursuer, e + corners[k].normalized() * radius});
  }
  agents.push_back({4, Role::kEvader, e});
  const Scene s(agents);
  const std::vector<AgentPosition> team = s.Team();
  // WHEN each applies the capture law
  PursuitParams params;
  ASSERT_GT(params.closing_radius_m, 0.45);
  for (std::size_t k = 0; k < 4; ++k) {
    const Goal g = SprrPursuerGoal(s.View(k, &team), params);
    if (k == 2) {
      // THEN the nearest heads for the evader itself
      EXPECT_EQ(g.kind, GoalKind::kStrike);
      EXPECT_EQ(g.point, e);
    } else {
      // AND the others back off to closing_radius_m along their bearing from the evader
      EXPECT_EQ(g.kind, GoalKind::kMakeRoom);
      EXPECT_NEAR((g.point - e).norm(), params.closing_radius_m, 1e-12);
      EXPECT_NEAR((g.point - e).normalized().dot(corners[k].normalized()), 1.0, 1e-12);
    }
  }
  // AND with the rule off every pursuer follows eq. 13 to its shared face
  params.closing_radius_m = 0.0;
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_EQ(SprrPursuerGoal(s.View(k, &team), params).kind, GoalKind::kSharedFace);
}

TEST(StrategyTest, SprrClosingRuleLeavesFarPursuersToEq13) {
  // GIVEN one pursuer within closing_radius_m of the evader and one 3 m away
  Scene s({{0, Role::kPursuer, {12.1, 12.5, 2.5}},
           {1, Role::kPursuer, {12.5, 15.5, 2.5}},
           {2, Role::kEvader, {12.5, 12.5, 2.5}}});
  const std::vector<AgentPosition> team = s.Team();
  // WHEN both apply the capture law THEN the near one strikes and the far one keeps eq. 13
  EXPECT_EQ(SprrPursuerGoal(s.View(0, &team)).kind, GoalKind::kStrike);
  EXPECT_EQ(SprrPursuerGoal(s.View(1, &team)).kind, GoalKind::kSharedFace);
}

TEST(StrategyTest, EvenRingCapturesOnlyWhereTheTetrahedronFitsInsideTheCaptureRadius) {
  // GIVEN r_c = 0.4 m WHEN the planning radius is the kinematic one (0.31 m: circumradius
  // 0.38 m) or the full-fidelity one (0.36 m: 0.44 m) THEN only the first ring closes alone
  EXPECT_TRUE(EvenRingCaptures(0.31, 0.4));
  EXPECT_FALSE(EvenRingCaptures(0.36, 0.4));
  // AND the bound is the tetrahedron's: edge 2 r_plan, circumradius sqrt(6)/4 of it
  const double r_plan_at_bound = 0.4 / (2.0 * std::sqrt(6.0) / 4.0);
  EXPECT_TRUE(EvenRingCaptures(r_plan_at_bound - 1e-9, 0.4));
  EXPECT_FALSE(EvenRingCaptures(r_plan_at_bound + 1e-9, 0.4));
}

TEST(StrategyTest, BvcGreedyGoesToOwnCellPointClosestToEvader) {
  Scene s({{0, Role::kPursuer, {5, 12.5, 2.5}}, {1, Role::kEvader, {15, 12.5, 2.5}}});
  const Goal g = BvcGreedyGoal(s.View(0, nullptr));
  EXPECT_EQ(g.kind, GoalKind::kClosestToEvader);
  EXPECT_NEAR((g.point - Eigen::Vector3d(10, 12.5, 2.5)).norm(), 0.0, 1e-9);
  EXPECT_TRUE(s.regions[0].polytope.Contains(g.point, 1e-9));
}

TEST(StrategyTest, ConvexHullContainment) {
  const std::vector<AgentPosition> tetra = {{0, Role::kPursuer, {0, 0, 0}},
                                            {1, Role::kPursuer, {4, 0, 0}},
                                            {2, Role::kPursuer, {0, 4, 0}},
                                            {3, Role::kPursuer, {0, 0, 4}}};
  EXPECT_TRUE(InsideConvexHull(tetra, {0.5, 0.5, 0.5}));
  EXPECT_FALSE(InsideConvexHull(tetra, {3, 3, 3}));
  EXPECT_FALSE(InsideConvexHull(tetra, {0, 1, 1}));  // on a facet is not strictly inside
  const std::vector<AgentPosition> flat = {{0, Role::kPursuer, {0, 0, 0}},
                                           {1, Role::kPursuer, {4, 0, 0}},
                                           {2, Role::kPursuer, {0, 4, 0}},
                                           {3, Role::kPursuer, {4, 4, 0}}};
  EXPECT_FALSE(InsideConvexHull(flat, {1, 1, 0}));
  EXPECT_FALSE(InsideConvexHull({tetra.begin(), tetra.begin() + 3}, {0.5, 0.5, 0.5}));
}

TEST(StrategyTest, BEcbvcEncirclesWithDistinctSlotsThenCaptures) {
  // GIVEN four pursuers on one side of the evader (it is outside their hull)
  Scene s({{0, Role::kPursuer, {4, 10, 1}},
           {1, Role::kPursuer, {4, 15, 1}},
           {2, Role::kPursuer, {4, 10, 4}},
           {3, Role::kPursuer, {4, 15, 4}},
           {4, Role::kEvader, {12, 12.5, 2.5}}});
  const auto team = s.Team();
  PursuitParams params;
  std::vector<Eigen::Vector3d> goals;
  for (std::size_t i = 0; i < team.size(); ++i) {
    const Goal g = BEcbvcGoal(s.View(i, &team), params);
    // THEN each heads for a slot (projected onto its own cell), and no two share one
    EXPECT_EQ(g.kind, GoalKind::kEncircleSlot);
    EXPECT_TRUE(s.regions[i].polytope.Contains(g.point, 1e-9));
    for (const auto& other : goals) EXPECT_GT((other - g.point).norm(), 1e-6);
    goals.push_back(g.point);
  }
  // GIVEN the evader inside the pursuers' hull THEN they all close in on it
  Scene inside({{0, Role::kPursuer, {8, 8, 1}},
                {1, Role::kPursuer, {16, 8, 1}},
                {2, Role::kPursuer, {12, 16, 1}},
                {3, Role::kPursuer, {12, 11, 4.5}},
                {4, Role::kEvader, {12, 11, 2}}});
  const auto team2 = inside.Team();
  for (std::size_t i = 0; i < team2.size(); ++i) {
    const Goal g = BEcbvcGoal(inside.View(i, &team2), params);
    EXPECT_EQ(g.kind, GoalKind::kClosestToEvader);
    EXPECT_LT((g.point - inside.all.back().position).norm(),
              (inside.all[i].position - inside.all.back().position).norm());
  }
}

TEST(StrategyTest, EvaderPolicies) {
  Scene s({{0, Role::kPursuer, {10, 12.5, 2.5}},
           {1, Role::kPursuer, {20, 20, 2.5}},
           {2, Role::kEvader, {12, 12.5, 2.5}}});
  const auto pursuers = s.Team();
  EvaderView view;
  view.self = s.all.back().position;
  view.own = &s.regions.back();
  view.pursuers = &pursuers;
  EvasionParams params;

  // GP runs straight away from the nearest pursuer
  const Goal gp = GreedyEvaderGoal(view, params);
  EXPECT_NEAR((gp.point - Eigen::Vector3d(13, 12.5, 2.5)).norm(), 0.0, 1e-12);
  // MCP heads for the centroid of its own region
  const Goal mcp = CentroidEvaderGoal(view);
  EXPECT_NEAR((mcp.point - s.regions.back().polytope.Centroid()).norm(), 0.0, 1e-12);
  // PFP is pushed away from both pursuers, mostly from the nearer one
  const Goal pfp = PotentialFieldEvaderGoal(view, params);
  const Eigen::Vector3d dir = (pfp.point - view.self).normalized();
  EXPECT_GT(dir.x(), 0.5);
  EXPECT_LT(dir.y(), 0.0);
  EXPECT_NEAR((pfp.point - view.self).norm(), params.v_max_mps * params.lookahead_s, 1e-12);

  // A wall within range pushes the PFP evader off it
  view.self = Eigen::Vector3d(12, 12.5, 0.3);
  const std::vector<AgentPosition> none;
  view.pursuers = &none;
  EXPECT_GT(PotentialFieldEvaderGoal(view, params).point.z(), 0.3);
  // With no pursuers and no walls near, the evader holds
  view.self = Eigen::Vector3d(12, 12.5, 2.5);
  EXPECT_EQ(GreedyEvaderGoal(view, params).kind, GoalKind::kHold);
}

TEST(StrategyTest, UnusableRegionHolds) {
  Scene s({{0, Role::kPursuer, {5, 12.5, 2.5}}, {1, Role::kEvader, {15, 12.5, 2.5}}});
  Region broken;  // never built: empty
  PursuerView v = s.View(0, nullptr);
  v.own = &broken;
  for (PursuerMethod m : {PursuerMethod::kSprr, PursuerMethod::kBvcG, PursuerMethod::kBEcbvc}) {
    const Goal g = PursuerGoal(m, v, {});
    EXPECT_EQ(g.kind, GoalKind::kHold) << ToString(m);
    EXPECT_EQ(g.point, v.self);
  }
}

TEST(StrategyTest, ParsesNames) {
  PursuerMethod m;
  EvaderPolicy p;
  EXPECT_TRUE(Parse("B-ECBVC", &m));
  EXPECT_EQ(m, PursuerMethod::kBEcbvc);
  EXPECT_TRUE(Parse("mcp", &p));
  EXPECT_EQ(p, EvaderPolicy::kMoveToCentroid);
  EXPECT_FALSE(Parse("nope", &m));
  EXPECT_FALSE(Parse("", &p));
}

}  // namespace
}  // namespace sprr::planner
