#include "sprr/perception/voxel_map.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>

namespace sprr::perception {
namespace {

constexpr double kRSafeM = 0.3;
constexpr double kResolutionM = 0.1;
constexpr double kPi = 3.14159265358979323846;

double Clearance(const PointCloud& points, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3f& o : points) best = std::min(best, (o.cast<double>() - p).norm());
  return best;
}

Eigen::Vector3d RandomIn(const Box& box, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  return box.min + box.Size().cwiseProduct(Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng)));
}

PointCloud RandomCloud(const Box& box, int count, std::mt19937_64* rng) {
  PointCloud points;
  for (int i = 0; i < count; ++i) points.push_back(RandomIn(box, rng).cast<float>());
  return points;
}

// A vertical wall of points on the plane x = x_m, y in [y0, y1], z in [0, z_top].
PointCloud Wall(double x_m, double y0, double y1, double z_top, double step_m) {
  PointCloud points;
  for (double y = y0; y <= y1 + 1e-9; y += step_m) {
    for (double z = 0.0; z <= z_top + 1e-9; z += step_m) {
      points.emplace_back(static_cast<float>(x_m), static_cast<float>(y), static_cast<float>(z));
    }
  }
  return points;
}

TEST(VoxelMapTest, FreePositionsAreAtLeastRSafeFromEveryPoint) {
  // GIVEN random points in a 4 x 4 x 2 m box (some just outside it)
  std::mt19937_64 rng(7);
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(4.0, 4.0, 2.0)};
  const PointCloud points = RandomCloud(box.Inflated(0.3), 60, &rng);
  const VoxelMap map(points, box, kRSafeM, kResolutionM);
  // WHEN random positions are queried
  int free_count = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p = RandomIn(box, &rng);
    const double clearance = Clearance(points, p);
    if (map.IsFree(p)) {
      ++free_count;
      // THEN every free position is >= r_s from every point (brute force)
      ASSERT_GE(clearance, kRSafeM) << "p = " << p.transpose();
    }
    // AND the map is not more conservative than its documented bound r_s + 2 sqrt(3) res
    if (clearance > kRSafeM + 2.0 * std::sqrt(3.0) * kResolutionM) {
      ASSERT_TRUE(map.IsFree(p)) << "p = " << p.transpose() << " clearance " << clearance;
    }
  }
  EXPECT_GT(free_count, 1000);  // the test exercised free space
}

TEST(VoxelMapTest, FreeSegmentsAreAtLeastRSafeFromEveryPoint) {
  // GIVEN random points and random short segments
  std::mt19937_64 rng(11);
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(4.0, 4.0, 2.0)};
  const PointCloud points = RandomCloud(box, 40, &rng);
  const VoxelMap map(points, box, kRSafeM, kResolutionM);
  std::normal_distribution<double> step(0.0, 0.5);
  int free_count = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d a = RandomIn(box, &rng);
    const Eigen::Vector3d b = a + Eigen::Vector3d(step(rng), step(rng), step(rng));
    // WHEN a segment is reported free
    if (!map.IsSegmentFree(a, b)) continue;
    ++free_count;
    // THEN every densely sampled point on it is >= r_s from every point
    constexpr int kSamples = 200;
    for (int k = 0; k <= kSamples; ++k) {
      const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(k) / kSamples);
      ASSERT_GE(Clearance(points, p), kRSafeM)
          << "segment " << a.transpose() << " -> " << b.transpose();
    }
  }
  EXPECT_GT(free_count, 100);
}

TEST(VoxelMapTest, SegmentThroughAThinWallIsNotFree) {
  // GIVEN a wall of points at x = 2.05 and two free positions on either side, close to it
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(4.0, 4.0, 2.0)};
  const VoxelMap map(Wall(2.05, 0.0, 4.0, 2.0, 0.1), box, kRSafeM, kResolutionM);
  const Eigen::Vector3d a(1.55, 2.0, 1.0);
  const Eigen::Vector3d b(2.55, 2.03, 1.0);
  ASSERT_TRUE(map.IsFree(a));
  ASSERT_TRUE(map.IsFree(b));
  // WHEN the segment between them is checked THEN it is not free, in both directions
  EXPECT_FALSE(map.IsSegmentFree(a, b));
  EXPECT_FALSE(map.IsSegmentFree(b, a));
  // AND a segment parallel to the wall on one side is free
  EXPECT_TRUE(map.IsSegmentFree(a, Eigen::Vector3d(1.55, 0.5, 0.3)));
}

