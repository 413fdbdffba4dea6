#include "sprr/planner/hybrid_astar.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <stdexcept>
#include <vector>

#include "sprr/perception/voxel_map.h"

// Counts heap allocations, so that a test can show that a warm Search() does not allocate.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace sprr::planner {
namespace {

using perception::PointCloud;
using perception::VoxelMap;

constexpr double kRSafeM = 0.3;
constexpr double kResolutionM = 0.1;
constexpr double kPi = 3.14159265358979323846;
constexpr double kSampleDtS = 1e-3;

// J*(T) of the paper's form: sum over axes of alpha^2 T^3 / 3 + alpha beta T^2 + beta^2 T.
double PaperCost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, const Eigen::Vector3d& p1,
                 const Eigen::Vector3d& v1, double rho, double T) {
  const HybridAStar::EffortPolynomial poly = HybridAStar::OptimalInput(p0, v0, p1, v1, T);
  double cost = rho * T;
  for (int axis = 0; axis < 3; ++axis) {
    const double a = poly.alpha[axis];
    const double b = poly.beta[axis];
    cost += a * a * T * T * T / 3.0 + a * b * T * T + b * b * T;
  }
  return cost;
}

// min over T of J*(T) by a log-spaced grid and golden-section refinement around its best cell.
double BruteForceMinimum(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                         const Eigen::Vector3d& p1, const Eigen::Vector3d& v1, double rho) {
  constexpr int kGrid = 20000;
  constexpr double kLogMin = -4.0;
  constexpr double kLogMax = 4.0;
  const auto J = [&](double T) { return HybridAStar::EffortTimeCost(p0, v0, p1, v1, rho, T); };
  const auto T_at = [&](int i) {
    return std::pow(10.0, kLogMin + (kLogMax - kLogMin) * i / kGrid);
  };
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= kGrid; ++i) {
    const double cost = J(T_at(i));
    if (cost < best_cost) {
      best_cost = cost;
      best = i;
    }
  }
  double lo = T_at(std::max(0, best - 1));
  double hi = T_at(std::min(kGrid, best + 1));
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int it = 0; it < 200; ++it) {
    const double a = hi - ratio * (hi - lo);
    const double b = lo + ratio * (hi - lo);
    if (J(a) < J(b)) {
      hi = b;
    } else {
      lo = a;
    }
  }
  return std::min(best_cost, J(0.5 * (lo + hi)));
}

// Cost of a path recomputed from its pieces: int ||u||^2 ds + rho T per piece, u = a0 + jerk s.
double PathCost(const HybridAStarPath& path, double rho) {
  double cost = 0.0;
  for (const PathSegment& seg : path.segments) {
    const double T = seg.duration_s;
    cost += seg.a0.squaredNorm() * T + seg.a0.dot(seg.jerk) * T * T +
            seg.jerk.squaredNorm() * T * T * T / 3.0 + rho * T;
  }
  return cost;
}

Eigen::Vector3d RandomIn(const Box& box, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  return box.min + box.Size().cwiseProduct(Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng)));
}

// Points on the faces of a box, every step_m.
PointCloud BoxSurface(const Box& box, double step_m) {
  PointCloud points;
  const Eigen::Vector3d size = box.Size();
  const Eigen::Vector3i n = (size / step_m).array().ceil().cast<int>();
  for (int i = 0; i <= n.x(); ++i) {
    for (int j = 0; j <= n.y(); ++j) {
      for (int k = 0; k <= n.z(); ++k) {
        if (i != 0 && i != n.x() && j != 0 && j != n.y() && k != 0 && k != n.z()) continue;
        const Eigen::Vector3d p =
            box.min + size.cwiseProduct(Eigen::Vector3d(i, j, k).cwiseQuotient(n.cast<double>()));
        points.push_back(p.cast<float>());
      }
    }
  }
  return points;
}

