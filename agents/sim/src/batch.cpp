#include "sprr/agents/sim/batch.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/csv_log.h"
#include "sprr/agents/core/percentile.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/agents/sim/closed_loop.h"
#include "sprr/perception/free_space.h"
#include "sprr/perception/map_io.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
using SteadyClock = std::chrono::steady_clock;

struct Job {
  int pursuers;
  planner::PursuerMethod method;
  planner::EvaderPolicy policy;
  int trial;
  std::size_t start;  // index into the starts of (pursuers, trial)
};

struct Outcome {
  TrialResult result;
  double wall_s = 0.0;
  std::string error;
};

std::string CpuModel() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown";
}

// Names in files use '_' ("bvc_g"), the planner's use '-'.
std::string Slug(const std::string& s) {
  std::string out = s;
  std::replace(out.begin(), out.end(), '-', '_');
  return out;
}

// history/<method>_<policy>_<pursuers>p_<trial>.csv
std::string HistoryName(const Job& job) {
  return Slug(planner::ToString(job.method)) + "_" + Slug(planner::ToString(job.policy)) + "_" +
         std::to_string(job.pursuers) + "p_" + std::to_string(job.trial) + ".csv";
}

/// One trial's 10 Hz series; throws std::runtime_error naming the file if it cannot be written.
void WriteHistory(const fs::path& path, const TrialResult& r) {
  CsvLog csv(path.string(),
             "t_s,capture_distance_m,min_obstacle_clearance_m,min_pursuer_separation_m,"
             "evader_volume_m3");
  char line[160];
  for (const TrialSample& s : r.history) {
    std::snprintf(line, sizeof(line), "%.17g,%.17g,%.17g,%.17g,%.17g", s.t_s, s.capture_distance_m,
                  s.min_obstacle_clearance_m, s.min_pursuer_separation_m, s.evader_volume_m3);
    csv.Line(line);
  }
}

/// A recorded trial's verdict, series and map beside its drones' replay files, named and laid
/// out as the referee writes them into a process run's folder.
void WriteRecordedTrial(const fs::path& dir, const MissionConfig& mission,
                        const perception::World& world, const TrialResult& r) {
  RefereeReport report;
  report.phase = ToString(r.captured ? MissionPhase::kCaptured : MissionPhase::kTimeout);
  report.captured = r.captured;
  report.capture_time_s = r.capture_time_s;
  report.captured_by = r.captured_by;
  report.min_pursuer_separation_m = r.min_pursuer_separation_m;
  report.min_obstacle_clearance_m = r.min_obstacle_clearance_m;
  if (!r.history.empty()) report.final_capture_distance_m = r.history.back().capture_distance_m;
  report.reason = "sprr_sim trial";
  SetMission(mission, &report);
  WriteReport((dir / kRefereeReportFile).string(), nlohmann::json(report));
  CsvLog series((dir / kRefereeSeriesFile).string(), kRefereeSeriesHeader);
  char line[160];
  for (const TrialSample& s : r.history) {
    std::snprintf(line, sizeof(line), "%.6g,%.6g,%.6g,%.6g,%.6g,0", s.t_s, s.capture_distance_m,
                  s.min_pursuer_separation_m, s.min_obstacle_clearance_m, s.evader_volume_m3);
    series.Line(line);
  }
  WriteMapPoints((dir / kMapPointsFile).string(), world.points);
}

// Runs work on `threads` threads and prints a progress line a second on a terminal, one every
// ten seconds into a log.
template <typename Work>
double RunPool(int threads, std::size_t total, std::atomic<std::size_t>* done, bool quiet,
               const Work& work) {
  const auto start = SteadyClock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(work);
  const bool tty = isatty(fileno(stderr)) != 0;
  const double progress_period_s = tty ? 1.0 : 10.0;
  double last_progress_s = 0.0;
  while (*done < total) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const double elapsed = std::chrono::duration<double>(SteadyClock::now() - start).count();
    if (quiet || elapsed - last_progress_s < progress_period_s) continue;
    last_progress_s = elapsed;
    const std::size_t d = *done;
    const double eta =
        d > 0 ? elapsed * static_cast<double>(total - d) / static_cast<double>(d) : 0.0;
    std::fprintf(stderr, "%ssprr_sim: %zu/%zu trials  elapsed %.0f s  ETA %.0f s%s",
                 tty ? "\r" : "", d, total, elapsed, eta, tty ? "   " : "\n");
  }
  for (auto& t : pool) t.join();
  if (!quiet && tty) std::fprintf(stderr, "\n");
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// Names on the command line use '_' ("bvc_g"), the planner's use '-'.
std::string Dashed(const std::string& s) {
  std::string out = s;
  std::replace(out.begin(), out.end(), '_', '-');
  return out;
}

