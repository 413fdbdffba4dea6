#include "sprr/planner/hybrid_astar.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace sprr::planner {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxAccelStepsPerSide = 4;
constexpr int kMaxNodes = 10'000'000;
constexpr double kMaxTauS = 5.0;
// Velocity cells use 5 bits per axis: indices floor(v / cell) in [-15, 16] are kept apart.
constexpr double kMaxVelocityCellsPerSide = 14.0;
constexpr int kVelocityIndexOffset = 15;
constexpr int kVelocityIndexMax = 31;
// Position cells use 16 bits per axis, counted from the map's lower corner.
constexpr int kPositionIndexMax = 65535;
// Relative tolerance on the speed and acceleration limits, absolute on the corridor (m).
constexpr double kLimitRelTol = 1e-9;
constexpr double kCorridorTolM = 1e-9;
// A goal shot shorter than this (s) counts as "already at the goal".
constexpr double kMinShotTimeS = 1e-9;
constexpr double kAtGoalTolM = 1e-9;
// T_h is tried first; if the shot breaks a limit, longer shots are slower and gentler.
constexpr double kShotTimeScales[] = {1.0, 1.5, 2.0, 3.0};
// A curve that would need more chord samples than this is treated as infeasible.
constexpr int kMaxChordSamples = 20000;
constexpr int kNewtonIterations = 100;
constexpr double kRootRelTol = 1e-15;
// Distance field: the largest ratio of the 26-connected grid distance to the euclidean one,
// |(1, sqrt 2 - 1, sqrt 3 - sqrt 2)|, and the limits of its configuration.
const double kOctileOverEuclidean = std::sqrt(1.0 + std::pow(std::sqrt(2.0) - 1.0, 2) +
                                              std::pow(std::sqrt(3.0) - std::sqrt(2.0), 2));
constexpr int kMaxVoxelsPerCell = 8;
// A query settles at most this many cells beyond the start's; the others get the bound
// through the open set (see GridDistanceM). 4 and 64 gave the same p99 of expansions on the
// bench; 0 (only the start's ellipse exact) guided the search much less.
constexpr int kSettleBudgetPerQuery = 16;
// The heuristic's length to go is the grid distance less half a cell (a point's offset
// from its cell's centre, on average).
constexpr double kGridSlackCells = 0.5;
constexpr int kMinWindowCells = 8;
constexpr int kMaxWindowCells = 256;

bool Finite(const Eigen::Vector3d& x) { return x.allFinite(); }

// Real roots of t^3 + p t + q = 0 (closed form: trigonometric / hyperbolic), polished by
// Newton steps. Returns the count written to roots.
int DepressedCubicRoots(double p, double q, double roots[3]) {
  int count = 0;
  if (p == 0.0) {
    roots[count++] = std::cbrt(-q);
  } else if (p < 0.0) {
    const double m = 2.0 * std::sqrt(-p / 3.0);
    const double arg = 3.0 * q / (p * m);
    if (std::abs(arg) <= 1.0) {
      const double theta = std::acos(arg) / 3.0;
      for (int k = 0; k < 3; ++k) roots[count++] = m * std::cos(theta - 2.0 * kPi * k / 3.0);
    } else {
      roots[count++] = -std::copysign(1.0, q) * m * std::cosh(std::acosh(std::abs(arg)) / 3.0);
    }
  } else {
    const double m = 2.0 * std::sqrt(p / 3.0);
    roots[count++] = -m * std::sinh(std::asinh(3.0 * q / (p * m)) / 3.0);
  }
  for (int i = 0; i < count; ++i) {
    for (int it = 0; it < 2; ++it) {
      const double t = roots[i];
      const double df = 3.0 * t * t + p;
      if (df == 0.0) break;
      const double next = t - (t * t * t + p * t + q) / df;
      if (std::isfinite(next)) roots[i] = next;
    }
  }
  return count;
}

// Real roots of c2 t^2 + c1 t + c0 (degenerate degrees handled). Returns the count.
int QuadraticRoots(double c2, double c1, double c0, double roots[2]) {
  const double scale = std::max({std::abs(c2), std::abs(c1), std::abs(c0)});
  if (scale == 0.0) return 0;
  if (std::abs(c2) <= 1e-14 * scale) {
    if (c1 == 0.0) return 0;
    roots[0] = -c0 / c1;
    return 1;
  }
  const double disc = c1 * c1 - 4.0 * c2 * c0;
  if (disc < 0.0) return 0;
  const double s = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
  if (s == 0.0) {
    roots[0] = 0.0;
    return 1;
  }
  roots[0] = s / c2;
  roots[1] = c0 / s;
  return 2;
}

// Real roots of c3 t^3 + c2 t^2 + c1 t + c0. Returns the count.
int CubicRoots(double c3, double c2, double c1, double c0, double roots[3]) {
  const double scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  if (scale == 0.0) return 0;
  if (std::abs(c3) <= 1e-12 * scale) return QuadraticRoots(c2, c1, c0, roots);
  const double b2 = c2 / c3;
  const double b1 = c1 / c3;
  const double b0 = c0 / c3;
  const double p = b1 - b2 * b2 / 3.0;
  const double q = 2.0 * b2 * b2 * b2 / 27.0 - b2 * b1 / 3.0 + b0;
  const int count = DepressedCubicRoots(p, q, roots);
  for (int i = 0; i < count; ++i) {
    double t = roots[i] - b2 / 3.0;
    for (int it = 0; it < 2; ++it) {
      const double df = (3.0 * t + 2.0 * b2) * t + b1;
      if (df == 0.0) break;
      const double next = t - (((t + b2) * t + b1) * t + b0) / df;
      if (std::isfinite(next)) t = next;
    }
    roots[i] = t;
  }
  return count;
}

// Coefficients of J*(T) = A / T^3 - B / T^2 + C / T + rho T.
struct CostCoefficients {
  double A;
  double B;
  double C;
};

