#include "sprr/perception/obstacle_halfspaces.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "sprr/perception/world.h"

namespace sprr::perception {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kGuaranteeTolM = 1e-9;

double BruteDistance(const PointCloud& cloud, const Eigen::Vector3d& y) {
  double best = kInf;
  for (const Eigen::Vector3f& p : cloud) best = std::min(best, (p.cast<double>() - y).norm());
  return best;
}

bool InsideAll(const std::vector<Halfspace>& hs, const Eigen::Vector3d& y) {
  for (const Halfspace& h : hs) {
    if (!h.Contains(y)) return false;
  }
  return true;
}

/// The point where the ray x + t d leaves the region {halfspaces} ∩ S (x inside it).
Eigen::Vector3d RayExit(const std::vector<Halfspace>& hs, const Box& s, const Eigen::Vector3d& x,
                        const Eigen::Vector3d& d) {
  double t = kInf;
  for (const Halfspace& h : hs) {
    const double rate = h.normal.dot(d);
    if (rate > 0.0) t = std::min(t, (h.offset - h.normal.dot(x)) / rate);
  }
  for (const Halfspace& h : s.Halfspaces(FaceKind::kSensing)) {
    const double rate = h.normal.dot(d);
    if (rate > 0.0) t = std::min(t, (h.offset - h.normal.dot(x)) / rate);
  }
  return x + std::max(0.0, t) * d;
}

/// Dense clutter: n random points in a 6 m cube, except within bubble_m of each given spot.
PointCloud Clutter(std::mt19937_64* rng, int n, const std::vector<Eigen::Vector3d>& spots,
                   double bubble_m) {
  std::uniform_real_distribution<float> u(0.0F, 6.0F);
  PointCloud cloud;
  while (static_cast<int>(cloud.size()) < n) {
    const Eigen::Vector3f p(u(*rng), u(*rng), u(*rng));
    bool in_bubble = false;
    for (const Eigen::Vector3d& s : spots) {
      in_bubble = in_bubble || (p.cast<double>() - s).norm() < bubble_m;
    }
    if (!in_bubble) cloud.push_back(p);
  }
  return cloud;
}

/// Checks the guarantee of Alg. 1 around x: points of the region {halfspaces} ∩ S, sampled on
/// rays from x out to the boundary (where clearance is smallest) and in their interior, keep
/// r_s from every map point. Returns the number of points checked.
int CheckClearanceOnRays(const PointCloud& cloud, const ObstacleResult& result,
                         const Eigen::Vector3d& x, const ObstacleHalfspaceParams& params,
                         std::mt19937_64* rng, int num_rays) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Box s = SensingBox(x, params.sensing_range_m);
  int checked = 0;
  for (int ray = 0; ray < num_rays; ++ray) {
    const Eigen::Vector3d d = Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized();
    const Eigen::Vector3d exit = RayExit(result.halfspaces, s, x, d);
    for (const Eigen::Vector3d& y : {exit, Eigen::Vector3d(x + u(*rng) * (exit - x))}) {
      EXPECT_TRUE(InsideAll(result.halfspaces, y - 1e-12 * d));
      EXPECT_GE(BruteDistance(cloud, y), params.r_safe_m - kGuaranteeTolM) << y.transpose();
      ++checked;
    }
  }
  return checked;
}

