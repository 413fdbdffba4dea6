#include "sprr/agents/referee.h"

#include <gtest/gtest.h>

#include "sprr/agents/validate.h"
#include "sprr/perception/world.h"
#include "sprr/planner/sprr.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kS_ns = 1'000'000'000;
constexpr std::int64_t kT0_ns = 1'700'000'000 * kS_ns;

/// What a drone accepts from the referee (validate.h), for a scenario's drone 0.
Validator DroneValidator(const Scenario& s) {
  ValidationLimits limits;
  limits.world = s.world.bounds;
  limits.self_id = 0;
  for (int id = 0; id < s.num_drones(); ++id) limits.roles.push_back(s.RoleOf(id));
  return Validator(limits);
}

StateMsg State(const Scenario& s, int id, const Eigen::Vector3d& p, std::int64_t stamp_ns) {
  StateMsg m;
  m.id = id;
  m.role = s.RoleOf(id);
  m.stamp_ns = stamp_ns;
  m.p = p;
  m.health = Health::kReady;
  return m;
}

TEST(RefereeTest, AbortBeforeTheStartPassesTheDronesValidator) {
  // GIVEN a referee whose drones never come
  Scenario s;
  s.launch.peer_wait_s = 2.0;
  const perception::World world = perception::GenerateWorld(s.world);
  const perception::KdTree tree(world.points);
  Referee referee(s, &tree, kT0_ns);
  // WHEN the wait runs out, THEN the abort it publishes is one every drone accepts (it was
  // dropped as malformed, for want of an epoch, and the drones timed out instead)
  const std::int64_t now = kT0_ns + 3 * kS_ns;
  EXPECT_TRUE(referee.Update(now));
  ASSERT_EQ(referee.Status().phase, MissionPhase::kAborted);
  EXPECT_EQ(DroneValidator(s).Check(referee.Status(), now), Reject::kNone);
  // AND a Ctrl-C before the start gives an acceptable abort too
  Referee interrupted(s, &tree, kT0_ns);
  interrupted.Update(kT0_ns + kS_ns);
  interrupted.Abort(kT0_ns + kS_ns, "interrupted (Ctrl-C)");
  interrupted.Update(kT0_ns + kS_ns + 20'000'000);
  EXPECT_EQ(DroneValidator(s).Check(interrupted.Status(), kT0_ns + kS_ns + 20'000'000),
            Reject::kNone);
}

TEST(RefereeTest, EvaderRegionVolumeIsTheRefereesOwn) {
  // GIVEN a referee of the default scenario whose five drones are ready at known places
  Scenario s;
  const perception::World world = perception::GenerateWorld(s.world);
  const perception::KdTree tree(world.points);
  Referee referee(s, &tree, kT0_ns);
  const std::vector<Eigen::Vector3d> at = {
      {4, 4, 2}, {20, 4, 2}, {4, 20, 2}, {20, 20, 2}, {12.5, 12.5, 2.5}};
  for (int id = 0; id < s.num_drones(); ++id) referee.OnState(State(s, id, at[id], kT0_ns));
  ASSERT_TRUE(referee.Update(kT0_ns));
  const std::int64_t epoch = referee.Status().epoch_ns;
  // WHEN they report from the running mission
  const std::int64_t now = epoch + kS_ns;
  for (int id = 0; id < s.num_drones(); ++id) referee.OnState(State(s, id, at[id], now));
  referee.Update(now);
  // THEN the volume it shows is the evader's SPRR as the referee builds it from the states
  planner::SprrParams params;
  params.world = s.world.bounds;
  params.r_safe_m = s.r_safe_m + s.planning_margin_m;
  params.sensing_range_m = s.sensing_range_m;
  const planner::SprrBuilder builder(&tree, params);
  std::vector<planner::AgentPosition> pursuers;
  for (int id = 0; id < s.num_pursuers; ++id) pursuers.push_back({id, Role::kPursuer, at[id], 0});
  planner::Region region;
  builder.Build({s.evader_id(), Role::kEvader, at.back(), 0}, pursuers, &region);
  ASSERT_FALSE(region.polytope.empty());
  ASSERT_TRUE(referee.has_sample());
  EXPECT_GT(referee.sample().evader_volume_m3, 1.0);
  EXPECT_NEAR(referee.sample().evader_volume_m3, region.polytope.Volume(), 1e-9);
  EXPECT_NEAR(referee.Status().evader_volume_m3, region.polytope.Volume(), 1e-9);
}

}  // namespace
}  // namespace sprr::agents