CostCoefficients Coefficients(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                              const Eigen::Vector3d& p1, const Eigen::Vector3d& v1) {
  const Eigen::Vector3d d = p1 - p0;
  return {12.0 * d.squaredNorm(), 12.0 * d.dot(v0 + v1),
          4.0 * (v0.squaredNorm() + v0.dot(v1) + v1.squaredNorm())};
}

double CostAt(const CostCoefficients& k, double rho, double T) {
  const double inv = 1.0 / T;
  return ((k.A * inv - k.B) * inv + k.C) * inv + rho * T;
}

// One root of the monotone f on [lo, hi] with f(lo) f(hi) < 0, by Newton steps from x0 kept
// inside the shrinking bracket (bisection when a step leaves it).
template <typename F, typename DF>
double BracketedRoot(const F& f, const DF& df, double lo, double hi, double x0) {
  const bool rising = f(lo) < 0.0;
  double x = x0;
  for (int it = 0; it < kNewtonIterations; ++it) {
    const double fx = f(x);
    if (fx == 0.0) return x;
    if ((fx < 0.0) == rising) {
      lo = x;
    } else {
      hi = x;
    }
    const double d = df(x);
    double next = (d != 0.0) ? x - fx / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - x) <= kRootRelTol * std::abs(x) || hi - lo <= kRootRelTol * hi) {
      return next;
    }
    x = next;
  }
  return x;
}

}  // namespace

void HybridAStarConfig::Validate() const {
  const auto fail = [](const std::string& field, double value, const std::string& rule) {
    throw std::invalid_argument("HybridAStarConfig: " + field + " = " + std::to_string(value) +
                                " is invalid (" + rule + ")");
  };
  const auto positive = [&](const char* field, double value) {
    if (!std::isfinite(value) || value <= 0.0) fail(field, value, "finite and > 0");
  };
  positive("a_max_mps2", a_max_mps2);
  positive("v_max_mps", v_max_mps);
  positive("tau_s", tau_s);
  positive("rho", rho);
  positive("position_cell_m", position_cell_m);
  positive("velocity_cell_mps", velocity_cell_mps);
  positive("max_chord_deviation_m", max_chord_deviation_m);
  if (tau_s > kMaxTauS) fail("tau_s", tau_s, "<= 5 s");
  if (accel_steps_per_side < 1 || accel_steps_per_side > kMaxAccelStepsPerSide) {
    fail("accel_steps_per_side", accel_steps_per_side, "1..4");
  }
  if (!std::isfinite(heuristic_weight) || heuristic_weight < 1.0) {
    fail("heuristic_weight", heuristic_weight, "finite and >= 1");
  }
  if (v_max_mps / velocity_cell_mps > kMaxVelocityCellsPerSide) {
    fail("velocity_cell_mps", velocity_cell_mps, "v_max_mps / velocity_cell_mps <= 14");
  }
  if (max_nodes < 1 || max_nodes > kMaxNodes) fail("max_nodes", max_nodes, "1..10000000");
  if (!std::isfinite(goal_shot_distance_m) || goal_shot_distance_m < 0.0) {
    fail("goal_shot_distance_m", goal_shot_distance_m, "finite and >= 0");
  }
  if (distance_field_voxels_per_cell < 1 || distance_field_voxels_per_cell > kMaxVoxelsPerCell) {
    fail("distance_field_voxels_per_cell", distance_field_voxels_per_cell, "1..8");
  }
  if (!std::isfinite(distance_field_weight) || distance_field_weight < 1.0) {
    fail("distance_field_weight", distance_field_weight, "finite and >= 1");
  }
  if (distance_field_after_expansions < 1) {
    fail("distance_field_after_expansions", distance_field_after_expansions, ">= 1");
  }
  if (distance_field_window_cells < kMinWindowCells ||
      distance_field_window_cells > kMaxWindowCells) {
    fail("distance_field_window_cells", distance_field_window_cells, "8..256");
  }
}

namespace {
// The 26-connected grid distance between two cells with no obstacle between them, in cells.
float OctileCells(const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
  static const float kEdge = static_cast<float>(std::sqrt(2.0) - 1.0);
  static const float kCorner = static_cast<float>(std::sqrt(3.0) - std::sqrt(2.0));
  int d[3] = {std::abs(a.x() - b.x()), std::abs(a.y() - b.y()), std::abs(a.z() - b.z())};
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  if (d[1] < d[2]) std::swap(d[1], d[2]);
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  return static_cast<float>(d[0]) + kEdge * static_cast<float>(d[1]) +
         kCorner * static_cast<float>(d[2]);
}
}  // namespace

GoalDistanceField::GoalDistanceField(int voxels_per_cell, int window_cells)
    : voxels_per_cell_(voxels_per_cell), window_cells_(window_cells) {
  if (voxels_per_cell < 1 || voxels_per_cell > kMaxVoxelsPerCell) {
    throw std::invalid_argument("GoalDistanceField: voxels_per_cell = " +
                                std::to_string(voxels_per_cell) + " is not in 1..8");
  }
  if (window_cells < kMinWindowCells || window_cells > kMaxWindowCells) {
    throw std::invalid_argument(
        "GoalDistanceField: window_cells = " + std::to_string(window_cells) + " is not in 8..256");
  }
  const std::size_t n = static_cast<std::size_t>(window_cells) * window_cells * window_cells;
  stamps_.assign(n, 0);
  distance_.resize(n);
  priority_.resize(n);
  heap_pos_.resize(n);
  state_.resize(n);
  heap_.resize(n);
}

