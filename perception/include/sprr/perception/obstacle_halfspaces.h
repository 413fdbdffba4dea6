#pragma once
// Obstacle halfspaces of a drone at x from the point cloud: paper Alg. 1 and eq. 8, as
// DESIGN.md section 4 states them.
//
// Points considered: those in the sensing box S = x +- sensing_range_m, enlarged by r_s, so
// that no point just outside S is forgotten. Loop: take the nearest remaining point o,
// n = (o - x) / ||o - x||, add the halfspace n^T y <= n^T o - r_s, then drop every point with
// n^T y >= n^T o (it is at least r_s beyond the new plane and can no longer constrain). Repeat
// until no point remains (the paper's xi = 0).
//
// Guarantee: every y in S that satisfies all returned halfspaces is at least r_s from every
// map point. Points inside S + r_s were each dropped by some plane k, so
// n_k^T (p - y) >= r_s; points outside S + r_s are more than r_s from S. Callers therefore
// bound the region by S as well (FaceKind::kSensing).

#include <Eigen/Core>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/perception/kdtree.h"

namespace sprr::perception {

struct ObstacleHalfspaceParams {
  double r_safe_m = 0.3;         ///< r_s, body radius plus margin
  double sensing_range_m = 6.0;  ///< half-width of the sensing box
  int max_halfspaces = 256;      ///< hard bound; reaching it is reported, never silent
};

enum class ObstacleStatus {
  kOk,
  kTooClose,       ///< x is within r_s of a map point (or on it): x is not in its own region
  kBudgetReached,  ///< max_halfspaces were produced and points remained
  kInvalidInput,   ///< non-finite x or bad parameters
};

/// The sensing box S of a drone at x.
Box SensingBox(const Eigen::Vector3d& x, double sensing_range_m);

/// Output of ComputeObstacleHalfspaces. Keep one per caller and reuse it: after the first
/// calls its vectors have grown to their working size and the computation no longer allocates.
struct ObstacleResult {
  std::vector<Halfspace> halfspaces;            ///< FaceKind::kObstacle, ids 0, 1, ... in order
  std::vector<Eigen::Vector3d> support_points;  ///< the point o_k behind each halfspace
  double nearest_m = 0.0;      ///< distance from x to the nearest considered point (+inf if none)
  std::vector<Cut> cuts;       ///< working storage, one cut per halfspace
  KdTree::UncutSearch search;  ///< working storage of the nearest-point search
};

/// Replaces the contents of *result with the obstacle halfspaces of a drone at x. Never throws.
/// Nearest-point ties go to the lexicographically smallest point, so the result depends on the
/// map's points only. kTooClose (nearest point closer than r_s) still returns the halfspaces,
/// which keep the guarantee but exclude x; a drone exactly on a point gets the normal +x for
/// it. kTooClose wins over kBudgetReached when both apply; kInvalidInput (non-finite x,
/// r_safe_m or sensing_range_m not finite and > 0, max_halfspaces < 1) returns no halfspaces.
/// Allocates nothing once result's vectors have reached their working size.
ObstacleStatus ComputeObstacleHalfspaces(const KdTree& map, const Eigen::Vector3d& x,
                                         const ObstacleHalfspaceParams& params,
                                         ObstacleResult* result);

}  // namespace sprr::perception