// Vertical cylinders of points (radius 0.2..0.5 m), floor to ceiling, at random centres.
PointCloud Pillars(const Box& world, int count, std::mt19937_64* rng) {
  PointCloud points;
  std::uniform_real_distribution<double> x(world.min.x() + 1.0, world.max.x() - 1.0);
  std::uniform_real_distribution<double> y(world.min.y() + 1.0, world.max.y() - 1.0);
  std::uniform_real_distribution<double> radius(0.2, 0.5);
  for (int n = 0; n < count; ++n) {
    const double cx = x(*rng);
    const double cy = y(*rng);
    const double r = radius(*rng);
    const int around = static_cast<int>(std::ceil(2.0 * kPi * r / kResolutionM));
    for (int a = 0; a < around; ++a) {
      const double angle = 2.0 * kPi * a / around;
      for (double z = world.min.z(); z <= world.max.z() + 1e-9; z += kResolutionM) {
        points.emplace_back(static_cast<float>(cx + r * std::cos(angle)),
                            static_cast<float>(cy + r * std::sin(angle)), static_cast<float>(z));
      }
    }
  }
  return points;
}

double Clearance(const PointCloud& points, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3f& o : points) best = std::min(best, (o.cast<double>() - p).norm());
  return best;
}

// The largest y the path reaches, sampled every kSampleDtS.
double MaxY(const HybridAStarResult& result) {
  std::vector<Eigen::Vector3d> samples;
  result.path.SamplePositions(kSampleDtS, &samples);
  double max_y = 0.0;
  for (const Eigen::Vector3d& p : samples) max_y = std::max(max_y, p.y());
  return max_y;
}

// Checks what a user of the front end relies on: the path starts at the start state, ends at
// the goal at rest, is continuous in p and v, keeps the speed and acceleration limits and, if
// points is given, keeps r_s - max_chord_deviation from every point along a 1 ms sampling.
void ExpectValidPath(const HybridAStarResult& result, const HybridAStarConfig& config,
                     const Eigen::Vector3d& start_p, const Eigen::Vector3d& start_v,
                     const Eigen::Vector3d& goal_p, const PointCloud* points) {
  const HybridAStarPath& path = result.path;
  ASSERT_FALSE(path.empty());
  ASSERT_EQ(path.states.size(), path.segments.size() + 1);
  EXPECT_LT((path.states.front().p - start_p).norm(), 1e-12);
  EXPECT_LT((path.states.front().v - start_v).norm(), 1e-12);
  EXPECT_LT((path.states.back().p - goal_p).norm(), 1e-12);
  EXPECT_LT(path.states.back().v.norm(), 1e-12);
  for (std::size_t i = 0; i < path.segments.size(); ++i) {
    const PathSegment& seg = path.segments[i];
    const PathState& next = path.states[i + 1];
    EXPECT_LT((seg.Position(seg.duration_s) - next.p).norm(), 1e-9) << "piece " << i;
    EXPECT_LT((seg.Velocity(seg.duration_s) - next.v).norm(), 1e-9) << "piece " << i;
    EXPECT_NEAR(seg.t0_s + seg.duration_s, next.t_s, 1e-12);
    for (double s = 0.0; s <= seg.duration_s; s += kSampleDtS) {
      EXPECT_LE(seg.Acceleration(s).cwiseAbs().maxCoeff(), config.a_max_mps2 * (1.0 + 1e-9));
      if (i > 0 || s > 0.0) {
        EXPECT_LE(seg.Velocity(s).norm(), config.v_max_mps * (1.0 + 1e-9));
      }
    }
  }
  EXPECT_NEAR(PathCost(path, config.rho), result.cost_total, 1e-9 * (1.0 + result.cost_total));
  if (points == nullptr) return;
  std::vector<Eigen::Vector3d> samples;
  path.SamplePositions(kSampleDtS, &samples);
  ASSERT_GE(samples.size(), 2u);
  EXPECT_LT((samples.front() - start_p).norm(), 1e-12);
  EXPECT_LT((samples.back() - goal_p).norm(), 1e-12);
  double min_clearance = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& p : samples)
    min_clearance = std::min(min_clearance, Clearance(*points, p));
  EXPECT_GE(min_clearance, kRSafeM - config.max_chord_deviation_m);
}