bool GoalDistanceField::Reset(const perception::VoxelMap& map, const Eigen::Vector3d& start,
                              const Eigen::Vector3d& goal) {
  active_ = false;
  cells_settled_ = 0;
  heap_size_ = 0;
  map_ = &map;
  const auto in_box = [&map](const Eigen::Vector3d& p) {
    return p.allFinite() && (p.array() >= map.bounds().min.array()).all() &&
           (p.array() <= map.bounds().max.array()).all();
  };
  if (!in_box(start) || !in_box(goal)) return false;
  cell_m_ = voxels_per_cell_ * map.resolution_m();
  const Eigen::Vector3i map_cells = (map.dims().array() + voxels_per_cell_ - 1) / voxels_per_cell_;
  const Eigen::Vector3i start_cell = map.VoxelIndex(start) / voxels_per_cell_;
  const Eigen::Vector3i goal_cell = map.VoxelIndex(goal) / voxels_per_cell_;
  for (int axis = 0; axis < 3; ++axis) {
    dims_[axis] = std::min(window_cells_, map_cells[axis]);
    const int lo = std::min(start_cell[axis], goal_cell[axis]);
    const int hi = std::max(start_cell[axis], goal_cell[axis]);
    if (hi - lo >= dims_[axis]) return false;
    // Centred on the two cells, then moved inside the map.
    origin_[axis] = std::clamp((lo + hi + 1 - dims_[axis]) / 2, 0, map_cells[axis] - dims_[axis]);
    // Integer division truncates towards zero; the clamp keeps both cells inside anyway.
    origin_[axis] = std::clamp(origin_[axis], hi - dims_[axis] + 1, lo);
  }
  if (++stamp_ == 0) {
    std::fill(stamps_.begin(), stamps_.end(), 0u);
    stamp_ = 1;
  }
  start_cell_ = start_cell - origin_;
  goal_cell_ = goal_cell - origin_;
  const Eigen::Vector3i& goal_local = goal_cell_;
  const int goal_index = Local(goal_local);
  Touch(goal_index, goal_local);
  // The goal is free, so its cell is passable, whatever its other voxels.
  const auto g = static_cast<std::size_t>(goal_index);
  state_[g] = kOpen;
  distance_[g] = 0.0f;
  priority_[g] = OctileCells(goal_local, start_cell_);
  HeapPush(goal_index);
  active_ = true;
  return true;
}

void GoalDistanceField::Touch(int index, const Eigen::Vector3i& cell) {
  const auto i = static_cast<std::size_t>(index);
  if (stamps_[i] == stamp_) return;
  stamps_[i] = stamp_;
  const Eigen::Vector3i first = (cell + origin_) * voxels_per_cell_;
  bool passable = false;
  for (int k = 0; k < voxels_per_cell_ && !passable; ++k) {
    for (int j = 0; j < voxels_per_cell_ && !passable; ++j) {
      for (int v = 0; v < voxels_per_cell_; ++v) {
        if (!map_->IsOccupiedVoxel(first.x() + v, first.y() + j, first.z() + k)) {
          passable = true;
          break;
        }
      }
    }
  }
  state_[i] = passable ? kUnreached : kBlocked;
}

void GoalDistanceField::SettleUntil(int target, int budget) {
  static const float kStep[4] = {0.0f, 1.0f, static_cast<float>(std::sqrt(2.0)),
                                 static_cast<float>(std::sqrt(3.0))};
  for (int settled = 0;
       settled < budget && heap_size_ > 0 && state_[static_cast<std::size_t>(target)] != kSettled;
       ++settled) {
    const int index = HeapPop();
    const auto i = static_cast<std::size_t>(index);
    state_[i] = kSettled;
    ++cells_settled_;
    const int x = index % dims_.x();
    const int y = (index / dims_.x()) % dims_.y();
    const int z = index / (dims_.x() * dims_.y());
    const float d = distance_[i];
    for (int dz = -1; dz <= 1; ++dz) {
      const int nz = z + dz;
      if (nz < 0 || nz >= dims_.z()) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int ny = y + dy;
        if (ny < 0 || ny >= dims_.y()) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx;
          if (nx < 0 || nx >= dims_.x()) continue;
          const int axes = (dx != 0) + (dy != 0) + (dz != 0);
          if (axes == 0) continue;
          const Eigen::Vector3i cell(nx, ny, nz);
          const int n = Local(cell);
          Touch(n, cell);
          const auto ni = static_cast<std::size_t>(n);
          const std::uint8_t st = state_[ni];
          if (st == kBlocked || st == kSettled) continue;
          const float nd = d + kStep[axes];
          if (st == kOpen && nd >= distance_[ni]) continue;
          const float h = OctileCells(cell, start_cell_);
          distance_[ni] = nd;
          priority_[ni] = nd + h;
          if (st == kOpen) {
            HeapSiftUp(heap_pos_[ni]);
          } else {
            state_[ni] = kOpen;
            HeapPush(n);
          }
        }
      }
    }
  }
}

double GoalDistanceField::GridDistanceM(const Eigen::Vector3d& p) {
  if (!active_) return 0.0;
  for (int axis = 0; axis < 3; ++axis) {
    if (!(p[axis] >= map_->bounds().min[axis] && p[axis] <= map_->bounds().max[axis])) return 0.0;
  }
  const Eigen::Vector3i cell = map_->VoxelIndex(p) / voxels_per_cell_ - origin_;
  if ((cell.array() < 0).any() || (cell.array() >= dims_.array()).any()) return 0.0;
  const int index = Local(cell);
  Touch(index, cell);
  // The start's cell first, in full: its distance bounds those of the cells around it.
  SettleUntil(Local(start_cell_), std::numeric_limits<int>::max());
  SettleUntil(index, kSettleBudgetPerQuery);
  const auto i = static_cast<std::size_t>(index);
  if (state_[i] == kSettled) return cell_m_ * distance_[i];
  if (heap_size_ == 0) return 0.0;  // cut off from the goal inside the window
  // Not settled yet: D + h >= the smallest open priority (h is consistent), and D is at least
  // the distance without obstacles.
  const float f_min = priority_[static_cast<std::size_t>(heap_[0])];
  return cell_m_ * std::max(OctileCells(cell, goal_cell_), f_min - OctileCells(cell, start_cell_));
}

