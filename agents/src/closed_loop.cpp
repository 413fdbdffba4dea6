#include "sprr/agents/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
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

// Safety and capture bookkeeping, shared by every fidelity. Positions: pursuers, then evader.
class Recorder {
 public:
  Recorder(const perception::KdTree& map, const TrialConfig& config, std::size_t drones,
           TrialResult* result)
      : map_(map), config_(config), n_(drones - 1), result_(result) {
    result_->min_pursuer_separation_m = std::numeric_limits<double>::infinity();
    result_->min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
    result_->paths.assign(drones, {});
  }

  /// Measures the positions at t; returns true on capture. A history sample is kept when
  /// `keep` (once per decision step) and at capture.
  bool Measure(double t, const std::vector<Eigen::Vector3d>& pos, double evader_volume, bool keep) {
    TrialSample s;
    s.t_s = t;
    s.capture_distance_m = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < n_; ++k)
      s.capture_distance_m = std::min(s.capture_distance_m, (pos[k] - pos.back()).norm());
    s.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
    for (const auto& p : pos)
      s.min_obstacle_clearance_m = std::min(s.min_obstacle_clearance_m, map_.NearestDistance(p));
    s.min_pursuer_separation_m = Separation(pos, n_);
    s.evader_volume_m3 = evader_volume;
    result_->min_pursuer_separation_m =
        std::min(result_->min_pursuer_separation_m, s.min_pursuer_separation_m);
    result_->min_obstacle_clearance_m =
        std::min(result_->min_obstacle_clearance_m, s.min_obstacle_clearance_m);
    const bool captured = s.capture_distance_m < config_.r_capture_m;
    if (config_.record_history && (keep || captured)) {
      result_->history.push_back(s);
      for (std::size_t k = 0; k < pos.size(); ++k) result_->paths[k].push_back(pos[k]);
    }
    result_->capture_time_s = t;
    result_->captured = captured;
    return captured;
  }

 private:
  const perception::KdTree& map_;
  const TrialConfig& config_;
  std::size_t n_;
  TrialResult* result_;
};

// Every drone decides from the same snapshot pos; returns the evader's region volume.
double DecideAll(std::vector<DroneLogic>* drones, const std::vector<Eigen::Vector3d>& pos,
                 std::vector<AgentPosition>* peers) {
  double evader_volume = 0.0;
  for (std::size_t k = 0; k < drones->size(); ++k) {
    peers->clear();
    for (std::size_t j = 0; j < drones->size(); ++j)
      if (j != k) peers->push_back({static_cast<int>(j), (*drones)[j].config().role, pos[j]});
    const Decision& d = (*drones)[k].Decide(pos[k], *peers);
    if ((*drones)[k].config().role == Role::kEvader) evader_volume = d.evader_volume_m3;
  }
  return evader_volume;
}

TrialResult RunKinematic(const PlanningMap& map, const TrialConfig& config,
                         const StartConfig& start) {
  std::vector<DroneLogic> drones = MakeDrones(map, config);
  std::vector<Eigen::Vector3d> pos(start.pursuers);
  pos.push_back(start.evader);
  std::vector<Eigen::Vector3d> next(pos.size());
  std::vector<AgentPosition> peers;
  peers.reserve(pos.size());

  TrialResult result;
  Recorder recorder(map.tree, config, pos.size(), &result);
  const int max_steps = static_cast<int>(std::ceil(config.t_limit_s / config.dt_s));
  const double step_m = config.v_max_mps * config.dt_s;
  if (recorder.Measure(0.0, pos, 0.0, true)) return result;
  for (int step = 1; step <= max_steps; ++step) {
    const double evader_volume = DecideAll(&drones, pos, &peers);
    for (std::size_t k = 0; k < drones.size(); ++k) {
      const planner::Region& region = drones[k].own_region();
      if (!region.usable()) {
        ++result.unusable_regions;
        next[k] = pos[k];
        continue;
      }
      const Eigen::Vector3d goal = drones[k].decision().goal.point;
      const Eigen::Vector3d delta = goal - pos[k];
      const double dist = delta.norm();
      const Eigen::Vector3d wanted =
          dist > step_m ? Eigen::Vector3d(pos[k] + delta * (step_m / dist)) : goal;
      // Projection onto a convex set holding pos[k] never lengthens the step.
      next[k] = region.polytope.ClosestPoint(wanted);
    }
    pos.swap(next);
    result.steps = step;
    if (recorder.Measure(step * config.dt_s, pos, evader_volume, true)) break;
  }
  return result;
}

