#include "sprr/perception/world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>

#include "sprr/perception/kdtree.h"

namespace sprr::perception {
namespace {

constexpr double kResolutionM = 0.1;

TEST(WorldTest, SameSeedGivesIdenticalMap) {
  // GIVEN two generations from the same config
  const World a = GenerateWorld(WorldConfig{});
  const World b = GenerateWorld(WorldConfig{});
  // THEN the obstacles and the points are identical, point for point
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_TRUE(a.points == b.points);
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (std::size_t i = 0; i < a.obstacles.size(); ++i) {
    EXPECT_EQ(a.obstacles[i].shape, b.obstacles[i].shape);
    EXPECT_EQ(a.obstacles[i].extent.min, b.obstacles[i].extent.min);
    EXPECT_EQ(a.obstacles[i].extent.max, b.obstacles[i].extent.max);
  }
}

TEST(WorldTest, DifferentSeedsGiveDifferentMaps) {
  WorldConfig other;
  other.seed = 2;
  const World a = GenerateWorld(WorldConfig{});
  const World b = GenerateWorld(other);
  EXPECT_FALSE(a.points == b.points);
}

TEST(WorldTest, DefaultMapIsPinned) {
  // The map must be the same on every platform: the generator uses its own PRNG and integer
  // lattice arithmetic. This fingerprint changes only when the generator is changed on purpose.
  const World world = GenerateWorld(WorldConfig{});
  std::uint64_t hash = 1469598103934665603ULL;  // FNV-1a over the lattice indices
  for (const Eigen::Vector3f& p : world.points) {
    for (int axis = 0; axis < 3; ++axis) {
      hash ^= static_cast<std::uint64_t>(std::lround(p[axis] / kResolutionM));
      hash *= 1099511628211ULL;
    }
  }
  EXPECT_EQ(world.points.size(), 66479u);
  EXPECT_EQ(hash, 13170431976924915540ULL) << "fingerprint of the default map";
}

TEST(WorldTest, DefaultMapHoldsAtLeast50kPointsInsideQ) {
  const World world = GenerateWorld(WorldConfig{});
  EXPECT_GE(world.points.size(), 50000u);
  EXPECT_EQ(world.bounds.min, Box::DefaultWorld().min);
  EXPECT_EQ(world.bounds.max, Box::DefaultWorld().max);
  for (const Eigen::Vector3f& p : world.points) {
    ASSERT_TRUE(world.bounds.Contains(p.cast<double>())) << p.transpose();
  }
}

TEST(WorldTest, DefaultMapHoldsAllThreeKindsOfObstacle) {
  const WorldConfig config;
  const World world = GenerateWorld(config);
  int counts[3] = {0, 0, 0};
  for (const Obstacle& o : world.obstacles) ++counts[static_cast<int>(o.shape)];
  EXPECT_EQ(counts[static_cast<int>(Obstacle::Shape::kPillar)], config.num_pillars);
  EXPECT_EQ(counts[static_cast<int>(Obstacle::Shape::kBox)], config.num_boxes);
  EXPECT_EQ(counts[static_cast<int>(Obstacle::Shape::kWall)], config.num_walls);
}

TEST(WorldTest, PointsAreOnALatticeWithoutDuplicates) {
  const World world = GenerateWorld(WorldConfig{});
  std::vector<std::int64_t> keys;
  keys.reserve(world.points.size());
  for (const Eigen::Vector3f& p : world.points) {
    std::int64_t key = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double cells = p[axis] / kResolutionM;
      ASSERT_NEAR(cells, std::round(cells), 1e-3) << p.transpose();
      key = key * 1000 + std::lround(cells);
    }
    keys.push_back(key);
  }
  std::sort(keys.begin(), keys.end());
  EXPECT_EQ(std::adjacent_find(keys.begin(), keys.end()), keys.end());
}

TEST(WorldTest, ObstaclesKeepTheMarginAndTheirGaps) {
  // GIVEN the default map
  const WorldConfig config;
  const World world = GenerateWorld(config);
  constexpr double kTolM = 1e-9;
  for (std::size_t i = 0; i < world.obstacles.size(); ++i) {
    const Box& a = world.obstacles[i].extent;
    // THEN every obstacle keeps free_margin_m from the sides of Q
    for (int axis = 0; axis < 2; ++axis) {
      EXPECT_GE(a.min[axis], config.bounds.min[axis] + config.free_margin_m - kTolM);
      EXPECT_LE(a.max[axis], config.bounds.max[axis] - config.free_margin_m + kTolM);
    }
    // AND no two footprints come closer than min_gap_m (they do not overlap)
    for (std::size_t j = i + 1; j < world.obstacles.size(); ++j) {
      const Box& b = world.obstacles[j].extent;
      const double gap = std::max({b.min.x() - a.max.x(), a.min.x() - b.max.x(),
                                   b.min.y() - a.max.y(), a.min.y() - b.max.y()});
      EXPECT_GE(gap, config.min_gap_m - kTolM) << "obstacles " << i << " and " << j;
    }
  }
}

TEST(WorldTest, LeavesRoomToFly) {
  // GIVEN the default map and uniformly random positions in Q
  const World world = GenerateWorld(WorldConfig{});
  const KdTree tree(world.points);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr int kSamples = 20000;
  constexpr double kClearanceM = 1.0;
  int free = 0;
  for (int s = 0; s < kSamples; ++s) {
    const Eigen::Vector3d p =
        world.bounds.min +
        (world.bounds.Size().array() * Eigen::Array3d(unit(rng), unit(rng), unit(rng))).matrix();
    if (tree.NearestDistance(p) >= kClearanceM) ++free;
  }
  // THEN at least half of the volume has 1 m of clearance from every obstacle point
  EXPECT_GE(static_cast<double>(free) / kSamples, 0.5);
}

TEST(WorldTest, InsideObstacleMatchesTheSolids) {
  const World world = GenerateWorld(WorldConfig{});
  for (const Obstacle& o : world.obstacles) {
    EXPECT_TRUE(world.InsideObstacle(o.extent.Center()));
  }
  // A pillar's extent corner is outside its cylinder, and the margin of Q is free.
  for (const Obstacle& o : world.obstacles) {
    if (o.shape != Obstacle::Shape::kPillar) continue;
    const Eigen::Vector3d corner(o.extent.min.x() + 1e-3, o.extent.min.y() + 1e-3, 2.0);
    bool inside_other = false;
    for (const Obstacle& other : world.obstacles) {
      inside_other = inside_other || (&other != &o && other.extent.Contains(corner));
    }
    if (!inside_other) {
      EXPECT_FALSE(world.InsideObstacle(corner));
    }
  }
  EXPECT_FALSE(world.InsideObstacle(Eigen::Vector3d(0.5, 0.5, 2.5)));
  EXPECT_FALSE(world.InsideObstacle(Eigen::Vector3d(24.5, 12.0, 1.0)));
}

TEST(WorldTest, EveryPointLiesOnAnObstacle) {
  const World world = GenerateWorld(WorldConfig{});
  constexpr double kTolM = 1e-4;
  for (const Eigen::Vector3f& p : world.points) {
    bool on_some = false;
    for (const Obstacle& o : world.obstacles) {
      on_some = on_some || o.extent.Contains(p.cast<double>(), kTolM);
    }
    ASSERT_TRUE(on_some) << p.transpose();
  }
}

TEST(WorldTest, OtherBoundsAndResolutionStayInsideQ) {
  // GIVEN a smaller, offset box sampled at 0.2 m
  WorldConfig config;
  config.bounds = Box{Eigen::Vector3d(-5.0, 3.0, 0.5), Eigen::Vector3d(7.0, 13.0, 3.5)};
  config.resolution_m = 0.2;
  config.num_pillars = 5;
  config.num_boxes = 3;
  config.num_walls = 2;
  const World world = GenerateWorld(config);
  // THEN it has points, all inside Q and on the 0.2 m lattice anchored at Q's corner
  ASSERT_FALSE(world.points.empty());
  for (const Eigen::Vector3f& p : world.points) {
    ASSERT_TRUE(config.bounds.Contains(p.cast<double>())) << p.transpose();
    const Eigen::Vector3d cells = (p.cast<double>() - config.bounds.min) / config.resolution_m;
    ASSERT_TRUE(cells.isApprox(cells.array().round().matrix(), 1e-4)) << p.transpose();
  }
}

TEST(WorldTest, EmptyConfigGivesEmptyMap) {
  WorldConfig config;
  config.num_pillars = config.num_boxes = config.num_walls = 0;
  const World world = GenerateWorld(config);
  EXPECT_TRUE(world.points.empty());
  EXPECT_TRUE(world.obstacles.empty());
}

TEST(WorldTest, BadConfigThrows) {
  WorldConfig config;
  config.resolution_m = 0.0;
  EXPECT_THROW(GenerateWorld(config), std::invalid_argument);
  config = WorldConfig{};
  config.num_boxes = -1;
  EXPECT_THROW(GenerateWorld(config), std::invalid_argument);
  config = WorldConfig{};
  config.bounds.max.x() = config.bounds.min.x();
  EXPECT_THROW(GenerateWorld(config), std::invalid_argument);
}

}  // namespace
}  // namespace sprr::perception
