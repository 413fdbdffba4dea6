#include "sprr/planner/sprr.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>

#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"
#include "sprr/planner/strategy.h"
#include "support/scenes.h"

namespace sprr::planner {
namespace {

using test::Others;
using test::RandomTeam;

const Box kQ = Box::DefaultWorld();

SprrParams NoSensingLimit() {
  SprrParams p;
  p.sensing_range_m = 100.0;  // the sensing box covers Q
  return p;
}

TEST(SprrTest, PlainVoronoiCellsTileQWithoutObstacles) {
  // GIVEN an empty map and plain (unbuffered) bisectors
  const perception::KdTree empty_map;
  SprrParams params = NoSensingLimit();
  params.buffer_pursuers = false;
  const SprrBuilder builder(&empty_map, params);
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 2 + trial % 15;
    const auto all = RandomTeam(kQ, n, rng);
    // WHEN every drone builds its cell
    double total = 0.0;
    Region region;
    for (std::size_t k = 0; k < all.size(); ++k) {
      ASSERT_EQ(builder.Build(all[k], Others(all, k), &region), SprrStatus::kOk);
      total += region.polytope.Volume();
    }
    // THEN the cells tile Q
    EXPECT_NEAR(total, kQ.Volume(), 1e-9 * kQ.Volume())
        << "trial " << trial << ", " << n << " pursuers";
  }
}

TEST(SprrTest, BufferedPursuerCellsKeepTwoRsApart) {
  // GIVEN buffered cells of pursuers at least 2 r_s apart
  const perception::KdTree empty_map;
  const SprrBuilder builder(&empty_map, NoSensingLimit());
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 30; ++trial) {
    const auto all = RandomTeam(kQ, 6, rng);
    std::vector<Region> regions(all.size());
    for (std::size_t k = 0; k < all.size(); ++k) builder.Build(all[k], Others(all, k), &regions[k]);
    // THEN any two points of two pursuers' cells are at least 2 r_s apart: every vertex of one
    // cell is at least 2 r_s beyond the other's buffered plane.
    for (std::size_t a = 0; a + 1 < all.size(); ++a) {
      for (std::size_t b = a + 1; b + 1 < all.size(); ++b) {
        if (regions[a].polytope.empty() || regions[b].polytope.empty()) continue;
        const Eigen::Vector3d n = (all[b].position - all[a].position).normalized();
        double max_a = -1e300, min_b = 1e300;
        for (const auto& v : regions[a].polytope.vertices()) max_a = std::max(max_a, n.dot(v));
        for (const auto& v : regions[b].polytope.vertices()) min_b = std::min(min_b, n.dot(v));
        EXPECT_GE(min_b - max_a, 2 * builder.params().r_plan_m - 1e-9);
      }
    }
  }
}

TEST(SprrTest, StalePeerIsGrownByItsUncertainty) {
  // GIVEN two pursuers 4 m apart, the peer's sample u = 0.5 m stale (v_max x age)
  const perception::KdTree empty_map;
  const SprrBuilder builder(&empty_map, NoSensingLimit());
  const AgentPosition self{0, Role::kPursuer, Eigen::Vector3d(10.0, 10.0, 2.5)};
  AgentPosition peer{1, Role::kPursuer, Eigen::Vector3d(14.0, 10.0, 2.5)};
  Region fresh, stale;
  ASSERT_EQ(builder.Build(self, {peer}, &fresh), SprrStatus::kOk);
  peer.uncertainty_m = 0.5;
  ASSERT_EQ(builder.Build(self, {peer}, &stale), SprrStatus::kOk);
  // THEN the stale cell keeps to the fresh cell's distance from the nearest place the peer may
  // be (0.5 m nearer), so wherever the peer has gone, the buffer of 2 r_s still holds
  const auto farthest_x = [](const Region& r) {
    double x = -1e300;
    for (const auto& v : r.polytope.vertices()) x = std::max(x, v.x());
    return x;
  };
  const double r_s = builder.params().r_plan_m;
  EXPECT_NEAR(farthest_x(fresh), 12.0 - r_s, 1e-9);
  EXPECT_NEAR(farthest_x(stale), 12.0 - r_s - 0.5, 1e-9);
  // AND a non-finite uncertainty is invalid input, never a region
  peer.uncertainty_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(builder.Build(self, {peer}, &stale), SprrStatus::kInvalidInput);
}