double GoalDistanceField::LowerBoundFromGridM(double grid_m, double cell_m) {
  return std::max(0.0, grid_m / kOctileOverEuclidean - std::sqrt(3.0) * cell_m);
}

void GoalDistanceField::HeapPush(int index) {
  heap_[static_cast<std::size_t>(heap_size_)] = index;
  ++heap_size_;
  HeapSiftUp(heap_size_ - 1);
}

int GoalDistanceField::HeapPop() {
  const int top = heap_[0];
  --heap_size_;
  if (heap_size_ > 0) {
    heap_[0] = heap_[static_cast<std::size_t>(heap_size_)];
    HeapSiftDown(0);
  }
  return top;
}

namespace {
// Heap order of the field: lower priority first, ties by lower index (deterministic).
bool FieldLess(const std::vector<float>& priority, const std::vector<float>& distance, int a,
               int b) {
  const auto ia = static_cast<std::size_t>(a);
  const auto ib = static_cast<std::size_t>(b);
  if (priority[ia] != priority[ib]) return priority[ia] < priority[ib];
  // Ties: the cell farther from the goal first (closer to the start), then the lower index.
  if (distance[ia] != distance[ib]) return distance[ia] > distance[ib];
  return a < b;
}
}  // namespace

void GoalDistanceField::HeapSiftUp(int pos) {
  const int index = heap_[static_cast<std::size_t>(pos)];
  while (pos > 0) {
    const int parent = (pos - 1) / 2;
    const int other = heap_[static_cast<std::size_t>(parent)];
    if (!FieldLess(priority_, distance_, index, other)) break;
    heap_[static_cast<std::size_t>(pos)] = other;
    heap_pos_[static_cast<std::size_t>(other)] = pos;
    pos = parent;
  }
  heap_[static_cast<std::size_t>(pos)] = index;
  heap_pos_[static_cast<std::size_t>(index)] = pos;
}

void GoalDistanceField::HeapSiftDown(int pos) {
  const int index = heap_[static_cast<std::size_t>(pos)];
  for (;;) {
    int child = 2 * pos + 1;
    if (child >= heap_size_) break;
    if (child + 1 < heap_size_ &&
        FieldLess(priority_, distance_, heap_[static_cast<std::size_t>(child + 1)],
                  heap_[static_cast<std::size_t>(child)])) {
      ++child;
    }
    const int other = heap_[static_cast<std::size_t>(child)];
    if (!FieldLess(priority_, distance_, other, index)) break;
    heap_[static_cast<std::size_t>(pos)] = other;
    heap_pos_[static_cast<std::size_t>(other)] = pos;
    pos = child;
  }
  heap_[static_cast<std::size_t>(pos)] = index;
  heap_pos_[static_cast<std::size_t>(index)] = pos;
}

