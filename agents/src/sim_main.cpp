// sprr_sim: many seeded trials in one process, lockstep and deterministic, with the agent,
// planner and dynamics code the per-drone processes fly (agents::RunTrial: agents::Agent over
// an in-memory board instead of DDS). Every (method, policy) pair plays trials 0..N-1 from start
// seed seed0 + trial, so all pairs meet the same starts; trials run in parallel on the
// machine's cores, and a trial's outcome does not depend on the thread that plays it.

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/cli.h"
#include "sprr/agents/closed_loop.h"
#include "sprr/perception/free_space.h"
#include "sprr/perception/map_io.h"
#include "sprr/perception/world.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string fidelity = "kinematic";
  std::vector<std::string> methods = {"sprr"};
  std::vector<std::string> policies = {"mcp"};
  int trials = 10;
  std::uint64_t seed0 = 1;
  std::vector<int> pursuers = {4};
  std::string map_pcd;
  std::uint64_t map_seed = 1;
  perception::WorldConfig map_config;  // the generated map's obstacle counts
  int threads = 0;
  double t_limit_s = 120.0;
  std::string out;
  bool quiet = false;
};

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

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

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

// Names on the command line and in files use '_' ("bvc_g"), the planner's use '-'.
std::string Dashed(const std::string& s) {
  std::string out = s;
  std::replace(out.begin(), out.end(), '_', '-');
  return out;
}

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

void WriteHistory(const fs::path& path, const TrialResult& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return;
  std::fprintf(f,
               "t_s,capture_distance_m,min_obstacle_clearance_m,min_pursuer_separation_m,"
               "evader_volume_m3\n");
  for (const TrialSample& s : r.history)
    std::fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g\n", s.t_s, s.capture_distance_m,
                 s.min_obstacle_clearance_m, s.min_pursuer_separation_m, s.evader_volume_m3);
  std::fclose(f);
}

