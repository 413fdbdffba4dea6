// Generated worlds (paper section V, Fig. 3): obstacles are drawn on an integer lattice of
// pitch resolution_m, voxelised into one occupancy grid, and the grid's surface cells become
// the point cloud. Everything after the PRNG is integer arithmetic, so a config gives the same
// map on every platform, and the union of overlapping solids has no interior points.

#include "sprr/perception/world.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>

namespace sprr::perception {
namespace {

// Obstacle dimensions, metres (before snapping to the lattice).
constexpr double kPillarRadiusMinM = 0.25;
constexpr double kPillarRadiusMaxM = 0.6;
constexpr double kBoxSideMinM = 1.0;
constexpr double kBoxSideMaxM = 3.0;
constexpr double kBoxHeightMinM = 1.0;
constexpr double kBoxHeightMaxFraction = 0.7;  // of the height of Q
constexpr double kWallLengthMinM = 3.0;
constexpr double kWallLengthMaxM = 7.0;
constexpr double kWallThicknessM = 0.2;
constexpr double kWallHeightMinFraction = 0.5;  // of the height of Q
constexpr int kPlacementAttempts = 200;  // per obstacle; an obstacle that never fits is skipped
constexpr double kLatticeSlack = 1e-9;   // absorbs rounding in size / resolution
constexpr std::int64_t kMaxLatticeCells = std::int64_t{1} << 31;

/// splitmix64 (Steele, Lea, Flood 2014): tiny, full-period, and the same bits everywhere.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}

  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double Unit() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  /// Uniform integer in [lo, hi] (hi >= lo); the modulo bias is below 2^-40 for our ranges.
  int UniformInt(int lo, int hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo) + 1;
    return lo + static_cast<int>(Next() % span);
  }

 private:
  std::uint64_t state_;
};

/// Lattice index range [lo, hi] per axis, inclusive.
struct CellBox {
  int lo[3];
  int hi[3];
};

struct Lattice {
  Eigen::Vector3d origin;
  double pitch_m;
  int n[3];

  std::size_t Index(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * static_cast<std::size_t>(n[1]) +
            static_cast<std::size_t>(j)) *
               static_cast<std::size_t>(n[0]) +
           static_cast<std::size_t>(i);
  }
  bool InRange(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2];
  }
  double Coord(int axis, int i) const { return origin[axis] + pitch_m * i; }
  int Cells(double length_m) const { return static_cast<int>(std::lround(length_m / pitch_m)); }
};

/// A placed obstacle in lattice units. For a pillar, the footprint is the square around the
/// axis (ci, cj) with half-width radius.
struct CellObstacle {
  Obstacle::Shape shape;
  CellBox cells;
  int ci = 0, cj = 0, radius = 0;
};

bool InsidePillarCells(const CellObstacle& o, int i, int j) {
  const int di = i - o.ci;
  const int dj = j - o.cj;
  // (r + 1/2)^2 rounded down: a lattice disc that looks round at small radii.
  return di * di + dj * dj <= o.radius * o.radius + o.radius;
}

/// 2-D gap in cells between two footprints (negative when they overlap).
int FootprintGap(const CellBox& a, const CellBox& b) {
  int gap = std::numeric_limits<int>::min();
  for (int axis = 0; axis < 2; ++axis) {
    gap = std::max(gap, b.lo[axis] - a.hi[axis]);
    gap = std::max(gap, a.lo[axis] - b.hi[axis]);
  }
  return gap;
}

class Placer {
 public:
  Placer(const Lattice& lattice, int margin_cells, int gap_cells)
      : lattice_(lattice), margin_(margin_cells), gap_(gap_cells) {}

  /// A footprint of size (wi, wj) cells at a random free place, or false if none was found.
  bool Place(SplitMix64* rng, int wi, int wj, CellBox* out) {
    const int max_i = lattice_.n[0] - 1 - margin_ - wi;
    const int max_j = lattice_.n[1] - 1 - margin_ - wj;
    if (max_i < margin_ || max_j < margin_) return false;
    for (int attempt = 0; attempt < kPlacementAttempts; ++attempt) {
      CellBox c{};
      c.lo[0] = rng->UniformInt(margin_, max_i);
      c.lo[1] = rng->UniformInt(margin_, max_j);
      c.hi[0] = c.lo[0] + wi;
      c.hi[1] = c.lo[1] + wj;
      bool free = true;
      for (const CellBox& other : placed_) {
        if (FootprintGap(c, other) < gap_) {
          free = false;
          break;
        }
      }
      if (free) {
        placed_.push_back(c);
        *out = c;
        return true;
      }
    }
    return false;
  }

