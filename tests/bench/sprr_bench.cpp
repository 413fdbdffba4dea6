// sprr_bench: wall-clock percentiles of the stages of a drone's cycle on the default map.
// Performance targets live here, never in tests (DESIGN/STYLE: benchmarks apart from tests).
//
//   build/bin/sprr_bench --json            all stages, one JSON object per line
//   build/bin/sprr_bench --stage minco     one stage
//   build/bin/sprr_bench --configs 100     fewer random configurations (dynamics: one 60 s
//                                          flight per 80 configurations, at least one)
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/drone_logic.h"
#include "sprr/agents/core/intake.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/mission_runner.h"
#include "sprr/agents/core/peer_table.h"
#include "sprr/agents/core/percentile.h"
#include "sprr/agents/net/convert.h"
#include "sprr/agents/net/dds.h"
#include "sprr/agents/net/net_config.h"
#include "sprr/agents/sim/closed_loop.h"
#include "sprr/dynamics/figure_eight.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/obstacle_halfspaces.h"
#include "sprr/perception/voxel_map.h"
#include "sprr/perception/world.h"
#include "sprr/planner/hybrid_astar.h"
#include "sprr/planner/local_planner.h"
#include "sprr/planner/minco.h"

namespace {

using Clock = std::chrono::steady_clock;
using sprr::agents::DroneConfig;
using sprr::agents::DroneLogic;
using sprr::planner::AgentPosition;
using sprr::planner::Role;

struct Stats {
  std::vector<double> ms;
  nlohmann::json extra = nlohmann::json::object();
};

/// Nearest-rank percentile (core/percentile.h) of samples in any order, q a fraction; 0 for none.
double Percentile(const std::vector<double>& v, double q) {
  return v.empty() ? 0.0 : sprr::agents::Percentile(v, 100.0 * q);
}

template <typename F>
double TimeMs(F&& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// CPU time of the calling thread: less disturbed than wall time by others on a shared machine.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

/// r_s of the front end's grid in the hybrid_astar stage (DESIGN.md section 1).
constexpr double kSafeRadiusM = 0.3;

/// The default scene: the default map, 4 pursuers and 1 evader at random free positions.
struct Scene {
  sprr::perception::World world = sprr::perception::GenerateWorld({});
  sprr::agents::PlanningMap planning{world.points, world.bounds};
  const sprr::perception::KdTree& map = planning.tree;
  /// The occupancy grid inflated by r_s over Q, for the stand-alone front-end search.
  sprr::perception::VoxelMap voxels_rs{world.points, world.bounds, kSafeRadiusM};
  int num_pursuers = 4;

  /// A random start of the scene's team, or of `pursuers` pursuers and the evader: pursuers by
  /// id, then the evader.
  std::vector<AgentPosition> Config(std::uint64_t seed, int pursuers = -1) const {
    if (pursuers < 0) pursuers = num_pursuers;
    sprr::agents::StartSampling s;
    s.min_clearance_m = 0.5;
    s.min_pursuer_gap_m = 1.0;
    s.min_evader_gap_m = 1.5;
    const auto start = sprr::agents::SampleStart(world, map, pursuers, seed, s);
    std::vector<AgentPosition> all;
    for (int k = 0; k < pursuers; ++k)
      all.push_back({k, Role::kPursuer, start.pursuers[static_cast<std::size_t>(k)]});
    all.push_back({pursuers, Role::kEvader, start.evader});
    return all;
  }

  /// The drones of the scene; with routing, a pursuer whose way is blocked also plans a route.
  std::vector<DroneLogic> Drones(bool routing) const {
    std::vector<DroneLogic> drones;
    for (int k = 0; k <= num_pursuers; ++k) {
      DroneConfig c;
      c.id = k;
      c.role = k < num_pursuers ? Role::kPursuer : Role::kEvader;
      c.sprr.r_plan_m =
          sprr::agents::MissionConfig::ForFidelity(sprr::dynamics::Fidelity::kKinematic).r_plan_m();
      drones.emplace_back(c, &map, routing ? &planning.route_voxels : nullptr);
    }
    return drones;
  }
};

std::vector<AgentPosition> PeersOf(const std::vector<AgentPosition>& all, std::size_t k) {
  std::vector<AgentPosition> peers;
  for (std::size_t j = 0; j < all.size(); ++j)
    if (j != k) peers.push_back(all[j]);
  return peers;
}

Stats BenchSprrStrategy(const Scene& scene, int configs) {
  Stats st;
  auto drones = scene.Drones(false);
  // Where a decision's time goes: its own region, the evader's region (pursuers), the strategy.
  double own_ms = 0.0, evader_ms = 0.0, strategy_ms = 0.0;
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k < all.size(); ++k) {
      const auto peers = PeersOf(all, k);
      st.ms.push_back(TimeMs([&] { drones[k].Decide(all[k].position, peers); }));
      const auto& timing = drones[k].decision().timing;
      own_ms += timing.own_region_ms;
      evader_ms += timing.evader_region_ms;
      strategy_ms += timing.strategy_ms;
    }
  }
  const auto n = static_cast<double>(st.ms.size());
  st.extra["own_region_ms_mean"] = own_ms / n;
  st.extra["evader_region_ms_mean"] = evader_ms / n;
  st.extra["strategy_ms_mean"] = strategy_ms / n;
  return st;
}

// A pursuer's route to a blocked aim, planned from scratch (in flight it is cached and
// planned again only when the aim moves): the samples are the drones that routed.
Stats BenchRoute(const Scene& scene, int configs) {
  Stats st;
  int decisions = 0;
  for (int c = 0; c < configs; ++c) {
    auto fresh = scene.Drones(true);  // no cached routes
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k + 1 < all.size(); ++k) {
      const auto& d = fresh[k].Decide(all[k].position, PeersOf(all, k));
      ++decisions;
      if (d.routed) st.ms.push_back(d.timing.route_ms);
    }
  }
  st.extra["routed_fraction"] = static_cast<double>(st.ms.size()) / decisions;
  return st;
}

// The split of one region: the obstacle loop (KD-tree search + halfspaces) against clipping.
Stats BenchObstacles(const Scene& scene, int configs) {
  Stats st;
  sprr::perception::ObstacleResult result;
  sprr::perception::ObstacleHalfspaceParams p;
  double planes = 0.0;
  for (int c = 0; c < configs; ++c) {
    for (const auto& a : scene.Config(1000 + static_cast<std::uint64_t>(c))) {
      st.ms.push_back(
          TimeMs([&] { ComputeObstacleHalfspaces(scene.map, a.position, p, &result); }));
      planes += static_cast<double>(result.halfspaces.size());
    }
  }
  st.extra["halfspaces_mean"] = planes / static_cast<double>(st.ms.size());
  return st;
}