/// Paper Alg. 1 / eq. 8 as plainly as possible, over all points, for comparison.
std::vector<Halfspace> BruteForceHalfspaces(const PointCloud& cloud, const Eigen::Vector3d& x,
                                            const ObstacleHalfspaceParams& params,
                                            std::vector<Eigen::Vector3d>* support) {
  const Box box = SensingBox(x, params.sensing_range_m).Inflated(params.r_safe_m);
  std::vector<Eigen::Vector3d> remain;
  for (const Eigen::Vector3f& p : cloud) {
    if (box.Contains(p.cast<double>())) remain.push_back(p.cast<double>());
  }
  std::vector<Halfspace> out;
  while (!remain.empty()) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < remain.size(); ++i) {
      const double di = (remain[i] - x).squaredNorm(), db = (remain[best] - x).squaredNorm();
      if (di < db || (di == db &&
                      std::lexicographical_compare(remain[i].data(), remain[i].data() + 3,
                                                   remain[best].data(), remain[best].data() + 3))) {
        best = i;
      }
    }
    const Eigen::Vector3d o = remain[best];
    const Eigen::Vector3d n = (o - x).normalized();
    Cut cut{n, 0.0};
    cut.offset = cut.Value(o);
    out.push_back(
        {n, cut.offset - params.r_safe_m, {FaceKind::kObstacle, static_cast<int>(out.size())}});
    support->push_back(o);
    std::vector<Eigen::Vector3d> kept;
    for (const Eigen::Vector3d& p : remain) {
      if (!cut.Removes(p)) kept.push_back(p);
    }
    remain.swap(kept);
  }
  return out;
}

class DefaultMapTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new World(GenerateWorld(WorldConfig{}));
    tree_ = new KdTree(world_->points);
  }
  static void TearDownTestSuite() {
    delete tree_;
    delete world_;
  }
  /// Random positions in Q with at least min_clearance_m from every obstacle point.
  static std::vector<Eigen::Vector3d> FreePositions(std::mt19937_64* rng, int n,
                                                    double min_clearance_m) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Eigen::Vector3d> out;
    const Box inner = world_->bounds.Inflated(-min_clearance_m);
    while (static_cast<int>(out.size()) < n) {
      const Eigen::Vector3d p =
          inner.min + (inner.Size().array() * Eigen::Array3d(u(*rng), u(*rng), u(*rng))).matrix();
      if (tree_->NearestDistance(p) >= min_clearance_m) out.push_back(p);
    }
    return out;
  }
  static World* world_;
  static KdTree* tree_;
};
World* DefaultMapTest::world_ = nullptr;
KdTree* DefaultMapTest::tree_ = nullptr;

TEST_F(DefaultMapTest, RegionKeepsSafetyRadiusFromEveryPoint) {
  // GIVEN drones at random free positions of the default map
  std::mt19937_64 rng(1);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  int checked = 0;
  for (const Eigen::Vector3d& x : FreePositions(&rng, 12, params.r_safe_m + 0.05)) {
    // WHEN their obstacle halfspaces are computed
    ASSERT_EQ(ComputeObstacleHalfspaces(*tree_, x, params, &result), ObstacleStatus::kOk);
    // THEN every point of the region inside S is at least r_s from every map point
    checked += CheckClearanceOnRays(world_->points, result, x, params, &rng, 40);
  }
  EXPECT_EQ(checked, 12 * 40 * 2);
}

TEST_F(DefaultMapTest, RandomSamplesOfTheRegionKeepSafetyRadius) {
  // GIVEN a drone on the default map, and random points of its sensing box
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  int accepted = 0;
  for (const Eigen::Vector3d& x : FreePositions(&rng, 4, params.r_safe_m + 0.05)) {
    ASSERT_EQ(ComputeObstacleHalfspaces(*tree_, x, params, &result), ObstacleStatus::kOk);
    for (const double scale_m : {0.5, 1.5, 3.0, 6.0}) {
      for (int s = 0; s < 150; ++s) {
        const Eigen::Vector3d y = x + scale_m * Eigen::Vector3d(u(rng), u(rng), u(rng));
        if (!InsideAll(result.halfspaces, y)) continue;
        // THEN those that satisfy every halfspace keep r_s from every map point
        ++accepted;
        ASSERT_GE(BruteDistance(world_->points, y), params.r_safe_m - kGuaranteeTolM);
      }
    }
  }
  EXPECT_GT(accepted, 200);
}