const char* ToString(HybridAStarStatus status) {
  switch (status) {
    case HybridAStarStatus::kSuccess:
      return "success";
    case HybridAStarStatus::kNoPath:
      return "no_path";
    case HybridAStarStatus::kStartInCollision:
      return "start_in_collision";
    case HybridAStarStatus::kGoalInCollision:
      return "goal_in_collision";
    case HybridAStarStatus::kBudgetExhausted:
      return "budget_exhausted";
    case HybridAStarStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

Eigen::Vector3d PathSegment::Position(double s) const {
  return p0 + s * (v0 + s * (0.5 * a0 + s * (jerk / 6.0)));
}
Eigen::Vector3d PathSegment::Velocity(double s) const { return v0 + s * (a0 + 0.5 * s * jerk); }
Eigen::Vector3d PathSegment::Acceleration(double s) const { return a0 + s * jerk; }

PathState HybridAStarPath::Sample(double t_s) const {
  PathState state;
  if (states.empty()) return state;
  const double t = std::clamp(t_s, 0.0, Duration());
  if (segments.empty()) {
    state = states.front();
    state.t_s = t;
    return state;
  }
  // Pieces are few (tens); a binary search over their start times.
  const auto it = std::upper_bound(segments.begin(), segments.end(), t,
                                   [](double x, const PathSegment& s) { return x < s.t0_s; });
  const PathSegment& seg = it == segments.begin() ? segments.front() : *(it - 1);
  const double s = std::clamp(t - seg.t0_s, 0.0, seg.duration_s);
  state.t_s = t;
  state.p = seg.Position(s);
  state.v = seg.Velocity(s);
  return state;
}

void HybridAStarPath::SamplePositions(double dt_s, std::vector<Eigen::Vector3d>* out) const {
  if (out == nullptr || states.empty() || !(dt_s > 0.0)) return;
  out->clear();
  const double duration = Duration();
  const auto count = static_cast<long>(std::floor(duration / dt_s));
  for (long k = 0; k <= count; ++k) {
    const double t = static_cast<double>(k) * dt_s;
    if (t >= duration) break;
    out->push_back(Sample(t).p);
  }
  out->push_back(states.back().p);
}

HybridAStar::EffortPolynomial HybridAStar::OptimalInput(const Eigen::Vector3d& p0,
                                                        const Eigen::Vector3d& v0,
                                                        const Eigen::Vector3d& p1,
                                                        const Eigen::Vector3d& v1, double T_s) {
  const Eigen::Vector3d dp = p1 - p0 - v0 * T_s;
  const Eigen::Vector3d dv = v1 - v0;
  EffortPolynomial poly;
  poly.alpha = (6.0 * T_s * dv - 12.0 * dp) / (T_s * T_s * T_s);
  poly.beta = (6.0 * dp - 2.0 * T_s * dv) / (T_s * T_s);
  return poly;
}

double HybridAStar::EffortTimeCost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                   const Eigen::Vector3d& p1, const Eigen::Vector3d& v1, double rho,
                                   double T_s) {
  return CostAt(Coefficients(p0, v0, p1, v1), rho, T_s);
}

double HybridAStar::MinimumEffortTimeCost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                          const Eigen::Vector3d& p1, const Eigen::Vector3d& v1,
                                          double rho, double* T_opt_s) {
  const CostCoefficients k = Coefficients(p0, v0, p1, v1);
  if (k.A == 0.0 && k.C == 0.0) {
    // At the goal with v0 = v1 = 0: J*(T) = rho T, infimum 0 at T -> 0.
    if (T_opt_s != nullptr) *T_opt_s = 0.0;
    return 0.0;
  }
  // f(T) = rho T^4 - C T^2 + 2 B T - 3 A = T^4 dJ*/dT.
  const auto f = [&](double T) { return ((rho * T * T - k.C) * T + 2.0 * k.B) * T - 3.0 * k.A; };
  const auto df = [&](double T) { return (4.0 * rho * T * T - 2.0 * k.C) * T + 2.0 * k.B; };
  // f is monotone between 0, the positive roots of f' (a depressed cubic) and Fujiwara's
  // bound on the roots of T^4 - C/rho T^2 + 2B/rho T - 3A/rho, beyond which f > 0.
  double breaks[5];
  int num_breaks = 0;
  breaks[num_breaks++] = 0.0;
  const double bound = 2.0 * std::max({std::sqrt(k.C / rho), std::cbrt(2.0 * std::abs(k.B) / rho),
                                       std::sqrt(std::sqrt(1.5 * k.A / rho))});
  double crit[3];
  const int num_crit = DepressedCubicRoots(-k.C / (2.0 * rho), k.B / (2.0 * rho), crit);
  // Insertion sort of at most three values (std::sort trips a GCC 12 array-bounds warning).
  for (int i = 1; i < num_crit; ++i) {
    for (int j = i; j > 0 && crit[j] < crit[j - 1]; --j) std::swap(crit[j], crit[j - 1]);
  }
  for (int i = 0; i < num_crit; ++i) {
    if (crit[i] > 0.0 && crit[i] < bound) breaks[num_breaks++] = crit[i];
  }
  breaks[num_breaks++] = bound;

  double best_cost = std::numeric_limits<double>::infinity();
  double best_T = 0.0;
  const auto consider = [&](double T) {
    if (!(T > 0.0)) return;
    const double cost = CostAt(k, rho, T);
    if (cost < best_cost) {
      best_cost = cost;
      best_T = T;
    }
  };
  for (int i = 0; i + 1 < num_breaks; ++i) {
    const double lo = breaks[i];
    const double hi = breaks[i + 1];
    const double f_lo = f(lo);
    const double f_hi = f(hi);
    if (f_lo == 0.0) consider(lo);
    if (f_hi == 0.0) consider(hi);
    if ((f_lo < 0.0 && f_hi > 0.0) || (f_lo > 0.0 && f_hi < 0.0)) {
      // On the last interval f rises and is convex, so Newton from its right end converges
      // monotonically.
      const double x0 = i + 2 == num_breaks ? hi : 0.5 * (lo + hi);
      consider(BracketedRoot(f, df, lo, hi, x0));
    }
  }
  if (!std::isfinite(best_cost)) {
    // Unreachable for finite input with A + C > 0, since f(0) <= 0 < f(bound) brackets a
    // root; 0 is still a lower bound should rounding ever get here.
    best_cost = 0.0;
    best_T = 0.0;
  }
  if (T_opt_s != nullptr) *T_opt_s = best_T;
  return best_cost;
}

HybridAStar::HybridAStar(const HybridAStarConfig& config)
    : config_(config),
      field_(
          (config.Validate(), config.distance_field_voxels_per_cell),
          // Without the heuristic the field is never reset: the smallest window will do.
          config.obstacle_aware_heuristic ? config.distance_field_window_cells : kMinWindowCells) {
  inv_position_cell_ = 1.0 / config_.position_cell_m;
  inv_velocity_cell_ = 1.0 / config_.velocity_cell_mps;
  const int r = config_.accel_steps_per_side;
  const int n = 2 * r + 1;
  primitives_.reserve(static_cast<std::size_t>(n * n * n));
  for (int i = -r; i <= r; ++i) {
    for (int j = -r; j <= r; ++j) {
      for (int k = -r; k <= r; ++k) {
        Primitive prim;
        prim.u = config_.a_max_mps2 / r * Eigen::Vector3d(i, j, k);
        prim.cost = (prim.u.squaredNorm() + config_.rho) * config_.tau_s;
        primitives_.push_back(prim);
      }
    }
  }
  nodes_.resize(static_cast<std::size_t>(config_.max_nodes));
  heap_.resize(static_cast<std::size_t>(config_.max_nodes));
  std::size_t capacity = 16;
  while (capacity < 2 * static_cast<std::size_t>(config_.max_nodes)) capacity *= 2;
  table_.assign(capacity, HashEntry{0, -1, 0});
  table_mask_ = capacity - 1;
}

std::uint64_t HybridAStar::Key(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const {
  // p is inside the map box (checked before), so its offsets are >= 0 and truncation is floor.
  std::uint64_t key = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const int cell = static_cast<int>((p[axis] - map_->bounds().min[axis]) * inv_position_cell_);
    key = (key << 16) | static_cast<std::uint64_t>(std::clamp(cell, 0, kPositionIndexMax));
  }
  for (int axis = 0; axis < 3; ++axis) {
    const int cell =
        static_cast<int>(std::floor(v[axis] * inv_velocity_cell_)) + kVelocityIndexOffset;
    key = (key << 5) | static_cast<std::uint64_t>(std::clamp(cell, 0, kVelocityIndexMax));
  }
  return key;
}

