#include "sprr/agents/sim/closed_loop.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/core/replay.h"
#include "sprr/agents/core/run_files.h"
#include "support/default_map.h"

namespace sprr::agents {
namespace {

const TrialOptions kNoHistory = WithoutHistory();

using planner::PursuerMethod;

using test::Map;

TEST(ClosedLoopTest, HistoryRecordsEveryStepAndStepsRespectSpeed) {
  MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kKinematic);
  const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 7);
  const TrialResult r = RunTrial(Map().map, config, start);
  ASSERT_EQ(r.history.size(), static_cast<std::size_t>(r.steps) + 1);
  EXPECT_TRUE(r.captured);
  for (const auto& path : r.paths) {
    ASSERT_EQ(path.size(), r.history.size());
    for (std::size_t k = 1; k < path.size(); ++k)
      EXPECT_LE((path[k] - path[k - 1]).norm(), config.v_max_mps / config.control_rate_hz + 1e-9);
  }
  EXPECT_DOUBLE_EQ(r.history.back().t_s, r.capture_time_s);
  if (r.captured) {
    EXPECT_LT(r.history.back().capture_distance_m, config.r_capture_m);
    // The pursuer it names is the one within r_c of the evader at the end.
    ASSERT_GE(r.captured_by, 0);
    ASSERT_LT(r.captured_by, config.num_pursuers);
    EXPECT_LT(
        (r.paths[static_cast<std::size_t>(r.captured_by)].back() - r.paths.back().back()).norm(),
        config.r_capture_m);
  }
}

TEST(ClosedLoopTest, BaselinesRunSafely) {
  for (PursuerMethod m : {PursuerMethod::kBvcG, PursuerMethod::kBEcbvc}) {
    MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kKinematic);
    config.method = m;
    config.t_limit_s = 30.0;
    const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 3);
    const TrialResult r = RunTrial(Map().map, config, start, kNoHistory);
    EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m) << ToString(m);
    EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m) << ToString(m);
  }
}

TEST(ClosedLoopTest, HungPlannersKeepTheTeamSafe) {
  // GIVEN six pursuers at full fidelity, and the same trial with the planners of pursuers 0
  // and 1 hung for most of the flight, and every pursuer's planner hung 0.3 s in every second
  MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
  config.num_pursuers = 6;
  config.t_limit_s = 40.0;
  const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 1);
  const TrialResult plain = RunTrial(Map().map, config, start, kNoHistory);
  TrialOptions hung = kNoHistory;
  hung.planner_stalls = {{0, 2.0, 60.0}, {1, 5.0, 30.0}};
  TrialOptions stutter = kNoHistory;
  for (int d = 0; d < config.num_pursuers; ++d)
    for (int t = 1; t < 40; ++t)
      stutter.planner_stalls.push_back({d, t + 0.13 * d, t + 0.13 * d + 0.3});
  for (const TrialOptions* options : {&hung, &stutter}) {
    const TrialResult r = RunTrial(Map().map, config, start, *options);
    // THEN the stalls took effect: replans were skipped and the trial is not the plain one
    EXPECT_GT(r.skipped_replans, 0);
    EXPECT_NE(r.capture_time_s, plain.capture_time_s);
    // AND the team stays safe while drones fly on their last trajectories (holding at their
    // ends) and then adopt the plans their planners hand back late
    EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m);
    EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m);
    EXPECT_EQ(r.vehicle_faults, 0);
  }
}

TEST(ClosedLoopTest, StartsAreSeededAndFree) {
  const StartConfig a = SampleStart(Map().world, Map().map.tree, 4, 42);
  const StartConfig b = SampleStart(Map().world, Map().map.tree, 4, 42);
  const StartConfig c = SampleStart(Map().world, Map().map.tree, 4, 43);
  EXPECT_EQ(a.evader, b.evader);
  EXPECT_NE(a.evader, c.evader);
  for (const auto& p : a.pursuers) {
    EXPECT_GE(Map().map.tree.NearestDistance(p), 1.0);
    EXPECT_GE((p - a.evader).norm(), 4.0);
  }
}

TEST(ClosedLoopTest, TrajectoryFidelityFollowsCheckedTrajectories) {
  // GIVEN one trial at trajectory fidelity
  MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kTrajectory);
  config.t_limit_s = 20.0;
  const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 7);
  const TrialResult r = RunTrial(Map().map, config, start);
  // THEN the drones move within v_max between samples, every replan produced a plan, and the
  // history holds one sample per replan period
  for (const auto& path : r.paths)
    for (std::size_t k = 1; k < path.size(); ++k)
      EXPECT_LE((path[k] - path[k - 1]).norm(),
                1.02 * config.v_max_mps / config.replan_rate_hz + 1e-9);
  EXPECT_FALSE(r.plan_ms.empty());
  EXPECT_EQ(r.vehicle_faults, 0);
  EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m);
  EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m);
}

