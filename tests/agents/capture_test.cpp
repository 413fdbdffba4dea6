// The capture guarantees of the SPRR core, in closed loop on the default map: 4 SPRR pursuers
// catch each evader policy from 20 seeded starts within the time limit, and safety holds
// throughout. Labelled `slow` (about a minute at kinematic and a few at trajectory fidelity).
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "sprr/agents/closed_loop.h"
#include "sprr/perception/world.h"

namespace sprr::agents {
namespace {

using dynamics::Fidelity;
using planner::EvaderPolicy;

constexpr int kStarts = 20;

struct DefaultMap {
  perception::World world = perception::GenerateWorld({});
  PlanningMap map{world.points, world.bounds};
};

const DefaultMap& Map() {
  static const DefaultMap m;
  return m;
}

class Capture : public ::testing::TestWithParam<std::tuple<Fidelity, EvaderPolicy>> {};

TEST_P(Capture, FourSprrPursuersCaptureFromTwentyStarts) {
  // GIVEN the default map, 4 SPRR pursuers and an evader with the policy under test
  const auto [fidelity, policy] = GetParam();
  TrialConfig config = TrialConfig::ForFidelity(fidelity);
  config.policy = policy;
  config.record_history = false;
  for (int s = 0; s < kStarts; ++s) {
    const StartConfig start = SampleStart(Map().world, Map().map.tree, config.num_pursuers, 100 + s);
    // WHEN the closed loop runs
    const TrialResult r = RunTrial(Map().map, config, start);
    // THEN the evader is caught within the time limit, and safety held all along the motion
    EXPECT_TRUE(r.captured) << ToString(policy) << " start " << s << " not captured in "
                            << config.t_limit_s << " s";
    EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m) << "start " << s;
    EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m) << "start " << s;
    EXPECT_EQ(r.vehicle_faults, 0) << "start " << s;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Policies, Capture,
    ::testing::Combine(::testing::Values(Fidelity::kKinematic, Fidelity::kTrajectory),
                       ::testing::Values(EvaderPolicy::kGreedy, EvaderPolicy::kMoveToCentroid,
                                         EvaderPolicy::kPotentialField)),
    [](const ::testing::TestParamInfo<std::tuple<Fidelity, EvaderPolicy>>& param_info) {
      return std::string(dynamics::ToString(std::get<0>(param_info.param))) + "_" +
             planner::ToString(std::get<1>(param_info.param));
    });

}  // namespace
}  // namespace sprr::agents