TEST(HybridAStarHeuristicTest, MatchesBruteForceMinimumOverT) {
  // GIVEN random start and goal states and time weights
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> pos(-5.0, 5.0);
  std::uniform_real_distribution<double> vel(-1.5, 1.5);
  std::uniform_real_distribution<double> log_rho(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d p0(pos(rng), pos(rng), pos(rng));
    const Eigen::Vector3d v0(vel(rng), vel(rng), vel(rng));
    const Eigen::Vector3d p1(pos(rng), pos(rng), pos(rng));
    const Eigen::Vector3d v1 =
        trial % 2 == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(vel(rng), vel(rng), vel(rng));
    const double rho = std::pow(10.0, log_rho(rng));
    // WHEN the heuristic solves the quartic
    double T_h = 0.0;
    const double h = HybridAStar::MinimumEffortTimeCost(p0, v0, p1, v1, rho, &T_h);
    // THEN J*(T_h) equals the brute-force minimum of J*(T) to 1e-6 relative
    const double brute = BruteForceMinimum(p0, v0, p1, v1, rho);
    EXPECT_NEAR(h, brute, 1e-6 * brute) << "trial " << trial;
    EXPECT_GT(T_h, 0.0);
    EXPECT_NEAR(HybridAStar::EffortTimeCost(p0, v0, p1, v1, rho, T_h), h, 1e-12 * h);
  }
}

TEST(HybridAStarHeuristicTest, ClosedFormIsThePontryaginSolution) {
  // GIVEN random boundary states and durations
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(-5.0, 5.0);
  std::uniform_real_distribution<double> vel(-1.5, 1.5);
  std::uniform_real_distribution<double> duration(0.2, 10.0);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3d p0(pos(rng), pos(rng), pos(rng));
    const Eigen::Vector3d v0(vel(rng), vel(rng), vel(rng));
    const Eigen::Vector3d p1(pos(rng), pos(rng), pos(rng));
    const Eigen::Vector3d v1(vel(rng), vel(rng), vel(rng));
    const double T = duration(rng);
    // WHEN the input u = alpha t + beta is integrated
    const HybridAStar::EffortPolynomial poly = HybridAStar::OptimalInput(p0, v0, p1, v1, T);
    const Eigen::Vector3d pT = p0 + v0 * T + poly.beta * T * T / 2.0 + poly.alpha * T * T * T / 6.0;
    const Eigen::Vector3d vT = v0 + poly.beta * T + poly.alpha * T * T / 2.0;
    // THEN it meets the boundary conditions and its cost is the closed form A/T^3 - B/T^2 + ...
    EXPECT_LT((pT - p1).norm(), 1e-9);
    EXPECT_LT((vT - v1).norm(), 1e-9);
    const double closed = HybridAStar::EffortTimeCost(p0, v0, p1, v1, 1.0, T);
    EXPECT_NEAR(PaperCost(p0, v0, p1, v1, 1.0, T), closed, 1e-9 * closed);
  }
}

TEST(HybridAStarHeuristicTest, AtTheGoalAtRestCostsNothing) {
  const Eigen::Vector3d p(1.0, 2.0, 3.0);
  double T_h = -1.0;
  EXPECT_EQ(HybridAStar::MinimumEffortTimeCost(p, Eigen::Vector3d::Zero(), p,
                                               Eigen::Vector3d::Zero(), 1.0, &T_h),
            0.0);
  EXPECT_EQ(T_h, 0.0);
  // At the goal but moving: J = rho T + C / T, minimum 2 sqrt(rho C) at T = sqrt(C / rho).
  const Eigen::Vector3d v(0.5, 0.0, 0.0);
  const double C = 4.0 * v.squaredNorm();
  EXPECT_NEAR(HybridAStar::MinimumEffortTimeCost(p, v, p, Eigen::Vector3d::Zero(), 2.0, &T_h),
              2.0 * std::sqrt(2.0 * C), 1e-12);
  EXPECT_NEAR(T_h, std::sqrt(C / 2.0), 1e-12);
}

