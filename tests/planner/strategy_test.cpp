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
  /// The evader's view of the pursuers in `pursuers` (which must outlive it).
  EvaderView EvaderViewOf(const std::vector<AgentPosition>* pursuers) const {
    EvaderView v;
    v.self = all.back().position;
    v.own = &regions.back();
    v.pursuers = pursuers;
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

TEST(StrategyTest, SprrPursuerNearTheEvaderPressesPartOfTheWayToIt) {
  // GIVEN a pursuer 2 m from the evader, inside the pressing radius
  Scene s({{0, Role::kPursuer, {10, 12.5, 2.5}}, {1, Role::kEvader, {12, 12.5, 2.5}}});
  const PursuitParams params;
  ASSERT_LT(2.0, params.press_radius_m);
  // WHEN it applies SPRR THEN its goal lies press_share of the way from C_si to the evader
  const SharedFace face = FindSharedFace(s.evader_region, 0);
  const Goal g = SprrPursuerGoal(s.View(0, nullptr), params);
  EXPECT_EQ(g.kind, GoalKind::kSharedFace);
  EXPECT_NEAR((g.point - (face.centroid + params.press_share * (s.all[1].position - face.centroid)))
                  .norm(),
              0.0, 1e-12);
  // AND with pressing off it is eq. 13's face centroid itself
  PursuitParams plain = params;
  plain.press_share = 0.0;
  EXPECT_NEAR((SprrPursuerGoal(s.View(0, nullptr), plain).point - face.centroid).norm(), 0.0, 1e-12);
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

// Four pursuers closed evenly around e on a regular tetrahedron, pursuer 2 a little nearer.
std::vector<AgentPosition> TetrahedronRing(const Eigen::Vector3d& e) {
  const Eigen::Vector3d corners[4] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  std::vector<AgentPosition> agents;
  for (int k = 0; k < 4; ++k) {
    const double radius = k == 2 ? 0.44 : 0.45;
    agents.push_back({k, Role::kPursuer, e + corners[k].normalized() * radius});
  }
  agents.push_back({4, Role::kEvader, e});
  return agents;
}

TEST(StrategyTest, EndgameSendsTheNearestInAndHoldsTheOthersClearOfItsWay) {
  // GIVEN four pursuers closed evenly around the evader (edge 0.73 m, so two buffered cells
  // of r_plan 0.36 m touch), pursuer 2 a little nearer, and the full-fidelity endgame
  const Eigen::Vector3d e(12.5, 12.5, 2.5);
  const Scene s(TetrahedronRing(e));
  const std::vector<AgentPosition> team = s.Team();
  const PursuitParams params = EndgameParams(0.36, 0.4);
  ASSERT_GT(params.closing_radius_m, 0.45);
  const Eigen::Vector3d strike_point =
      e + (s.all[2].position - e).normalized() * params.strike_m;
  for (PursuerMethod method : {PursuerMethod::kSprr, PursuerMethod::kBvcG, PursuerMethod::kBEcbvc}) {
    for (std::size_t k = 0; k < 4; ++k) {
      // WHEN each applies its method
      const Goal g = PursuerGoal(method, s.View(k, &team), params);
      if (k == 2) {
        // THEN whatever the method, the nearest heads for the evader itself
        EXPECT_EQ(g.kind, GoalKind::kStrike);
        EXPECT_EQ(g.point, e);
      } else {
        // AND the others hold on their bearing, exactly 2 r_plan from where the striker is
        // going, so that their buffered cells leave it the way in
        EXPECT_EQ(g.kind, GoalKind::kMakeRoom);
        EXPECT_NEAR((g.point - e).normalized().dot(s.all[k].position - e) /
                        (s.all[k].position - e).norm(),
                    1.0, 1e-12);
        EXPECT_NEAR((g.point - strike_point).norm(), params.gap_m, 1e-9);
      }
    }
  }
  // AND with the endgame off every SPRR pursuer follows eq. 13 to its shared face
  PursuitParams off = params;
  off.closing_radius_m = 0.0;
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_EQ(PursuerGoal(PursuerMethod::kSprr, s.View(k, &team), off).kind,
              GoalKind::kSharedFace);
}

TEST(StrategyTest, EndgameHoldDistanceKeepsTwoPlanningRadiiFromTheStrikerAtAnyAngle) {
  // GIVEN the full-fidelity strike (0.38 m) and gap (0.72 m)
  const double r = 0.38, gap = 0.72;
  // THEN at the tetrahedron's angle the hold is the old 0.5 m, at 90 degrees sqrt(gap^2 -
  // r^2), opposite the striker gap - r
  EXPECT_NEAR(EndgameHoldDistance(-1.0 / 3.0, r, gap), 0.4979, 1e-4);
  EXPECT_NEAR(EndgameHoldDistance(0.0, r, gap), std::sqrt(gap * gap - r * r), 1e-12);
  EXPECT_NEAR(EndgameHoldDistance(-1.0, r, gap), gap - r, 1e-12);
  // AND for random bearings the striker at r and the holder at R(theta) are exactly gap apart
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d us = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Eigen::Vector3d uh = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double hold = EndgameHoldDistance(us.dot(uh), r, gap);
    EXPECT_NEAR((us * r - uh * hold).norm(), gap, 1e-9);
  }
}

TEST(StrategyTest, EndgameHoldersStandingAtTheirHoldPointStayInTheRule) {
  // GIVEN the tetrahedron ring, and every holder moved to the point the endgame sent it to
  const Eigen::Vector3d e(12.5, 12.5, 2.5);
  const PursuitParams params = EndgameParams(0.36, 0.4);
  std::vector<AgentPosition> agents = TetrahedronRing(e);
  {
    const Scene before(agents);
    const std::vector<AgentPosition> team = before.Team();
    for (std::size_t k = 0; k < 4; ++k)
      agents[k].position = PursuerGoal(PursuerMethod::kSprr, before.View(k, &team), params).point;
  }
  // (the striker's goal is the evader itself; put it where it is headed, 0.38 m out)
  agents[2].position = e + (TetrahedronRing(e)[2].position - e).normalized() * params.strike_m;
  const Scene after(agents);
  const std::vector<AgentPosition> team = after.Team();
  // WHEN they decide on the next cycle THEN the same pursuer strikes and the others still hold
  // where they stand (a holder beyond closing_radius_m is not dropped out of the rule)
  for (std::size_t k = 0; k < 4; ++k) {
    const Goal g = PursuerGoal(PursuerMethod::kSprr, after.View(k, &team), params);
    EXPECT_EQ(g.kind, k == 2 ? GoalKind::kStrike : GoalKind::kMakeRoom) << k;
    if (k != 2) {
      EXPECT_NEAR((g.point - agents[k].position).norm(), 0.0, 1e-9) << k;
    }
  }
}

TEST(StrategyTest, EndgameWorksForATeamOfSixteen) {
  // GIVEN sixteen pursuers: four closed evenly around the evader (pursuer 2 nearest), twelve
  // more on a shell 1.2 m out
  const Eigen::Vector3d e(12.5, 12.5, 2.5);
  const PursuitParams params = EndgameParams(0.36, 0.4);
  std::vector<AgentPosition> agents = TetrahedronRing(e);
  agents.pop_back();
  for (int k = 4; k < 16; ++k) {
    const double z = 1.0 - 2.0 * ((k - 4) + 0.5) / 12.0, phi = 2.399963 * k;
    const double rho = std::sqrt(1.0 - z * z);
    agents.push_back(
        {k, Role::kPursuer, e + 1.2 * Eigen::Vector3d(rho * std::cos(phi), rho * std::sin(phi), z)});
  }
  agents.push_back({16, Role::kEvader, e});
  const Scene s(agents);
  const std::vector<AgentPosition> team = s.Team();
  // WHEN each applies SPRR THEN exactly one strikes (the nearest), the other three of the
  // ring hold 2 r_plan from its strike point, and the outer twelve keep eq. 13
  const Eigen::Vector3d strike_point = e + (s.all[2].position - e).normalized() * params.strike_m;
  for (std::size_t k = 0; k < 16; ++k) {
    const Goal g = PursuerGoal(PursuerMethod::kSprr, s.View(k, &team), params);
    if (k == 2) {
      EXPECT_EQ(g.kind, GoalKind::kStrike);
    } else if (k < 4) {
      EXPECT_EQ(g.kind, GoalKind::kMakeRoom);
      EXPECT_NEAR((g.point - strike_point).norm(), params.gap_m, 1e-9);
    } else {
      EXPECT_TRUE(g.kind == GoalKind::kSharedFace || g.kind == GoalKind::kChaseEvader) << k;
    }
  }
}

TEST(StrategyTest, EndgameLeavesFarPursuersToTheirMethod) {
  // GIVEN one pursuer within the endgame's reach of the evader and one 3 m away
  Scene s({{0, Role::kPursuer, {12.1, 12.5, 2.5}},
           {1, Role::kPursuer, {12.5, 15.5, 2.5}},
           {2, Role::kEvader, {12.5, 12.5, 2.5}}});
  const std::vector<AgentPosition> team = s.Team();
  const PursuitParams params = EndgameParams(0.36, 0.4);
  // WHEN both apply SPRR THEN the near one strikes and the far one keeps eq. 13
  EXPECT_EQ(PursuerGoal(PursuerMethod::kSprr, s.View(0, &team), params).kind, GoalKind::kStrike);
  EXPECT_EQ(PursuerGoal(PursuerMethod::kSprr, s.View(1, &team), params).kind,
            GoalKind::kSharedFace);
  // AND where an even ring closes alone (the kinematic planning radius) the endgame is off
  EXPECT_EQ(EndgameParams(0.31, 0.4).closing_radius_m, 0.0);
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

TEST(StrategyTest, BEcbvcCountsNearWallsInTheEncirclement) {
  // GIVEN three pursuers in a triangle 0.8 m above an evader that is 0.8 m above the floor
  const auto scene_at = [](double z) {
    return Scene({{0, Role::kPursuer, {11, 11, z + 0.8}},
                  {1, Role::kPursuer, {13, 11, z + 0.8}},
                  {2, Role::kPursuer, {12, 13, z + 0.8}},
                  {3, Role::kEvader, {12, 11.7, z}}});
  };
  const Scene low = scene_at(0.8);
  const auto team = low.Team();
  PursuitParams params;
  // WHEN B-ECBVC decides THEN the floor closes the ring below: every pursuer closes in
  for (std::size_t i = 0; i < team.size(); ++i)
    EXPECT_EQ(BEcbvcGoal(low.View(i, &team), params).kind, GoalKind::kClosestToEvader);
  // AND the same triangle with the evader 2.5 m up (no wall within R) only encircles
  const Scene high = scene_at(2.5);
  const auto team_high = high.Team();
  for (std::size_t i = 0; i < team_high.size(); ++i)
    EXPECT_EQ(BEcbvcGoal(high.View(i, &team_high), params).kind, GoalKind::kEncircleSlot);
}

TEST(StrategyTest, LookaheadEvaderEscapesAnApproachingPursuerInsideItsRegion) {
  // GIVEN a pursuer 2 m on the evader's -x side flying at it at v_max, one idle far away
  std::vector<AgentPosition> agents = {{0, Role::kPursuer, {10, 12.5, 2.5}},
                                       {1, Role::kPursuer, {20, 20, 2.5}},
                                       {2, Role::kEvader, {12, 12.5, 2.5}}};
  agents[0].velocity = {1, 0, 0};
  const Scene s(agents);
  const auto pursuers = s.Team();
  EvaderView view = s.EvaderViewOf(&pursuers);
  const EvasionParams params;
  for (const EvaderPolicy policy : {EvaderPolicy::kLookahead, EvaderPolicy::kCover}) {
    // WHEN the look-ahead policies choose
    const Goal g = EvaderGoal(policy, view, params);
    // THEN the goal is a point of the evader's own region (a safe straight flight) ...
    EXPECT_EQ(g.kind, GoalKind::kEvasion);
    EXPECT_TRUE(s.regions.back().polytope.Contains(g.point, 1e-9)) << ToString(policy);
    // ... that opens the gap to the chasing pursuer and does not run at the idle one
    const Eigen::Vector3d dir = (g.point - view.self).normalized();
    EXPECT_GT(dir.x(), 0.3) << ToString(policy);
    EXPECT_GT((g.point - s.all[0].position).norm(), 2.0) << ToString(policy);
  }
  // AND with nobody to flee from the evader holds
  const std::vector<AgentPosition> none;
  view.pursuers = &none;
  EXPECT_EQ(LookaheadEvaderGoal(view, params).kind, GoalKind::kHold);
}

TEST(StrategyTest, CoverEvaderShunsCornersThatTheLookaheadOneRunsInto) {
  // GIVEN an evader 1 m from the floor and a wall, a pursuer chasing it into that corner
  std::vector<AgentPosition> agents = {{0, Role::kPursuer, {3.5, 12.5, 3.0}},
                                       {1, Role::kEvader, {1.0, 12.5, 1.0}}};
  agents[0].velocity = {-1, 0, -0.8};
  const Scene s(agents);
  const auto pursuers = s.Team();
  EvaderView view = s.EvaderViewOf(&pursuers);
  const EvasionParams params;
  // WHEN both look-ahead policies choose THEN the cover evader keeps more room around its goal
  const auto room = [](const Eigen::Vector3d& p) {
    return std::min({p.x(), p.z(), 25.0 - p.x(), 5.0 - p.z(), p.y(), 25.0 - p.y()});
  };
  const Goal plain = LookaheadEvaderGoal(view, params);
  const Goal cover = CoverEvaderGoal(view, params);
  EXPECT_LT(room(plain.point), params.cover_room_m);
  EXPECT_GT(room(cover.point), room(plain.point));
}

TEST(StrategyTest, CoverEvaderKeepsAWallBetweenItAndThePursuer) {
  // GIVEN a thin wall x = 13, y in [9, 16], floor to ceiling; the evader just behind it, a
  // pursuer in front of it that flies at the evader
  const perception::PointCloud wall = test::WallAtX(13.0, 9.0, 16.0);
  const perception::KdTree map(wall);
  const perception::VoxelMap voxels(wall, kQ, 0.0);
  SprrParams sprr = WideSensing();
  const SprrBuilder builder(&map, sprr);
  std::vector<AgentPosition> agents = {{0, Role::kPursuer, {11.5, 12.5, 2.5}},
                                       {1, Role::kEvader, {14.0, 12.5, 2.5}}};
  agents[0].velocity = {0.3, 0, 0};
  Region own;
  ASSERT_TRUE(builder.Build(agents[1], {agents[0]}, &own) == SprrStatus::kOk);
  const std::vector<AgentPosition> pursuers = {agents[0]};
  EvaderView view;
  view.self = agents[1].position;
  view.own = &own;
  view.pursuers = &pursuers;
  view.voxels = &voxels;
  const EvasionParams params;
  // WHEN both look-ahead policies choose
  const Goal plain = LookaheadEvaderGoal(view, params);
  const Goal cover = CoverEvaderGoal(view, params);
  // THEN the cover evader's escape keeps the wall between it and the pursuer, inside its region
  const auto hidden = [&](const Eigen::Vector3d& p) {
    return !voxels.IsSegmentFree(agents[0].position, p);
  };
  EXPECT_TRUE(hidden(cover.point));
  EXPECT_TRUE(own.polytope.Contains(cover.point, 1e-9));
  EXPECT_TRUE(own.polytope.Contains(plain.point, 1e-9));
}

TEST(StrategyTest, EvaderPolicies) {
  Scene s({{0, Role::kPursuer, {10, 12.5, 2.5}},
           {1, Role::kPursuer, {20, 20, 2.5}},
           {2, Role::kEvader, {12, 12.5, 2.5}}});
  const auto pursuers = s.Team();
  EvaderView view = s.EvaderViewOf(&pursuers);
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
  EXPECT_TRUE(Parse("Lookahead", &p));
  EXPECT_EQ(p, EvaderPolicy::kLookahead);
  EXPECT_TRUE(Parse("cover", &p));
  EXPECT_EQ(p, EvaderPolicy::kCover);
  for (EvaderPolicy q : {EvaderPolicy::kGreedy, EvaderPolicy::kMoveToCentroid,
                         EvaderPolicy::kPotentialField, EvaderPolicy::kLookahead,
                         EvaderPolicy::kCover}) {
    EXPECT_TRUE(Parse(ToString(q), &p));
    EXPECT_EQ(p, q);
  }
  EXPECT_FALSE(Parse("nope", &m));
  EXPECT_FALSE(Parse("", &p));
}

}  // namespace
}  // namespace sprr::planner
