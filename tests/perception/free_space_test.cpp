#include "sprr/perception/free_space.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sprr/perception/world.h"
#include "support/trunk.h"

namespace sprr::perception {
namespace {

// A trunk floor to ceiling of the 2 m tall Q below, sampled every step_m.
PointCloud Trunk(const Eigen::Vector2d& centre, double radius_m, double step_m) {
  return test::HollowTrunk(centre, radius_m, 2.0, step_m);
}

const Box kQ{Eigen::Vector3d::Zero(), Eigen::Vector3d(5.0, 5.0, 2.0)};

TEST(FreeSpaceTest, InsideOfAClosedTrunkIsNotMainFreeSpace) {
  // GIVEN a trunk of radius 0.5 m sampled every 0.1 m, as a mapping system would report it
  const VoxelMap voxels(Trunk({2.5, 2.5}, 0.5, 0.1), kQ, 0.0);
  const FreeSpace space(voxels);
  // THEN its centre, 0.5 m from every point, is enclosed, and the room around it is not
  EXPECT_FALSE(space.InMain({2.5, 2.5, 1.0}));
  EXPECT_TRUE(space.InMain({1.0, 1.0, 1.0}));
  EXPECT_TRUE(space.InMain({4.5, 2.5, 0.2}));
  EXPECT_GT(space.enclosed_voxels(), 0);
  EXPECT_GT(space.main_voxels(), space.enclosed_voxels());
  // AND occupied or outside positions are not free space at all
  EXPECT_FALSE(space.InMain({3.0, 2.5, 1.0}));
  EXPECT_FALSE(space.InMain({6.0, 2.5, 1.0}));
}

TEST(FreeSpaceTest, SurfaceWithGapsWiderThanTheGridClosesEnclosesNothing) {
  // GIVEN the same trunk sampled only every 0.5 m: the grid cannot tell its inside (the rule's
  // stated limit), so the inside counts as reachable and only the clearance check applies
  const VoxelMap voxels(Trunk({2.5, 2.5}, 0.5, 0.5), kQ, 0.0);
  const FreeSpace space(voxels);
  EXPECT_TRUE(space.InMain({2.5, 2.5, 1.0}));
  EXPECT_EQ(space.enclosed_voxels(), 0);
}

TEST(FreeSpaceTest, GeneratedObstaclesEncloseTheirInsides) {
  // GIVEN the default generated map
  const World world = GenerateWorld(WorldConfig{});
  const VoxelMap voxels(world.points, world.bounds, 0.0);
  const FreeSpace space(voxels);
  // THEN the centre of every obstacle's solid is outside the main free space
  int checked = 0;
  for (const Obstacle& o : world.obstacles) {
    const Eigen::Vector3d c = o.extent.Center();
    if (!world.InsideObstacle(c) || !voxels.IsFree(c)) continue;  // a thin wall has no inside
    EXPECT_FALSE(space.InMain(c)) << c.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

}  // namespace
}  // namespace sprr::perception
