#include "sprr/perception/obstacle_halfspaces.h"

#include <cmath>
#include <limits>

namespace sprr::perception {
namespace {

// Below this distance o - x has no usable direction.
constexpr double kCoincidentM = 1e-9;

bool ValidParams(const ObstacleHalfspaceParams& p) {
  return std::isfinite(p.r_safe_m) && p.r_safe_m > 0.0 && std::isfinite(p.sensing_range_m) &&
         p.sensing_range_m > 0.0 && p.max_halfspaces >= 1;
}

}  // namespace

Box SensingBox(const Eigen::Vector3d& x, double sensing_range_m) {
  return Box{x.array() - sensing_range_m, x.array() + sensing_range_m};
}

ObstacleStatus ComputeObstacleHalfspaces(const KdTree& map, const Eigen::Vector3d& x,
                                         const ObstacleHalfspaceParams& params,
                                         ObstacleResult* result) {
  result->halfspaces.clear();
  result->support_points.clear();
  result->cuts.clear();
  result->nearest_m = std::numeric_limits<double>::infinity();
  if (!x.allFinite() || !ValidParams(params)) return ObstacleStatus::kInvalidInput;

  const double r_s = params.r_safe_m;
  const Box query_box = SensingBox(x, params.sensing_range_m).Inflated(r_s);
  bool too_close = false;
  bool budget_reached = false;
  result->search.Start(map, x, query_box);
  for (;;) {
    double distance_m = 0.0;
    const int index = result->search.Next(result->cuts, &distance_m);
    if (index < 0) break;
    if (static_cast<int>(result->halfspaces.size()) >= params.max_halfspaces) {
      budget_reached = true;
      break;
    }
    const Eigen::Vector3d o = map.point(static_cast<std::size_t>(index));
    if (result->halfspaces.empty()) {
      result->nearest_m = distance_m;
      too_close = distance_m < r_s;
    }
    // Eq. 8 with the normal pointing from x to o, out of the drone's region. A drone sitting
    // on the point has no direction to it: +x is as good as any, and the status says so.
    const Eigen::Vector3d delta = o - x;
    const double length = delta.norm();
    const Eigen::Vector3d n =
        length > kCoincidentM ? Eigen::Vector3d(delta / length) : Eigen::Vector3d::UnitX();
    Cut cut{n, 0.0};
    cut.offset = cut.Value(o);  // removes o itself, so the loop always progresses
    Halfspace h;
    h.normal = n;
    h.offset = cut.offset - r_s;
    h.label = {FaceKind::kObstacle, static_cast<int>(result->halfspaces.size())};
    result->halfspaces.push_back(h);
    result->support_points.push_back(o);
    result->cuts.push_back(cut);
  }
  if (too_close) return ObstacleStatus::kTooClose;
  if (budget_reached) return ObstacleStatus::kBudgetReached;
  return ObstacleStatus::kOk;
}

}  // namespace sprr::perception
