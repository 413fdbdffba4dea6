#include "sprr/planner/route.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sprr::planner {
const char* ToString(RouteStatus status) {
  switch (status) {
    case RouteStatus::kOk:
      return "ok";
    case RouteStatus::kNoRoute:
      return "no route";
    case RouteStatus::kBudgetExhausted:
      return "budget exhausted";
    case RouteStatus::kInvalidInput:
      return "invalid input";
  }
  return "unknown";
}

GridRouter::GridRouter(const perception::VoxelMap* map, const RouteConfig& config)
    : map_(map), config_(config) {
  if (map_ == nullptr) throw std::invalid_argument("GridRouter: map is null");
  if (config_.stride_voxels < 1)
    throw std::invalid_argument("GridRouter: stride_voxels must be >= 1");
  if (config_.max_expansions < 1)
    throw std::invalid_argument("GridRouter: max_expansions must be >= 1");
  if (!(config_.lookahead_m > 0.0))
    throw std::invalid_argument("GridRouter: lookahead_m must be > 0");
  if (!(config_.heuristic_weight >= 1.0))
    throw std::invalid_argument("GridRouter: heuristic_weight must be >= 1");
  cell_m_ = map_->resolution_m() * config_.stride_voxels;
  const Eigen::Vector3d size = map_->bounds().Size();
  for (int axis = 0; axis < 3; ++axis)
    dims_[axis] = std::max(1, static_cast<int>(std::floor(size[axis] / cell_m_)));
  const std::size_t n = static_cast<std::size_t>(dims_.prod());
  free_.resize(n);
  for (int k = 0; k < dims_.z(); ++k)
    for (int j = 0; j < dims_.y(); ++j)
      for (int i = 0; i < dims_.x(); ++i)
        free_[static_cast<std::size_t>(Index(i, j, k))] = map_->IsFree(Center(i, j, k)) ? 1 : 0;
  g_.resize(n);
  parent_.resize(n);
  stamp_.assign(n, 0);
  closed_.resize(n);
  heap_.reserve(1024);
}

Eigen::Vector3d GridRouter::Center(int i, int j, int k) const {
  return map_->bounds().min + cell_m_ * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
}

bool GridRouter::Free(int i, int j, int k) const {
  if (i < 0 || j < 0 || k < 0 || i >= dims_.x() || j >= dims_.y() || k >= dims_.z()) return false;
  return free_[static_cast<std::size_t>(Index(i, j, k))] != 0;
}

int GridRouter::Snap(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d rel = (p - map_->bounds().min) / cell_m_;
  const Eigen::Vector3i c(static_cast<int>(std::floor(rel.x())),
                          static_cast<int>(std::floor(rel.y())),
                          static_cast<int>(std::floor(rel.z())));
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  const int r = config_.snap_radius_cells;
  for (int dk = -r; dk <= r; ++dk)
    for (int dj = -r; dj <= r; ++dj)
      for (int di = -r; di <= r; ++di) {
        const int i = c.x() + di, j = c.y() + dj, k = c.z() + dk;
        if (!Free(i, j, k)) continue;
        const double d2 = (Center(i, j, k) - p).squaredNorm();
        if (d2 < best_d2) best_d2 = d2, best = Index(i, j, k);
      }
  return best;
}

