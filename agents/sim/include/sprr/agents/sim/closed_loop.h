#pragma once
// In-process closed loop, lockstep and deterministic: the trial's drones are agents::Agent
// (core/agent.h), the very class each sprr_agent process runs, exchanging their messages over
// an in-memory board (memory_exchange.h) instead of DDS, through the same validator. Safety
// and capture are the core Judge's. Three fidelities (MissionConfig::ForFidelity):
//   kinematic   every drone is a single integrator at v_max (paper eq. 1). Each step every
//               drone decides from the same snapshot of positions, then moves toward its goal
//               by at most v_max dt and is projected onto its own region. A region is convex
//               and holds both ends of the step, so the whole segment between them is safe.
//   trajectory  drones publish their state every 20 ms and replan at replan_rate_hz
//               (staggered by id, as the processes do) a Hybrid-A* + MINCO trajectory inside
//               their region (local_planner.h), which they then follow exactly.
//   full        as trajectory, but the drone is the rigid-body model under the tracking
//               controller at 500 Hz, and it replans from its measured state when it has
//               drifted from its reference.
// Safety and capture are measured at every step along the continuous motion. A trial is a
// pure function of its map, config and start: the same inputs give the same trial, bit for
// bit, on any thread (no wall-clock budget enters a decision).

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/planning_map.h"
#include "sprr/agents/core/start.h"

namespace sprr::agents {

/// Fault injection: drone `drone`'s planner hangs from from_s to until_s (mission time): its
/// replans are skipped while it keeps flying its last trajectory (Agent::StallPlanner).
struct PlannerStall {
  int drone = 0;
  double from_s = 0.0;
  double until_s = 0.0;
};

/// What a trial records besides its verdict.
struct TrialOptions {
  bool record_history = true;  ///< TrialResult::history and paths, once per decision period
  /// Non-empty: every drone's replay record (core/replay.h), drone_<K>_replay.bin in this
  /// existing folder, as the drones' processes write it into their run folder.
  std::string replay_dir;
  std::vector<PlannerStall> planner_stalls;
};
/// TrialOptions without the history (a batch's trials).
inline TrialOptions WithoutHistory() {
  TrialOptions o;
  o.record_history = false;
  return o;
}

struct TrialSample {
  double t_s = 0.0;
  double capture_distance_m = 0.0;        ///< min over pursuers of the distance to the evader
  double min_obstacle_clearance_m = 0.0;  ///< min over drones of the distance to the map
  double min_pursuer_separation_m = 0.0;  ///< min over pursuer pairs
  double evader_volume_m3 = 0.0;          ///< the evader's SPRR volume
};

struct TrialResult {
  bool captured = false;
  double capture_time_s = 0.0;  ///< time of capture, or of the end of the trial
  int captured_by = -1;         ///< the pursuer within r_c at the capture, -1 if none
  double min_pursuer_separation_m = 0.0;
  double min_obstacle_clearance_m = 0.0;
  int steps = 0;
  int unusable_regions = 0;  ///< drone-decisions without a usable region (the drone holds)
  int failed_plans = 0;      ///< replans with no checked trajectory (the old one is kept)
  int braking_plans = 0;     ///< replans that could only brake
  int skipped_replans = 0;   ///< replans not made while a planner hung (planner_stalls)
  int vehicle_faults = 0;    ///< vehicle steps that reported a non-ok status
  std::uint64_t rejected_messages = 0;  ///< samples the drones' gates refused (intake.h)
  std::vector<double> plan_ms;  ///< per drone and replan: its whole cycle (decision + local plan)
  std::vector<TrialSample> history;                 ///< one per step, if recorded
  std::vector<std::vector<Eigen::Vector3d>> paths;  ///< per drone (pursuers, then evader)
};

/// Plays one trial of the mission (pursuers 0..n-1 at start.pursuers, the evader at
/// start.evader). Throws std::invalid_argument on an invalid mission or start.
TrialResult RunTrial(const PlanningMap& map, const MissionConfig& mission, const StartConfig& start,
                     const TrialOptions& options = {});

}  // namespace sprr::agents
