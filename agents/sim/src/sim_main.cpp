// sprr_sim: many seeded trials in one process, lockstep and deterministic, with the agent,
// planner and dynamics code the per-drone processes fly (agents/sim/batch.h).

#include <cstdio>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/config/scenario.h"
#include "sprr/agents/sim/batch.h"

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  agents::SimArgs a;
  int trials = 10;
  std::uint64_t seed0 = 1;
  double t_limit_s = 120.0;
  CLI::App app{
      "sprr_sim: plays seeded capture trials in lockstep, in parallel, with the same agent, "
      "planner and dynamics code as the per-drone processes. Writes OUT/trials.csv, "
      "OUT/history/<method>_<policy>_<pursuers>p_<trial>.csv (10 Hz) and OUT/sim.json.\n"
      "With --scenario, trials fly that scenario (its map, team, method, policy, radii and, at "
      "full fidelity, its rates; trial i starts from start.seed + i, or every trial from "
      "start.positions); the options below override it.\nExit codes: 0 ok, 1 a trial failed "
      "to run, 2 bad arguments."};
  app.add_option("--scenario", a.scenario, "a scenario YAML file (deploy/scenarios/*.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--fidelity", a.fidelity,
                 "kinematic, trajectory or full (default: full with --scenario, else kinematic)");
  app.add_option("--method", a.methods, "pursuer methods: sprr, bvc_g, b_ecbvc (default sprr)")
      ->delimiter(',');
  app.add_option("--policy", a.policies,
                 "evader policies: gp, mcp, pfp, lookahead, cover (default mcp)")
      ->delimiter(',');
  app.add_option("--trials", trials, "trials per (method, policy)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--seed0", seed0, "start seed of trial 0 (trial i: seed0 + i)")
      ->check(agents::PlainUnsigned())
      ->capture_default_str();
  app.add_option("--pursuers", a.pursuers,
                 "pursuers per trial; a list (4,8,12,16) plays every team size (default 4)")
      ->delimiter(',')
      ->check(CLI::Range(1, agents::kMaxPursuers));
  app.add_option("--map", a.map_pcd, "a PCD map file inside the default Q (else a generated map)")
      ->check(CLI::ExistingFile);
  app.add_option("--map-seed", a.map_seed, "seed of the generated map")
      ->check(agents::PlainUnsigned())
      ->capture_default_str();
  app.add_option("--pillars", a.map_config.num_pillars, "generated map: floor-to-ceiling columns")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--boxes", a.map_config.num_boxes, "generated map: boxes on the floor")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--walls", a.map_config.num_walls, "generated map: thin vertical walls")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--threads", a.threads, "worker threads (default: one per core)")
      ->check(CLI::Range(1, agents::kMaxSimThreads));
  app.add_option("--t-limit", t_limit_s, "seconds before a trial counts as not captured")
      ->check(agents::FiniteRange(1.0, 3600.0))
      ->capture_default_str();
  int record_trial = 0;
  app.add_option("--record", record_trial,
                 "also record trial TRIAL of every group for a replay: "
                 "OUT/replay/<method>_<policy>_<pursuers>p_<trial>/")
      ->check(CLI::Range(0, 100000));
  app.add_option("--stall-planner", a.planner_stalls,
                 "fault injection, repeatable: drone ID's planner hangs from FROM to UNTIL s of "
                 "mission time (ID:FROM:UNTIL) while it flies on its last trajectory");
  app.add_option("--out", a.out, "output folder")->required();
  app.add_flag("--quiet", a.quiet, "no progress line");
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (app.count("--trials") > 0 || a.scenario.empty()) a.trials = trials;
  if (app.count("--seed0") > 0 || a.scenario.empty()) a.seed0 = seed0;
  if (app.count("--t-limit") > 0 || a.scenario.empty()) a.t_limit_s = t_limit_s;
  if (app.count("--record") > 0) a.record_trial = record_trial;
  // Anything thrown (a bad name, scenario or map file, a start that cannot be drawn) is bad
  // input; a trial that fails to run is counted by RunBatch instead.
  try {
    const agents::BatchPlan plan = agents::PlanBatch(a);
    return agents::RunBatch(plan.batch, plan.world) == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprr_sim: %s\n", e.what());
    return agents::kExitBadInput;
  }
}