TEST(VoxelMapTest, PositionsOutsideTheBoxAreNotFree) {
  // GIVEN an empty map
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(2.0, 2.0, 1.0)};
  const VoxelMap map(PointCloud{}, box, kRSafeM, kResolutionM);
  // THEN inside is free, the closed boundary is free, outside and NaN are not
  EXPECT_TRUE(map.IsFree(Eigen::Vector3d(1.0, 1.0, 0.5)));
  EXPECT_TRUE(map.IsFree(Eigen::Vector3d(2.0, 2.0, 1.0)));
  EXPECT_FALSE(map.IsFree(Eigen::Vector3d(2.01, 1.0, 0.5)));
  EXPECT_FALSE(map.IsFree(Eigen::Vector3d(1.0, -0.01, 0.5)));
  EXPECT_FALSE(map.IsFree(Eigen::Vector3d(1.0, 1.0, std::nan(""))));
  EXPECT_FALSE(map.IsSegmentFree(Eigen::Vector3d(1.0, 1.0, 0.5), Eigen::Vector3d(3.0, 1.0, 0.5)));
  EXPECT_EQ(map.num_occupied(), 0);
  EXPECT_EQ(map.dims(), Eigen::Vector3i(20, 20, 10));
}

TEST(VoxelMapTest, PointsJustOutsideTheBoxInflateVoxelsInside) {
  // GIVEN one point 0.1 m beyond the +x face of the box
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(2.0, 2.0, 1.0)};
  const PointCloud points{Eigen::Vector3f(2.1f, 1.0f, 0.5f)};
  const VoxelMap map(points, box, kRSafeM, kResolutionM);
  // THEN positions inside the box within r_s of it are occupied
  EXPECT_FALSE(map.IsFree(Eigen::Vector3d(1.95, 1.0, 0.5)));
  EXPECT_TRUE(map.IsFree(Eigen::Vector3d(1.0, 1.0, 0.5)));
}

TEST(VoxelMapTest, ConstructionRejectsBadInput) {
  const Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(2.0, 2.0, 1.0)};
  const PointCloud none;
  EXPECT_THROW(VoxelMap(none, Box{}, kRSafeM), std::invalid_argument);
  EXPECT_THROW(
      VoxelMap(none, Box{Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, -1.0, 1.0)}, kRSafeM),
      std::invalid_argument);
  EXPECT_THROW(VoxelMap(none, box, -0.1), std::invalid_argument);
  EXPECT_THROW(VoxelMap(none, box, std::nan("")), std::invalid_argument);
  EXPECT_THROW(VoxelMap(none, box, kRSafeM, 0.0), std::invalid_argument);
  EXPECT_THROW(VoxelMap(none, box, kRSafeM, -0.1), std::invalid_argument);
  EXPECT_THROW(VoxelMap(none, box, kRSafeM, 1e-5), std::invalid_argument);  // too many voxels
  const PointCloud bad{Eigen::Vector3f(1.0f, std::nanf(""), 0.5f)};
  EXPECT_THROW(VoxelMap(bad, box, kRSafeM), std::invalid_argument);
}

TEST(VoxelMapTest, DefaultWorldSizeBuildsQuickly) {
  // GIVEN a 25 x 25 x 5 m box with 30 pillars of radius 0.3..0.6 m sampled every 0.1 m
  std::mt19937_64 rng(3);
  const Box box = Box::DefaultWorld();
  PointCloud points;
  std::uniform_real_distribution<double> xy(1.0, 24.0);
  std::uniform_real_distribution<double> radius(0.3, 0.6);
  for (int n = 0; n < 30; ++n) {
    const double cx = xy(rng);
    const double cy = xy(rng);
    const double r = radius(rng);
    const int around = static_cast<int>(std::ceil(2.0 * kPi * r / kResolutionM));
    for (int a = 0; a < around; ++a) {
      const double angle = 2.0 * kPi * a / around;
      for (double z = 0.0; z <= 5.0; z += kResolutionM) {
        points.emplace_back(static_cast<float>(cx + r * std::cos(angle)),
                            static_cast<float>(cy + r * std::sin(angle)), static_cast<float>(z));
      }
    }
  }
  // WHEN the map is built
  const auto t0 = std::chrono::steady_clock::now();
  const VoxelMap map(points, box, kRSafeM, kResolutionM);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ measure  ] VoxelMap build: %zu points, %lld voxels, %lld occupied, %.1f ms\n",
              points.size(), static_cast<long long>(map.num_voxels()),
              static_cast<long long>(map.num_occupied()), ms);
  // THEN it has the expected size and some, but not most, voxels occupied
  EXPECT_EQ(map.num_voxels(), 250LL * 250 * 50);
  EXPECT_GT(map.num_occupied(), 0);
  EXPECT_LT(map.num_occupied(), map.num_voxels() / 5);
}

}  // namespace
}  // namespace sprr::perception