 private:
  const Lattice& lattice_;
  int margin_;
  int gap_;
  std::vector<CellBox> placed_;
};

void Validate(const WorldConfig& c) {
  if (!c.bounds.Valid()) throw std::invalid_argument("WorldConfig.bounds: not a valid box");
  if (!(c.resolution_m > 0.0) || !std::isfinite(c.resolution_m)) {
    throw std::invalid_argument("WorldConfig.resolution_m: must be > 0, got " +
                                std::to_string(c.resolution_m));
  }
  if (c.num_pillars < 0 || c.num_boxes < 0 || c.num_walls < 0) {
    throw std::invalid_argument("WorldConfig: obstacle counts must be >= 0");
  }
  if (!(c.free_margin_m >= 0.0) || !(c.min_gap_m >= 0.0)) {
    throw std::invalid_argument("WorldConfig: free_margin_m and min_gap_m must be >= 0");
  }
  double cells = 1.0;
  for (int axis = 0; axis < 3; ++axis) {
    cells *= std::floor(c.bounds.Size()[axis] / c.resolution_m) + 1.0;
    if (cells > static_cast<double>(kMaxLatticeCells)) {
      throw std::invalid_argument("WorldConfig.resolution_m: lattice too fine for the box");
    }
  }
}

}  // namespace

bool World::InsideObstacle(const Eigen::Vector3d& p) const {
  for (const Obstacle& o : obstacles) {
    if (!o.extent.Contains(p)) continue;
    if (o.shape != Obstacle::Shape::kPillar) return true;
    const Eigen::Vector2d center = o.extent.Center().head<2>();
    const double radius_m = 0.5 * o.extent.Size().x();
    if ((p.head<2>() - center).squaredNorm() <= radius_m * radius_m) return true;
  }
  return false;
}