// A control tick's clearance measurement (Agent::Advance): the map's nearest point to a drone,
// searched within its minimum clearance so far plus 0.5 m (the samples), against the whole map
// and against the search with a query box (NearestUncut, unbounded: what it was before).
Stats BenchClearance(const Scene& scene, int configs) {
  Stats st;
  constexpr int kQueries = 200;  // a sample: this many queries, 2 mm apart like a tick's flight
  constexpr double kWithinM = 0.4 + 0.5;
  const sprr::Box everywhere{Eigen::Vector3d::Constant(-1e300), Eigen::Vector3d::Constant(1e300)};
  const std::vector<sprr::perception::Cut> no_cuts;
  std::vector<double> whole_ms, boxed_ms;
  double sink = 0.0;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> step(0.0, 1.0);
  for (int c = 0; c < configs; ++c) {
    for (const auto& a : scene.Config(1000 + static_cast<std::uint64_t>(c))) {
      std::vector<Eigen::Vector3d> path{a.position};
      for (int i = 1; i < kQueries; ++i)
        path.push_back(path.back() +
                       0.002 * Eigen::Vector3d(step(rng), step(rng), step(rng)).normalized());
      st.ms.push_back(TimeMs([&] {
                        for (const auto& p : path) sink += scene.map.NearestDistance(p, kWithinM);
                      }) /
                      kQueries);
      whole_ms.push_back(TimeMs([&] {
                           for (const auto& p : path) sink += scene.map.NearestDistance(p);
                         }) /
                         kQueries);
      boxed_ms.push_back(TimeMs([&] {
                           double d = 0.0;
                           for (const auto& p : path) {
                             scene.map.NearestUncut(p, everywhere, no_cuts, &d);
                             sink += d;
                           }
                         }) /
                         kQueries);
    }
  }
  st.extra["whole_map_p50_ms"] = Percentile(whole_ms, 0.5);
  st.extra["whole_map_p99_ms"] = Percentile(whole_ms, 0.99);
  st.extra["query_box_p50_ms"] = Percentile(boxed_ms, 0.5);
  st.extra["query_box_p99_ms"] = Percentile(boxed_ms, 0.99);
  st.extra["checksum"] = sink;  // keeps the queries from being optimised away
  return st;
}

Stats BenchPolytope(const Scene& scene, int configs) {
  Stats st;
  sprr::planner::SprrBuilder builder(&scene.map, {});
  sprr::planner::Region region;
  sprr::planner::Polytope poly;
  double faces = 0.0;
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k < all.size(); ++k) {
      builder.Build(all[k], PeersOf(all, k), &region);
      st.ms.push_back(TimeMs([&] {
        poly.SetBox(builder.params().world);
        for (std::size_t h = 6; h < region.halfspaces.size(); ++h) poly.Clip(region.halfspaces[h]);
        for (int f = 0; f < poly.num_faces(); ++f) poly.FaceCentroid(f);
        poly.Centroid();
      }));
      faces += poly.num_faces();
    }
  }
  st.extra["faces_mean"] = faces / static_cast<double>(st.ms.size());
  return st;
}

/// A uniformly random vector of norm at most max_norm (uniform direction, uniform norm).
Eigen::Vector3d RandomVector(std::mt19937_64& rng, double max_norm) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_norm);
  Eigen::Vector3d d(n(rng), n(rng), n(rng));
  const double len = d.norm();
  return len > 0.0 ? Eigen::Vector3d(d * (u(rng) / len)) : Eigen::Vector3d::Zero();
}

/// A unit vector of uniformly random direction.
Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d d(n(rng), n(rng), n(rng));
    if (d.norm() > 1e-6) return d.normalized();
  }
}

// What one drone does per replan cycle in a team of n drones (n - 1 pursuers and the evader at a
// random free start), without the middleware: the state samples of a cycle from every peer
// through the receiver's gate (state_hz / replan_hz of them per peer), the peer table, Decide
// (SPRR, strategy, route) and LocalPlanner::Plan (Hybrid-A* + MINCO). One sample is one drone's
// cycle; the per-n figures say how that cost grows with the team (DESIGN.md: linear per drone).
struct SwarmFigures {
  std::vector<double> cycle_ms;
  double intake_us_per_sample = 0.0;
  double decide_ms_mean = 0.0;
  double plan_ms_mean = 0.0;
};

SwarmFigures SwarmCycles(const Scene& scene, int num_drones, int configs) {
  constexpr double kStartSpeedMaxMps = 0.8;
  constexpr double kStartAccelMaxMps2 = 1.0;
  constexpr std::int64_t kConfigSpacingNs = 10'000'000'000;  // configs 10 s apart on the clock
  auto tc = sprr::agents::MissionConfig::ForFidelity(sprr::dynamics::Fidelity::kFull);
  tc.num_pursuers = num_drones - 1;
  const int samples_per_cycle = static_cast<int>(std::lround(tc.state_rate_hz / tc.replan_rate_hz));
  const auto state_period_ns = static_cast<std::int64_t>(std::lround(1e9 / tc.state_rate_hz));
  const auto n = static_cast<std::size_t>(num_drones);
  std::vector<DroneLogic> drones;
  std::vector<std::unique_ptr<sprr::planner::LocalPlanner>> planners;
  std::vector<std::unique_ptr<sprr::agents::SampleGate>> gates;
  std::vector<sprr::agents::PeerTable> tables;
  for (int k = 0; k < num_drones; ++k) {
    drones.emplace_back(sprr::agents::DroneConfigFor(tc, k), &scene.planning.tree,
                        &scene.planning.route_voxels);
    planners.push_back(std::make_unique<sprr::planner::LocalPlanner>(
        &scene.planning.route_voxels, sprr::agents::LocalPlannerFor(tc)));
    gates.push_back(std::make_unique<sprr::agents::SampleGate>(
        sprr::agents::ValidationLimitsFor(tc, k), "bench", nullptr));
    tables.emplace_back(k, tc.v_max_mps, tc.peer_lost_after_s);
  }
  SwarmFigures out;
  double intake_ms = 0.0, decide_ms = 0.0, plan_ms = 0.0;
  std::int64_t admitted = 0;
  std::vector<sprr::agents::StateMsg> newest(n);
  std::vector<sprr::agents::StateMsg> heard;
  heard.reserve(n);
  std::uint32_t seq = 0;
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(5000 + static_cast<std::uint64_t>(c), num_drones - 1);
    std::vector<Eigen::Vector3d> at;
    for (const AgentPosition& p : all) at.push_back(p.position);
    std::mt19937_64 rng(6000 + static_cast<std::uint64_t>(c));
    const std::int64_t now_ns = (c + 1) * kConfigSpacingNs;
    const double t_s = static_cast<double>(now_ns) * 1e-9;
    seq += static_cast<std::uint32_t>(samples_per_cycle);
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector3d v = RandomVector(rng, kStartSpeedMaxMps);
      const Eigen::Vector3d a = RandomVector(rng, kStartAccelMaxMps2);
      const auto t0 = Clock::now();
      heard.clear();
      for (std::size_t j = 0; j < n; ++j) {
        if (j == k) continue;
        sprr::agents::StateMsg m;
        m.id = static_cast<int>(j);
        m.role = tc.RoleOf(m.id);
        m.p = at[j];
        m.health = sprr::agents::Health::kFlying;
        for (int i = samples_per_cycle - 1; i >= 0; --i) {
          m.seq = seq - static_cast<std::uint32_t>(i);
          m.stamp_ns = now_ns - i * state_period_ns;
          if (gates[k]->Admit(m, sprr::agents::MemoryWriterId(m.id), now_ns) ==
              sprr::agents::Reject::kNone) {
            ++admitted;
            newest[j] = m;
          }
        }
        heard.push_back(newest[j]);
      }
      const auto t1 = Clock::now();
      tables[k].Update(heard, t_s, now_ns, &at[k], tc.r_plan_m());
      const auto& d = drones[k].Decide(at[k], tables[k].live(), v, &tables[k].out_of_sight());
      const auto t2 = Clock::now();
      if (drones[k].motion_region().usable())
        planners[k]->Plan(at[k], v, a, d.goal.point, drones[k].motion_region());
      const auto t3 = Clock::now();
      using Ms = std::chrono::duration<double, std::milli>;
      intake_ms += Ms(t1 - t0).count();
      decide_ms += Ms(t2 - t1).count();
      plan_ms += Ms(t3 - t2).count();
      out.cycle_ms.push_back(Ms(t3 - t0).count());
    }
  }
  const double cycles = std::max<double>(1.0, static_cast<double>(out.cycle_ms.size()));
  out.intake_us_per_sample = admitted > 0 ? 1e3 * intake_ms / static_cast<double>(admitted) : 0.0;
  out.decide_ms_mean = decide_ms / cycles;
  out.plan_ms_mean = plan_ms / cycles;
  return out;
}

double Mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (const double x : v) sum += x;
  return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
}

// The swarm: per team size n = 4, 8, 16, 32 drones, one drone's cycle (SwarmCycles), configs /
// 4 configurations of n drones each. The stage's samples are those of n = 32; `teams` holds
// every n, and `mean_ratio_32_to_4` the growth of the mean cycle from 4 drones to 32.
Stats BenchSwarm(const Scene& scene, int configs) {
  Stats st;
  nlohmann::json teams = nlohmann::json::array();
  double mean4 = 0.0, mean32 = 0.0;
  for (const int n : {4, 8, 16, 32}) {
    const SwarmFigures f = SwarmCycles(scene, n, std::max(1, configs / 4));
    const double mean = Mean(f.cycle_ms);
    if (n == 4) mean4 = mean;
    if (n == 32) {
      mean32 = mean;
      st.ms = f.cycle_ms;
    }
    teams.push_back({{"drones", n},
                     {"cycle_ms_mean", mean},
                     {"cycle_ms_p50", Percentile(f.cycle_ms, 0.50)},
                     {"cycle_ms_p99", Percentile(f.cycle_ms, 0.99)},
                     {"intake_us_per_sample", f.intake_us_per_sample},
                     {"decide_ms_mean", f.decide_ms_mean},
                     {"plan_ms_mean", f.plan_ms_mean},
                     {"cycles", f.cycle_ms.size()}});
  }
  st.extra["teams"] = teams;
  st.extra["mean_ratio_32_to_4"] = mean4 > 0.0 ? mean32 / mean4 : 0.0;
  return st;
}

// A local front-end search of about 5 m: start with >= 0.5 m clearance and a small random
// velocity, goal free in the r_s grid, 4.5-5.5 m away. Only Search is timed.
Stats BenchHybridAStar(const Scene& scene, int configs) {
  constexpr double kStartClearanceM = 0.5;
  constexpr double kStartSpeedMaxMps = 0.3;
  constexpr double kGoalDistanceMinM = 4.5;
  constexpr double kGoalDistanceMaxM = 5.5;
  Stats st;
  sprr::planner::HybridAStar search(sprr::planner::HybridAStarConfig{});
  sprr::planner::HybridAStarResult result;
  const sprr::Box inner = scene.world.bounds.Inflated(-kStartClearanceM);
  std::uniform_real_distribution<double> ux(inner.min.x(), inner.max.x());
  std::uniform_real_distribution<double> uy(inner.min.y(), inner.max.y());
  std::uniform_real_distribution<double> uz(inner.min.z(), inner.max.z());
  std::uniform_real_distribution<double> ud(kGoalDistanceMinM, kGoalDistanceMaxM);
  std::vector<double> expanded;
  int successes = 0;
  for (int c = 0; c < configs; ++c) {
    std::mt19937_64 rng(2000 + static_cast<std::uint64_t>(c));
    Eigen::Vector3d start;
    do {
      start = {ux(rng), uy(rng), uz(rng)};
    } while (scene.map.NearestDistance(start) < kStartClearanceM ||
             scene.world.InsideObstacle(start) || !scene.voxels_rs.IsFree(start));
    Eigen::Vector3d goal;
    do {
      goal = start + ud(rng) * RandomDirection(rng);
    } while (!scene.voxels_rs.IsFree(goal) || scene.world.InsideObstacle(goal));
    const Eigen::Vector3d v0 = RandomVector(rng, kStartSpeedMaxMps);
    st.ms.push_back(TimeMs([&] { search.Search(scene.voxels_rs, start, v0, goal, &result); }));
    if (result.status == sprr::planner::HybridAStarStatus::kSuccess) ++successes;
    expanded.push_back(result.nodes_expanded);
  }
  st.extra["success_fraction"] = static_cast<double>(successes) / configs;
  st.extra["nodes_expanded_p50"] = Percentile(expanded, 0.50);
  st.extra["nodes_expanded_p99"] = Percentile(expanded, 0.99);
  return st;
}

// The MINCO stages' problem c: a local plan inside a real SPRR (r_s = 0.3, default params) of
// drone c mod N of start configuration c, from its position with a random velocity and
// acceleration to the region's closest point to a target 3-5 m away. False when that drone's
// region is unusable.
bool MincoProblem(const Scene& scene, int c, sprr::planner::SprrBuilder* builder,
                  sprr::planner::Region* region, sprr::planner::TrajectoryRequest* request) {
  constexpr double kStartSpeedMaxMps = 0.8;
  constexpr double kStartAccelMaxMps2 = 1.0;
  constexpr double kTargetDistanceMinM = 3.0;
  constexpr double kTargetDistanceMaxM = 5.0;
  const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
  std::mt19937_64 rng(3000 + static_cast<std::uint64_t>(c));
  const std::size_t k = static_cast<std::size_t>(c) % all.size();
  builder->Build(all[k], PeersOf(all, k), region);
  if (!region->usable()) return false;
  std::uniform_real_distribution<double> ud(kTargetDistanceMinM, kTargetDistanceMaxM);
  request->start_p = all[k].position;
  request->start_v = RandomVector(rng, kStartSpeedMaxMps);
  request->start_a = RandomVector(rng, kStartAccelMaxMps2);
  request->goal_p = region->polytope.ClosestPoint(all[k].position + ud(rng) * RandomDirection(rng));
  request->halfspaces = region->halfspaces;
  return true;
}