TEST(HybridAStarTest, FindsAWayAroundAWall) {
  // GIVEN a floor-to-ceiling wall at x = 3.05 from y = 0 to y = 4.5 between start and goal
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  PointCloud points;
  for (double y = 0.0; y <= 4.5 + 1e-9; y += kResolutionM) {
    for (double z = 0.0; z <= 3.0 + 1e-9; z += kResolutionM) {
      points.emplace_back(3.05f, static_cast<float>(y), static_cast<float>(z));
    }
  }
  const VoxelMap map(points, world, kRSafeM, kResolutionM);
  const HybridAStarConfig config;
  HybridAStar astar(config);
  const Eigen::Vector3d start_p(1.5, 2.0, 1.5);
  const Eigen::Vector3d start_v(0.2, 0.0, 0.0);
  const Eigen::Vector3d goal_p(4.5, 2.0, 1.5);
  // WHEN searching
  HybridAStarResult result;
  const HybridAStarStatus status = astar.Search(map, start_p, start_v, goal_p, &result);
  // THEN a path is found that goes around the wall's end (y > 4.5) without touching it
  ASSERT_EQ(status, HybridAStarStatus::kSuccess) << ToString(status);
  EXPECT_EQ(result.status, status);
  ExpectValidPath(result, config, start_p, start_v, goal_p, &points);
  EXPECT_GT(MaxY(result), 4.5 + kRSafeM);
  EXPECT_GE(result.cost_total, result.heuristic_start);
}

// A floor-to-ceiling wall at x = 3.05 from y = 0 to y = wall_end_y in a 6 x 6 x 3 m box.
PointCloud WallPoints(double wall_end_y) {
  PointCloud points;
  for (double y = 0.0; y <= wall_end_y + 1e-9; y += kResolutionM) {
    for (double z = 0.0; z <= 3.0 + 1e-9; z += kResolutionM) {
      points.emplace_back(3.05f, static_cast<float>(y), static_cast<float>(z));
    }
  }
  return points;
}

// Length of a path from its 1 ms samples.
double PathLength(const HybridAStarPath& path) {
  std::vector<Eigen::Vector3d> samples;
  path.SamplePositions(kSampleDtS, &samples);
  double length = 0.0;
  for (std::size_t i = 1; i < samples.size(); ++i) length += (samples[i] - samples[i - 1]).norm();
  return length;
}

TEST(HybridAStarTest, GoalBehindAWallTakesFarFewerExpansionsWithTheObstacleAwareHeuristic) {
  // GIVEN a goal behind a wall that leaves a way round at y > 4.5 only
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const PointCloud points = WallPoints(4.5);
  const VoxelMap map(points, world, kRSafeM, kResolutionM);
  const Eigen::Vector3d start_p(1.5, 1.0, 1.5);
  const Eigen::Vector3d start_v(0.2, 0.0, 0.0);
  const Eigen::Vector3d goal_p(4.5, 1.0, 1.5);
  HybridAStarConfig blind;
  blind.obstacle_aware_heuristic = false;
  const HybridAStarConfig aware;
  HybridAStar blind_search(blind);
  HybridAStar aware_search(aware);
  HybridAStarResult blind_result;
  HybridAStarResult aware_result;
  // WHEN searching with the heuristic that ignores obstacles and with the obstacle-aware one
  ASSERT_EQ(blind_search.Search(map, start_p, start_v, goal_p, &blind_result),
            HybridAStarStatus::kSuccess);
  const HybridAStarStatus status =
      aware_search.Search(map, start_p, start_v, goal_p, &aware_result);
  // THEN the aware search succeeds with a valid, free path around the wall's end
  ASSERT_EQ(status, HybridAStarStatus::kSuccess) << ToString(status);
  ExpectValidPath(aware_result, aware, start_p, start_v, goal_p, &points);
  EXPECT_GT(MaxY(aware_result), 4.5 + kRSafeM);
  EXPECT_GT(aware_result.field_cells_settled, 0);
  EXPECT_EQ(blind_result.field_cells_settled, 0);
  // AND it expands at most a quarter of the nodes, for a path no more than 10 % costlier
  EXPECT_LE(4 * aware_result.nodes_expanded, blind_result.nodes_expanded)
      << aware_result.nodes_expanded << " against " << blind_result.nodes_expanded;
  EXPECT_LE(aware_result.cost_total, 1.1 * blind_result.cost_total);
}

