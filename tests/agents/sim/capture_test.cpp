// The capture guarantees of the SPRR core, in closed loop on the default map: 4 SPRR pursuers
// catch each evader policy from 20 seeded starts (at kinematic and trajectory fidelity), and
// an MCP evader from 10 starts flying the rigid-body model (full fidelity), and safety holds
// all along the motion. Labelled slow: a few minutes in all.
// The limit here is 240 s, not the experiments' 120 s: what is guaranteed is capture, not its
// speed (the experiments report that), and an evader that slips out of a closing ring takes a
// while to corner again (PFP from start 114 at trajectory fidelity: 182 s).
constexpr double kCaptureLimitS = 240.0;
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "sprr/agents/sim/closed_loop.h"
#include "support/default_map.h"

namespace sprr::agents {
namespace {

const TrialOptions kNoHistory = WithoutHistory();

using dynamics::Fidelity;
using planner::EvaderPolicy;

constexpr int kStarts = 20;
constexpr int kFullFidelityStarts = 10;

using test::Map;

// Runs the starts 100, 101, ... and checks capture and safety for each.
void ExpectCaptures(const MissionConfig& config, int starts) {
  for (int s = 0; s < starts; ++s) {
    const StartConfig start =
        SampleStart(Map().world, Map().map.tree, config.num_pursuers, 100 + s);
    ASSERT_EQ(config.t_limit_s, kCaptureLimitS);
    // WHEN the closed loop runs
    const TrialResult r = RunTrial(Map().map, config, start, kNoHistory);
    // THEN the evader is caught within the time limit, and safety held all along the motion
    EXPECT_TRUE(r.captured) << dynamics::ToString(config.fidelity) << " " << ToString(config.policy)
                            << " start " << s << " not captured in " << config.t_limit_s << " s";
    EXPECT_GT(r.min_pursuer_separation_m, 2 * config.r_safe_m) << "start " << s;
    EXPECT_GE(r.min_obstacle_clearance_m, config.r_safe_m) << "start " << s;
    EXPECT_EQ(r.vehicle_faults, 0) << "start " << s;
  }
}

class Capture : public ::testing::TestWithParam<std::tuple<Fidelity, EvaderPolicy>> {};

TEST_P(Capture, FourSprrPursuersCaptureFromTwentyStarts) {
  // GIVEN the default map, 4 SPRR pursuers and an evader with the policy under test
  const auto [fidelity, policy] = GetParam();
  MissionConfig config = MissionConfig::ForFidelity(fidelity);
  config.policy = policy;
  config.t_limit_s = kCaptureLimitS;
  ExpectCaptures(config, kStarts);
}

TEST(FullFidelityCapture, FourSprrPursuersCaptureMcpFlyingTheRigidBodyModel) {
  // GIVEN every drone flying the SUNDIALS model under the tracking controller
  MissionConfig config = MissionConfig::ForFidelity(Fidelity::kFull);
  config.policy = EvaderPolicy::kMoveToCentroid;
  config.t_limit_s = kCaptureLimitS;
  ExpectCaptures(config, kFullFidelityStarts);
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