// MINCO on MincoProblem's problems from the straight-line guess, 6 pieces. Only Solve is timed.
Stats BenchMinco(const Scene& scene, int configs) {
  constexpr int kNumPieces = 6;
  Stats st;
  sprr::planner::SprrBuilder builder(&scene.map, {});
  sprr::planner::Region region;
  sprr::planner::TrajectoryOptimizerConfig oc;
  oc.num_pieces = kNumPieces;
  sprr::planner::TrajectoryOptimizer optimizer(oc);
  sprr::planner::TrajectoryRequest request;
  std::vector<double> iterations;
  std::vector<double> eval_fraction;
  double max_violation = 0.0;
  int converged = 0, infeasible = 0;
  for (int c = 0; c < configs; ++c) {
    if (!MincoProblem(scene, c, &builder, &region, &request)) continue;
    sprr::planner::OptimizerResult result;
    st.ms.push_back(TimeMs([&] { result = optimizer.Solve(request); }));
    iterations.push_back(result.iterations);
    if (result.solve_time_s > 0.0)
      eval_fraction.push_back(result.evaluation_time_s / result.solve_time_s);
    if (result.status == sprr::planner::OptimizerStatus::kConverged) ++converged;
    if (result.status == sprr::planner::OptimizerStatus::kInfeasible) ++infeasible;
    if (result.status != sprr::planner::OptimizerStatus::kBadInput)
      max_violation = std::max(max_violation, result.check.max_violation_m);
  }
  const double n = std::max<double>(1.0, static_cast<double>(st.ms.size()));
  st.extra["num_pieces"] = kNumPieces;
  st.extra["iterations"] = Percentile(iterations, 0.50);
  st.extra["iterations_p99"] = Percentile(iterations, 0.99);
  st.extra["max_violation_m"] = max_violation;
  st.extra["converged_fraction"] = converged / n;
  st.extra["infeasible_fraction"] = infeasible / n;
  st.extra["evaluation_time_fraction_p50"] = Percentile(eval_fraction, 0.50);
  return st;
}

// MINCO's optimality and honesty per number of pieces M = 1..6: BenchMinco's problems, each
// solved with the default config (timed) and then re-solved tightly (not timed), warm-started
// from the default result: tolerances near machine precision, L-BFGS memory 20, up to 500
// more iterations; its penalised cost J is the reference, the local optimum the default
// result stopped short of (it can only be lower than the result's: the re-solve starts there).
// within_1pct_fraction compares the penalised cost J (what L-BFGS minimises);
// objective_within_1pct_fraction the unpenalised objective (jerk energy + rho T) of the two
// trajectories. A result is infeasible when, sampled every 1 ms, it breaks the local
// planner's default acceptance (LocalPlannerConfig: 1 cm outside a face beyond the start's
// own violation + 1 mm, 2 % over v_max, 5 % over a_max): converged_infeasible counts those
// that MINCO reported converged and must be 0.
Stats BenchMincoPieces(const Scene& scene, int configs) {
  constexpr int kMaxPieces = 6;
  constexpr double kWithin = 0.01;
  constexpr double kCheckDtS = 1e-3;
  constexpr double kStartSlackM = 1e-3;  // as LocalPlanner's
  constexpr int kTightIterations = 500;
  constexpr int kTightRank = 20;
  const int problems = std::max(1, configs / 2);
  Stats st;
  sprr::planner::SprrBuilder builder(&scene.map, {});
  sprr::planner::Region region;
  // The problems, shared by every M.
  std::vector<sprr::planner::TrajectoryRequest> requests;
  for (int c = 0; static_cast<int>(requests.size()) < problems && c < 10 * problems; ++c) {
    sprr::planner::TrajectoryRequest request;
    if (MincoProblem(scene, c, &builder, &region, &request)) requests.push_back(std::move(request));
  }
  const sprr::planner::LocalPlannerConfig acceptance;
  nlohmann::json per_m = nlohmann::json::array();
  for (int m = 1; m <= kMaxPieces; ++m) {
    sprr::planner::TrajectoryOptimizerConfig oc;
    oc.num_pieces = m;
    sprr::planner::TrajectoryOptimizerConfig tight = oc;
    tight.function_tolerance = 1e-15;
    tight.gradient_tolerance = 1e-12;
    tight.parameter_tolerance = 1e-15;
    tight.max_iterations = kTightIterations;
    tight.lbfgs_rank = kTightRank;
    sprr::planner::TrajectoryOptimizer optimizer(oc);
    sprr::planner::TrajectoryOptimizer reference(tight);
    std::vector<double> ms, cpu_ms, iterations, gap;
    std::map<std::string, int> statuses;
    int within = 0, objective_within = 0, infeasible = 0, converged_infeasible = 0;
    for (const auto& request : requests) {
      sprr::planner::OptimizerResult result;
      const double cpu0_ms = ThreadCpuMs();
      const double t_ms = TimeMs([&] { result = optimizer.Solve(request); });
      cpu_ms.push_back(ThreadCpuMs() - cpu0_ms);
      ms.push_back(t_ms);
      st.ms.push_back(t_ms);
      iterations.push_back(result.iterations);
      ++statuses[sprr::planner::ToString(result.status)];
      if (result.trajectory.empty()) continue;
      double start_violation_m = 0.0;
      for (const auto& h : request.halfspaces)
        start_violation_m = std::max(start_violation_m, h.SignedDistance(request.start_p));
      const auto check =
          sprr::planner::CheckTrajectory(result.trajectory, request.halfspaces, kCheckDtS);
      const bool usable =
          check.max_violation_m <=
              std::max(acceptance.max_violation_m, start_violation_m + kStartSlackM) &&
          check.max_speed_mps <= (1.0 + acceptance.speed_tolerance) * oc.v_max_mps &&
          check.max_accel_mps2 <= (1.0 + acceptance.accel_tolerance) * oc.a_max_mps2;
      if (!usable) ++infeasible;
      if (!usable && result.status == sprr::planner::OptimizerStatus::kConverged)
        ++converged_infeasible;

      sprr::planner::TrajectoryWarmStart warm;
      warm.durations.resize(m);
      warm.waypoints.resize(3, m - 1);
      double t_s = 0.0;
      for (int i = 0; i < m; ++i) {
        t_s += result.trajectory.PieceDuration(i);
        warm.durations[i] = result.trajectory.PieceDuration(i);
        if (i + 1 < m) warm.waypoints.col(i) = result.trajectory.Position(t_s);
      }
      const auto tight_warm = reference.Solve(request, &warm);
      const auto objective = [&](const sprr::planner::OptimizerResult& r) {
        return r.trajectory.JerkEnergy() + oc.rho * r.trajectory.Duration();
      };
      double best = result.cost;
      double best_objective = objective(result);
      if (!tight_warm.trajectory.empty() && tight_warm.cost < best) {
        best = tight_warm.cost;
        best_objective = objective(tight_warm);
      }
      gap.push_back(result.cost / best - 1.0);
      if (result.cost <= (1.0 + kWithin) * best) ++within;
      if (objective(result) <= (1.0 + kWithin) * best_objective) ++objective_within;
    }
    const double n = std::max<double>(1.0, static_cast<double>(requests.size()));
    nlohmann::json row;
    row["num_pieces"] = m;
    row["samples"] = requests.size();
    row["p50_ms"] = Percentile(ms, 0.50);
    row["p99_ms"] = Percentile(ms, 0.99);
    row["cpu_p50_ms"] = Percentile(cpu_ms, 0.50);
    row["cpu_p99_ms"] = Percentile(cpu_ms, 0.99);
    row["iterations_p50"] = Percentile(iterations, 0.50);
    row["iterations_p99"] = Percentile(iterations, 0.99);
    row["within_1pct_fraction"] = within / n;
    row["objective_within_1pct_fraction"] = objective_within / n;
    row["cost_gap_p99"] = Percentile(gap, 0.99);
    row["cost_gap_max"] = Percentile(gap, 1.0);
    for (const auto& [name, count] : statuses) row[name] = count;
    row["infeasible_by_check"] = infeasible;
    row["converged_infeasible"] = converged_infeasible;
    per_m.push_back(row);
  }
  st.extra["per_num_pieces"] = per_m;
  return st;
}