TEST(HybridAStarTest, SearchIsDeterministicWithTheField) {
  // GIVEN the wall map and one searcher that also runs another search in between
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const VoxelMap map(WallPoints(4.5), world, kRSafeM, kResolutionM);
  HybridAStar astar(HybridAStarConfig{});
  const Eigen::Vector3d start_p(1.5, 1.0, 1.5);
  const Eigen::Vector3d start_v(0.2, 0.1, 0.0);
  const Eigen::Vector3d goal_p(4.5, 1.5, 1.2);
  HybridAStarResult first;
  HybridAStarResult other;
  HybridAStarResult second;
  // WHEN the same search runs twice, with a different one between them
  ASSERT_EQ(astar.Search(map, start_p, start_v, goal_p, &first), HybridAStarStatus::kSuccess);
  astar.Search(map, Eigen::Vector3d(4.5, 5.0, 2.0), Eigen::Vector3d::Zero(),
               Eigen::Vector3d(1.0, 1.0, 1.0), &other);
  ASSERT_EQ(astar.Search(map, start_p, start_v, goal_p, &second), HybridAStarStatus::kSuccess);
  // THEN both give the same path, bit for bit, and the same counts
  EXPECT_EQ(first.nodes_expanded, second.nodes_expanded);
  EXPECT_EQ(first.field_cells_settled, second.field_cells_settled);
  EXPECT_EQ(first.cost_total, second.cost_total);
  ASSERT_EQ(first.path.states.size(), second.path.states.size());
  for (std::size_t i = 0; i < first.path.states.size(); ++i) {
    EXPECT_EQ(first.path.states[i].p, second.path.states[i].p) << "state " << i;
    EXPECT_EQ(first.path.states[i].v, second.path.states[i].v) << "state " << i;
  }
}

TEST(GoalDistanceFieldTest, BoundsTheLengthOfFreePaths) {
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const Eigen::Vector3d goal_p(4.5, 1.0, 1.5);
  // GIVEN an empty map: THEN the bound never exceeds the straight line, and the grid
  // distance is the straight line to within the octile metric's 12.8 % and two cells
  {
    const VoxelMap map(PointCloud{}, world, kRSafeM, kResolutionM);
    GoalDistanceField field(3, 44);
    std::mt19937_64 rng(7);
    const Box inner{Eigen::Vector3d(0.1, 0.1, 0.1), Eigen::Vector3d(5.9, 5.9, 2.9)};
    ASSERT_TRUE(field.Reset(map, Eigen::Vector3d(1.0, 5.0, 1.0), goal_p));
    for (int trial = 0; trial < 200; ++trial) {
      const Eigen::Vector3d p = RandomIn(inner, &rng);
      const double straight = (p - goal_p).norm();
      EXPECT_LE(field.LowerBoundM(p), straight + 1e-9) << p.transpose();
      const double grid = field.GridDistanceM(p);
      EXPECT_GE(grid, straight - 2.0 * std::sqrt(3.0) * field.cell_m()) << p.transpose();
      EXPECT_LE(grid, 1.13 * straight + 2.0 * std::sqrt(3.0) * field.cell_m()) << p.transpose();
    }
  }
  // GIVEN the goal behind a wall: THEN the bound at the start sees the detour (longer than the
  // straight line) and stays below the length of the path the search finds
  const PointCloud points = WallPoints(4.5);
  const VoxelMap map(points, world, kRSafeM, kResolutionM);
  const Eigen::Vector3d start_p(1.5, 1.0, 1.5);
  GoalDistanceField field(3, 44);
  ASSERT_TRUE(field.Reset(map, start_p, goal_p));
  const double bound = field.LowerBoundM(start_p);
  EXPECT_GT(bound, 1.5 * (goal_p - start_p).norm());
  HybridAStar astar(HybridAStarConfig{});
  HybridAStarResult result;
  ASSERT_EQ(astar.Search(map, start_p, Eigen::Vector3d::Zero(), goal_p, &result),
            HybridAStarStatus::kSuccess);
  EXPECT_LE(bound, PathLength(result.path));
  // GIVEN start and goal farther apart than one window THEN the field knows nothing
  GoalDistanceField small(1, 8);
  EXPECT_FALSE(small.Reset(map, start_p, goal_p));
  EXPECT_EQ(small.LowerBoundM(start_p), 0.0);
}

