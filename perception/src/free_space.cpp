#include "sprr/perception/free_space.h"

#include <cstddef>

namespace sprr::perception {
namespace {

// The fill's queue drops the voxels it has visited once this many have piled up at its front.
constexpr std::size_t kCompactAfter = std::size_t{1} << 16;

std::int64_t Linear(const Eigen::Vector3i& dims, int i, int j, int k) {
  return (static_cast<std::int64_t>(k) * dims.y() + j) * dims.x() + i;
}

}  // namespace

FreeSpace::FreeSpace(const VoxelMap& voxels) : voxels_(voxels) {
  const std::int64_t n = voxels.num_voxels();
  const Eigen::Vector3i& dims = voxels.dims();
  std::vector<bool> seen(static_cast<std::size_t>(n), false);
  std::vector<std::int64_t> queue;
  std::int64_t best_seed = -1, best_size = 0, total_free = 0;
  for (int k = 0; k < dims.z(); ++k) {
    for (int j = 0; j < dims.y(); ++j) {
      for (int i = 0; i < dims.x(); ++i) {
        const std::int64_t v = Linear(dims, i, j, k);
        if (seen[static_cast<std::size_t>(v)] || voxels.IsOccupiedVoxel(i, j, k)) continue;
        const std::int64_t size = Fill(v, &seen, &queue);
        total_free += size;
        if (size > best_size) {
          best_size = size;
          best_seed = v;
        }
      }
    }
  }
  main_.assign(static_cast<std::size_t>(n), false);
  if (best_seed >= 0) Fill(best_seed, &main_, &queue);
  main_voxels_ = best_size;
  enclosed_voxels_ = total_free - best_size;
}

std::int64_t FreeSpace::Fill(std::int64_t seed, std::vector<bool>* mark,
                             std::vector<std::int64_t>* queue) const {
  const Eigen::Vector3i& dims = voxels_.dims();
  const std::int64_t nx = dims.x(), nxy = static_cast<std::int64_t>(dims.x()) * dims.y();
  queue->clear();
  queue->push_back(seed);
  (*mark)[static_cast<std::size_t>(seed)] = true;
  std::int64_t size = 1;
  for (std::size_t head = 0; head < queue->size(); ++head) {
    // Keep only the frontier: the queue then stays near the size of a front, not of the set.
    if (head >= kCompactAfter && 2 * head >= queue->size()) {
      queue->erase(queue->begin(), queue->begin() + static_cast<std::ptrdiff_t>(head));
      head = 0;
    }
    const std::int64_t v = (*queue)[head];
    const int k = static_cast<int>(v / nxy);
    const int j = static_cast<int>((v % nxy) / nx);
    const int i = static_cast<int>(v % nx);
    const int next[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                            {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
    for (const auto& n : next) {
      // IsOccupiedVoxel counts indices outside the grid as occupied: Q closes every set.
      if (voxels_.IsOccupiedVoxel(n[0], n[1], n[2])) continue;
      const std::int64_t w = Linear(dims, n[0], n[1], n[2]);
      if ((*mark)[static_cast<std::size_t>(w)]) continue;
      (*mark)[static_cast<std::size_t>(w)] = true;
      queue->push_back(w);
      ++size;
    }
  }
  return size;
}

bool FreeSpace::InMain(const Eigen::Vector3d& p) const {
  if (!voxels_.IsFree(p)) return false;
  const Eigen::Vector3i index = voxels_.VoxelIndex(p);
  return main_[static_cast<std::size_t>(Linear(voxels_.dims(), index.x(), index.y(), index.z()))];
}

}  // namespace sprr::perception