// One drone's whole replan as the trajectory-fidelity closed loop does it (RunTracked): Decide
// (SPRR, strategy, route) then LocalPlanner::Plan (Hybrid-A* + MINCO) from the drone's
// position with a random velocity and acceleration. Drones and planners persist across
// configurations, so routes are cached as in flight, but each configuration is new, so a
// blocked pursuer mostly plans its route anew (the worst case of a cycle).
Stats BenchReplanCycle(const Scene& scene, int configs) {
  constexpr double kStartSpeedMaxMps = 0.8;
  constexpr double kStartAccelMaxMps2 = 1.0;
  const auto tc = sprr::agents::MissionConfig::ForFidelity(sprr::dynamics::Fidelity::kTrajectory);
  const std::size_t count = static_cast<std::size_t>(scene.num_pursuers) + 1;
  std::vector<DroneLogic> drones;
  for (int k = 0; k < tc.num_drones(); ++k)
    drones.emplace_back(sprr::agents::DroneConfigFor(tc, k), &scene.planning.tree,
                        &scene.planning.route_voxels);
  std::vector<std::unique_ptr<sprr::planner::LocalPlanner>> planners;
  for (std::size_t k = 0; k < count; ++k)
    planners.push_back(std::make_unique<sprr::planner::LocalPlanner>(
        &scene.planning.route_voxels, sprr::agents::LocalPlannerFor(tc)));
  Stats st;
  std::vector<double> decide_ms;
  std::vector<double> front_ms;
  std::vector<double> back_ms;
  int ok = 0;
  int braking = 0;
  int unusable = 0;
  std::vector<AgentPosition> peers;
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    std::mt19937_64 rng(4000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k < count; ++k) {
      peers = PeersOf(all, k);
      const Eigen::Vector3d v = RandomVector(rng, kStartSpeedMaxMps);
      const Eigen::Vector3d a = RandomVector(rng, kStartAccelMaxMps2);
      double decide = 0.0;
      const sprr::planner::LocalPlan* plan = nullptr;
      st.ms.push_back(TimeMs([&] {
        const auto t0 = Clock::now();
        const auto& d = drones[k].Decide(all[k].position, peers);
        decide = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (drones[k].own_region().usable())
          plan = &planners[k]->Plan(all[k].position, v, a, d.goal.point, drones[k].own_region());
      }));
      decide_ms.push_back(decide);
      if (plan == nullptr) {
        ++unusable;
        continue;
      }
      front_ms.push_back(plan->front_end_ms);
      back_ms.push_back(plan->back_end_ms);
      if (plan->status == sprr::planner::LocalPlanStatus::kOk) ++ok;
      if (plan->status == sprr::planner::LocalPlanStatus::kBraking) ++braking;
    }
  }
  const double n = std::max<double>(1.0, static_cast<double>(st.ms.size()));
  st.extra["decide_ms_p50"] = Percentile(decide_ms, 0.50);
  st.extra["decide_ms_p99"] = Percentile(decide_ms, 0.99);
  st.extra["front_end_ms_p50"] = Percentile(front_ms, 0.50);
  st.extra["front_end_ms_p99"] = Percentile(front_ms, 0.99);
  st.extra["back_end_ms_p50"] = Percentile(back_ms, 0.50);
  st.extra["back_end_ms_p99"] = Percentile(back_ms, 0.99);
  st.extra["ok_fraction"] = ok / n;
  st.extra["braking_fraction"] = braking / n;
  st.extra["failed_fraction"] = (n - ok - braking - unusable) / n;
  st.extra["unusable_fraction"] = unusable / n;
  return st;
}

// The same cycle in flight: every drone's cycle at every replan of trajectory-fidelity trials
// (MCP evader, 30 s each), so routes are cached and start states are what flight produces.
Stats BenchReplanCycleInFlight(const Scene& scene, int configs) {
  auto tc = sprr::agents::MissionConfig::ForFidelity(sprr::dynamics::Fidelity::kTrajectory);
  tc.t_limit_s = 30.0;
  Stats st;
  const int trials = std::max(1, configs / 100);
  for (int s = 0; s < trials; ++s) {
    const auto start = sprr::agents::SampleStart(scene.world, scene.map, scene.num_pursuers,
                                                 100 + static_cast<std::uint64_t>(s));
    const auto r =
        sprr::agents::RunTrial(scene.planning, tc, start, sprr::agents::WithoutHistory());
    st.ms.insert(st.ms.end(), r.plan_ms.begin(), r.plan_ms.end());
  }
  st.extra["trials"] = trials;
  return st;
}

