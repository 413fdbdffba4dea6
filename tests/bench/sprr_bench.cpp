// sprr_bench: wall-clock percentiles of the stages of a drone's cycle on the default map.
// Performance targets live here, never in tests (DESIGN/STYLE: benchmarks apart from tests).
//
//   build/bin/sprr_bench --json            all stages, one JSON object per line
//   build/bin/sprr_bench --stage minco     one stage
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sprr/agents/closed_loop.h"
#include "sprr/agents/drone_logic.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/obstacle_halfspaces.h"
#include "sprr/perception/world.h"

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

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

template <typename F>
double TimeMs(F&& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// The default scene: the default map, 4 pursuers and 1 evader at random free positions.
struct Scene {
  sprr::perception::World world = sprr::perception::GenerateWorld({});
  sprr::agents::PlanningMap planning{world.points, world.bounds};
  const sprr::perception::KdTree& map = planning.tree;
  int num_pursuers = 4;

  std::vector<AgentPosition> Config(std::uint64_t seed) const {
    sprr::agents::StartSampling s;
    s.min_clearance_m = 0.5;
    s.min_pursuer_gap_m = 1.0;
    s.min_evader_gap_m = 1.5;
    const auto start = sprr::agents::SampleStart(world, map, num_pursuers, seed, s);
    std::vector<AgentPosition> all;
    for (int k = 0; k < num_pursuers; ++k)
      all.push_back({k, Role::kPursuer, start.pursuers[static_cast<std::size_t>(k)]});
    all.push_back({num_pursuers, Role::kEvader, start.evader});
    return all;
  }

  /// The drones of the scene; with routing, a pursuer whose way is blocked also plans a route.
  std::vector<DroneLogic> Drones(bool routing) const {
    std::vector<DroneLogic> drones;
    for (int k = 0; k <= num_pursuers; ++k) {
      DroneConfig c;
      c.id = k;
      c.role = k < num_pursuers ? Role::kPursuer : Role::kEvader;
      c.sprr.r_safe_m = sprr::agents::TrialConfig{}.r_plan_m();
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
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k < all.size(); ++k) {
      const auto peers = PeersOf(all, k);
      st.ms.push_back(TimeMs([&] { drones[k].Decide(all[k].position, peers); }));
    }
  }
  return st;
}

Stats BenchSwarm(const Scene& scene, int configs) {
  Stats st;
  auto drones = scene.Drones(false);
  std::vector<std::vector<AgentPosition>> peers(drones.size());
  for (int c = 0; c < configs; ++c) {
    const auto all = scene.Config(1000 + static_cast<std::uint64_t>(c));
    for (std::size_t k = 0; k < all.size(); ++k) peers[k] = PeersOf(all, k);
    st.ms.push_back(TimeMs([&] {
      for (std::size_t k = 0; k < all.size(); ++k) drones[k].Decide(all[k].position, peers[k]);
    }));
  }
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
  CLI11_PARSE(app, argc, argv);

  const Scene scene;
  using Bench = std::function<Stats(const Scene&, int)>;
  const std::vector<std::pair<std::string, Bench>> all = {
      {"sprr_strategy", BenchSprrStrategy},
      {"swarm_sprr_strategy", BenchSwarm},
      {"sprr_obstacle_halfspaces", BenchObstacles},
      {"route", BenchRoute},
      {"sprr_polytope", BenchPolytope},
  };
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
    }
  }
  return 0;
}