namespace {
std::uint64_t Mix(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}
}  // namespace

int HybridAStar::Find(std::uint64_t key) const {
  for (std::uint64_t slot = Mix(key) & table_mask_;; slot = (slot + 1) & table_mask_) {
    const HashEntry& entry = table_[slot];
    if (entry.stamp != stamp_) return -1;
    if (entry.key == key) return entry.node;
  }
}

void HybridAStar::Insert(std::uint64_t key, int node) {
  for (std::uint64_t slot = Mix(key) & table_mask_;; slot = (slot + 1) & table_mask_) {
    HashEntry& entry = table_[slot];
    if (entry.stamp != stamp_) {
      entry = HashEntry{key, node, stamp_};
      return;
    }
  }
}

bool HybridAStar::HeapLess(int a, int b) const {
  const Node& na = nodes_[static_cast<std::size_t>(a)];
  const Node& nb = nodes_[static_cast<std::size_t>(b)];
  if (na.f != nb.f) return na.f < nb.f;
  return na.g > nb.g;  // ties: the deeper node first
}

void HybridAStar::HeapSiftUp(int pos) {
  const int node = heap_[static_cast<std::size_t>(pos)];
  while (pos > 0) {
    const int parent = (pos - 1) / 2;
    const int other = heap_[static_cast<std::size_t>(parent)];
    if (!HeapLess(node, other)) break;
    heap_[static_cast<std::size_t>(pos)] = other;
    nodes_[static_cast<std::size_t>(other)].heap_pos = pos;
    pos = parent;
  }
  heap_[static_cast<std::size_t>(pos)] = node;
  nodes_[static_cast<std::size_t>(node)].heap_pos = pos;
}

void HybridAStar::HeapSiftDown(int pos) {
  const int node = heap_[static_cast<std::size_t>(pos)];
  for (;;) {
    int child = 2 * pos + 1;
    if (child >= heap_size_) break;
    if (child + 1 < heap_size_ && HeapLess(heap_[static_cast<std::size_t>(child + 1)],
                                           heap_[static_cast<std::size_t>(child)])) {
      ++child;
    }
    const int other = heap_[static_cast<std::size_t>(child)];
    if (!HeapLess(other, node)) break;
    heap_[static_cast<std::size_t>(pos)] = other;
    nodes_[static_cast<std::size_t>(other)].heap_pos = pos;
    pos = child;
  }
  heap_[static_cast<std::size_t>(pos)] = node;
  nodes_[static_cast<std::size_t>(node)].heap_pos = pos;
}

void HybridAStar::HeapPush(int node) {
  heap_[static_cast<std::size_t>(heap_size_)] = node;
  ++heap_size_;
  HeapSiftUp(heap_size_ - 1);
}

int HybridAStar::HeapPop() {
  const int top = heap_[0];
  --heap_size_;
  if (heap_size_ > 0) {
    heap_[0] = heap_[static_cast<std::size_t>(heap_size_)];
    HeapSiftDown(0);
  }
  nodes_[static_cast<std::size_t>(top)].heap_pos = -1;
  return top;
}

bool HybridAStar::SegmentFeasible(const PathSegment& seg, bool check_accel) const {
  const double T = seg.duration_s;
  const double v_max = config_.v_max_mps * (1.0 + kLimitRelTol);
  const Eigen::Vector3d a_end = seg.Acceleration(T);
  if (check_accel) {
    const double a_max = config_.a_max_mps2 * (1.0 + kLimitRelTol);
    if (seg.a0.cwiseAbs().maxCoeff() > a_max || a_end.cwiseAbs().maxCoeff() > a_max) {
      return false;
    }
  }
  // Speed: the end, and the interior maxima of |v|^2 (roots of v . a, a cubic in s). The
  // start is the node's state, already checked (or the given start state).
  if (seg.Velocity(T).squaredNorm() > v_max * v_max) return false;
  const bool has_jerk = !seg.jerk.isZero(0.0);
  if (has_jerk) {
    double roots[3];
    const int count =
        CubicRoots(0.5 * seg.jerk.squaredNorm(), 1.5 * seg.a0.dot(seg.jerk),
                   seg.v0.dot(seg.jerk) + seg.a0.squaredNorm(), seg.v0.dot(seg.a0), roots);
    for (int i = 0; i < count; ++i) {
      if (roots[i] > 0.0 && roots[i] < T && seg.Velocity(roots[i]).squaredNorm() > v_max * v_max) {
        return false;
      }
    }
  }
  // Corridor: n^T p(s) at the end and at the roots of n^T v(s), a quadratic in s.
  for (const Halfspace& h : *corridor_) {
    if (h.SignedDistance(seg.Position(T)) > kCorridorTolM) return false;
    double roots[2];
    const int count = QuadraticRoots(0.5 * h.normal.dot(seg.jerk), h.normal.dot(seg.a0),
                                     h.normal.dot(seg.v0), roots);
    for (int i = 0; i < count; ++i) {
      if (roots[i] > 0.0 && roots[i] < T &&
          h.SignedDistance(seg.Position(roots[i])) > kCorridorTolM) {
        return false;
      }
    }
  }
  // Map: chords between samples close enough that the curve stays within
  // max_chord_deviation_m of them (|a| dt^2 / 8, |a| is largest at an end) and no chord
  // is longer than a voxel.
  const Eigen::Vector3d p_end = seg.Position(T);
  if (!map_->IsFree(p_end)) return false;
  const double a_norm = std::max(seg.a0.norm(), a_end.norm());
  const double speed_bound = std::max(seg.v0.norm(), config_.v_max_mps);
  const double samples_dev = T * std::sqrt(a_norm / (8.0 * config_.max_chord_deviation_m));
  const double samples_len = speed_bound * T / map_->resolution_m();
  const double samples = std::ceil(std::max({samples_dev, samples_len, 1.0}));
  if (!(samples <= kMaxChordSamples)) return false;
  const int n = static_cast<int>(samples);
  const double dt = T / n;
  Eigen::Vector3d prev = seg.p0;
  for (int k = 1; k <= n; ++k) {
    const Eigen::Vector3d cur = k == n ? p_end : seg.Position(k * dt);
    if (!map_->IsSegmentFree(prev, cur)) return false;
    prev = cur;
  }
  return true;
}