template <typename T>
std::vector<T> ParseNames(const std::vector<std::string>& names, const char* option,
                          const char* expected) {
  std::vector<T> out;
  for (const std::string& name : names) {
    T value;
    if (!planner::Parse(Dashed(name), &value))
      throw InputError(std::string(option) + " " + name + ": expected " + expected);
    out.push_back(value);
  }
  return out;
}

}  // namespace

BatchPlan PlanBatch(const SimArgs& a) {
  BatchPlan plan;
  Batch& b = plan.batch;
  const bool with_scenario = !a.scenario.empty();
  if (with_scenario && !a.map_pcd.empty())
    throw InputError("--map: a scenario names its own map (world.map); give one or the other");
  dynamics::Fidelity fidelity =
      with_scenario ? dynamics::Fidelity::kFull : dynamics::Fidelity::kKinematic;
  if (!a.fidelity.empty() && !dynamics::ParseFidelity(a.fidelity, &fidelity))
    throw InputError("--fidelity " + a.fidelity + ": expected kinematic, trajectory or full");
  if (with_scenario) {
    const Scenario s = LoadScenario(a.scenario);
    plan.world = LoadScenarioMap(s);
    b.mission = MissionAtFidelity(s, fidelity);
    b.methods = {s.mission.method};
    b.policies = {s.mission.policy};
    b.pursuers = {s.mission.num_pursuers};
    b.seed0 = s.start_seed;
    b.fixed_start = s.start_positions;
    b.sampling = StartSamplingFor(s);
    b.starts_in_main_free_space = true;
    b.map_name = s.map_pcd.empty()
                     ? "scenario " + s.name + " (seed " + std::to_string(s.world.seed) + ")"
                     : s.map_pcd;
    if (!b.fixed_start.empty() && (!a.pursuers.empty() || a.seed0))
      throw InputError("--pursuers/--seed0: the scenario gives start.positions for " +
                       std::to_string(s.mission.num_pursuers) + " pursuers");
  } else {
    b.mission = MissionConfig::ForFidelity(fidelity);
    b.methods = {planner::PursuerMethod::kSprr};
    b.policies = {planner::EvaderPolicy::kMoveToCentroid};
    b.pursuers = {4};
    if (a.map_pcd.empty()) {
      perception::WorldConfig wc = a.map_config;
      wc.seed = a.map_seed;
      plan.world = perception::GenerateWorld(wc);
      b.map_name = "seed " + std::to_string(a.map_seed);
      const perception::WorldConfig defaults;
      if (wc.num_pillars != defaults.num_pillars || wc.num_boxes != defaults.num_boxes ||
          wc.num_walls != defaults.num_walls)
        b.map_name += " (" + std::to_string(wc.num_pillars) + " pillars, " +
                      std::to_string(wc.num_boxes) + " boxes, " + std::to_string(wc.num_walls) +
                      " walls)";
    } else {
      plan.world.bounds = Box::DefaultWorld();
      plan.world.points = perception::LoadPcd(a.map_pcd, plan.world.bounds);  // names the file
      b.map_name = a.map_pcd;
      // A generated map knows its solids; a map file does not, so there a start must also lie
      // in the map's main free space (never inside a closed obstacle).
      b.starts_in_main_free_space = true;
    }
    b.mission.world = plan.world.bounds;
  }
  if (!a.methods.empty())
    b.methods = ParseNames<planner::PursuerMethod>(a.methods, "--method", "sprr, bvc_g or b_ecbvc");
  if (!a.policies.empty())
    b.policies = ParseNames<planner::EvaderPolicy>(a.policies, "--policy",
                                                   "gp, mcp, pfp, lookahead or cover");
  if (!a.pursuers.empty()) b.pursuers = a.pursuers;
  for (std::size_t i = 0; i < b.pursuers.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (b.pursuers[i] == b.pursuers[j])
        throw InputError("--pursuers: team size " + std::to_string(b.pursuers[i]) + " given twice");
  if (a.trials) b.trials = *a.trials;
  if (a.seed0) b.seed0 = *a.seed0;
  if (a.t_limit_s) b.mission.t_limit_s = *a.t_limit_s;
  b.threads = a.threads;
  b.out = a.out;
  b.quiet = a.quiet;
  if (a.record_trial) {
    if (*a.record_trial < 0 || *a.record_trial >= b.trials)
      throw InputError("--record " + std::to_string(*a.record_trial) +
                       ": the batch has trials 0.." + std::to_string(b.trials - 1));
    b.record_trial = *a.record_trial;
  }
  const int smallest_team = *std::min_element(b.pursuers.begin(), b.pursuers.end());
  for (const std::string& text : a.planner_stalls)
    b.planner_stalls.push_back(ParsePlannerStall(text, smallest_team + 1));
  return plan;
}

PlannerStall ParsePlannerStall(const std::string& text, int num_drones) {
  const std::string what = "--stall-planner " + text;
  PlannerStall s;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d:%lf:%lf%c", &s.drone, &s.from_s, &s.until_s, &tail) != 3)
    throw InputError(what + ": want ID:FROM:UNTIL, e.g. 1:10:15");
  if (s.drone < 0 || s.drone >= num_drones)
    throw InputError(what + ": drone " + std::to_string(s.drone) + " is not in the team (0.." +
                     std::to_string(num_drones - 1) + ")");
  if (!std::isfinite(s.from_s) || !std::isfinite(s.until_s) || s.from_s < 0.0 ||
      !(s.until_s > s.from_s))
    throw InputError(what + ": want 0 <= FROM < UNTIL, in seconds");
  return s;
}

int RunBatch(const Batch& batch, const perception::World& world) {
  const PlanningMap map(world.points, world.bounds);
  StartSampling sampling = batch.sampling;
  std::unique_ptr<perception::FreeSpace> free_space;
  if (batch.starts_in_main_free_space) {
    free_space = std::make_unique<perception::FreeSpace>(map.route_voxels);
    sampling.free_space = free_space.get();
  }
  // Every (method, policy) pair of a team size meets the same starts.
  std::vector<StartConfig> starts;
  std::vector<Job> jobs;
  for (const int n : batch.pursuers) {
    const std::size_t first = starts.size();
    for (int t = 0; t < batch.trials; ++t) {
      if (!batch.fixed_start.empty()) {
        StartConfig s;
        s.pursuers.assign(batch.fixed_start.begin(), batch.fixed_start.end() - 1);
        s.evader = batch.fixed_start.back();
        starts.push_back(s);
      } else {
        starts.push_back(
            SampleStart(world, map.tree, n, batch.seed0 + static_cast<std::uint64_t>(t), sampling));
      }
    }
    for (auto m : batch.methods)
      for (auto p : batch.policies)
        for (int t = 0; t < batch.trials; ++t)
          jobs.push_back({n, m, p, t, first + static_cast<std::size_t>(t)});
  }
  std::vector<Outcome> outcomes(jobs.size());

  const fs::path out(batch.out);
  fs::create_directories(out / "history");
  const int threads = std::max(
      1, std::min(batch.threads > 0 ? batch.threads
                                    : static_cast<int>(std::thread::hardware_concurrency()),
                  static_cast<int>(jobs.size())));
  std::atomic<std::size_t> next{0}, done{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      const Job& job = jobs[i];
      MissionConfig mission = batch.mission;
      mission.num_pursuers = job.pursuers;
      mission.method = job.method;
      mission.policy = job.policy;
      TrialOptions options;
      options.planner_stalls = batch.planner_stalls;
      const fs::path record_dir = out / "replay" / fs::path(HistoryName(job)).stem();
      if (job.trial == batch.record_trial) options.replay_dir = record_dir.string();
      const auto t0 = SteadyClock::now();
      try {
        if (!options.replay_dir.empty()) fs::create_directories(record_dir);
        outcomes[i].result = RunTrial(map, mission, starts[job.start], options);
        if (!options.replay_dir.empty())
          WriteRecordedTrial(record_dir, mission, world, outcomes[i].result);
      } catch (const std::exception& e) {
        outcomes[i].error = e.what();
      }
      outcomes[i].wall_s = std::chrono::duration<double>(SteadyClock::now() - t0).count();
      try {
        WriteHistory(out / "history" / HistoryName(job), outcomes[i].result);
      } catch (const std::exception& e) {
        if (outcomes[i].error.empty()) outcomes[i].error = e.what();
      }
      ++done;
    }
  };
  const double wall_s = RunPool(threads, jobs.size(), &done, batch.quiet, work);

  CsvLog csv((out / "trials.csv").string(),
             "method,policy,fidelity,trial,seed,captured,capture_time_s,"
             "min_pursuer_separation_m,min_obstacle_clearance_m,unusable_regions,failed_plans,"
             "braking_plans,vehicle_faults,replan_p50_ms,replan_p99_ms,wall_s,pursuers");
  int errors = 0;
  std::uint64_t rejected = 0;
  char line[512];
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const Job& job = jobs[i];
    const Outcome& o = outcomes[i];
    if (!o.error.empty()) {
      ++errors;
      std::fprintf(stderr, "sprr_sim: %s vs %s, %d pursuers, trial %d: %s\n",
                   planner::ToString(job.method), planner::ToString(job.policy), job.pursuers,
                   job.trial, o.error.c_str());
      continue;
    }
    const TrialResult& r = o.result;
    rejected += r.rejected_messages;
    std::snprintf(
        line, sizeof(line), "%s,%s,%s,%d,%llu,%d,%.17g,%.17g,%.17g,%d,%d,%d,%d,%.4g,%.4g,%.3f,%d",
        Slug(planner::ToString(job.method)).c_str(), Slug(planner::ToString(job.policy)).c_str(),
        dynamics::ToString(batch.mission.fidelity), job.trial,
        static_cast<unsigned long long>(batch.seed0 + static_cast<std::uint64_t>(job.trial)),
        r.captured ? 1 : 0, r.capture_time_s, r.min_pursuer_separation_m,
        r.min_obstacle_clearance_m, r.unusable_regions, r.failed_plans, r.braking_plans,
        r.vehicle_faults, Percentile(r.plan_ms, 50.0), Percentile(r.plan_ms, 99.0), o.wall_s,
        job.pursuers);
    csv.Line(line);
  }
  csv.Flush();
  nlohmann::json meta;
  meta["fidelity"] = dynamics::ToString(batch.mission.fidelity);
  meta["pursuers"] = batch.pursuers;  // a list: the team sizes played
  meta["trials"] = batch.trials;
  meta["seed0"] = batch.seed0;
  meta["threads"] = threads;
  meta["wall_s"] = wall_s;
  meta["map"] = batch.map_name;
  meta["r_capture_m"] = batch.mission.r_capture_m;
  meta["r_safe_m"] = batch.mission.r_safe_m;
  meta["t_limit_s"] = batch.mission.t_limit_s;
  meta["methods"] = nlohmann::json::array();
  for (auto m : batch.methods) meta["methods"].push_back(Slug(planner::ToString(m)));
  meta["policies"] = nlohmann::json::array();
  for (auto p : batch.policies) meta["policies"].push_back(Slug(planner::ToString(p)));
  meta["machine"] = {{"cpus", std::thread::hardware_concurrency()}, {"cpu_model", CpuModel()}};
  meta["planner_stalls"] = nlohmann::json::array();
  for (const PlannerStall& st : batch.planner_stalls)
    meta["planner_stalls"].push_back(
        {{"drone", st.drone}, {"from_s", st.from_s}, {"until_s", st.until_s}});
  meta["errors"] = errors;
  meta["rejected_messages"] = rejected;
  std::ofstream(out / "sim.json") << meta.dump(2) << "\n";
  if (!batch.quiet)
    std::fprintf(stderr, "sprr_sim: %zu trials in %.1f s on %d threads -> %s\n", jobs.size(),
                 wall_s, threads, batch.out.c_str());
  return errors;
}

}  // namespace sprr::agents