// One drone flying 60 s of the figure-eight (top speed 1 m/s) with FullVehicle, one Step per
// 500 Hz controller tick with a fresh reference. One sample is the wall time of a whole
// flight; the number of flights is configs / kConfigsPerFlight (at least one).
Stats BenchDynamics(const Scene&, int configs) {
  constexpr double kFlightS = 60.0;
  constexpr double kTickS = 0.002;
  constexpr int kConfigsPerFlight = 80;  // the default 400 configs give 5 flights
  constexpr double kHalfWidthM = 2.0;
  constexpr double kTopSpeedMps = 1.0;
  const int flights = std::max(1, configs / kConfigsPerFlight);
  const auto curve = sprr::dynamics::FigureEight::WithTopSpeed(kHalfWidthM, kTopSpeedMps);
  const int ticks = static_cast<int>(std::lround(kFlightS / kTickS));
  Stats st;
  std::vector<double> factors;
  double rms = 0.0;
  int faults = 0;
  for (int f = 0; f < flights; ++f) {
    sprr::dynamics::VehicleConfig vc;
    sprr::dynamics::FullVehicle vehicle(vc);
    // Start on the curve in its flat state: a perfect tracker stepped by a vanishing dt
    // lands on the reference with its attitude, body rates and rotor speeds.
    sprr::dynamics::TrajectoryVehicle perfect(vc.airframe);
    sprr::dynamics::QuadrotorState s;
    s.p_world = curve.At(0.0).p_world;
    perfect.Reset(s, 0.0);
    perfect.Step(curve.At(0.0), 1e-12);
    vehicle.Reset(perfect.state(), 0.0);
    double sum_sq = 0.0;
    const double ms = TimeMs([&] {
      for (int i = 0; i < ticks; ++i) {
        if (vehicle.Step(curve.At(i * kTickS), kTickS) != sprr::dynamics::Status::kOk) ++faults;
        sum_sq += (vehicle.state().p_world - curve.At((i + 1) * kTickS).p_world).squaredNorm();
      }
    });
    st.ms.push_back(ms);
    factors.push_back(kFlightS / (ms * 1e-3));
    rms = std::sqrt(sum_sq / ticks);
  }
  st.extra["realtime_factor"] = Percentile(factors, 0.50);
  st.extra["tracking_rms_m"] = rms;
  st.extra["simulated_s"] = kFlightS;
  st.extra["vehicle_faults"] = faults;
  return st;
}

// dds_state_latency: a ping-pong of the state topic between this process and a child (this
// binary with --dds-echo), both through DdsNode's publishing, conversion and validation, on
// loopback UDP as the default scenario runs. The child republishes each sample of drone 0 as
// drone 1 with the same stamp; one way is half the round trip.
constexpr int kBenchDomain = 230;
/// Between pings: 500 Hz, ten times the state rate, each sample on an idle link.
constexpr std::int64_t kPingGapNs = 2'000'000;

sprr::agents::Scenario EchoScenario() {
  sprr::agents::Scenario sc;
  sc.mission.num_pursuers = 1;  // drone 0 pings, drone 1 (the evader) echoes
  return sc;
}

/// pki: DDS Security's PKI folder, empty = off.
sprr::agents::DdsOptions EchoOptions(int self, const std::string& pki) {
  auto o = sprr::agents::DdsOptionsFor(EchoScenario(), kBenchDomain,
                                       sprr::agents::DroneParticipantId(self),
                                       "bench " + std::to_string(self));
  o.publish_state = true;
  o.subscribe_state = true;
  o.pki_dir = pki;
  return o;
}

/// This binary, for its child processes.
std::string SelfPath() { return std::filesystem::read_symlink("/proc/self/exe").string(); }

/// Forks this binary with args; the child dies with its parent.
pid_t StartChild(std::vector<std::string> args) {
  const pid_t child = fork();
  if (child == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    std::string self = SelfPath();
    std::vector<char*> argv = {self.data()};
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(self.c_str(), argv.data());
    _exit(127);
  }
  return child;
}

/// The echo child gives up after this long without a ping (its parent died, or it was started
/// by hand): it never waits for ever.
constexpr std::int64_t kEchoIdleNs = 10'000'000'000;

int RunDdsEcho(const std::string& pki) {
  using namespace sprr::agents;
  InstallStopHandlers();
  std::unique_ptr<DdsNode> node;
  std::atomic<std::int64_t> last_ping_ns{SystemNowNs()};
  DdsHandlers h;
  h.on_state = [&node, &last_ping_ns](const StateMsg& m, std::int64_t received_ns) {
    last_ping_ns = received_ns;
    StateMsg echo = m;
    echo.id = 1;
    echo.role = Role::kEvader;
    if (node) node->Publish(echo);
  };
  node = std::make_unique<DdsNode>(EchoOptions(1, pki),
                                   ValidationLimitsFor(EchoScenario().mission, 1), h);
  bool idle = false;
  while (!StopRequested() && !idle) {
    sprr::agents::SystemClock().SleepUntilNs(SystemNowNs() + 10'000'000);
    idle = SystemNowNs() - last_ping_ns > kEchoIdleNs;
  }
  node.reset();
  if (idle) {
    std::fprintf(stderr,
                 "sprr_bench --dds-echo: no ping for %.0f s (this is dds_state_latency's own "
                 "child process)\n",
                 1e-9 * static_cast<double>(kEchoIdleNs));
    return kExitBadInput;
  }
  return 0;
}

/// The state latency (one way, ms) through an echo child, with DDS Security when pki is set.
Stats StateLatency(int configs, const std::string& pki) {
  using namespace sprr::agents;
  Stats st;
  std::vector<std::string> args = {"--dds-echo"};
  if (!pki.empty()) args.insert(args.end(), {"--pki", pki});
  const pid_t child = StartChild(args);
  std::mutex mutex;
  std::condition_variable cv;
  std::uint32_t echoed = 0;
  std::int64_t echo_rx_ns = 0;
  DdsHandlers h;
  h.on_state = [&](const StateMsg& m, std::int64_t received_ns) {
    std::lock_guard<std::mutex> lock(mutex);
    echoed = m.seq;
    echo_rx_ns = received_ns;
    cv.notify_all();
  };
  {
    DdsNode node(EchoOptions(0, pki), ValidationLimitsFor(EchoScenario().mission, 0), h);
    const std::int64_t deadline = SystemNowNs() + 10'000'000'000;
    while (node.MatchedPeers() == 0 && SystemNowNs() < deadline)
      sprr::agents::SystemClock().SleepUntilNs(SystemNowNs() + 10'000'000);
    constexpr int kWarmup = 50;
    const int samples = std::max(100, 5 * configs);
    StateMsg ping;
    ping.id = 0;
    ping.p = sprr::Box::DefaultWorld().Center();
    ping.health = Health::kFlying;
    int lost = 0;
    std::vector<double> rtt;
    for (int i = 0; i < samples + kWarmup; ++i) {
      ping.seq = static_cast<std::uint32_t>(i + 1);
      ping.stamp_ns = SystemNowNs();
      node.Publish(ping);
      std::unique_lock<std::mutex> lock(mutex);
      if (!cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return echoed == ping.seq; })) {
        ++lost;
        continue;
      }
      if (i >= kWarmup) rtt.push_back(1e-6 * static_cast<double>(echo_rx_ns - ping.stamp_ns));
      lock.unlock();
      sprr::agents::SystemClock().SleepUntilNs(SystemNowNs() + kPingGapNs);
    }
    for (double r : rtt) st.ms.push_back(0.5 * r);
    st.extra["round_trip_ms_p50"] = Percentile(rtt, 0.50);
    st.extra["round_trip_ms_p99"] = Percentile(rtt, 0.99);
    st.extra["lost"] = lost;
    st.extra["p90_ms"] = Percentile(st.ms, 0.90);
    st.extra["transport"] = "udp loopback";
  }
  kill(child, SIGTERM);
  int status = 0;
  waitpid(child, &status, 0);
  return st;
}

