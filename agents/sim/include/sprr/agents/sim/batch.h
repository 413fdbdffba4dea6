#pragma once
// sprr_sim's work: many seeded trials of one mission in one process, in parallel, written as
// trials.csv (one row per trial), history/<method>_<policy>_<N>p_<trial>.csv (10 Hz) and
// sim.json. Every (method, policy) pair of a team size plays trials 0..T-1 from start seed
// seed0 + trial, so all pairs meet the same starts; a trial's outcome does not depend on the
// thread that plays it.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/planning_map.h"
#include "sprr/agents/core/start.h"
#include "sprr/agents/sim/closed_loop.h"
#include "sprr/perception/world.h"

namespace sprr::agents {

struct Batch {
  /// The mission every trial flies, but for the team size, method and policy of its group.
  MissionConfig mission;
  std::vector<planner::PursuerMethod> methods;
  std::vector<planner::EvaderPolicy> policies;
  std::vector<int> pursuers;  ///< team sizes, each its own group of trials
  int trials = 10;
  std::uint64_t seed0 = 1;
  /// Every trial starts here instead of at a sampled start (a scenario's start.positions).
  std::vector<Eigen::Vector3d> fixed_start;
  StartSampling sampling;  ///< how sampled starts are drawn (free_space: set by RunBatch)
  bool starts_in_main_free_space = false;  ///< a map file: no start inside a closed obstacle
  std::string map_name;                    ///< for sim.json
  int threads = 0;                         ///< 0: one per core
  std::string out;
  bool quiet = false;
  /// >= 0: this trial of every group is also recorded as a run folder a replay opens,
  /// out/replay/<method>_<policy>_<N>p_<trial>/ (RunBatch's comment).
  int record_trial = -1;
  /// Fault injection in every trial: these drones' planners hang (--stall-planner).
  std::vector<PlannerStall> planner_stalls;
};

/// sprr_sim's command line as given; empty lists and unset optionals take the defaults of the
/// scenario, or without one sprr_sim's own (kinematic, sprr vs mcp, 4 pursuers, seed 1).
struct SimArgs {
  std::string scenario;  ///< a scenario file: its map, team, radii, rates and start seed
  std::string fidelity;  ///< default: full with a scenario, kinematic without
  std::vector<std::string> methods, policies;
  std::vector<int> pursuers;
  std::optional<int> trials;
  std::optional<std::uint64_t> seed0;
  std::string map_pcd;
  std::uint64_t map_seed = 1;
  perception::WorldConfig map_config;  ///< the generated map's obstacle counts
  int threads = 0;
  std::optional<double> t_limit_s;
  std::string out;
  bool quiet = false;
  std::optional<int> record_trial;          ///< --record TRIAL
  std::vector<std::string> planner_stalls;  ///< --stall-planner ID:FROM:UNTIL, as given
};

/// A batch and its map from the command line. Throws InputError (config/cli.h) naming the
/// option for a bad name or a clash (--map with --scenario), ScenarioError for a bad scenario.
struct BatchPlan {
  Batch batch;
  perception::World world;
};
BatchPlan PlanBatch(const SimArgs& args);
/// One --stall-planner value, ID:FROM:UNTIL, for a team of num_drones (evader included).
/// Throws InputError naming the option and what is wrong.
PlannerStall ParsePlannerStall(const std::string& text, int num_drones);

/// Plays the batch on world and writes its files into batch.out. A recorded trial's folder
/// holds what a drone process run's folder holds for a replay: drone_<K>_replay.bin per drone,
/// referee.json (the trial's verdict), referee.csv (its 10 Hz series) and map_points.csv. Returns
/// the number of trials that could not be played (each reported on stderr); throws
/// std::runtime_error when a start cannot be drawn or the output cannot be written.
int RunBatch(const Batch& batch, const perception::World& world);

}  // namespace sprr::agents
