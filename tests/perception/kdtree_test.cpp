#include "sprr/perception/kdtree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace sprr::perception {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

PointCloud RandomCloud(std::mt19937_64* rng, int n, double size_m) {
  std::uniform_real_distribution<float> u(0.0F, static_cast<float>(size_m));
  PointCloud cloud(static_cast<std::size_t>(n));
  for (Eigen::Vector3f& p : cloud) p = Eigen::Vector3f(u(*rng), u(*rng), u(*rng));
  return cloud;
}

/// A cloud on a coarse lattice, full of exact distance ties and duplicates.
PointCloud LatticeCloud(std::mt19937_64* rng, int n) {
  std::uniform_int_distribution<int> cell(0, 6);
  PointCloud cloud(static_cast<std::size_t>(n));
  for (Eigen::Vector3f& p : cloud) {
    p = 0.5F * Eigen::Vector3f(static_cast<float>(cell(*rng)), static_cast<float>(cell(*rng)),
                               static_cast<float>(cell(*rng)));
  }
  return cloud;
}

Box RandomBox(std::mt19937_64* rng, double size_m) {
  std::uniform_real_distribution<double> u(-0.2 * size_m, 1.2 * size_m);
  const Eigen::Vector3d a(u(*rng), u(*rng), u(*rng));
  const Eigen::Vector3d b(u(*rng), u(*rng), u(*rng));
  return Box{a.cwiseMin(b), a.cwiseMax(b)};
}

/// n cut planes at distances in [0, reach_m) from query, on the far side from it.
std::vector<Cut> RandomCuts(std::mt19937_64* rng, const Eigen::Vector3d& query, int n,
                            double reach_m) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> dist(0.0, reach_m);
  std::vector<Cut> cuts;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d normal = Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized();
    cuts.push_back({normal, normal.dot(query) + dist(*rng)});
  }
  return cuts;
}

bool LexLess(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}

/// Brute-force NearestUncut over the tree's own point order, with the documented tie rule.
int BruteNearestUncut(const KdTree& tree, const Eigen::Vector3d& q, const Box& box,
                      const std::vector<Cut>& cuts, double* distance_m) {
  int best = -1;
  double best_d2 = kInf;
  for (std::size_t i = 0; i < tree.size(); ++i) {
    const Eigen::Vector3d p = tree.point(i);
    if (!box.Contains(p)) continue;
    if (std::any_of(cuts.begin(), cuts.end(), [&](const Cut& c) { return c.Removes(p); })) {
      continue;
    }
    const double d2 = (p - q).squaredNorm();
    if (d2 < best_d2 || (d2 == best_d2 && LexLess(p, tree.point(static_cast<std::size_t>(best))))) {
      best_d2 = d2;
      best = static_cast<int>(i);
    }
  }
  *distance_m = best < 0 ? kInf : std::sqrt(best_d2);
  return best;
}

TEST(KdTreeTest, HoldsExactlyTheGivenPoints) {
  std::mt19937_64 rng(1);
  const PointCloud cloud = RandomCloud(&rng, 1000, 10.0);
  const KdTree tree(cloud);
  ASSERT_EQ(tree.size(), cloud.size());
  std::vector<Eigen::Vector3f> from_tree;
  for (std::size_t i = 0; i < tree.size(); ++i) from_tree.push_back(tree.point(i).cast<float>());
  auto less = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  PointCloud sorted = cloud;
  std::sort(sorted.begin(), sorted.end(), less);
  std::sort(from_tree.begin(), from_tree.end(), less);
  EXPECT_TRUE(sorted == from_tree);
}

TEST(KdTreeTest, EmptyTreeAnswersNothing) {
  const KdTree tree(PointCloud{});
  EXPECT_TRUE(tree.empty());
  double d = 0.0;
  EXPECT_EQ(tree.NearestUncut(Eigen::Vector3d::Zero(), Box::DefaultWorld(), {}, &d), -1);
  EXPECT_EQ(d, kInf);
  EXPECT_EQ(tree.NearestDistance(Eigen::Vector3d::Zero()), kInf);
  std::vector<int> in_box;
  tree.PointsInBox(Box::DefaultWorld(), &in_box);
  EXPECT_TRUE(in_box.empty());
  KdTree::UncutSearch search;
  search.Start(tree, Eigen::Vector3d::Zero(), Box::DefaultWorld());
  EXPECT_EQ(search.Next({}, &d), -1);
}