Stats BenchDdsStateLatency(const Scene&, int configs) { return StateLatency(configs, ""); }

// dds_security: what DDS Security costs a drone. The state latency as dds_state_latency measures
// it, and the CPU of a team's traffic: kTrafficDrones processes, each publishing what a drone
// publishes (state at 50 Hz, region and trajectory at 10 Hz) and reading what a drone reads
// (every state, the mission), for kTrafficS; both with security off and on, in one run.
constexpr int kTrafficDomain = 231;
constexpr int kTrafficDrones = 5;
constexpr double kTrafficS = 10.0;

sprr::agents::Scenario TrafficScenario() {
  sprr::agents::Scenario sc;
  sc.mission.num_pursuers = kTrafficDrones - 1;
  return sc;
}

/// One drone's traffic (a child process: --dds-traffic K).
int RunDdsTraffic(int id, const std::string& pki) {
  using namespace sprr::agents;
  InstallStopHandlers();
  const Scenario sc = TrafficScenario();
  DdsOptions o =
      DdsOptionsFor(sc, kTrafficDomain, DroneParticipantId(id), "traffic " + std::to_string(id));
  o.pki_dir = pki;
  DdsExchange exchange(o, ValidationLimitsFor(sc.mission, id));
  const Eigen::Vector3d centre = sprr::Box::DefaultWorld().Center();
  StateMsg state;
  state.id = id;
  state.role = sc.RoleOf(id);
  state.health = Health::kFlying;
  state.p = centre + Eigen::Vector3d(id, 0.0, 0.0);
  RegionMsg region;  // about the size of a region among obstacles
  region.id = id;
  region.role = state.role;
  region.halfspaces.resize(40);
  for (auto& h : region.halfspaces) {
    h.normal = Eigen::Vector3d::UnitX();
    h.offset = 1.0;
  }
  TrajectoryMsg trajectory;
  trajectory.id = id;
  for (int piece = 0; piece < 6; ++piece)
    trajectory.trajectory.AddPiece(0.5, sprr::planner::Trajectory::Coeffs::Zero());
  SystemClock clock;
  std::vector<StateMsg> peers;
  const std::int64_t start = clock.NowNs();
  std::uint32_t tick = 0;
  for (std::int64_t t = start; t < start + SecondsToNs(kTrafficS) && !StopRequested();
       t += 20'000'000) {
    clock.SleepUntilNs(t);
    ++tick;
    state.seq = tick;
    state.stamp_ns = clock.NowNs();
    for (int k = 0; k < 3; ++k) state.p[k] = centre[k] + (k == 0 ? id : 0.0);
    exchange.Publish(state);
    if (tick % 5 == 0) {
      region.seq = trajectory.seq = tick / 5;
      region.stamp_ns = trajectory.stamp_ns = state.stamp_ns;
      exchange.Publish(region);
      exchange.Publish(trajectory);
    }
    exchange.PeerStates(&peers);
  }
  return 0;
}

/// CPU per drone (% of one core, mean over the team) of the team's traffic.
double TrafficCpuPercent(const std::string& pki) {
  std::vector<pid_t> children;
  for (int k = 0; k < kTrafficDrones; ++k) {
    std::vector<std::string> args = {"--dds-traffic", std::to_string(k)};
    if (!pki.empty()) args.insert(args.end(), {"--pki", pki});
    children.push_back(StartChild(args));
  }
  double cpu_s = 0.0;
  for (const pid_t child : children) {
    int status = 0;
    rusage usage{};
    wait4(child, &status, 0, &usage);
    cpu_s += static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
             1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  }
  return 100.0 * cpu_s / (kTrafficDrones * kTrafficS);
}

/// dds_security's PKI when --pki is given to the benchmark itself (e.g. one with another
/// governance); empty: a fresh one.
std::string g_given_pki;  // NOLINT: set once in main before any stage runs