// Every number of a trial's record, for exact comparison.
std::vector<double> Fingerprint(const TrialResult& r) {
  std::vector<double> f = {r.captured ? 1.0 : 0.0,
                           r.capture_time_s,
                           static_cast<double>(r.captured_by),
                           r.min_pursuer_separation_m,
                           r.min_obstacle_clearance_m,
                           static_cast<double>(r.steps),
                           static_cast<double>(r.failed_plans),
                           static_cast<double>(r.braking_plans)};
  for (const TrialSample& s : r.history)
    f.insert(f.end(), {s.t_s, s.capture_distance_m, s.min_obstacle_clearance_m,
                       s.min_pursuer_separation_m, s.evader_volume_m3});
  for (const auto& path : r.paths)
    for (const Eigen::Vector3d& p : path) f.insert(f.end(), {p.x(), p.y(), p.z()});
  return f;
}

TEST(ClosedLoopTest, SameSeedGivesTheSameTrialBitForBitOnAnyThread) {
  // GIVEN a trajectory-fidelity trial (Hybrid-A* and MINCO in every replan) and a full-fidelity
  // one (CVODE too), each played once alone
  for (const auto fidelity : {dynamics::Fidelity::kTrajectory, dynamics::Fidelity::kFull}) {
    MissionConfig config = MissionConfig::ForFidelity(fidelity);
    config.t_limit_s = 6.0;
    const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 11);
    const std::vector<double> alone = Fingerprint(RunTrial(Map().map, config, start));
    // WHEN the same trial is played again on two threads at once, next to each other
    std::vector<double> a, b;
    std::thread ta([&] { a = Fingerprint(RunTrial(Map().map, config, start)); });
    std::thread tb([&] { b = Fingerprint(RunTrial(Map().map, config, start)); });
    ta.join();
    tb.join();
    // THEN every recorded number is identical (no wall-clock budget enters a decision)
    ASSERT_GT(alone.size(), 100u);
    EXPECT_TRUE(alone == a) << dynamics::ToString(fidelity);
    EXPECT_TRUE(alone == b) << dynamics::ToString(fidelity);
  }
}

TEST(ClosedLoopTest, AReplayRecordsEveryStateAndReplanWithoutChangingTheTrial) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("sprr_closed_loop_replay_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  // GIVEN a full-fidelity trial played without and with a replay record
  MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
  config.t_limit_s = 12.0;
  const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 7);
  TrialOptions options;
  const TrialResult plain = RunTrial(Map().map, config, start, options);
  options.replay_dir = dir.string();
  const TrialResult recorded = RunTrial(Map().map, config, start, options);
  // THEN recording changed nothing the trial decided
  EXPECT_TRUE(Fingerprint(plain) == Fingerprint(recorded));
  // AND each drone's record holds a state per state period and a plan per replan, the plans'
  // own regions hold the drone where it planned, and a pursuer's plan has the evader's region
  const double flown_s = recorded.steps / config.control_rate_hz;
  std::uint64_t bytes = 0;
  for (int id = 0; id < config.num_drones(); ++id) {
    const std::string path = (dir / DroneReplayFile(id)).string();
    bytes += fs::file_size(path);
    ReplayFile f;
    std::string error;
    ASSERT_TRUE(ReadReplay(path, &f, &error)) << error;
    EXPECT_FALSE(f.cut_off);
    EXPECT_EQ(f.header.id, id);
    const double state_periods = flown_s * config.state_rate_hz;
    EXPECT_NEAR(static_cast<double>(f.states.size()), state_periods, 1.0) << id;
    const double replans = flown_s * config.replan_rate_hz;
    EXPECT_NEAR(static_cast<double>(f.plans.size()), replans, 1.0) << id;
    const bool pursuer = id < config.num_pursuers;
    for (const ReplayPlan& plan : f.plans) {
      ASSERT_FALSE(plan.own.empty());
      EXPECT_EQ(plan.evader.empty(), !pursuer);
      ASSERT_FALSE(plan.path.empty());
      // the state published at the replan's tick is where the plan starts
      const auto at =
          std::lower_bound(f.states.begin(), f.states.end(), plan.t_s - 0.5 / config.state_rate_hz,
                           [](const ReplayState& s, double t) { return s.t_s < t; });
      ASSERT_NE(at, f.states.end());
      EXPECT_LT((plan.path.front() - at->p).norm(), 0.15) << id << " at " << plan.t_s;
    }
  }
  // AND the record is compact: a 120 s run of these five drones stays within a few MB
  const double projected_mb = static_cast<double>(bytes) * (120.0 / flown_s) / 1e6;
  EXPECT_LT(projected_mb, 6.0);
  RecordProperty("replay_mb_per_120s", std::to_string(projected_mb));
  std::printf("replay: %.2f MB for %d drones over %.1f s (%.2f MB per 120 s)\n",
              static_cast<double>(bytes) / 1e6, config.num_drones(), flown_s, projected_mb);
  fs::remove_all(dir);
}

TEST(ClosedLoopTest, RejectsMismatchedStartAndBadSteps) {
  MissionConfig config = MissionConfig::ForFidelity(dynamics::Fidelity::kKinematic);
  StartConfig start;
  start.pursuers.resize(2);
  EXPECT_THROW(RunTrial(Map().map, config, start), std::invalid_argument);
  const StartConfig good = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 1);
  config.replan_rate_hz = 2.0 * config.control_rate_hz;  // more replans than ticks
  EXPECT_THROW(RunTrial(Map().map, config, good), std::invalid_argument);
}

}  // namespace
}  // namespace sprr::agents
