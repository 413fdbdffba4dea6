#include "sprr/agents/closed_loop.h"

#include <gtest/gtest.h>

#include "sprr/perception/world.h"

namespace sprr::agents {
namespace {

using planner::EvaderPolicy;
using planner::PursuerMethod;

constexpr int kStarts = 20;

struct DefaultMap {
  perception::World world = perception::GenerateWorld({});
  PlanningMap map{world.points, world.bounds};
};

const DefaultMap& Map() {
  static const DefaultMap m;
  return m;
}

class KinematicCapture : public ::testing::TestWithParam<EvaderPolicy> {};

TEST_P(KinematicCapture, FourSprrPursuersCaptureFromTwentyStarts) {
  // GIVEN the default map, 4 SPRR pursuers and an evader with the policy under test
  TrialConfig config;
  config.policy = GetParam();
  config.record_history = false;
  for (int s = 0; s < kStarts; ++s) {
    const StartConfig start =
        SampleStart(Map().world, Map().map.tree, config.num_pursuers, 100 + s);
    // WHEN the kinematic closed loop runs
    const TrialResult r = RunKinematicTrial(Map().map, config, start);
    // THEN the evader is caught within the time limit, and safety held at every step
    EXPECT_TRUE(r.captured) << ToString(config.policy) << " start " << s << " not captured in "
                            << config.t_limit_s << " s";
    EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m) << "start " << s;
    EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m) << "start " << s;
    EXPECT_EQ(r.unusable_regions, 0) << "start " << s;
  }
}

INSTANTIATE_TEST_SUITE_P(Policies, KinematicCapture,
                         ::testing::Values(EvaderPolicy::kGreedy, EvaderPolicy::kMoveToCentroid,
                                           EvaderPolicy::kPotentialField),
                         [](const ::testing::TestParamInfo<EvaderPolicy>& param_info) {
                           return std::string(planner::ToString(param_info.param));
                         });

TEST(ClosedLoopTest, HistoryRecordsEveryStepAndStepsRespectSpeed) {
  TrialConfig config;
  const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 7);
  const TrialResult r = RunKinematicTrial(Map().map, config, start);
  ASSERT_EQ(r.history.size(), static_cast<std::size_t>(r.steps) + 1);
  for (const auto& path : r.paths) {
    ASSERT_EQ(path.size(), r.history.size());
    for (std::size_t k = 1; k < path.size(); ++k)
      EXPECT_LE((path[k] - path[k - 1]).norm(), config.v_max_mps * config.dt_s + 1e-9);
  }
  EXPECT_DOUBLE_EQ(r.history.back().t_s, r.capture_time_s);
  if (r.captured) {
    EXPECT_LT(r.history.back().capture_distance_m, config.r_capture_m);
  }
}

TEST(ClosedLoopTest, BaselinesRunSafely) {
  for (PursuerMethod m : {PursuerMethod::kBvcG, PursuerMethod::kBEcbvc}) {
    TrialConfig config;
    config.method = m;
    config.t_limit_s = 30.0;
    config.record_history = false;
    const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 3);
    const TrialResult r = RunKinematicTrial(Map().map, config, start);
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

TEST(ClosedLoopTest, RejectsMismatchedStart) {
  TrialConfig config;
  StartConfig start;
  start.pursuers.resize(2);
  EXPECT_THROW(RunKinematicTrial(Map().map, config, start), std::invalid_argument);
}

}  // namespace
}  // namespace sprr::agents