/// A fresh PKI for the benchmark's drones (make-pki.sh next to this binary), removed with it.
struct BenchPki {
  std::filesystem::path dir;
  bool own = true;
  BenchPki() {
    if (!g_given_pki.empty()) {
      dir = g_given_pki;
      own = false;
      return;
    }
    dir = std::filesystem::temp_directory_path() / ("sprr_bench_pki_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir);
    const std::string script =
        (std::filesystem::path(SelfPath()).parent_path() / "sprr-make-pki.sh").string();
    const std::string cmd = script + " --out " + dir.string() + " --drones " +
                            std::to_string(kTrafficDrones) + " > /dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("sprr_bench: " + cmd + " failed");
  }
  ~BenchPki() {
    if (own) std::filesystem::remove_all(dir);
  }
  BenchPki(const BenchPki&) = delete;
  BenchPki& operator=(const BenchPki&) = delete;
};

Stats BenchDdsSecurity(const Scene&, int configs) {
  const BenchPki pki;
  const Stats open = StateLatency(configs, "");
  Stats st = StateLatency(configs, pki.dir.string());
  st.extra["unsecured_p50_ms"] = Percentile(open.ms, 0.50);
  st.extra["unsecured_p99_ms"] = Percentile(open.ms, 0.99);
  const double cpu_open = TrafficCpuPercent("");
  const double cpu_secured = TrafficCpuPercent(pki.dir.string());
  st.extra["traffic_drones"] = kTrafficDrones;
  st.extra["traffic_s"] = kTrafficS;
  st.extra["cpu_percent_per_drone_unsecured"] = cpu_open;
  st.extra["cpu_percent_per_drone_secured"] = cpu_secured;
  st.extra["cpu_ratio"] = cpu_open > 0.0 ? cpu_secured / cpu_open : 0.0;
  st.extra["security"] = "PKI-DH, Access-Permissions, AES-GCM-GMAC (governance of make-pki.sh)";
  return st;
}

// host_timer: what this host does to a lone real-time loop, the yardstick for the control loops'
// missed deadlines (README, "Large swarms"). One thread at the control loop's SCHED_FIFO
// priority (normally scheduled where that is refused: "scheduler" says) sleeps on a 500 Hz
// grid with the drones' own clock, configs x 25 ticks (10,000, 20 s, by default); a sample
// is how late a tick woke, and a tick later than the period is missed, as DeadlineMeter
// counts them. Nothing else of the benchmark runs meanwhile.
const double kTimerPeriodS = 1.0 / sprr::agents::MissionConfig{}.control_rate_hz;
constexpr int kTimerTicksPerConfig = 25;
constexpr int kTimerPriority = sprr::agents::kDefaultControlPriority;

Stats BenchHostTimer(const Scene&, int configs) {
  Stats st;
  const int ticks = configs * kTimerTicksPerConfig;
  st.ms.reserve(static_cast<std::size_t>(ticks));
  std::string scheduler = "SCHED_FIFO " + std::to_string(kTimerPriority);
  std::thread loop([&] {
    std::string error;
    if (!sprr::agents::SetRealtimePriority(kTimerPriority, &error)) scheduler = "normal: " + error;
    sprr::agents::SystemClock clock;
    const std::int64_t period_ns = sprr::agents::SecondsToNs(kTimerPeriodS);
    const std::int64_t t0 = clock.NowNs() + period_ns;
    for (int k = 0; k < ticks; ++k) {
      const std::int64_t due = t0 + k * period_ns;
      clock.SleepUntilNs(due);
      st.ms.push_back(1e-6 * static_cast<double>(clock.NowNs() - due));
    }
  });
  loop.join();
  const auto missed = std::count_if(st.ms.begin(), st.ms.end(),
                                    [](double late_ms) { return late_ms > 1e3 * kTimerPeriodS; });
  st.extra["period_ms"] = 1e3 * kTimerPeriodS;
  st.extra["ticks"] = ticks;
  st.extra["missed"] = missed;
  st.extra["missed_fraction"] = ticks > 0 ? static_cast<double>(missed) / ticks : 0.0;
  st.extra["scheduler"] = scheduler;
  return st;
}

// host_stalls: what the host does to this machine when every one of its CPUs is busy, the
// other yardstick (README, "Large swarms"). One normally scheduled thread pinned to each CPU
// this process may use reads the drones' clock without pause for configs x 75 ms (30 s by
// default); a sample is a gap of more than 1 ms between two reads: time that CPU did not run
// the thread. The guest's own scheduler takes a few such gaps; a host that stops a busy virtual
// machine shows gaps of tens of ms or more. Nothing else of the benchmark runs meanwhile.
constexpr double kStallSpinSPerConfig = 0.075;
constexpr double kStallGapMs = 1.0;

Stats BenchHostStalls(const Scene&, int configs) {
  const std::vector<int> cpus = sprr::agents::AllowedCpus();
  const double spin_s = configs * kStallSpinSPerConfig;
  std::vector<std::vector<double>> gaps(cpus.size());
  std::vector<double> ran(cpus.size(), 0.0);
  std::vector<std::thread> spinners;
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    spinners.emplace_back([&, i] {
      std::string error;
      if (!sprr::agents::PinToCpu(cpus[i], &error)) return;
      sprr::agents::SystemClock clock;
      const std::int64_t t0 = clock.NowNs();
      const std::int64_t end = t0 + sprr::agents::SecondsToNs(spin_s);
      std::int64_t last = t0, away_ns = 0;
      for (std::int64_t now = t0; now < end; now = clock.NowNs()) {
        const double gap_ms = 1e-6 * static_cast<double>(now - last);
        if (gap_ms > kStallGapMs) {
          gaps[i].push_back(gap_ms);
          away_ns += now - last;
        }
        last = now;
      }
      ran[i] = 1.0 - static_cast<double>(away_ns) / static_cast<double>(end - t0);
    });
  }
  for (std::thread& t : spinners) t.join();
  Stats st;
  for (const std::vector<double>& g : gaps) st.ms.insert(st.ms.end(), g.begin(), g.end());
  st.extra["cpus"] = cpus.size();
  st.extra["spin_s"] = spin_s;
  st.extra["ran_fraction_min"] = ran.empty() ? 0.0 : *std::min_element(ran.begin(), ran.end());
  st.extra["gaps_over_50ms"] =
      std::count_if(st.ms.begin(), st.ms.end(), [](double gap_ms) { return gap_ms > 50.0; });
  return st;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sprr_bench: wall-clock percentiles of the SPRR stack's stages on the default map"};
  bool json = false;
  std::vector<std::string> stages;
  int configs = 400;
  app.add_flag("--json", json, "print one JSON object per stage and line");
  app.add_option("--stage", stages, "run only these stages (default: all)");
  app.add_option("--configs", configs, "random configurations per stage")
      ->check(CLI::PositiveNumber);
  bool dds_echo = false;
  int dds_traffic = -1;
  std::string pki;
  app.add_flag("--dds-echo", dds_echo, "internal: the echo process of dds_state_latency");
  app.add_option("--dds-traffic", dds_traffic, "internal: drone K's traffic in dds_security");
  app.add_option("--pki", pki,
                 "dds_security: use this PKI (make-pki.sh, drones 0..4) instead of a fresh one");
  if (const int code = sprr::agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (dds_echo) return RunDdsEcho(pki);
  if (dds_traffic >= 0) return RunDdsTraffic(dds_traffic, pki);
  g_given_pki = pki;

  const Scene scene;
  using Bench = std::function<Stats(const Scene&, int)>;
  const std::vector<std::pair<std::string, Bench>> all = {
      {"sprr_strategy", BenchSprrStrategy},
      {"swarm", BenchSwarm},
      {"sprr_obstacle_halfspaces", BenchObstacles},
      {"clearance", BenchClearance},
      {"route", BenchRoute},
      {"sprr_polytope", BenchPolytope},
      {"hybrid_astar", BenchHybridAStar},
      {"minco", BenchMinco},
      {"minco_pieces", BenchMincoPieces},
      {"replan_cycle", BenchReplanCycle},
      {"replan_cycle_in_flight", BenchReplanCycleInFlight},
      {"dynamics", BenchDynamics},
      {"dds_state_latency", BenchDdsStateLatency},
      {"dds_security", BenchDdsSecurity},
      {"host_timer", BenchHostTimer},
      {"host_stalls", BenchHostStalls},
  };
  for (const auto& wanted : stages) {
    const auto known = [&](const auto& stage) { return stage.first == wanted; };
    if (std::none_of(all.begin(), all.end(), known)) {
      std::cerr << "sprr_bench: unknown stage '" << wanted << "'\n";
      return 2;
    }
  }
  for (const auto& [name, bench] : all) {
    if (!stages.empty() && std::find(stages.begin(), stages.end(), name) == stages.end()) continue;
    bench(scene, std::max(1, configs / 10));  // warm caches and buffers
    Stats st = bench(scene, configs);
    nlohmann::json out = st.extra;
    out["stage"] = name;
    out["p50_ms"] = Percentile(st.ms, 0.50);
    out["p99_ms"] = Percentile(st.ms, 0.99);
    out["max_ms"] = Percentile(st.ms, 1.0);
    out["samples"] = st.ms.size();
    if (json) {
      std::cout << out.dump() << std::endl;
    } else {
      std::printf("%-26s p50 %8.4f ms  p99 %8.4f ms  (%zu samples)\n", name.c_str(),
                  out["p50_ms"].get<double>(), out["p99_ms"].get<double>(), st.ms.size());
      if (out.contains("per_num_pieces"))
        for (const auto& row : out["per_num_pieces"]) std::printf("  %s\n", row.dump().c_str());
    }
  }
  return 0;
}
