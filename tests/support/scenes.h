#pragma once
// Seeded scenes shared by the planner and agent tests.
#include <Eigen/Core>
#include <random>
#include <vector>

#include "sprr/perception/world.h"
#include "sprr/planner/sprr.h"

namespace sprr::test {

/// n random points uniformly in box.
inline perception::PointCloud RandomCloud(const Box& box, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  perception::PointCloud cloud;
  cloud.reserve(static_cast<std::size_t>(n));
  const Eigen::Vector3f lo = box.min.cast<float>(), size = box.Size().cast<float>();
  for (int i = 0; i < n; ++i)
    cloud.push_back(lo + Eigen::Vector3f(u(rng), u(rng), u(rng)).cwiseProduct(size));
  return cloud;
}

/// A uniformly random point of box.
/// A thin wall x = x_m, y in [y_min_m, y_max_m], floor to ceiling of a 5 m tall Q, sampled every
/// 0.1 m.
inline perception::PointCloud WallAtX(double x_m, double y_min_m, double y_max_m) {
  perception::PointCloud wall;
  for (double y = y_min_m; y <= y_max_m + 1e-9; y += 0.1)
    for (double z = 0.0; z <= 5.0 + 1e-9; z += 0.1)
      wall.emplace_back(static_cast<float>(x_m), static_cast<float>(y), static_cast<float>(z));
  return wall;
}

inline Eigen::Vector3d RandomPoint(const Box& box, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return box.min + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(box.Size());
}

/// n pursuers with ids 0..n-1 and an evader with id n, uniformly in box.
inline std::vector<planner::AgentPosition> RandomTeam(const Box& box, int n, std::mt19937_64& rng) {
  std::vector<planner::AgentPosition> all;
  for (int k = 0; k < n; ++k) all.push_back({k, planner::Role::kPursuer, RandomPoint(box, rng)});
  all.push_back({n, planner::Role::kEvader, RandomPoint(box, rng)});
  return all;
}

/// Everyone in all but all[k].
inline std::vector<planner::AgentPosition> Others(const std::vector<planner::AgentPosition>& all,
                                                  std::size_t k) {
  std::vector<planner::AgentPosition> out;
  for (std::size_t j = 0; j < all.size(); ++j)
    if (j != k) out.push_back(all[j]);
  return out;
}

}  // namespace sprr::test