double HybridAStar::FieldHeuristic(const Eigen::Vector3d& v, double grid_m) const {
  const double length_m = grid_m - kGridSlackCells * field_.cell_m();
  if (length_m <= 0.0) return 0.0;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  return config_.distance_field_weight *
         MinimumEffortTimeCost(zero, Eigen::Vector3d(v.norm(), 0.0, 0.0),
                               Eigen::Vector3d(length_m, 0.0, 0.0), zero, config_.rho, nullptr);
}

bool HybridAStar::TryGoalShot(const Node& node, PathSegment* shot, double* shot_cost) const {
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  if (node.T_h_s < kMinShotTimeS) {
    if ((node.p - goal_p_).norm() > kAtGoalTolM || node.v.norm() > kAtGoalTolM) return false;
    *shot = PathSegment{};
    shot->p0 = node.p;
    shot->v0 = node.v;
    *shot_cost = 0.0;
    return true;
  }
  for (const double scale : kShotTimeScales) {
    const double T = scale * node.T_h_s;
    // The shot is at most v_max T long and a free path at least lower_m.
    if (config_.v_max_mps * T * (1.0 + kLimitRelTol) < node.lower_m) continue;
    const EffortPolynomial poly = OptimalInput(node.p, node.v, goal_p_, zero, T);
    PathSegment seg;
    seg.duration_s = T;
    seg.p0 = node.p;
    seg.v0 = node.v;
    seg.a0 = poly.beta;
    seg.jerk = poly.alpha;
    // A longer shot is gentler and, from a moving state, also takes another way: each
    // scale is tried whatever made the previous one fail.
    if (SegmentFeasible(seg, /*check_accel=*/true)) {
      *shot = seg;
      *shot_cost = EffortTimeCost(node.p, node.v, goal_p_, zero, config_.rho, T);
      return true;
    }
  }
  return false;
}

void HybridAStar::BuildPath(int last, const PathSegment& shot, HybridAStarResult* result) const {
  int length = 0;
  for (int n = last; n >= 0; n = nodes_[static_cast<std::size_t>(n)].parent) ++length;
  const bool has_shot = shot.duration_s > 0.0;
  const int num_segments = length - 1 + (has_shot ? 1 : 0);
  HybridAStarPath& path = result->path;
  path.segments.resize(static_cast<std::size_t>(num_segments));
  path.states.resize(static_cast<std::size_t>(num_segments + 1));
  int index = length - 1;
  for (int n = last; n >= 0; n = nodes_[static_cast<std::size_t>(n)].parent, --index) {
    const Node& node = nodes_[static_cast<std::size_t>(n)];
    PathState& state = path.states[static_cast<std::size_t>(index)];
    state.p = node.p;
    state.v = node.v;
    if (node.parent >= 0) {
      const Node& parent = nodes_[static_cast<std::size_t>(node.parent)];
      PathSegment& seg = path.segments[static_cast<std::size_t>(index - 1)];
      seg.duration_s = config_.tau_s;
      seg.p0 = parent.p;
      seg.v0 = parent.v;
      seg.a0 = primitives_[static_cast<std::size_t>(node.input)].u;
      seg.jerk.setZero();
    }
  }
  if (has_shot) {
    path.segments.back() = shot;
    PathState& end = path.states.back();
    end.p = goal_p_;
    end.v.setZero();
  }
  double t = 0.0;
  for (int i = 0; i < num_segments; ++i) {
    path.states[static_cast<std::size_t>(i)].t_s = t;
    path.segments[static_cast<std::size_t>(i)].t0_s = t;
    t += path.segments[static_cast<std::size_t>(i)].duration_s;
  }
  path.states.back().t_s = t;
}

HybridAStarStatus HybridAStar::Search(const perception::VoxelMap& map,
                                      const Eigen::Vector3d& start_p,
                                      const Eigen::Vector3d& start_v, const Eigen::Vector3d& goal_p,
                                      HybridAStarResult* result) {
  static const std::vector<Halfspace> kNoCorridor;
  return Search(map, start_p, start_v, goal_p, kNoCorridor, result);
}