TEST(KdTreeTest, PointsInBoxMatchesBruteForce) {
  std::mt19937_64 rng(2);
  for (const int n : {1, 5, 13, 100, 5000}) {
    const KdTree tree(RandomCloud(&rng, n, 10.0));
    for (int trial = 0; trial < 50; ++trial) {
      const Box box = RandomBox(&rng, 10.0);
      std::vector<int> got;
      tree.PointsInBox(box, &got);
      std::vector<int> want;
      for (std::size_t i = 0; i < tree.size(); ++i) {
        if (box.Contains(tree.point(i))) want.push_back(static_cast<int>(i));
      }
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, want) << "n " << n << " trial " << trial;
    }
  }
}

TEST(KdTreeTest, PointsInBoxAppends) {
  std::mt19937_64 rng(3);
  const KdTree tree(RandomCloud(&rng, 100, 1.0));
  std::vector<int> out = {-7};
  tree.PointsInBox(Box{Eigen::Vector3d::Constant(-1.0), Eigen::Vector3d::Constant(2.0)}, &out);
  ASSERT_EQ(out.size(), 101u);
  EXPECT_EQ(out.front(), -7);
}

TEST(KdTreeTest, NearestDistanceMatchesBruteForce) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2.0, 12.0);
  for (const int n : {1, 7, 200, 20000}) {
    const KdTree tree(RandomCloud(&rng, n, 10.0));
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::Vector3d q(u(rng), u(rng), u(rng));
      double want = kInf;
      for (std::size_t i = 0; i < tree.size(); ++i)
        want = std::min(want, (tree.point(i) - q).norm());
      ASSERT_DOUBLE_EQ(tree.NearestDistance(q), want);
    }
  }
}

TEST(KdTreeTest, NearestDistanceWithinABoundIsExactInsideItAndTheBoundBeyond) {
  // GIVEN random clouds and queries, and bounds below and above the nearest distance, near it
  // and far
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-2.0, 12.0);
  int inside = 0, beyond = 0;
  for (const int n : {1, 7, 200, 20000}) {
    const KdTree tree(RandomCloud(&rng, n, 10.0));
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::Vector3d q(u(rng), u(rng), u(rng));
      const double exact = tree.NearestDistance(q);
      // (the distance of the search it replaced, with an unbounded query box, to the bit)
      double boxed = 0.0;
      tree.NearestUncut(q, {-Eigen::Vector3d::Constant(kInf), Eigen::Vector3d::Constant(kInf)}, {},
                        &boxed);
      ASSERT_EQ(exact, boxed) << "n " << n;
      for (const double within : {0.5 * exact, 0.999 * exact, 1.001 * exact, 2.0 * exact}) {
        // THEN a point closer than the bound gives its distance to the bit, as the unbounded
        // search does; none gives the bound, never more
        const double got = tree.NearestDistance(q, within);
        if (exact < within) {
          ASSERT_EQ(got, exact) << "n " << n << ", within " << within;
          ++inside;
        } else {
          ASSERT_EQ(got, within) << "n " << n << ", exact " << exact;
          ++beyond;
        }
      }
    }
  }
  EXPECT_GT(inside, 0);
  EXPECT_GT(beyond, 0);
  // AND an empty map, or no ball to search, leaves the bound; a NaN query has no distance
  EXPECT_EQ(KdTree().NearestDistance(Eigen::Vector3d::Zero(), 2.0), 2.0);
  EXPECT_EQ(KdTree().NearestDistance(Eigen::Vector3d::Zero()), kInf);
  const KdTree tree(RandomCloud(&rng, 50, 10.0));
  EXPECT_EQ(tree.NearestDistance(Eigen::Vector3d::Zero(), 0.0), 0.0);
  EXPECT_TRUE(std::isnan(tree.NearestDistance(Eigen::Vector3d(std::nan(""), 1.0, 1.0))));
}

