#include "sprr/planner/route.h"

#include <gtest/gtest.h>

namespace sprr::planner {
namespace {

const Box kRoom{Eigen::Vector3d::Zero(), Eigen::Vector3d(10, 10, 3)};

// A wall of points across x = 5 from y = 0 to y = 8, floor to ceiling: the way round is y > 8.
perception::PointCloud Wall() {
  perception::PointCloud cloud;
  for (double y = 0.0; y <= 8.0; y += 0.1)
    for (double z = 0.0; z <= 3.0; z += 0.1)
      cloud.emplace_back(5.0f, static_cast<float>(y), static_cast<float>(z));
  return cloud;
}

TEST(RouteTest, FindsTheWayAroundAWallAndTheCarrotIsVisible) {
  // GIVEN a wall between the drone and its target
  const perception::VoxelMap map(Wall(), kRoom, 0.0);
  GridRouter router(&map);
  const Eigen::Vector3d from(2, 2, 1.5), to(8, 2, 1.5);
  ASSERT_FALSE(map.IsSegmentFree(from, to));
  // WHEN it plans a route
  std::vector<Eigen::Vector3d> route;
  ASSERT_EQ(router.Plan(from, to, &route), RouteStatus::kOk);
  // THEN the route runs from the drone to the target through free space, round the wall's end
  EXPECT_EQ(route.front(), from);
  EXPECT_EQ(route.back(), to);
  double max_y = 0.0;
  for (std::size_t k = 1; k + 1 < route.size(); ++k) {
    EXPECT_TRUE(map.IsFree(route[k])) << route[k].transpose();
    max_y = std::max(max_y, route[k].y());
  }
  EXPECT_GT(max_y, 8.0);
  // AND the carrot is a free, visible point ahead that brings the drone toward the wall's end
  Eigen::Vector3d carrot;
  ASSERT_TRUE(router.Carrot(from, route, &carrot));
  EXPECT_TRUE(map.IsSegmentFree(route[1], carrot));
  EXPECT_GT(carrot.y(), from.y());
  // AND a drone part way along still gets a carrot further on
  const Eigen::Vector3d later = route[route.size() / 2];
  Eigen::Vector3d next;
  ASSERT_TRUE(router.Carrot(later, route, &next));
  EXPECT_LT((next - to).norm(), (later - to).norm());
}

TEST(RouteTest, ReportsNoRouteToAnEnclosedTarget) {
  // GIVEN a target inside a closed box of points: [6, 8] x [6, 8] x [0.5, 2.5]
  perception::PointCloud cloud;
  const auto f = [](double v) { return static_cast<float>(v); };
  for (double a = 0.0; a <= 2.0001; a += 0.1)
    for (double b = 0.0; b <= 2.0001; b += 0.1)
      for (double side : {0.0, 2.0}) {
        cloud.emplace_back(f(6 + a), f(6 + b), f(0.5 + side));  // floor and lid
        cloud.emplace_back(f(6 + a), f(6 + side), f(0.5 + b));  // front and back
        cloud.emplace_back(f(6 + side), f(6 + a), f(0.5 + b));  // left and right
      }
  const perception::VoxelMap map(cloud, kRoom, 0.0);
  GridRouter router(&map);
  std::vector<Eigen::Vector3d> route;
  const RouteStatus status = router.Plan({2, 2, 1.5}, {7, 7, 1.5}, &route);
  // THEN it says so, with no route, and does not hang
  EXPECT_NE(status, RouteStatus::kOk) << ToString(status);
  EXPECT_TRUE(route.empty());
}

TEST(RouteTest, RejectsBadInput) {
  const perception::VoxelMap map(Wall(), kRoom, 0.0);
  GridRouter router(&map);
  std::vector<Eigen::Vector3d> route;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(router.Plan({nan, 1, 1}, {8, 2, 1}, &route), RouteStatus::kInvalidInput);
  EXPECT_THROW(GridRouter(nullptr), std::invalid_argument);
  RouteConfig bad;
  bad.stride_voxels = 0;
  EXPECT_THROW(GridRouter(&map, bad), std::invalid_argument);
}

}  // namespace
}  // namespace sprr::planner