HybridAStarStatus HybridAStar::Search(const perception::VoxelMap& map,
                                      const Eigen::Vector3d& start_p,
                                      const Eigen::Vector3d& start_v, const Eigen::Vector3d& goal_p,
                                      const std::vector<Halfspace>& corridor,
                                      HybridAStarResult* result) {
  if (result == nullptr) return HybridAStarStatus::kInvalidInput;
  result->path.Clear();
  result->cost_total = 0.0;
  result->heuristic_start = 0.0;
  result->nodes_expanded = 0;
  result->nodes_created = 0;
  result->goal_shots_tried = 0;
  result->field_cells_settled = 0;
  const auto finish = [result](HybridAStarStatus status) {
    result->status = status;
    return status;
  };

  if (!Finite(start_p) || !Finite(start_v) || !Finite(goal_p)) {
    return finish(HybridAStarStatus::kInvalidInput);
  }
  for (const Halfspace& h : corridor) {
    if (!Finite(h.normal) || !std::isfinite(h.offset)) {
      return finish(HybridAStarStatus::kInvalidInput);
    }
  }
  if ((map.bounds().Size() / config_.position_cell_m).maxCoeff() >= kPositionIndexMax) {
    return finish(HybridAStarStatus::kInvalidInput);
  }
  const auto in_corridor = [&corridor](const Eigen::Vector3d& p) {
    for (const Halfspace& h : corridor) {
      if (h.SignedDistance(p) > kCorridorTolM) return false;
    }
    return true;
  };
  if (!map.IsFree(start_p) || !in_corridor(start_p)) {
    return finish(HybridAStarStatus::kStartInCollision);
  }
  if (!map.IsFree(goal_p) || !in_corridor(goal_p)) {
    return finish(HybridAStarStatus::kGoalInCollision);
  }

  map_ = &map;
  corridor_ = &corridor;
  goal_p_ = goal_p;
  if (++stamp_ == 0) {
    for (HashEntry& entry : table_) entry.stamp = 0;
    stamp_ = 1;
  }
  num_nodes_ = 0;
  heap_size_ = 0;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const double w = config_.heuristic_weight;
  const double tau = config_.tau_s;
  const double v_max_sq = std::pow(config_.v_max_mps * (1.0 + kLimitRelTol), 2);
  const double shot_distance_sq = config_.goal_shot_distance_m * config_.goal_shot_distance_m;
  // The field is started only once a search has taken a few expansions: most end at once.
  bool use_field = false;

  {
    Node& start = nodes_[0];
    start.p = start_p;
    start.v = start_v;
    start.g = 0.0;
    const double h =
        MinimumEffortTimeCost(start_p, start_v, goal_p, zero, config_.rho, &start.T_h_s);
    result->heuristic_start = h;
    start.f = w * h;
    // Unknown until asked: a search the start's goal shot ends never builds the field.
    start.lower_m = 0.0;
    start.key = Key(start_p, start_v);
    start.parent = -1;
    start.input = -1;
    start.closed = false;
    num_nodes_ = 1;
    Insert(start.key, 0);
    HeapPush(0);
  }

  HybridAStarStatus status = HybridAStarStatus::kNoPath;
  PathSegment shot;
  while (heap_size_ > 0) {
    const int current = HeapPop();
    Node& node = nodes_[static_cast<std::size_t>(current)];
    node.closed = true;
    ++result->nodes_expanded;

    if ((node.p - goal_p).squaredNorm() <= shot_distance_sq) {
      ++result->goal_shots_tried;
      double shot_cost = 0.0;
      if (TryGoalShot(node, &shot, &shot_cost)) {
        result->cost_total = node.g + shot_cost;
        BuildPath(current, shot, result);
        status = HybridAStarStatus::kSuccess;
        break;
      }
    }

    if (!use_field && config_.obstacle_aware_heuristic &&
        result->nodes_expanded == config_.distance_field_after_expansions &&
        field_.Reset(map, start_p, goal_p)) {
      use_field = true;
      // Re-rank the open nodes by the new heuristic (it only grows: h is a maximum).
      for (int k = 0; k < heap_size_; ++k) {
        Node& open = nodes_[static_cast<std::size_t>(heap_[static_cast<std::size_t>(k)])];
        const double h_old = open.f - open.g;
        const double grid_m = field_.GridDistanceM(open.p);
        open.lower_m = GoalDistanceField::LowerBoundFromGridM(grid_m, field_.cell_m());
        open.f = open.g + std::max(h_old, w * FieldHeuristic(open.v, grid_m));
      }
      for (int k = heap_size_ / 2 - 1; k >= 0; --k) HeapSiftDown(k);
    }
    const Eigen::Vector3d p = node.p;
    const Eigen::Vector3d v = node.v;
    const double g = node.g;
    bool budget_spent = false;
    for (std::size_t i = 0; i < primitives_.size(); ++i) {
      const Primitive& prim = primitives_[i];
      const Eigen::Vector3d v1 = v + tau * prim.u;
      if (v1.squaredNorm() > v_max_sq) continue;
      const Eigen::Vector3d p1 = p + tau * (v + (0.5 * tau) * prim.u);
      if (!map.IsFree(p1)) continue;
      const std::uint64_t key = Key(p1, v1);
      const int existing = Find(key);
      const double g1 = g + prim.cost;
      if (existing >= 0) {
        const Node& other = nodes_[static_cast<std::size_t>(existing)];
        if (other.closed || g1 >= other.g) continue;
      } else if (num_nodes_ >= config_.max_nodes) {
        budget_spent = true;
        break;
      }
      PathSegment seg;
      seg.duration_s = tau;
      seg.p0 = p;
      seg.v0 = v;
      seg.a0 = prim.u;
      if (!SegmentFeasible(seg, /*check_accel=*/false)) continue;

      const int child_index = existing >= 0 ? existing : num_nodes_++;
      Node& child = nodes_[static_cast<std::size_t>(child_index)];
      child.p = p1;
      child.v = v1;
      child.g = g1;
      const double grid_m = use_field ? field_.GridDistanceM(p1) : 0.0;
      child.lower_m = GoalDistanceField::LowerBoundFromGridM(grid_m, field_.cell_m());
      child.f =
          g1 + w * std::max(MinimumEffortTimeCost(p1, v1, goal_p, zero, config_.rho, &child.T_h_s),
                            FieldHeuristic(v1, grid_m));
      child.parent = current;
      child.input = static_cast<int>(i);
      if (existing >= 0) {
        // g fell but h changed with the state, so f may have moved either way.
        HeapSiftUp(child.heap_pos);
        HeapSiftDown(child.heap_pos);
      } else {
        child.key = key;
        child.closed = false;
        Insert(key, child_index);
        HeapPush(child_index);
      }
    }
    if (budget_spent) {
      status = HybridAStarStatus::kBudgetExhausted;
      break;
    }
  }
  result->nodes_created = num_nodes_;
  result->field_cells_settled = use_field ? field_.cells_settled() : 0;
  map_ = nullptr;
  corridor_ = nullptr;
  return finish(status);
}

}  // namespace sprr::planner
