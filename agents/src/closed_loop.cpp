#include "sprr/agents/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace sprr::agents {
namespace {

using planner::AgentPosition;
using planner::Role;

// Minimum distance between any two of the first n positions.
double Separation(const std::vector<Eigen::Vector3d>& positions, std::size_t n) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      best = std::min(best, (positions[i] - positions[j]).norm());
  return best;
}

}  // namespace

StartConfig SampleStart(const perception::World& world, const perception::KdTree& map,
                        int num_pursuers, std::uint64_t seed, const StartSampling& sampling) {
  if (num_pursuers < 1) throw std::invalid_argument("SampleStart: need at least one pursuer");
  std::mt19937_64 rng(seed);
  const Box inner = world.bounds.Inflated(-sampling.min_clearance_m);
  if (!inner.Valid()) throw std::invalid_argument("SampleStart: Q is too small for the clearance");
  std::uniform_real_distribution<double> ux(inner.min.x(), inner.max.x());
  std::uniform_real_distribution<double> uy(inner.min.y(), inner.max.y());
  std::uniform_real_distribution<double> uz(inner.min.z(), inner.max.z());

  StartConfig start;
  std::vector<Eigen::Vector3d> placed;
  int attempts = 0;
  const int wanted = num_pursuers + 1;
  while (static_cast<int>(placed.size()) < wanted) {
    if (++attempts > sampling.max_attempts)
      throw std::runtime_error("SampleStart: no free start found for " + std::to_string(wanted) +
                               " drones after " + std::to_string(sampling.max_attempts) +
                               " draws (seed " + std::to_string(seed) + ")");
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    if (map.NearestDistance(p) < sampling.min_clearance_m || world.InsideObstacle(p)) continue;
    const bool is_evader = static_cast<int>(placed.size()) == num_pursuers;
    bool ok = true;
    for (std::size_t k = 0; k < placed.size() && ok; ++k) {
      const double gap = is_evader ? sampling.min_evader_gap_m : sampling.min_pursuer_gap_m;
      ok = (placed[k] - p).norm() >= gap;
    }
    if (ok) placed.push_back(p);
  }
  start.pursuers.assign(placed.begin(), placed.begin() + num_pursuers);
  start.evader = placed.back();
  return start;
}

PlanningMap::PlanningMap(const perception::PointCloud& points, const Box& world)
    : tree(points), route_voxels(points, world, 0.0) {}

TrialResult RunKinematicTrial(const PlanningMap& planning_map, const TrialConfig& config,
                              const StartConfig& start) {
  const perception::KdTree& map = planning_map.tree;
  const int n = static_cast<int>(start.pursuers.size());
  if (n != config.num_pursuers || n < 1)
    throw std::invalid_argument("RunKinematicTrial: start has " + std::to_string(n) +
                                " pursuers, config wants " + std::to_string(config.num_pursuers));
  if (!(config.dt_s > 0.0) || !(config.t_limit_s > 0.0) || !(config.v_max_mps > 0.0))
    throw std::invalid_argument("RunKinematicTrial: dt_s, t_limit_s and v_max_mps must be > 0");

  // Drones 0..n-1 are pursuers, drone n is the evader.
  std::vector<DroneLogic> drones;
  drones.reserve(static_cast<std::size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) {
    DroneConfig dc;
    dc.id = k;
    dc.role = k < n ? Role::kPursuer : Role::kEvader;
    dc.method = config.method;
    dc.policy = config.policy;
    dc.sprr.world = config.world;
    dc.sprr.r_safe_m = config.r_plan_m();
    dc.sprr.sensing_range_m = config.sensing_range_m;
    dc.evasion.v_max_mps = config.v_max_mps;
    drones.emplace_back(dc, &map, &planning_map.route_voxels);
  }

  std::vector<Eigen::Vector3d> pos(start.pursuers);
  pos.push_back(start.evader);
  std::vector<Eigen::Vector3d> next(pos.size());
  std::vector<AgentPosition> peers;
  peers.reserve(pos.size());

  TrialResult result;
  result.min_pursuer_separation_m = std::numeric_limits<double>::infinity();
  result.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  result.paths.assign(pos.size(), {});
  const int max_steps = static_cast<int>(std::ceil(config.t_limit_s / config.dt_s));
  const double step_m = config.v_max_mps * config.dt_s;

  auto measure = [&](double t, double evader_volume) {
    TrialSample s;
    s.t_s = t;
    s.capture_distance_m = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k)
      s.capture_distance_m =
          std::min(s.capture_distance_m, (pos[static_cast<std::size_t>(k)] - pos.back()).norm());
    s.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
    for (const auto& p : pos)
      s.min_obstacle_clearance_m = std::min(s.min_obstacle_clearance_m, map.NearestDistance(p));
    s.min_pursuer_separation_m = Separation(pos, static_cast<std::size_t>(n));
    s.evader_volume_m3 = evader_volume;
    result.min_pursuer_separation_m =
        std::min(result.min_pursuer_separation_m, s.min_pursuer_separation_m);
    result.min_obstacle_clearance_m =
        std::min(result.min_obstacle_clearance_m, s.min_obstacle_clearance_m);
    if (config.record_history) {
      result.history.push_back(s);
      for (std::size_t k = 0; k < pos.size(); ++k) result.paths[k].push_back(pos[k]);
    }
    return s.capture_distance_m;
  };

  double evader_volume = 0.0;
  double t = 0.0;
  if (measure(t, evader_volume) < config.r_capture_m) {
    result.captured = true;
    return result;
  }
  for (int step = 1; step <= max_steps; ++step) {
    for (std::size_t k = 0; k < drones.size(); ++k) {
      peers.clear();
      for (std::size_t j = 0; j < drones.size(); ++j) {
        if (j != k) peers.push_back({static_cast<int>(j), drones[j].config().role, pos[j]});
      }
      const Decision& d = drones[k].Decide(pos[k], peers);
      if (drones[k].config().role == Role::kEvader) evader_volume = d.evader_volume_m3;
      const planner::Region& region = drones[k].own_region();
      if (!region.usable()) {
        ++result.unusable_regions;
        next[k] = pos[k];
        continue;
      }
      const Eigen::Vector3d delta = d.goal.point - pos[k];
      const double dist = delta.norm();
      const Eigen::Vector3d wanted =
          dist > step_m ? Eigen::Vector3d(pos[k] + delta * (step_m / dist)) : d.goal.point;
      // Projection onto a convex set holding pos[k] never lengthens the step.
      next[k] = region.polytope.ClosestPoint(wanted);
    }
    pos.swap(next);
    t = step * config.dt_s;
    result.steps = step;
    if (measure(t, evader_volume) < config.r_capture_m) {
      result.captured = true;
      break;
    }
  }
  result.capture_time_s = t;
  return result;
}

}  // namespace sprr::agents
