#include "sprr/perception/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace sprr::perception {
namespace {

// Relative slack on the inflation radius so that rounding can only add occupied voxels.
constexpr double kInflationSlack = 1e-9;
// Absolute slack (in voxels) on the per-axis voxel count, so that a box of 25 m at 0.1 m gets
// 250 voxels and not 251 through rounding of 25 / 0.1.
constexpr double kDimsSlackVoxels = 1e-9;

// One x-run of the stencil: offsets (dx, dy, dz) with |dx| <= half_width are inflated.
struct StencilRow {
  int dy;
  int dz;
  int half_width;
};

// Distance from c to the axis-aligned cube of half size s centred at the origin.
double DistanceToCube(const Eigen::Vector3d& c, double s) {
  const Eigen::Vector3d excess = (c.cwiseAbs().array() - s).cwiseMax(0.0);
  return excess.norm();
}

std::vector<StencilRow> BuildStencil(double resolution_m, double radius_m) {
  const double half = 0.5 * resolution_m;
  const int reach = static_cast<int>(std::ceil(radius_m / resolution_m)) + 1;
  std::vector<StencilRow> rows;
  for (int dz = -reach; dz <= reach; ++dz) {
    for (int dy = -reach; dy <= reach; ++dy) {
      int half_width = -1;
      for (int dx = 0; dx <= reach; ++dx) {
        const Eigen::Vector3d c = resolution_m * Eigen::Vector3d(dx, dy, dz);
        if (DistanceToCube(c, half) <= radius_m) half_width = dx;
      }
      if (half_width >= 0) rows.push_back({dy, dz, half_width});
    }
  }
  return rows;
}

std::string Describe(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

}  // namespace

VoxelMap::VoxelMap(const PointCloud& points, const Box& bounds, double r_safe_m,
                   double resolution_m)
    : bounds_(bounds),
      resolution_m_(resolution_m),
      inv_resolution_(1.0 / resolution_m),
      r_safe_m_(r_safe_m) {
  if (!bounds.Valid()) {
    throw std::invalid_argument("VoxelMap: bounds must be finite with max > min, got min " +
                                Describe(bounds.min) + " max " + Describe(bounds.max));
  }
  if (!std::isfinite(resolution_m) || resolution_m <= 0.0) {
    throw std::invalid_argument("VoxelMap: resolution_m must be finite and > 0, got " +
                                std::to_string(resolution_m));
  }
  if (!std::isfinite(r_safe_m) || r_safe_m < 0.0) {
    throw std::invalid_argument("VoxelMap: r_safe_m must be finite and >= 0, got " +
                                std::to_string(r_safe_m));
  }
  const Eigen::Vector3d cells = bounds.Size() / resolution_m;
  if ((cells.array() > static_cast<double>(kMaxVoxels)).any() ||
      cells.prod() > static_cast<double>(kMaxVoxels)) {
    throw std::invalid_argument("VoxelMap: grid of " + Describe(cells) + " voxels exceeds " +
                                std::to_string(kMaxVoxels) + " voxels; use a coarser resolution");
  }
  for (int axis = 0; axis < 3; ++axis) {
    dims_[axis] = std::max(1, static_cast<int>(std::ceil(cells[axis] - kDimsSlackVoxels)));
  }
  const std::int64_t total = static_cast<std::int64_t>(dims_.x()) * dims_.y() * dims_.z();
  for (std::size_t n = 0; n < points.size(); ++n) {
    if (!points[n].allFinite()) {
      throw std::invalid_argument("VoxelMap: point " + std::to_string(n) + " is not finite");
    }
  }

  occupied_.assign(static_cast<std::size_t>(total), 0);
  const double half_diagonal_m = 0.5 * std::sqrt(3.0) * resolution_m;
  const double radius_m = (r_safe_m + half_diagonal_m) * (1.0 + kInflationSlack);
  const std::vector<StencilRow> stencil = BuildStencil(resolution_m, radius_m);
  const int reach = static_cast<int>(std::ceil(radius_m / resolution_m)) + 1;

  // Each distinct seed voxel (the voxel of a point) is inflated once.
  std::vector<std::uint8_t> seeded(static_cast<std::size_t>(total), 0);
  const auto inflate = [&](const Eigen::Vector3i& seed) {
    for (const StencilRow& row : stencil) {
      const int j = seed.y() + row.dy;
      const int k = seed.z() + row.dz;
      if (j < 0 || j >= dims_.y() || k < 0 || k >= dims_.z()) continue;
      const int i0 = std::max(0, seed.x() - row.half_width);
      const int i1 = std::min(dims_.x() - 1, seed.x() + row.half_width);
      if (i0 > i1) continue;
      std::memset(&occupied_[static_cast<std::size_t>(Linear(i0, j, k))], 1,
                  static_cast<std::size_t>(i1 - i0 + 1));
    }
  };
  for (const Eigen::Vector3f& point : points) {
    const Eigen::Vector3d rel = (point.cast<double>() - bounds_.min) / resolution_m;
    const Eigen::Vector3d floored = rel.array().floor();
    // Points farther than the stencil's reach from the grid cannot mark anything.
    if ((floored.array() < -reach).any() ||
        (floored.array() > (dims_.cast<double>().array() + reach)).any()) {
      continue;
    }
    const Eigen::Vector3i seed = floored.cast<int>();
    const bool inside = (seed.array() >= 0).all() && (seed.array() < dims_.array()).all();
    if (inside) {
      std::uint8_t& flag = seeded[static_cast<std::size_t>(Linear(seed.x(), seed.y(), seed.z()))];
      if (flag) continue;
      flag = 1;
    }
    inflate(seed);
  }
  num_occupied_ = static_cast<std::int64_t>(std::count(occupied_.begin(), occupied_.end(), 1));
}

Eigen::Vector3d VoxelMap::VoxelCenter(int i, int j, int k) const {
  return bounds_.min + resolution_m_ * (Eigen::Vector3d(i, j, k).array() + 0.5).matrix();
}

bool VoxelMap::IsOccupiedVoxel(int i, int j, int k) const {
  if (i < 0 || j < 0 || k < 0 || i >= dims_.x() || j >= dims_.y() || k >= dims_.z()) return true;
  return occupied_[static_cast<std::size_t>(Linear(i, j, k))] != 0;
}

bool VoxelMap::IsSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  if (!IsFree(a) || !IsFree(b)) return false;
  // Amanatides-Woo traversal from a's voxel to b's voxel. The box is convex, so the whole
  // segment is inside it. The number of steps is fixed in advance, so the walk ends in b's
  // voxel whatever the rounding.
  Eigen::Vector3i index = VoxelIndex(a);
  const Eigen::Vector3i last = VoxelIndex(b);
  const Eigen::Vector3d d = b - a;
  Eigen::Vector3i step;
  Eigen::Vector3d t_max;
  Eigen::Vector3d t_delta;
  int steps_left = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const int diff = last[axis] - index[axis];
    steps_left += std::abs(diff);
    step[axis] = diff > 0 ? 1 : (diff < 0 ? -1 : 0);
    if (step[axis] == 0 || d[axis] == 0.0) {
      t_max[axis] = std::numeric_limits<double>::infinity();
      t_delta[axis] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double boundary =
        bounds_.min[axis] + resolution_m_ * (index[axis] + (step[axis] > 0 ? 1 : 0));
    t_max[axis] = (boundary - a[axis]) / d[axis];
    t_delta[axis] = resolution_m_ / std::abs(d[axis]);
  }
  for (; steps_left > 0; --steps_left) {
    int axis = 0;
    // Only axes that still have steps to take are eligible.
    double best = std::numeric_limits<double>::infinity();
    for (int candidate = 0; candidate < 3; ++candidate) {
      if (index[candidate] != last[candidate] && t_max[candidate] <= best) {
        best = t_max[candidate];
        axis = candidate;
      }
    }
    index[axis] += step[axis];
    t_max[axis] += t_delta[axis];
    if (occupied_[static_cast<std::size_t>(Linear(index.x(), index.y(), index.z()))]) return false;
  }
  return true;
}

}  // namespace sprr::perception