TEST(KdTreeTest, NearestUncutMatchesBruteForceOnRandomClouds) {
  // GIVEN random clouds, query boxes and cut planes
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::uniform_int_distribution<int> num_cuts(0, 80);  // past 64: the unmasked path too
  int found = 0;
  for (const int n : {1, 30, 1000, 10000}) {
    const KdTree tree(RandomCloud(&rng, n, 10.0));
    for (int trial = 0; trial < 200; ++trial) {
      const Eigen::Vector3d q(u(rng), u(rng), u(rng));
      const Box box = RandomBox(&rng, 10.0);
      const int k = num_cuts(rng);
      const std::vector<Cut> cuts = RandomCuts(&rng, q, k, k > 20 ? 15.0 : 5.0);
      // WHEN the tree and brute force look for the nearest surviving point
      double got_d = -1.0, want_d = -1.0;
      const int got = tree.NearestUncut(q, box, cuts, &got_d);
      const int want = BruteNearestUncut(tree, q, box, cuts, &want_d);
      // THEN they agree
      ASSERT_EQ(got, want) << "n " << n << " trial " << trial;
      EXPECT_EQ(got_d, want_d);
      found += got >= 0;
    }
  }
  EXPECT_GT(found, 100);  // the comparison is not only about empty answers
}

TEST(KdTreeTest, NearestUncutBreaksTiesByCoordinates) {
  // GIVEN a lattice cloud full of equidistant points and duplicates
  std::mt19937_64 rng(6);
  const KdTree tree(LatticeCloud(&rng, 3000));
  std::uniform_int_distribution<int> cell(-1, 7);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d q = 0.5 * Eigen::Vector3d(cell(rng), cell(rng), cell(rng));
    const std::vector<Cut> cuts = RandomCuts(&rng, q, trial % 5, 3.0);
    const Box box = RandomBox(&rng, 3.0);
    double got_d = 0.0, want_d = 0.0;
    const int got = tree.NearestUncut(q, box, cuts, &got_d);
    const int want = BruteNearestUncut(tree, q, box, cuts, &want_d);
    // THEN the same point (by coordinates: duplicates are interchangeable) wins
    ASSERT_EQ(got < 0, want < 0);
    if (got >= 0) {
      EXPECT_EQ(tree.point(static_cast<std::size_t>(got)),
                tree.point(static_cast<std::size_t>(want)));
    }
  }
}

TEST(KdTreeTest, IdenticalPointsBuildAShallowTree) {
  const PointCloud cloud(50000, Eigen::Vector3f(1.0F, 2.0F, 3.0F));
  const KdTree tree(cloud);
  EXPECT_DOUBLE_EQ(tree.NearestDistance(Eigen::Vector3d(1.0, 2.0, 4.0)), 1.0);
  double d = 0.0;
  const std::vector<Cut> cuts = {{Eigen::Vector3d::UnitZ(), 3.0}};
  EXPECT_EQ(tree.NearestUncut(Eigen::Vector3d::Zero(), Box::DefaultWorld(), cuts, &d), -1);
}

TEST(KdTreeTest, UncutSearchReplaysTheGreedyLoop) {
  // GIVEN random clouds and queries
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  KdTree::UncutSearch search;
  for (const int n : {20, 2000, 20000}) {
    const KdTree tree(RandomCloud(&rng, n, 10.0));
    for (int trial = 0; trial < 30; ++trial) {
      const Eigen::Vector3d q(u(rng), u(rng), u(rng));
      const Box box = RandomBox(&rng, 10.0);
      // WHEN the incremental search and repeated NearestUncut calls run Alg. 1's loop, each
      // with a cut through the point just found
      std::vector<Cut> cuts_a, cuts_b;
      search.Start(tree, q, box);
      for (int step = 0;; ++step) {
        double da = 0.0, db = 0.0;
        const int a = search.Next(cuts_a, &da);
        const int b = tree.NearestUncut(q, box, cuts_b, &db);
        // THEN they find the same points in the same order
        ASSERT_EQ(a, b) << "n " << n << " trial " << trial << " step " << step;
        if (a < 0) break;
        EXPECT_EQ(da, db);
        const Eigen::Vector3d o = tree.point(static_cast<std::size_t>(a));
        const Eigen::Vector3d normal =
            (o - q).norm() > 0.0 ? Eigen::Vector3d((o - q).normalized()) : Eigen::Vector3d::UnitX();
        Cut cut{normal, 0.0};
        cut.offset = cut.Value(o);
        cuts_a.push_back(cut);
        cuts_b.push_back(cut);
      }
    }
  }
}

}  // namespace
}  // namespace sprr::perception