TEST_F(DefaultMapTest, HalfspacesAreEquationEight) {
  std::mt19937_64 rng(3);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  for (const Eigen::Vector3d& x : FreePositions(&rng, 50, params.r_safe_m + 0.01)) {
    ASSERT_EQ(ComputeObstacleHalfspaces(*tree_, x, params, &result), ObstacleStatus::kOk);
    ASSERT_FALSE(result.halfspaces.empty());
    ASSERT_EQ(result.support_points.size(), result.halfspaces.size());
    EXPECT_DOUBLE_EQ(result.nearest_m, (result.support_points[0] - x).norm());
    EXPECT_NEAR(result.nearest_m, tree_->NearestDistance(x), 1e-12);
    for (std::size_t k = 0; k < result.halfspaces.size(); ++k) {
      const Halfspace& h = result.halfspaces[k];
      const Eigen::Vector3d& o = result.support_points[k];
      EXPECT_EQ(h.label, (FaceLabel{FaceKind::kObstacle, static_cast<int>(k)}));
      EXPECT_NEAR(h.normal.norm(), 1.0, 1e-12);
      // The normal points from x to the support point, whose plane is r_s behind it...
      EXPECT_NEAR(h.normal.dot((o - x).normalized()), 1.0, 1e-12);
      EXPECT_NEAR(h.SignedDistance(o), params.r_safe_m, 1e-12);
      // ...and x is inside every halfspace.
      EXPECT_TRUE(h.Contains(x)) << "halfspace " << k;
      // Later support points survived every earlier cut.
      for (std::size_t j = 0; j < k; ++j) {
        EXPECT_FALSE(result.cuts[j].Removes(o));
      }
    }
  }
}

TEST(ObstacleHalfspacesTest, DenseClutterRegionKeepsSafetyRadius) {
  // GIVEN 20,000 random points in a 6 m cube with small free bubbles around the drones
  std::mt19937_64 rng(4);
  const std::vector<Eigen::Vector3d> spots = {
      {3.0, 3.0, 3.0}, {1.0, 1.2, 0.9}, {5.0, 2.0, 4.5}, {2.5, 4.8, 1.5}};
  const PointCloud cloud = Clutter(&rng, 20000, spots, 0.6);
  const KdTree tree(cloud);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  for (const Eigen::Vector3d& x : spots) {
    // WHEN a drone in a bubble computes its halfspaces
    ASSERT_EQ(ComputeObstacleHalfspaces(tree, x, params, &result), ObstacleStatus::kOk);
    EXPECT_GE(result.halfspaces.size(), 4u);
    // THEN its whole region keeps r_s from the clutter
    CheckClearanceOnRays(cloud, result, x, params, &rng, 100);
  }
}

TEST(ObstacleHalfspacesTest, DroneTooCloseStillGetsASafeRegion) {
  // GIVEN a drone in clutter, 0.15 m from one of its points (closer than r_s)
  std::mt19937_64 rng(5);
  const PointCloud cloud = Clutter(&rng, 2000, {}, 0.0);
  const KdTree tree(cloud);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  const Eigen::Vector3d x = Eigen::Vector3d(3.0, 3.0, 3.0);
  const Eigen::Vector3d near = tree.point(
      static_cast<std::size_t>(tree.NearestUncut(x, Box::DefaultWorld(), {}, &result.nearest_m)));
  const Eigen::Vector3d drone = near + Eigen::Vector3d(0.0, 0.15, 0.0);
  // WHEN it computes its halfspaces
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, drone, params, &result), ObstacleStatus::kTooClose);
  // THEN it is told it is too close, and the region it got is still safe
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int accepted = 0;
  for (int s = 0; s < 20000; ++s) {
    const Eigen::Vector3d y = drone + 1.5 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    if (!InsideAll(result.halfspaces, y)) continue;
    ++accepted;
    ASSERT_GE(BruteDistance(cloud, y), params.r_safe_m - kGuaranteeTolM);
  }
  EXPECT_GT(accepted, 0);
}