TEST(HybridAStarTest, EnclosedGoalIsReportedNotCrashedOn) {
  // GIVEN a goal inside a closed box of points
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const Box cage{Eigen::Vector3d(3.5, 3.5, 0.5), Eigen::Vector3d(5.0, 5.0, 2.5)};
  const VoxelMap map(BoxSurface(cage, kResolutionM), world, kRSafeM, kResolutionM);
  const Eigen::Vector3d goal_p = cage.Center();
  ASSERT_TRUE(map.IsFree(goal_p));
  HybridAStarConfig config;
  config.max_nodes = 20000;
  HybridAStar astar(config);
  // WHEN searching from outside
  HybridAStarResult result;
  const HybridAStarStatus status =
      astar.Search(map, Eigen::Vector3d(1.0, 1.0, 1.5), Eigen::Vector3d::Zero(), goal_p, &result);
  // THEN the search ends with "no path" or "budget spent", and no path
  EXPECT_TRUE(status == HybridAStarStatus::kNoPath || status == HybridAStarStatus::kBudgetExhausted)
      << ToString(status);
  EXPECT_TRUE(result.path.empty());
  EXPECT_LE(result.nodes_created, config.max_nodes);
}

TEST(HybridAStarTest, SmallEnclosureExhaustsTheOpenSet) {
  // GIVEN a start inside a small closed box of points and the goal outside it
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const Box cage{Eigen::Vector3d(2.0, 2.0, 0.5), Eigen::Vector3d(3.2, 3.2, 1.7)};
  const VoxelMap map(BoxSurface(cage, kResolutionM), world, kRSafeM, kResolutionM);
  HybridAStar astar(HybridAStarConfig{});
  // WHEN searching out of it
  HybridAStarResult result;
  const HybridAStarStatus status = astar.Search(map, cage.Center(), Eigen::Vector3d::Zero(),
                                                Eigen::Vector3d(5.0, 5.0, 1.5), &result);
  // THEN the reachable (p, v) cells run out: no path
  EXPECT_EQ(status, HybridAStarStatus::kNoPath) << ToString(status);
  EXPECT_TRUE(result.path.empty());
}