World GenerateWorld(const WorldConfig& config) {
  Validate(config);
  Lattice lattice{config.bounds.min, config.resolution_m, {0, 0, 0}};
  for (int axis = 0; axis < 3; ++axis) {
    lattice.n[axis] = static_cast<int>(std::floor(config.bounds.Size()[axis] / config.resolution_m +
                                                  kLatticeSlack)) +
                      1;
  }
  const int top = lattice.n[2] - 1;
  const double height_m = lattice.Coord(2, top) - lattice.origin.z();

  SplitMix64 rng(config.seed);
  // Round the margin up and the gap up so both hold in metres, not only in cells.
  Placer placer(
      lattice,
      static_cast<int>(std::ceil(config.free_margin_m / config.resolution_m - kLatticeSlack)),
      static_cast<int>(std::ceil(config.min_gap_m / config.resolution_m - kLatticeSlack)));
  std::vector<CellObstacle> placed;

  // Largest first, so that the long walls still find room.
  for (int w = 0; w < config.num_walls; ++w) {
    const int length = std::max(1, lattice.Cells(rng.Uniform(kWallLengthMinM, kWallLengthMaxM)));
    const int thickness = std::max(1, lattice.Cells(kWallThicknessM));
    const bool along_x = (rng.Next() & 1U) != 0U;
    const int height =
        std::clamp(lattice.Cells(rng.Uniform(kWallHeightMinFraction * height_m, height_m)), 1, top);
    CellObstacle o{Obstacle::Shape::kWall, {}, 0, 0, 0};
    if (!placer.Place(&rng, along_x ? length : thickness, along_x ? thickness : length, &o.cells)) {
      continue;
    }
    o.cells.lo[2] = 0;
    o.cells.hi[2] = height;
    placed.push_back(o);
  }
  for (int b = 0; b < config.num_boxes; ++b) {
    const int wi = std::max(1, lattice.Cells(rng.Uniform(kBoxSideMinM, kBoxSideMaxM)));
    const int wj = std::max(1, lattice.Cells(rng.Uniform(kBoxSideMinM, kBoxSideMaxM)));
    const int height = std::clamp(
        lattice.Cells(rng.Uniform(kBoxHeightMinM, kBoxHeightMaxFraction * height_m)), 1, top);
    CellObstacle o{Obstacle::Shape::kBox, {}, 0, 0, 0};
    if (!placer.Place(&rng, wi, wj, &o.cells)) continue;
    o.cells.lo[2] = 0;
    o.cells.hi[2] = height;
    placed.push_back(o);
  }
  for (int p = 0; p < config.num_pillars; ++p) {
    const int radius =
        std::max(1, lattice.Cells(rng.Uniform(kPillarRadiusMinM, kPillarRadiusMaxM)));
    CellObstacle o{Obstacle::Shape::kPillar, {}, 0, 0, radius};
    if (!placer.Place(&rng, 2 * radius, 2 * radius, &o.cells)) continue;
    o.ci = o.cells.lo[0] + radius;
    o.cj = o.cells.lo[1] + radius;
    o.cells.lo[2] = 0;
    o.cells.hi[2] = top;
    placed.push_back(o);
  }

  // Occupancy of the union of all solids, then its surface: solid cells with a free 6-neighbour
  // inside Q. Faces resting on the floor or ceiling of Q are not seen and give no points.
  constexpr std::uint8_t kFree = 0, kSolid = 1, kEmitted = 2;
  std::vector<std::uint8_t> grid(
      static_cast<std::size_t>(lattice.n[0]) * lattice.n[1] * lattice.n[2], kFree);
  for (const CellObstacle& o : placed) {
    for (int k = o.cells.lo[2]; k <= o.cells.hi[2]; ++k) {
      for (int j = o.cells.lo[1]; j <= o.cells.hi[1]; ++j) {
        for (int i = o.cells.lo[0]; i <= o.cells.hi[0]; ++i) {
          if (o.shape == Obstacle::Shape::kPillar && !InsidePillarCells(o, i, j)) continue;
          grid[lattice.Index(i, j, k)] = kSolid;
        }
      }
    }
  }
  auto free_neighbour = [&](int i, int j, int k) {
    return lattice.InRange(i, j, k) && grid[lattice.Index(i, j, k)] == kFree;
  };

  World world;
  world.bounds = config.bounds;
  for (const CellObstacle& o : placed) {
    Obstacle out;
    out.shape = o.shape;
    for (int axis = 0; axis < 3; ++axis) {
      out.extent.min[axis] = lattice.Coord(axis, o.cells.lo[axis]);
      out.extent.max[axis] = lattice.Coord(axis, o.cells.hi[axis]);
    }
    world.obstacles.push_back(out);

    for (int k = o.cells.lo[2]; k <= o.cells.hi[2]; ++k) {
      for (int j = o.cells.lo[1]; j <= o.cells.hi[1]; ++j) {
        for (int i = o.cells.lo[0]; i <= o.cells.hi[0]; ++i) {
          std::uint8_t& cell = grid[lattice.Index(i, j, k)];
          if (cell != kSolid) continue;
          if (!(free_neighbour(i - 1, j, k) || free_neighbour(i + 1, j, k) ||
                free_neighbour(i, j - 1, k) || free_neighbour(i, j + 1, k) ||
                free_neighbour(i, j, k - 1) || free_neighbour(i, j, k + 1))) {
            continue;
          }
          // Emitted cells stay solid for the neighbour test (kEmitted != kFree).
          cell = kEmitted;
          Eigen::Vector3f point;
          for (int axis = 0; axis < 3; ++axis) {
            const int idx = axis == 0 ? i : (axis == 1 ? j : k);
            // float rounding must not push a point on the far wall of Q out of Q.
            float v = static_cast<float>(lattice.Coord(axis, idx));
            if (static_cast<double>(v) > config.bounds.max[axis]) {
              v = std::nextafter(v, -std::numeric_limits<float>::infinity());
            }
            if (static_cast<double>(v) < config.bounds.min[axis]) {
              v = std::nextafter(v, std::numeric_limits<float>::infinity());
            }
            point[axis] = v;
          }
          world.points.push_back(point);
        }
      }
    }
  }
  return world;
}

}  // namespace sprr::perception