// V_e as a function of pursuer i's position, everything else fixed.
double EvaderVolume(const SprrBuilder& builder, std::vector<AgentPosition> all, std::size_t i,
                    const Eigen::Vector3d& x_i, Region* scratch) {
  all[i].position = x_i;
  const std::size_t e = all.size() - 1;
  builder.Build(all[e], Others(all, e), scratch);
  return scratch->polytope.empty() ? 0.0 : scratch->polytope.Volume();
}

void CheckVolumeGradient(const perception::KdTree& map, const SprrParams& params,
                         std::uint64_t seed, const Box& spawn) {
  const SprrBuilder builder(&map, params);
  std::mt19937_64 rng(seed);
  int checked = 0;
  Region region, scratch;
  for (int trial = 0; trial < 200 && checked < 100; ++trial) {
    const auto all = RandomTeam(spawn, 4, rng);
    const std::size_t e = all.size() - 1;
    if (builder.Build(all[e], Others(all, e), &region) != SprrStatus::kOk) continue;
    for (std::size_t i = 0; i < e; ++i) {
      const SharedFace face = FindSharedFace(region, all[i].id);
      const Eigen::Vector3d analytic = VolumeGradient(face, all[i].position, all[e].position);
      constexpr double h = 1e-5;
      Eigen::Vector3d fd;
      for (int axis = 0; axis < 3; ++axis) {
        const Eigen::Vector3d step = h * Eigen::Vector3d::Unit(axis);
        fd[axis] = (EvaderVolume(builder, all, i, all[i].position + step, &scratch) -
                    EvaderVolume(builder, all, i, all[i].position - step, &scratch)) /
                   (2 * h);
      }
      if (!face.exists) {
        EXPECT_LT(fd.norm(), 1e-6) << "no shared face but the volume moves, trial " << trial;
        continue;
      }
      EXPECT_LT((fd - analytic).norm(), 1e-3 * analytic.norm())
          << "trial " << trial << " pursuer " << i << "\n fd " << fd.transpose() << "\n analytic "
          << analytic.transpose();
      ++checked;
    }
  }
  EXPECT_GE(checked, 50);
}

TEST(SprrTest, VolumeGradientMatchesFiniteDifferenceWithoutObstacles) {
  // GIVEN random configurations in an empty Q, WHEN pursuer i moves, THEN dV_e/dx_i follows eq. 12.
  const perception::KdTree empty_map;
  CheckVolumeGradient(empty_map, NoSensingLimit(), 11, kQ);
}

TEST(SprrTest, VolumeGradientMatchesFiniteDifferenceOnDefaultMap) {
  // Obstacle halfspaces and the sensing box depend on x_e only, so eq. 12 still holds.
  const auto world = perception::GenerateWorld({});
  const perception::KdTree map(world.points);
  CheckVolumeGradient(map, SprrParams{}, 12,
                      Box{Eigen::Vector3d(6, 6, 0.5), Eigen::Vector3d(19, 19, 4.5)});
}

// Every vertex of the region, and points spread inside it, keep r_s from every map point.
void CheckObstacleClearance(const perception::PointCloud& cloud, const Box& spawn,
                            std::uint64_t seed, int drones) {
  const perception::KdTree map(cloud);
  SprrParams params;
  const SprrBuilder builder(&map, params);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Region region;
  int checked = 0;
  for (int trial = 0; trial < 100 * drones && checked < drones; ++trial) {
    const Eigen::Vector3d x = test::RandomPoint(spawn, rng);
    if (map.NearestDistance(x) <= params.r_plan_m) continue;
    const auto status = builder.Build({0, Role::kPursuer, x}, {}, &region);
    ASSERT_EQ(status, SprrStatus::kOk) << ToString(status);
    const auto& verts = region.polytope.vertices();
    ASSERT_GE(verts.size(), 4u);
    for (const auto& v : verts) {
      ASSERT_GE(map.NearestDistance(v), params.r_plan_m - 1e-9) << "vertex " << v.transpose();
    }
    for (int s = 0; s < 50; ++s) {
      // A random convex combination of the owner and three vertices lies inside.
      Eigen::Vector3d y = x;
      for (int j = 0; j < 3; ++j) {
        const double w = u(rng);
        y = (1 - w) * y + w * verts[static_cast<std::size_t>(rng() % verts.size())];
      }
      ASSERT_GE(map.NearestDistance(y), params.r_plan_m - 1e-9)
          << "interior point " << y.transpose();
    }
    ++checked;
  }
  EXPECT_EQ(checked, drones);
}

