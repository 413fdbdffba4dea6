#pragma once
// The side of a hollow trunk (a vertical cylinder standing floor to ceiling), sampled every
// step_m around and up, as a mapping system would report it.

#include <Eigen/Core>
#include <cmath>

#include "sprr/perception/world.h"

namespace sprr::test {

inline perception::PointCloud HollowTrunk(const Eigen::Vector2d& centre, double radius_m,
                                          double height_m, double step_m = 0.1) {
  perception::PointCloud points;
  const int around = static_cast<int>(std::ceil(2.0 * M_PI * radius_m / step_m));
  for (double z = 0.0; z <= height_m + 1e-9; z += step_m) {
    for (int k = 0; k < around; ++k) {
      const double a = 2.0 * M_PI * k / around;
      points.emplace_back(static_cast<float>(centre.x() + radius_m * std::cos(a)),
                          static_cast<float>(centre.y() + radius_m * std::sin(a)),
                          static_cast<float>(z));
    }
  }
  return points;
}

}  // namespace sprr::test
