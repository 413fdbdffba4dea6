#pragma once
// A geometric route to a far target around obstacles: A* on a coarse lattice over the inflated
// voxel map, then the farthest route vertex in straight, free line of sight from the drone.
//
// The voxel map it searches is for topology, not safety: it may be inflated by less than r_s
// (a drone at r_s from an obstacle must not sit in an occupied voxel). It serves DESIGN.md section
// 4's "a pursuer that shares no face with the evader heads for the evader along a collision-free
// path": Hybrid-A* (hybrid_astar.h) is the kinodynamic front end for the few metres a replan
// covers, but its heuristic ignores obstacles, so a target behind a long wall can cost it hundreds
// of milliseconds. The lattice search finds the way around in a few milliseconds, and the drone
// heads for the visible point of that way (the "carrot").

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/voxel_map.h"

namespace sprr::planner {

struct RouteConfig {
  int stride_voxels = 2;  ///< lattice spacing in voxels of the map (0.2 m at 0.1 m voxels)
  /// A search that fails explores until this runs out, so it is the price of every target
  /// the lattice cannot reach (a slot in a closed pocket, say). On the default map the largest
  /// successful search of 6,200 (Exp2, kinematic, 30 starts per method) took 9,686 expansions.
  int max_expansions = 50000;
  double lookahead_m = 4.0;   ///< the carrot is at most this far along the route
  int snap_radius_cells = 4;  ///< start/target in an occupied cell snap to a free one this near
  /// Weighted A*: the route is at most this many times longer than the shortest lattice path,
  /// and the search expands far fewer cells behind obstacles. A guide needs no more.
  double heuristic_weight = 2.0;
};

enum class RouteStatus : std::uint8_t { kOk, kNoRoute, kBudgetExhausted, kInvalidInput };
const char* ToString(RouteStatus status);

class GridRouter {
 public:
  /// map must outlive the router. Allocates its lattice here, once. Throws
  /// std::invalid_argument on a null map or a bad config.
  GridRouter(const perception::VoxelMap* map, const RouteConfig& config = {});

  /// A route from `from` to `to`: lattice vertices, first the start, last the target (both
  /// exactly). Never throws; does not allocate once the route vector has grown.
  RouteStatus Plan(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                   std::vector<Eigen::Vector3d>* route);

  /// The farthest vertex of route, within lookahead_m along it from the vertex nearest to
  /// `from`, that this nearest vertex sees along a free segment. Returns false when it sees none;
  /// *carrot is then the vertex after the nearest one. Safety never rests on the carrot: the drone
  /// still moves only inside its own region.
  bool Carrot(const Eigen::Vector3d& from, const std::vector<Eigen::Vector3d>& route,
              Eigen::Vector3d* carrot) const;

  const RouteConfig& config() const { return config_; }

 private:
  int Index(int i, int j, int k) const { return (k * dims_.y() + j) * dims_.x() + i; }
  Eigen::Vector3d Center(int i, int j, int k) const;
  bool Free(int i, int j, int k) const;
  int Snap(const Eigen::Vector3d& p) const;  // lattice index of a free cell near p, or -1

  const perception::VoxelMap* map_;
  RouteConfig config_;
  double cell_m_ = 0.0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<std::uint8_t> free_;  // per lattice cell
  std::vector<float> g_;            // cost-to-come, valid where stamp_ == search_
  std::vector<int> parent_;
  std::vector<std::uint32_t> stamp_;
  std::vector<std::uint8_t> closed_;  // valid where stamp_ == search_
  std::uint32_t search_ = 0;
  struct Open {
    float f;  // cost-to-come plus heuristic, in cells
    int cell;
  };
  std::vector<Open> heap_;
};

}  // namespace sprr::planner
