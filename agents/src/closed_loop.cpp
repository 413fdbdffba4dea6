#include "sprr/agents/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "sprr/agents/agent.h"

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
// Obstacle clearance is the agents' own (each keeps its exact minimum, and measures its
// clearance now only when asked), so it is read only for kept samples and at the end.
class Recorder {
 public:
  Recorder(const TrialConfig& config, const std::vector<std::unique_ptr<Agent>>& agents,
           TrialResult* result)
      : config_(config), agents_(agents), n_(agents.size() - 1), result_(result) {
    result_->min_pursuer_separation_m = std::numeric_limits<double>::infinity();
    result_->paths.assign(agents.size(), {});
  }

  /// Measures the positions at t; returns true on capture. A history sample is kept when
  /// `keep` (once per decision step) and at capture.
  bool Measure(double t, const std::vector<Eigen::Vector3d>& pos, double evader_volume, bool keep) {
    TrialSample s;
    s.t_s = t;
    s.capture_distance_m = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < n_; ++k)
      s.capture_distance_m = std::min(s.capture_distance_m, (pos[k] - pos.back()).norm());
    const bool captured = s.capture_distance_m < config_.r_capture_m;
    s.min_pursuer_separation_m = Separation(pos, n_);
    s.evader_volume_m3 = evader_volume;
    result_->min_pursuer_separation_m =
        std::min(result_->min_pursuer_separation_m, s.min_pursuer_separation_m);
    if (config_.record_history && (keep || captured)) {
      s.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
      for (const auto& a : agents_)
        s.min_obstacle_clearance_m = std::min(s.min_obstacle_clearance_m, a->clearance_m());
      result_->history.push_back(s);
      for (std::size_t k = 0; k < pos.size(); ++k) result_->paths[k].push_back(pos[k]);
    }
    result_->capture_time_s = t;
    result_->captured = captured;
    return captured;
  }

 private:
  const TrialConfig& config_;
  const std::vector<std::unique_ptr<Agent>>& agents_;
  std::size_t n_;
  TrialResult* result_;
};

// Mission time zero of a simulated trial; any positive stamp would do.
constexpr std::int64_t kSimEpochNs = 1'000'000'000;

// The drones are Agents over one in-memory board, stepped in lockstep: every tick each
// publishes what is due, then each decides and moves.
TrialResult RunAgents(const PlanningMap& map, const TrialConfig& config, const StartConfig& start) {
  const int n = config.num_pursuers;
  const auto count = static_cast<std::size_t>(n) + 1;
  MemoryBoard board(n + 1);
  std::vector<std::unique_ptr<MemoryExchange>> exchanges;
  std::vector<std::unique_ptr<Agent>> agents;
  std::vector<Eigen::Vector3d> pos(start.pursuers);
  pos.push_back(start.evader);
  for (std::size_t id = 0; id < count; ++id) {
    exchanges.push_back(std::make_unique<MemoryExchange>(&board, static_cast<int>(id)));
    agents.push_back(std::make_unique<Agent>(AgentConfigFor(config, static_cast<int>(id), pos[id]),
                                             &map, exchanges.back().get()));
  }
  const AgentConfig& ac = agents.front()->config();
  const double dt_s = ac.control_dt_s;
  const auto ticks = static_cast<std::int64_t>(std::ceil(config.t_limit_s / dt_s - 1e-9));
  // History once per decision period, as a user plots it.
  const int keep_every = ac.replan_every_ticks;

  TrialResult result;
  Recorder recorder(config, agents, &result);
  bool captured = recorder.Measure(0.0, pos, 0.0, true);
  for (std::int64_t k = 0; k < ticks && !captured; ++k) {
    for (auto& a : agents) a->Publish(k, kSimEpochNs);
    for (auto& a : agents) a->Advance(k, kSimEpochNs);
    for (std::size_t id = 0; id < count; ++id) pos[id] = agents[id]->position();
    result.steps = static_cast<int>(k + 1);
    const double evader_volume = agents.back()->decision().evader_volume_m3;
    captured = recorder.Measure(static_cast<double>(k + 1) * dt_s, pos, evader_volume,
                                (k + 1) % keep_every == 0);
  }
  result.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  for (const auto& a : agents) {
    const AgentStats& st = a->stats();
    result.min_obstacle_clearance_m =
        std::min(result.min_obstacle_clearance_m, st.min_obstacle_clearance_m);
    result.unusable_regions += st.unusable_regions;
    result.failed_plans += st.failed_plans;
    result.braking_plans += st.braking_plans;
    result.vehicle_faults += st.vehicle_faults;
    if (config.fidelity != dynamics::Fidelity::kKinematic)
      for (const ReplanTiming& t : a->timing()) result.plan_ms.push_back(t.replan_cycle_ms);
  }
  return result;
}

}  // namespace

StartConfig SampleStart(const perception::World& world, const perception::KdTree& map,
                        int num_pursuers, std::uint64_t seed, const StartSampling& sampling) {
  if (num_pursuers < 1) throw std::invalid_argument("SampleStart: need at least one pursuer");
  std::mt19937_64 rng(seed);
  const Box inner = world.bounds.Inflated(-sampling.min_clearance_m);
  if (!inner.Valid()) {
    std::ostringstream out;
    out << "no start exists: Q (" << world.bounds.Size().transpose()
        << ") m is too small for drones " << sampling.min_clearance_m
        << " m from each of its walls";
    throw std::invalid_argument(out.str());
  }
  std::uniform_real_distribution<double> ux(inner.min.x(), inner.max.x());
  std::uniform_real_distribution<double> uy(inner.min.y(), inner.max.y());
  std::uniform_real_distribution<double> uz(inner.min.z(), inner.max.z());

  StartConfig start;
  std::vector<Eigen::Vector3d> placed;
  int attempts = 0;
  const int wanted = num_pursuers + 1;
  while (static_cast<int>(placed.size()) < wanted) {
    if (++attempts > sampling.max_attempts) {
      std::ostringstream out;
      out << "no start found for " << wanted << " drones: " << placed.size()
          << " placed after " << sampling.max_attempts << " draws (seed " << seed << ") with "
          << sampling.min_clearance_m << " m from the map and Q's walls, pursuers "
          << sampling.min_pursuer_gap_m << " m apart, the evader " << sampling.min_evader_gap_m
          << " m from every pursuer; fewer pursuers, smaller radii or explicit start.positions "
             "may fit";
      throw std::runtime_error(out.str());
    }
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    if (map.NearestDistance(p) < sampling.min_clearance_m || world.InsideObstacle(p)) continue;
    if (sampling.free_space != nullptr && !sampling.free_space->InMain(p)) continue;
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
  dc.plan_past_evader = config.plan_past_evader;
  // The endgame is for rings that cannot close; where they close alone (the kinematic planning
  // radius) holding back would only open the ring (a GP evader then escaped).
  dc.pursuit = planner::EndgameParams(config.r_plan_m(), config.r_capture_m, dc.pursuit);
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
      break;
    case dynamics::Fidelity::kFull:
      c.planning_margin_m = 0.06;  // plus tracking error, a few centimetres at 1 m/s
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
  return RunAgents(planning_map, config, start);
}

}  // namespace sprr::agents