TEST(ObstacleHalfspacesTest, MatchesBruteForceGreedyLoop) {
  // GIVEN random small clouds and drone positions
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1.0, 11.0);
  std::uniform_real_distribution<float> uf(0.0F, 10.0F);
  std::uniform_int_distribution<int> size(1, 400);
  ObstacleHalfspaceParams params;
  params.sensing_range_m = 4.0;
  ObstacleResult result;
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    PointCloud cloud(static_cast<std::size_t>(size(rng)));
    for (Eigen::Vector3f& p : cloud) p = Eigen::Vector3f(uf(rng), uf(rng), uf(rng));
    const KdTree tree(cloud);
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    // WHEN the library and a plain implementation of Alg. 1 run
    const ObstacleStatus status = ComputeObstacleHalfspaces(tree, x, params, &result);
    std::vector<Eigen::Vector3d> support;
    const std::vector<Halfspace> want = BruteForceHalfspaces(cloud, x, params, &support);
    // THEN they give the same halfspaces in the same order
    ASSERT_TRUE(status == ObstacleStatus::kOk || status == ObstacleStatus::kTooClose);
    ASSERT_EQ(result.halfspaces.size(), want.size()) << "trial " << trial;
    for (std::size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(result.support_points[k], support[k]);
      EXPECT_EQ(result.halfspaces[k].normal, want[k].normal);
      EXPECT_EQ(result.halfspaces[k].offset, want[k].offset);
      EXPECT_EQ(result.halfspaces[k].label, want[k].label);
    }
    compared += !want.empty();
  }
  EXPECT_GT(compared, 150);
}

TEST(ObstacleHalfspacesTest, EmptyMapGivesNoHalfspaces) {
  const KdTree tree(PointCloud{});
  ObstacleResult result;
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(1, 2, 3), {}, &result),
            ObstacleStatus::kOk);
  EXPECT_TRUE(result.halfspaces.empty());
  EXPECT_TRUE(result.support_points.empty());
  EXPECT_EQ(result.nearest_m, kInf);
}

TEST(ObstacleHalfspacesTest, OnlyPointsWithinSensingBoxPlusSafetyRadiusCount) {
  // GIVEN one point just inside S + r_s and one just outside, along x
  const ObstacleHalfspaceParams params;
  const Eigen::Vector3d x(10.0, 10.0, 2.0);
  const double edge_m = params.sensing_range_m + params.r_safe_m;
  const KdTree tree(
      PointCloud{Eigen::Vector3f(10.0F + static_cast<float>(edge_m) - 0.01F, 10.0F, 2.0F),
                 Eigen::Vector3f(10.0F - static_cast<float>(edge_m) - 0.01F, 10.0F, 2.0F)});
  ObstacleResult result;
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, x, params, &result), ObstacleStatus::kOk);
  // THEN only the inside one gives a halfspace, facing +x, r_s in front of the point
  ASSERT_EQ(result.halfspaces.size(), 1u);
  EXPECT_NEAR(result.halfspaces[0].normal.x(), 1.0, 1e-12);
  EXPECT_NEAR(result.halfspaces[0].offset, 10.0 + edge_m - 0.01 - params.r_safe_m, 1e-5);
}

TEST(ObstacleHalfspacesTest, DroneTooCloseOrOnAPointIsReported) {
  // GIVEN a small cloud
  const PointCloud cloud = {{5.0F, 5.0F, 2.0F}, {6.0F, 5.0F, 2.0F}, {5.0F, 7.0F, 2.0F}};
  const KdTree tree(cloud);
  const ObstacleHalfspaceParams params;
  ObstacleResult result;
  // WHEN the drone is 0.1 m from a point, or exactly on one
  for (const Eigen::Vector3d& x :
       {Eigen::Vector3d(5.1, 5.0, 2.0), Eigen::Vector3d(5.0, 5.0, 2.0)}) {
    // THEN the status says so, and halfspaces are still produced with unit normals
    EXPECT_EQ(ComputeObstacleHalfspaces(tree, x, params, &result), ObstacleStatus::kTooClose);
    ASSERT_FALSE(result.halfspaces.empty());
    EXPECT_LT(result.nearest_m, params.r_safe_m);
    for (const Halfspace& h : result.halfspaces) {
      EXPECT_TRUE(h.normal.allFinite());
      EXPECT_NEAR(h.normal.norm(), 1.0, 1e-12);
      EXPECT_TRUE(std::isfinite(h.offset));
    }
    // AND every point of the cloud was accounted for by some cut
    for (const Eigen::Vector3f& p : cloud) {
      bool removed = false;
      for (const Cut& c : result.cuts) removed = removed || c.Removes(p.cast<double>());
      EXPECT_TRUE(removed);
    }
  }
}