TEST(HybridAStarTest, ReportsBadStartsAndGoals) {
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const PointCloud points{Eigen::Vector3f(2.0f, 2.0f, 1.5f)};
  const VoxelMap map(points, world, kRSafeM, kResolutionM);
  HybridAStar astar(HybridAStarConfig{});
  HybridAStarResult result;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const Eigen::Vector3d free_p(4.0, 4.0, 1.5);
  // GIVEN a start next to an obstacle point THEN kStartInCollision
  EXPECT_EQ(astar.Search(map, Eigen::Vector3d(2.1, 2.0, 1.5), zero, free_p, &result),
            HybridAStarStatus::kStartInCollision);
  EXPECT_EQ(result.status, HybridAStarStatus::kStartInCollision);
  // GIVEN a start outside the map box THEN kStartInCollision
  EXPECT_EQ(astar.Search(map, Eigen::Vector3d(-1.0, 2.0, 1.5), zero, free_p, &result),
            HybridAStarStatus::kStartInCollision);
  // GIVEN a goal on the obstacle or outside the box THEN kGoalInCollision
  EXPECT_EQ(astar.Search(map, free_p, zero, Eigen::Vector3d(2.0, 2.0, 1.6), &result),
            HybridAStarStatus::kGoalInCollision);
  EXPECT_EQ(astar.Search(map, free_p, zero, Eigen::Vector3d(2.0, 2.0, 7.0), &result),
            HybridAStarStatus::kGoalInCollision);
  // GIVEN non-finite input or no result THEN kInvalidInput
  const Eigen::Vector3d nan_v(std::nan(""), 0.0, 0.0);
  EXPECT_EQ(astar.Search(map, free_p, nan_v, Eigen::Vector3d(1.0, 1.0, 1.0), &result),
            HybridAStarStatus::kInvalidInput);
  EXPECT_EQ(astar.Search(map, free_p, zero, Eigen::Vector3d(1.0, 1.0, 1.0), nullptr),
            HybridAStarStatus::kInvalidInput);
  // GIVEN a start outside the corridor THEN kStartInCollision; a goal outside it: kGoalInCollision
  Halfspace below;
  below.normal = Eigen::Vector3d::UnitZ();
  below.offset = 1.0;
  EXPECT_EQ(astar.Search(map, free_p, zero, Eigen::Vector3d(1.0, 1.0, 0.5), {below}, &result),
            HybridAStarStatus::kStartInCollision);
  EXPECT_EQ(astar.Search(map, Eigen::Vector3d(1.0, 1.0, 0.5), zero, free_p, {below}, &result),
            HybridAStarStatus::kGoalInCollision);
}

TEST(HybridAStarTest, StartAtTheGoalIsAnEmptyDurationPath) {
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const VoxelMap map(PointCloud{}, world, kRSafeM, kResolutionM);
  HybridAStar astar(HybridAStarConfig{});
  HybridAStarResult result;
  const Eigen::Vector3d p(3.0, 3.0, 1.5);
  ASSERT_EQ(astar.Search(map, p, Eigen::Vector3d::Zero(), p, &result), HybridAStarStatus::kSuccess);
  EXPECT_EQ(result.path.states.size(), 1u);
  EXPECT_EQ(result.path.Duration(), 0.0);
  EXPECT_EQ(result.cost_total, 0.0);
}

TEST(HybridAStarTest, StaysInsideTheCorridor) {
  // GIVEN an empty map and a corridor (slanted slab) that excludes the straight line
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(6.0, 6.0, 3.0)};
  const VoxelMap map(PointCloud{}, world, kRSafeM, kResolutionM);
  Halfspace upper;
  upper.normal = Eigen::Vector3d(0.0, 0.0, 1.0);
  upper.offset = 2.0;
  Halfspace slant;
  slant.normal = Eigen::Vector3d(1.0, 0.0, -1.0).normalized();
  slant.offset = slant.normal.dot(Eigen::Vector3d(3.0, 3.0, 1.0));
  const std::vector<Halfspace> corridor{upper, slant};
  const HybridAStarConfig config;
  HybridAStar astar(config);
  const Eigen::Vector3d start_p(1.0, 3.0, 1.0);
  const Eigen::Vector3d goal_p(3.5, 3.0, 1.8);
  HybridAStarResult result;
  // WHEN searching with the corridor
  ASSERT_EQ(astar.Search(map, start_p, Eigen::Vector3d::Zero(), goal_p, corridor, &result),
            HybridAStarStatus::kSuccess);
  ExpectValidPath(result, config, start_p, Eigen::Vector3d::Zero(), goal_p, nullptr);
  // THEN every 1 ms sample stays inside every halfspace
  std::vector<Eigen::Vector3d> samples;
  result.path.SamplePositions(kSampleDtS, &samples);
  for (const Eigen::Vector3d& p : samples) {
    for (const Halfspace& h : corridor) ASSERT_LE(h.SignedDistance(p), 1e-9) << p.transpose();
  }
}