TEST(SprrTest, RegionKeepsRsFromObstaclesOnDefaultMap) {
  const auto world = perception::GenerateWorld({});
  CheckObstacleClearance(world.points, world.bounds, 21, 200);
}

TEST(SprrTest, RegionKeepsRsFromObstaclesInDenseClutter) {
  // 10,000 random points in a 10 m x 10 m x 5 m block: 20 points per cubic metre, so only about
  // one random position in ten has r_s of free space around it.
  const Box block{Eigen::Vector3d(5, 5, 0), Eigen::Vector3d(15, 15, 5)};
  CheckObstacleClearance(test::RandomCloud(block, 10000, 3), block, 22, 100);
}

TEST(SprrTest, RejectsBadInput) {
  const auto world = perception::GenerateWorld({});
  const perception::KdTree map(world.points);
  const SprrBuilder builder(&map, SprrParams{});
  Region region;
  const Eigen::Vector3d free_spot(0.5, 0.5,
                                  2.5);  // a corner of Q, obstacles keep away from the sides
  const double nan = std::numeric_limits<double>::quiet_NaN();

  // GIVEN a NaN position of the drone itself or of a peer THEN the region is empty
  EXPECT_EQ(builder.Build({0, Role::kPursuer, Eigen::Vector3d(nan, 1, 1)}, {}, &region),
            SprrStatus::kInvalidInput);
  EXPECT_TRUE(region.polytope.empty());
  EXPECT_FALSE(region.usable());
  EXPECT_EQ(builder.Build({0, Role::kPursuer, free_spot},
                          {{1, Role::kEvader, Eigen::Vector3d(1, nan, 1)}}, &region),
            SprrStatus::kInvalidInput);
  // GIVEN a drone outside Q
  EXPECT_EQ(builder.Build({0, Role::kPursuer, Eigen::Vector3d(-1, 3, 2)}, {}, &region),
            SprrStatus::kOutsideWorld);
  EXPECT_TRUE(region.polytope.empty());
  // GIVEN two coincident drones
  EXPECT_EQ(
      builder.Build({0, Role::kPursuer, free_spot}, {{1, Role::kPursuer, free_spot}}, &region),
      SprrStatus::kCoincidentPeer);
  EXPECT_FALSE(region.usable());
  // GIVEN two pursuers closer than 2 r_s, THEN the buffered cell cannot hold its owner
  EXPECT_EQ(builder.Build({0, Role::kPursuer, free_spot},
                          {{1, Role::kPursuer, free_spot + Eigen::Vector3d(0.2, 0, 0)}}, &region),
            SprrStatus::kSelfOutside);
  // GIVEN a drone sitting on an obstacle point
  const Eigen::Vector3d on_obstacle = world.points.front().cast<double>();
  EXPECT_EQ(builder.Build({0, Role::kPursuer, on_obstacle}, {}, &region),
            SprrStatus::kTooCloseToObstacle);
  EXPECT_FALSE(region.usable());
  // GIVEN an empty map THEN the region is Q cut by the sensing box alone
  const perception::KdTree empty_map;
  const SprrBuilder open(&empty_map, SprrParams{});
  ASSERT_EQ(open.Build({0, Role::kPursuer, free_spot}, {}, &region), SprrStatus::kOk);
  EXPECT_NEAR(region.polytope.Volume(), 6.5 * 6.5 * 5.0, 1e-9);
  // GIVEN invalid parameters THEN construction throws
  SprrParams bad;
  bad.r_plan_m = -1;
  EXPECT_THROW(SprrBuilder(&map, bad), std::invalid_argument);
  EXPECT_THROW(SprrBuilder(nullptr, SprrParams{}), std::invalid_argument);
}

}  // namespace
}  // namespace sprr::planner