int Run(const Options& opt) {
  dynamics::Fidelity fidelity;
  if (!dynamics::ParseFidelity(opt.fidelity, &fidelity)) {
    std::fprintf(stderr, "sprr_sim: --fidelity %s: expected kinematic, trajectory or full\n",
                 opt.fidelity.c_str());
    return 2;
  }
  std::vector<planner::PursuerMethod> methods;
  for (const std::string& m : opt.methods) {
    planner::PursuerMethod pm;
    if (!planner::Parse(Dashed(m), &pm)) {
      std::fprintf(stderr, "sprr_sim: --method %s: expected sprr, bvc_g or b_ecbvc\n", m.c_str());
      return 2;
    }
    methods.push_back(pm);
  }
  std::vector<planner::EvaderPolicy> policies;
  for (const std::string& p : opt.policies) {
    planner::EvaderPolicy ep;
    if (!planner::Parse(Dashed(p), &ep)) {
      std::fprintf(stderr, "sprr_sim: --policy %s: expected gp, mcp, pfp, lookahead or cover\n", p.c_str());
      return 2;
    }
    policies.push_back(ep);
  }

  perception::World world;
  std::string map_name;
  if (opt.map_pcd.empty()) {
    perception::WorldConfig wc = opt.map_config;
    wc.seed = opt.map_seed;
    world = perception::GenerateWorld(wc);
    map_name = "seed " + std::to_string(opt.map_seed);
    const perception::WorldConfig defaults;
    if (wc.num_pillars != defaults.num_pillars || wc.num_boxes != defaults.num_boxes ||
        wc.num_walls != defaults.num_walls)
      map_name += " (" + std::to_string(wc.num_pillars) + " pillars, " +
                  std::to_string(wc.num_boxes) + " boxes, " + std::to_string(wc.num_walls) +
                  " walls)";
  } else {
    world.bounds = Box::DefaultWorld();
    world.points = perception::LoadPcd(opt.map_pcd, world.bounds);  // MapError names the file
    map_name = opt.map_pcd;
  }
  const PlanningMap map(world.points, world.bounds);
  for (std::size_t i = 0; i < opt.pursuers.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (opt.pursuers[i] == opt.pursuers[j]) {
        std::fprintf(stderr, "sprr_sim: --pursuers: team size %d given twice\n", opt.pursuers[i]);
        return 2;
      }
  // A generated map knows its solids; a map file does not, so there a start must also lie in
  // the map's main free space (never inside a closed obstacle).
  std::unique_ptr<perception::FreeSpace> free_space;
  StartSampling sampling;
  if (!opt.map_pcd.empty()) {
    free_space = std::make_unique<perception::FreeSpace>(map.route_voxels);
    sampling.free_space = free_space.get();
  }
  // Every (method, policy) pair of a team size meets the same starts.
  std::vector<StartConfig> starts;
  std::vector<Job> jobs;
  for (const int n : opt.pursuers) {
    const std::size_t first = starts.size();
    for (int t = 0; t < opt.trials; ++t)
      starts.push_back(
          SampleStart(world, map.tree, n, opt.seed0 + static_cast<std::uint64_t>(t), sampling));
    for (auto m : methods)
      for (auto p : policies)
        for (int t = 0; t < opt.trials; ++t)
          jobs.push_back({n, m, p, t, first + static_cast<std::size_t>(t)});
  }
  std::vector<Outcome> outcomes(jobs.size());

  const fs::path out(opt.out);
  fs::create_directories(out / "history");
  const int threads =
      std::max(1, std::min(opt.threads > 0 ? opt.threads
                                           : static_cast<int>(std::thread::hardware_concurrency()),
                           static_cast<int>(jobs.size())));
  std::atomic<std::size_t> next{0}, done{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      const Job& job = jobs[i];
      TrialConfig config = TrialConfig::ForFidelity(fidelity);
      config.num_pursuers = job.pursuers;
      config.method = job.method;
      config.policy = job.policy;
      config.world = world.bounds;
      config.t_limit_s = opt.t_limit_s;
      const auto t0 = Clock::now();
      try {
        outcomes[i].result = RunTrial(map, config, starts[job.start]);
      } catch (const std::exception& e) {
        outcomes[i].error = e.what();
      }
      outcomes[i].wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      WriteHistory(out / "history" / HistoryName(job), outcomes[i].result);
      ++done;
    }
  };
  const auto start = Clock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(work);
  // A progress line a second on a terminal, one every ten seconds into a log.
  const bool tty = isatty(fileno(stderr)) != 0;
  const double progress_period_s = tty ? 1.0 : 10.0;
  double last_progress_s = 0.0;
  while (done < jobs.size()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    if (opt.quiet || elapsed - last_progress_s < progress_period_s) continue;
    last_progress_s = elapsed;
    const std::size_t d = done;
    const double eta =
        d > 0 ? elapsed * static_cast<double>(jobs.size() - d) / static_cast<double>(d) : 0.0;
    std::fprintf(stderr, "%ssprr_sim: %zu/%zu trials  elapsed %.0f s  ETA %.0f s%s",
                 tty ? "\r" : "", d, jobs.size(), elapsed, eta, tty ? "   " : "\n");
  }
  for (auto& t : pool) t.join();
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (!opt.quiet && tty) std::fprintf(stderr, "\n");

  std::ofstream csv(out / "trials.csv");
  csv << "method,policy,fidelity,trial,seed,captured,capture_time_s,min_pursuer_separation_m,"
         "min_obstacle_clearance_m,unusable_regions,failed_plans,braking_plans,vehicle_faults,"
         "replan_p50_ms,replan_p99_ms,wall_s,pursuers\n";
  int errors = 0;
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
    std::snprintf(
        line, sizeof(line), "%s,%s,%s,%d,%llu,%d,%.17g,%.17g,%.17g,%d,%d,%d,%d,%.4g,%.4g,%.3f,%d\n",
        Slug(planner::ToString(job.method)).c_str(), Slug(planner::ToString(job.policy)).c_str(),
        dynamics::ToString(fidelity), job.trial,
        static_cast<unsigned long long>(opt.seed0 + static_cast<std::uint64_t>(job.trial)),
        r.captured ? 1 : 0, r.capture_time_s, r.min_pursuer_separation_m,
        r.min_obstacle_clearance_m, r.unusable_regions, r.failed_plans, r.braking_plans,
        r.vehicle_faults, Percentile(r.plan_ms, 0.50), Percentile(r.plan_ms, 0.99), o.wall_s,
        job.pursuers);
    csv << line;
  }
  nlohmann::json meta;
  meta["fidelity"] = dynamics::ToString(fidelity);
  meta["pursuers"] = opt.pursuers;  // a list: the team sizes played
  meta["trials"] = opt.trials;
  meta["seed0"] = opt.seed0;
  meta["threads"] = threads;
  meta["wall_s"] = wall_s;
  meta["map"] = map_name;
  const TrialConfig defaults = TrialConfig::ForFidelity(fidelity);
  meta["r_capture_m"] = defaults.r_capture_m;
  meta["r_safe_m"] = defaults.r_safe_m;
  meta["t_limit_s"] = opt.t_limit_s;
  meta["methods"] = nlohmann::json::array();
  for (auto m : methods) meta["methods"].push_back(Slug(planner::ToString(m)));
  meta["policies"] = nlohmann::json::array();
  for (auto p : policies) meta["policies"].push_back(Slug(planner::ToString(p)));
  meta["machine"] = {{"cpus", std::thread::hardware_concurrency()}, {"cpu_model", CpuModel()}};
  meta["errors"] = errors;
  std::ofstream(out / "sim.json") << meta.dump(2) << "\n";
  if (!opt.quiet)
    std::fprintf(stderr, "sprr_sim: %zu trials in %.1f s on %d threads -> %s\n", jobs.size(),
                 wall_s, threads, opt.out.c_str());
  return errors == 0 ? 0 : 1;
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  sprr::agents::Options opt;
  CLI::App app{
      "sprr_sim: plays seeded capture trials in lockstep, in parallel, with the same agent, "
      "planner and dynamics code as the per-drone processes. Writes OUT/trials.csv, "
      "OUT/history/<method>_<policy>_<pursuers>p_<trial>.csv (10 Hz) and OUT/sim.json.\nExit codes: 0 ok, "
      "1 a trial failed to run, 2 bad arguments."};
  app.add_option("--fidelity", opt.fidelity, "kinematic, trajectory or full")
      ->capture_default_str();
  app.add_option("--method", opt.methods, "pursuer methods: sprr, bvc_g, b_ecbvc")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--policy", opt.policies, "evader policies: gp, mcp, pfp, lookahead, cover")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--trials", opt.trials, "trials per (method, policy)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--seed0", opt.seed0, "start seed of trial 0 (trial i: seed0 + i)")
      ->check(sprr::agents::PlainUnsigned())
      ->capture_default_str();
  app.add_option("--pursuers", opt.pursuers,
                 "pursuers per trial; a list (4,8,12,16) plays every team size")
      ->delimiter(',')
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  app.add_option("--map", opt.map_pcd, "a PCD map file inside the default Q (else a generated map)")
      ->check(CLI::ExistingFile);
  app.add_option("--map-seed", opt.map_seed, "seed of the generated map")
      ->check(sprr::agents::PlainUnsigned())
      ->capture_default_str();
  app.add_option("--pillars", opt.map_config.num_pillars, "generated map: floor-to-ceiling columns")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--boxes", opt.map_config.num_boxes, "generated map: boxes on the floor")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--walls", opt.map_config.num_walls, "generated map: thin vertical walls")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--threads", opt.threads, "worker threads (default: one per core)")
      ->check(CLI::Range(1, sprr::agents::kMaxSimThreads));
  app.add_option("--t-limit", opt.t_limit_s, "seconds before a trial counts as not captured")
      ->check(sprr::agents::FiniteRange(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--out", opt.out, "output folder")->required();
  app.add_flag("--quiet", opt.quiet, "no progress line");
  if (const int code = sprr::agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  try {
    return sprr::agents::Run(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprr_sim: %s\n", e.what());
    return 2;
  }
}