TEST(HybridAStarTest, CostNeverBelowTheHeuristicAndWarmSearchDoesNotAllocate) {
  // GIVEN a 12 x 12 x 3 m map with random pillars and random start and goal states
  std::mt19937_64 rng(99);
  const Box world{Eigen::Vector3d::Zero(), Eigen::Vector3d(12.0, 12.0, 3.0)};
  const PointCloud points = Pillars(world, 25, &rng);
  const VoxelMap map(points, world, kRSafeM, kResolutionM);
  HybridAStarConfig config;
  config.heuristic_weight = 1.0;
  HybridAStar astar(config);
  HybridAStarResult result;
  // Warm the result storage once with a long path; a fresh result does allocate (which also
  // shows that the allocation counter works).
  const long cold_before = g_allocations.load();
  ASSERT_EQ(astar.Search(map, Eigen::Vector3d(0.5, 0.5, 1.5), Eigen::Vector3d::Zero(),
                         Eigen::Vector3d(0.5, 11.5, 1.5), &result),
            HybridAStarStatus::kSuccess);
  EXPECT_GT(g_allocations.load() - cold_before, 0);
  const std::size_t warm_segments = result.path.segments.size();
  std::uniform_real_distribution<double> vel(-0.5, 0.5);
  const Box inner{Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(11.5, 11.5, 2.5)};
  int successes = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Vector3d start_p;
    Eigen::Vector3d goal_p;
    do {
      start_p = RandomIn(inner, &rng);
      goal_p = start_p + 4.0 * Eigen::Vector3d(vel(rng), vel(rng), 0.2 * vel(rng)).normalized();
    } while (!map.IsFree(start_p) || !map.IsFree(goal_p));
    const Eigen::Vector3d start_v(vel(rng), vel(rng), 0.0);
    // WHEN searching
    const long allocations_before = g_allocations.load();
    const HybridAStarStatus status = astar.Search(map, start_p, start_v, goal_p, &result);
    const long allocations = g_allocations.load() - allocations_before;
    if (status != HybridAStarStatus::kSuccess) continue;
    ++successes;
    // THEN the heuristic at the start never exceeds the found path's cost (admissibility),
    // the path is valid, and no heap allocation happened once the result was warm
    EXPECT_LE(result.heuristic_start, result.cost_total * (1.0 + 1e-12));
    ExpectValidPath(result, config, start_p, start_v, goal_p, nullptr);
    if (result.path.segments.size() <= warm_segments) {
      EXPECT_EQ(allocations, 0) << "trial " << trial;
    }
  }
  EXPECT_GE(successes, 15);
}

TEST(HybridAStarTest, ConfigValidationNamesTheBadField) {
  const auto expect_throw = [](auto mutate, const char* field) {
    HybridAStarConfig config;
    mutate(&config);
    try {
      HybridAStar astar(config);
      ADD_FAILURE() << "no throw for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_throw([](HybridAStarConfig* c) { c->a_max_mps2 = 0.0; }, "a_max_mps2");
  expect_throw([](HybridAStarConfig* c) { c->v_max_mps = -1.0; }, "v_max_mps");
  expect_throw([](HybridAStarConfig* c) { c->tau_s = std::nan(""); }, "tau_s");
  expect_throw([](HybridAStarConfig* c) { c->accel_steps_per_side = 0; }, "accel_steps_per_side");
  expect_throw([](HybridAStarConfig* c) { c->heuristic_weight = 0.5; }, "heuristic_weight");
  expect_throw([](HybridAStarConfig* c) { c->velocity_cell_mps = 0.01; }, "velocity_cell_mps");
  expect_throw([](HybridAStarConfig* c) { c->max_nodes = 0; }, "max_nodes");
  expect_throw([](HybridAStarConfig* c) { c->rho = 0.0; }, "rho");
  expect_throw([](HybridAStarConfig* c) { c->distance_field_weight = 0.9; },
               "distance_field_weight");
  expect_throw([](HybridAStarConfig* c) { c->distance_field_after_expansions = 0; },
               "distance_field_after_expansions");
  expect_throw([](HybridAStarConfig* c) { c->distance_field_voxels_per_cell = 9; },
               "distance_field_voxels_per_cell");
  expect_throw([](HybridAStarConfig* c) { c->distance_field_window_cells = 4; },
               "distance_field_window_cells");
}

}  // namespace
}  // namespace sprr::planner