RouteStatus GridRouter::Plan(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                             std::vector<Eigen::Vector3d>* route) {
  route->clear();
  if (!from.allFinite() || !to.allFinite()) return RouteStatus::kInvalidInput;
  const int start = Snap(from), goal = Snap(to);
  if (start < 0 || goal < 0) return RouteStatus::kNoRoute;

  const auto unpack = [this](int cell) {
    const int i = cell % dims_.x();
    const int j = (cell / dims_.x()) % dims_.y();
    return Eigen::Vector3i(i, j, cell / (dims_.x() * dims_.y()));
  };
  const Eigen::Vector3i goal_ijk = unpack(goal);
  const auto weight = static_cast<float>(config_.heuristic_weight);
  const auto heuristic = [&](const Eigen::Vector3i& c) {
    return weight * static_cast<float>((c - goal_ijk).cast<double>().norm());
  };

  if (++search_ == 0) {  // the stamp wrapped: forget every old search
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    search_ = 1;
  }
  heap_.clear();
  const auto touch = [&](int cell, float g, int parent) {
    const auto s = static_cast<std::size_t>(cell);
    stamp_[s] = search_;
    g_[s] = g;
    parent_[s] = parent;
    closed_[s] = 0;
  };
  touch(start, 0.0f, -1);
  heap_.push_back({heuristic(unpack(start)), start});

  RouteStatus status = RouteStatus::kNoRoute;
  int expansions = 0;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(),
                  [](const Open& a, const Open& b) { return a.f > b.f; });
    const Open top = heap_.back();
    heap_.pop_back();
    const auto s = static_cast<std::size_t>(top.cell);
    if (closed_[s]) continue;
    closed_[s] = 1;
    if (top.cell == goal) {
      status = RouteStatus::kOk;
      break;
    }
    if (++expansions > config_.max_expansions) {
      status = RouteStatus::kBudgetExhausted;
      break;
    }
    const Eigen::Vector3i c = unpack(top.cell);
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          if (di == 0 && dj == 0 && dk == 0) continue;
          const Eigen::Vector3i n(c.x() + di, c.y() + dj, c.z() + dk);
          if (!Free(n.x(), n.y(), n.z())) continue;
          // No corner cutting: a diagonal step needs its axis-aligned neighbours free too.
          if ((di && !Free(c.x() + di, c.y(), c.z())) || (dj && !Free(c.x(), c.y() + dj, c.z())) ||
              (dk && !Free(c.x(), c.y(), c.z() + dk)))
            continue;
          const int cell = Index(n.x(), n.y(), n.z());
          const auto ns = static_cast<std::size_t>(cell);
          const float g = g_[s] + static_cast<float>(std::sqrt(di * di + dj * dj + dk * dk));
          if (stamp_[ns] == search_ && (closed_[ns] || g >= g_[ns])) continue;
          touch(cell, g, top.cell);
          heap_.push_back({g + heuristic(n), cell});
          std::push_heap(heap_.begin(), heap_.end(),
                         [](const Open& a, const Open& b) { return a.f > b.f; });
        }
  }
  if (status != RouteStatus::kOk) return status;

  // Walk back from the goal, then reverse; the exact end points replace their cells' centres.
  route->push_back(to);
  for (int cell = parent_[static_cast<std::size_t>(goal)]; cell >= 0 && cell != start;
       cell = parent_[static_cast<std::size_t>(cell)]) {
    const Eigen::Vector3i ijk = unpack(cell);
    route->push_back(Center(ijk.x(), ijk.y(), ijk.z()));
  }
  if (start != goal) {
    const Eigen::Vector3i ijk = unpack(start);
    route->push_back(Center(ijk.x(), ijk.y(), ijk.z()));
  }
  route->push_back(from);
  std::reverse(route->begin(), route->end());
  return RouteStatus::kOk;
}

bool GridRouter::Carrot(const Eigen::Vector3d& from, const std::vector<Eigen::Vector3d>& route,
                        Eigen::Vector3d* carrot) const {
  if (route.empty()) return false;
  // Measure the lookahead from the route vertex nearest to the drone, so that a route planned
  // a while ago still leads forward.
  std::size_t nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < route.size(); ++k) {
    const double d2 = (route[k] - from).squaredNorm();
    if (d2 < best) best = d2, nearest = k;
  }
  // Sight lines start at that vertex, a free lattice cell: the drone itself may sit in a
  // voxel the conservative inflation marks occupied.
  bool seen = false;
  *carrot = route[std::min(nearest + 1, route.size() - 1)];
  double along = 0.0;
  for (std::size_t k = nearest + 1; k < route.size(); ++k) {
    along += (route[k] - route[k - 1]).norm();
    if (along > config_.lookahead_m) break;
    if (map_->IsSegmentFree(route[nearest], route[k])) {
      *carrot = route[k];
      seen = true;
    }
  }
  return seen;
}

}  // namespace sprr::planner