TrialResult RunTracked(const PlanningMap& map, const TrialConfig& config,
                       const StartConfig& start) {
  using Clock = std::chrono::steady_clock;
  std::vector<DroneLogic> drones = MakeDrones(map, config);
  std::vector<Eigen::Vector3d> pos(start.pursuers);
  pos.push_back(start.evader);
  const std::size_t count = pos.size();

  const planner::LocalPlannerConfig local = LocalPlannerFor(config);
  std::vector<std::unique_ptr<planner::LocalPlanner>> planners;
  std::vector<std::unique_ptr<dynamics::Vehicle>> vehicles;
  std::vector<planner::Trajectory> flying(count);
  std::vector<double> flying_since(count, 0.0);
  for (std::size_t k = 0; k < count; ++k) {
    planners.push_back(std::make_unique<planner::LocalPlanner>(&map.route_voxels, local));
    vehicles.push_back(dynamics::MakeVehicle(config.fidelity, config.vehicle));
    dynamics::QuadrotorState s;
    s.p_world = pos[k];
    s.rotor_speed_radps.setConstant(config.vehicle.airframe.HoverRotorSpeed());
    vehicles[k]->Reset(s, 0.0);
  }
  // What drone k tracks at time t: its trajectory, or a hover where it started.
  const std::vector<Eigen::Vector3d> home(pos);
  const auto reference = [&](std::size_t k, double t) {
    if (flying[k].empty()) return dynamics::Reference::Hold(home[k], 0.0);
    const planner::TrajectoryState ts = flying[k].Evaluate(t - flying_since[k]);
    dynamics::Reference r;
    r.p_world = ts.p;
    r.v_world = ts.v;
    r.a_world = ts.a;
    r.j_world = ts.j;
    return r;
  };

  TrialResult result;
  Recorder recorder(map.tree, config, count, &result);
  std::vector<AgentPosition> peers;
  peers.reserve(count);
  double evader_volume = 0.0;
  if (recorder.Measure(0.0, pos, evader_volume, true)) return result;

  const int steps_per_replan =
      std::max(1, static_cast<int>(std::lround(config.replan_period_s / config.sim_dt_s)));
  const int max_steps = static_cast<int>(std::ceil(config.t_limit_s / config.sim_dt_s));
  for (int step = 0; step < max_steps; ++step) {
    const double t = step * config.sim_dt_s;
    if (step % steps_per_replan == 0) {
      evader_volume = DecideAll(&drones, pos, &peers);
      for (std::size_t k = 0; k < count; ++k) {
        const planner::Region& region = drones[k].own_region();
        if (!region.usable()) {
          ++result.unusable_regions;
          continue;  // keep flying the last checked trajectory: it ends at rest
        }
        // Replan from the reference being flown, so that the controller keeps a smooth (C2)
        // reference; from the measured state when tracking has drifted from it.
        const dynamics::Reference ref = reference(k, t);
        const bool on_track =
            !flying[k].empty() && (ref.p_world - pos[k]).norm() <= config.replan_from_measured_m;
        const Eigen::Vector3d start_p = on_track ? ref.p_world : pos[k];
        const Eigen::Vector3d start_v = on_track ? ref.v_world : vehicles[k]->state().v_world;
        const auto t0 = Clock::now();
        const planner::LocalPlan& plan = planners[k]->Plan(start_p, start_v, ref.a_world,
                                                           drones[k].decision().goal.point, region);
        const DecisionTiming& dt = drones[k].decision().timing;
        result.plan_ms.push_back(
            dt.own_region_ms + dt.evader_region_ms + dt.strategy_ms + dt.route_ms +
            std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (plan.status == planner::LocalPlanStatus::kFailed) {
          ++result.failed_plans;
          continue;
        }
        if (plan.status == planner::LocalPlanStatus::kBraking) ++result.braking_plans;
        flying[k] = plan.trajectory;
        flying_since[k] = t;
      }
    }
    for (std::size_t k = 0; k < count; ++k) {
      if (vehicles[k]->Step(reference(k, t), config.sim_dt_s) != dynamics::Status::kOk)
        ++result.vehicle_faults;
      pos[k] = vehicles[k]->state().p_world;
    }
    result.steps = step + 1;
    const bool keep = (step + 1) % steps_per_replan == 0;
    if (recorder.Measure(t + config.sim_dt_s, pos, evader_volume, keep)) break;
  }
  return result;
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

DroneConfig DroneConfigFor(const TrialConfig& config, int id) {
  DroneConfig dc;
  dc.id = id;
  dc.role = id < config.num_pursuers ? Role::kPursuer : Role::kEvader;
  dc.method = config.method;
  dc.policy = config.policy;
  dc.sprr.world = config.world;
  dc.sprr.r_safe_m = config.r_plan_m();
  dc.sprr.sensing_range_m = config.sensing_range_m;
  // Tracked drones may sit a little outside their new region: half the margin is theirs.
  if (config.fidelity != dynamics::Fidelity::kKinematic)
    dc.sprr.outside_tolerance_m = 0.5 * config.planning_margin_m;
  dc.evasion.v_max_mps = config.v_max_mps;
  dc.goal_lookahead_m = config.goal_lookahead_m;
  return dc;
}

std::vector<DroneLogic> MakeDrones(const PlanningMap& map, const TrialConfig& config) {
  const int n = config.num_pursuers;
  std::vector<DroneLogic> drones;
  drones.reserve(static_cast<std::size_t>(n) + 1);
  for (int k = 0; k <= n; ++k)
    drones.emplace_back(DroneConfigFor(config, k), &map.tree, &map.route_voxels);
  return drones;
}

planner::LocalPlannerConfig LocalPlannerFor(const TrialConfig& config) {
  planner::LocalPlannerConfig local = config.local;
  local.back_end.v_max_mps = config.v_max_mps;
  local.front_end.v_max_mps = config.v_max_mps;
  return local;
}

TrialConfig TrialConfig::ForFidelity(dynamics::Fidelity fidelity) {
  TrialConfig c;
  c.fidelity = fidelity;
  switch (fidelity) {
    case dynamics::Fidelity::kKinematic:
      c.planning_margin_m = 0.01;  // rounding only
      break;
    case dynamics::Fidelity::kTrajectory:
      c.planning_margin_m = 0.03;  // > the 1 cm residual a checked trajectory may have
      c.goal_lookahead_m = 2.0;    // two seconds at v_max along eq. 13
      break;
    case dynamics::Fidelity::kFull:
      c.planning_margin_m = 0.06;  // plus tracking error, a few centimetres at 1 m/s
      c.goal_lookahead_m = 2.0;
      c.sim_dt_s = 0.002;  // one controller tick per step, fresh reference each tick
      break;
  }
  return c;
}

TrialResult RunTrial(const PlanningMap& planning_map, const TrialConfig& config,
                     const StartConfig& start) {
  const int n = static_cast<int>(start.pursuers.size());
  if (n != config.num_pursuers || n < 1)
    throw std::invalid_argument("RunTrial: start has " + std::to_string(n) +
                                " pursuers, config wants " + std::to_string(config.num_pursuers));
  if (!(config.dt_s > 0.0) || !(config.t_limit_s > 0.0) || !(config.v_max_mps > 0.0) ||
      !(config.replan_period_s > 0.0) || !(config.sim_dt_s > 0.0) ||
      config.sim_dt_s > config.replan_period_s)
    throw std::invalid_argument(
        "RunTrial: dt_s, t_limit_s, v_max_mps, replan_period_s and sim_dt_s must be > 0, and "
        "sim_dt_s <= replan_period_s");
  if (config.fidelity == dynamics::Fidelity::kKinematic)
    return RunKinematic(planning_map, config, start);
  return RunTracked(planning_map, config, start);
}

}  // namespace sprr::agents