TEST(ObstacleHalfspacesTest, BadInputIsRejected) {
  const KdTree tree(PointCloud{{5.0F, 5.0F, 2.0F}});
  ObstacleResult result;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(nan, 1.0, 1.0), {}, &result),
            ObstacleStatus::kInvalidInput);
  EXPECT_TRUE(result.halfspaces.empty());
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(kInf, 1.0, 1.0), {}, &result),
            ObstacleStatus::kInvalidInput);
  for (const double bad : {0.0, -0.3, nan, kInf}) {
    ObstacleHalfspaceParams params;
    params.r_safe_m = bad;
    EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(4, 4, 2), params, &result),
              ObstacleStatus::kInvalidInput);
    params = ObstacleHalfspaceParams{};
    params.sensing_range_m = bad;
    EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(4, 4, 2), params, &result),
              ObstacleStatus::kInvalidInput);
    EXPECT_TRUE(result.halfspaces.empty());
  }
  ObstacleHalfspaceParams params;
  params.max_halfspaces = 0;
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(4, 4, 2), params, &result),
            ObstacleStatus::kInvalidInput);
}

TEST(ObstacleHalfspacesTest, BudgetIsReportedNotSilent) {
  // GIVEN points all around the drone, needing more halfspaces than the budget
  PointCloud cloud;
  for (int axis = 0; axis < 3; ++axis) {
    for (const float sign : {-1.0F, 1.0F}) {
      Eigen::Vector3f p(5.0F, 5.0F, 2.5F);
      p[axis] += sign;
      cloud.push_back(p);
    }
  }
  const KdTree tree(cloud);
  ObstacleHalfspaceParams params;
  params.max_halfspaces = 3;
  ObstacleResult result;
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(5.0, 5.0, 2.5), params, &result),
            ObstacleStatus::kBudgetReached);
  EXPECT_EQ(result.halfspaces.size(), 3u);
  // AND with exactly enough budget, the answer is complete
  params.max_halfspaces = 6;
  EXPECT_EQ(ComputeObstacleHalfspaces(tree, Eigen::Vector3d(5.0, 5.0, 2.5), params, &result),
            ObstacleStatus::kOk);
  EXPECT_EQ(result.halfspaces.size(), 6u);
}

TEST(ObstacleHalfspacesTest, ReusedResultGivesTheSameAnswer) {
  std::mt19937_64 rng(8);
  const PointCloud cloud = Clutter(&rng, 3000, {{3.0, 3.0, 3.0}, {1.5, 1.5, 1.5}}, 0.8);
  const KdTree tree(cloud);
  ObstacleResult reused, fresh;
  for (const Eigen::Vector3d& x :
       {Eigen::Vector3d(3, 3, 3), Eigen::Vector3d(1.5, 1.5, 1.5), Eigen::Vector3d(3, 3, 3)}) {
    ComputeObstacleHalfspaces(tree, x, {}, &reused);
    fresh = ObstacleResult{};
    ComputeObstacleHalfspaces(tree, x, {}, &fresh);
    ASSERT_EQ(reused.halfspaces.size(), fresh.halfspaces.size());
    for (std::size_t k = 0; k < fresh.halfspaces.size(); ++k) {
      EXPECT_EQ(reused.halfspaces[k].normal, fresh.halfspaces[k].normal);
      EXPECT_EQ(reused.halfspaces[k].offset, fresh.halfspaces[k].offset);
    }
  }
}

TEST(ObstacleHalfspacesTest, SensingBoxIsCentredOnTheDrone) {
  const Box s = SensingBox(Eigen::Vector3d(1.0, 2.0, 3.0), 6.0);
  EXPECT_EQ(s.min, Eigen::Vector3d(-5.0, -4.0, -3.0));
  EXPECT_EQ(s.max, Eigen::Vector3d(7.0, 8.0, 9.0));
}

}  // namespace
}  // namespace sprr::perception
