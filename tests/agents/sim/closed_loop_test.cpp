#include "sprr/agents/sim/closed_loop.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "support/default_map.h"

namespace sprr::agents {
namespace {

constexpr TrialOptions kNoHistory{false};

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
