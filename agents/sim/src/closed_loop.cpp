#include "sprr/agents/sim/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "sprr/agents/core/agent.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/judge.h"
#include "sprr/agents/sim/memory_exchange.h"

namespace sprr::agents {
namespace {

// Safety and capture bookkeeping, shared by every fidelity: the core Judge's verdict at every
// step. Positions: pursuers, then evader. Obstacle clearance is the agents' own (each keeps its
// exact minimum, and measures its clearance now only when asked), so it is read only for kept
// samples and at the end.
class Recorder {
 public:
  Recorder(const MissionConfig& mission, const TrialOptions& options,
           const std::vector<std::unique_ptr<Agent>>& agents, TrialResult* result)
      : judge_(mission.num_pursuers, mission.r_capture_m, mission.r_safe_m),
        options_(options),
        agents_(agents),
        result_(result) {
    result_->min_pursuer_separation_m = std::numeric_limits<double>::infinity();
    result_->paths.assign(agents.size(), {});
  }

  /// Measures the positions at t; returns true on capture. A history sample is kept when
  /// `keep` (once per decision step) and at capture.
  bool Measure(double t, const std::vector<Eigen::Vector3d>& pos, double evader_volume, bool keep) {
    const Measurement m = judge_.Measure(pos);
    const bool captured = judge_.Captured(m);
    result_->min_pursuer_separation_m =
        std::min(result_->min_pursuer_separation_m, m.min_pursuer_separation_m);
    if (options_.record_history && (keep || captured)) {
      TrialSample s;
      s.t_s = t;
      s.capture_distance_m = m.capture_distance_m;
      s.min_pursuer_separation_m = m.min_pursuer_separation_m;
      s.evader_volume_m3 = evader_volume;
      s.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
      for (const auto& a : agents_)
        s.min_obstacle_clearance_m = std::min(s.min_obstacle_clearance_m, a->clearance_m());
      result_->history.push_back(s);
      for (std::size_t k = 0; k < pos.size(); ++k) result_->paths[k].push_back(pos[k]);
    }
    result_->capture_time_s = t;
    result_->captured = captured;
    result_->captured_by = captured ? m.closest_pursuer : -1;
    return captured;
  }

 private:
  Judge judge_;
  const TrialOptions& options_;
  const std::vector<std::unique_ptr<Agent>>& agents_;
  TrialResult* result_;
};

// Mission time zero of a simulated trial; any positive stamp would do.
constexpr std::int64_t kSimEpochNs = 1'000'000'000;

// The drones are Agents over one in-memory board, stepped in lockstep: every tick each
// publishes what is due, then each decides and moves. Nothing is discovered: every drone hears
// every other from the first tick, so they are not told the team's starts (Agent::ExpectTeam),
// which would bound them by planes for the instants their first states take to name each other.
TrialResult RunAgents(const PlanningMap& map, const MissionConfig& mission,
                      const StartConfig& start, const TrialOptions& options) {
  const auto count = static_cast<std::size_t>(mission.num_drones());
  MemoryBoard board(mission.num_drones());
  std::vector<std::unique_ptr<MemoryExchange>> exchanges;
  std::vector<std::unique_ptr<ReplayWriter>> replays;  // before the agents, which write to them
  std::vector<std::unique_ptr<Agent>> agents;
  std::vector<Eigen::Vector3d> pos(start.pursuers);
  pos.push_back(start.evader);
  for (std::size_t id = 0; id < count; ++id) {
    const int k = static_cast<int>(id);
    exchanges.push_back(
        std::make_unique<MemoryExchange>(&board, k, ValidationLimitsFor(mission, k)));
    agents.push_back(
        std::make_unique<Agent>(AgentConfigFor(mission, k, pos[id]), &map, exchanges.back().get()));
    if (!options.replay_dir.empty()) {
      replays.push_back(MakeReplayWriter(options.replay_dir, agents.back()->config()));
      agents.back()->SetReplay(replays.back().get());
    }
  }
  const AgentConfig& ac = agents.front()->config();
  const double dt_s = ac.control_dt_s;
  const auto ticks = static_cast<std::int64_t>(std::ceil(mission.t_limit_s / dt_s - 1e-9));
  // History once per decision period, as a user plots it.
  const int keep_every = ac.replan_every_ticks;

  TrialResult result;
  Recorder recorder(mission, options, agents, &result);
  bool captured = recorder.Measure(0.0, pos, 0.0, true);
  for (std::int64_t k = 0; k < ticks && !captured; ++k) {
    board.now_ns = StampNs(kSimEpochNs, static_cast<double>(k) * dt_s);
    if (!options.planner_stalls.empty()) {
      // A drone's planner hangs while one of its stalls covers this tick.
      const double t_s = static_cast<double>(k) * dt_s;
      for (std::size_t id = 0; id < count; ++id) {
        agents[id]->StallPlanner(std::any_of(
            options.planner_stalls.begin(), options.planner_stalls.end(),
            [&](const PlannerStall& s) {
              return static_cast<std::size_t>(s.drone) == id && t_s >= s.from_s && t_s < s.until_s;
            }));
      }
    }
    for (auto& a : agents) a->Publish(k, kSimEpochNs);
    for (auto& a : agents) a->Advance(k, kSimEpochNs);
    for (std::size_t id = 0; id < count; ++id) pos[id] = agents[id]->position();
    result.steps = static_cast<int>(k + 1);
    const double evader_volume = agents.back()->decision().evader_volume_m3;
    captured = recorder.Measure(static_cast<double>(k + 1) * dt_s, pos, evader_volume,
                                (k + 1) % keep_every == 0);
  }
  result.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  for (std::size_t id = 0; id < count; ++id) {
    const AgentStats& st = agents[id]->stats();
    result.min_obstacle_clearance_m =
        std::min(result.min_obstacle_clearance_m, st.min_obstacle_clearance_m);
    result.unusable_regions += st.unusable_regions;
    result.failed_plans += st.failed_plans;
    result.braking_plans += st.braking_plans;
    result.skipped_replans += st.skipped_replans;
    result.vehicle_faults += st.vehicle_faults;
    result.rejected_messages += exchanges[id]->Rejected().total();
    if (mission.fidelity != dynamics::Fidelity::kKinematic)
      for (const ReplanTiming& t : agents[id]->timing())
        result.plan_ms.push_back(t.replan_cycle_ms);
  }
  return result;
}

}  // namespace

TrialResult RunTrial(const PlanningMap& map, const MissionConfig& mission, const StartConfig& start,
                     const TrialOptions& options) {
  const int n = static_cast<int>(start.pursuers.size());
  if (n != mission.num_pursuers || n < 1)
    throw std::invalid_argument("RunTrial: start has " + std::to_string(n) +
                                " pursuers, the mission wants " +
                                std::to_string(mission.num_pursuers));
  if (!(mission.t_limit_s > 0.0) || !(mission.v_max_mps > 0.0) ||
      !(mission.control_rate_hz > 0.0) || !(mission.replan_rate_hz > 0.0) ||
      !(mission.state_rate_hz > 0.0) || mission.replan_rate_hz > mission.control_rate_hz ||
      mission.state_rate_hz > mission.control_rate_hz)
    throw std::invalid_argument(
        "RunTrial: t_limit_s, v_max_mps and the rates must be > 0, and the state and replan "
        "rates at most the control rate");
  return RunAgents(map, mission, start, options);
}

}  // namespace sprr::agents
