// The referee's verdicts from the drones' states alone, on a fake timeline (no processes, no
// DDS): when it starts, capture, the two safety breaches, a lost drone, the time limit, and
// that what it publishes is what a drone accepts.

#include "sprr/agents/core/referee.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/validate.h"
#include "sprr/perception/world.h"
#include "sprr/planner/sprr.h"
#include "support/messages.h"
#include "support/scenes.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kT0_ns = 1'700'000'000 * kNsPerS;
constexpr std::int64_t kTick_ns = 20'000'000;  // the drones' state period

/// Two pursuers and an evader; the map is one wall at x = 12.
struct Fixture {
  MissionConfig mission = [] {
    MissionConfig m = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
    m.num_pursuers = 2;
    m.peer_wait_s = 2.0;
    m.t_limit_s = 20.0;
    m.peer_rejoin_s = 3.0;
    return m;
  }();
  perception::PointCloud wall = test::WallAtX(12.0, 0.0, 25.0);
  perception::KdTree tree{wall};
  Referee referee{mission, &tree, kT0_ns};

  StateMsg State(int id, const Eigen::Vector3d& p, std::int64_t stamp_ns,
                 Health health = Health::kFlying) const {
    return test::StateOf(mission, id, p, stamp_ns, health);
  }
  /// Every drone ready at its place; returns the epoch of the mission the referee starts.
  std::int64_t Start(const std::vector<Eigen::Vector3d>& at) {
    for (int id = 0; id < mission.num_drones(); ++id)
      referee.OnState(State(id, at[static_cast<std::size_t>(id)], kT0_ns, Health::kReady));
    EXPECT_TRUE(referee.Update(kT0_ns));
    EXPECT_EQ(referee.Status().phase, MissionPhase::kRunning);
    return referee.Status().epoch_ns;
  }
  /// The drones report `at` at stamp t and the referee judges then.
  void Report(const std::vector<Eigen::Vector3d>& at, std::int64_t t,
              const std::vector<int>& silent = {}) {
    for (int id = 0; id < mission.num_drones(); ++id)
      if (std::find(silent.begin(), silent.end(), id) == silent.end())
        referee.OnState(State(id, at[static_cast<std::size_t>(id)], t));
    referee.Update(t);
  }
  std::vector<std::string> EventKinds() {
    std::vector<std::string> kinds;
    for (const RefereeEvent& e : referee.TakeEvents()) kinds.push_back(e.kind);
    return kinds;
  }
};

const std::vector<Eigen::Vector3d> kApart = {{4, 4, 2}, {4, 20, 2}, {20, 12, 2.5}};

bool Has(const std::vector<std::string>& kinds, const std::string& kind) {
  return std::find(kinds.begin(), kinds.end(), kind) != kinds.end();
}

TEST(RefereeTest, StartsWhenEveryDroneIsReadyAtALeadTime) {
  Fixture f;
  const std::int64_t epoch = f.Start(kApart);
  EXPECT_EQ(epoch, kT0_ns + SecondsToNs(kStartLeadS));
  EXPECT_TRUE(f.referee.result().missing_at_start.empty());
}

TEST(RefereeTest, StartsWithoutAMissingPursuerAfterTheWaitButNeverWithoutTheEvader) {
  // GIVEN pursuer 1 never comes
  Fixture f;
  f.referee.OnState(f.State(0, kApart[0], kT0_ns, Health::kReady));
  f.referee.OnState(f.State(2, kApart[2], kT0_ns, Health::kReady));
  EXPECT_FALSE(f.referee.Update(kT0_ns + kNsPerS));  // still waiting
  // WHEN the wait is over THEN it starts and says who was missing
  EXPECT_TRUE(f.referee.Update(kT0_ns + 2 * kNsPerS));
  EXPECT_EQ(f.referee.Status().phase, MissionPhase::kRunning);
  EXPECT_EQ(f.referee.result().missing_at_start, std::vector<int>{1});
  // AND without the evader the wait ends in an abort
  Fixture g;
  g.referee.OnState(g.State(0, kApart[0], kT0_ns, Health::kReady));
  g.referee.Update(kT0_ns + 3 * kNsPerS);
  EXPECT_EQ(g.referee.Status().phase, MissionPhase::kAborted);
}

TEST(RefereeTest, WaitsForPursuersThatHaveNotHeardEachOtherAndNamesThemIfTheWaitRunsOut) {
  // GIVEN every drone ready, but pursuer 1's states do not name pursuer 0 as heard yet
  Fixture f;
  StateMsg one = f.State(1, kApart[1], kT0_ns, Health::kReady);
  one.heard = std::uint64_t{1} << 2;  // the evader only
  f.referee.OnState(f.State(0, kApart[0], kT0_ns, Health::kReady));
  f.referee.OnState(one);
  f.referee.OnState(f.State(2, kApart[2], kT0_ns, Health::kReady));
  // THEN the referee waits
  EXPECT_FALSE(f.referee.Update(kT0_ns + kNsPerS / 2));
  EXPECT_EQ(f.referee.Status().phase, MissionPhase::kWaiting);
  // WHEN 1 hears 0 THEN it starts, every drone counted ready
  one.heard |= std::uint64_t{1} << 0;
  one.stamp_ns += kNsPerS / 2;
  f.referee.OnState(one);
  EXPECT_TRUE(f.referee.Update(kT0_ns + kNsPerS / 2));
  EXPECT_EQ(f.referee.Status().phase, MissionPhase::kRunning);
  EXPECT_TRUE(f.referee.result().missing_at_start.empty());
  // AND a pair that never hears each other is waited for peers.wait_s, then named at the start
  Fixture g;
  one.heard = std::uint64_t{1} << 2;
  g.referee.OnState(g.State(0, kApart[0], kT0_ns, Health::kReady));
  g.referee.OnState(one);
  g.referee.OnState(g.State(2, kApart[2], kT0_ns, Health::kReady));
  EXPECT_FALSE(g.referee.Update(kT0_ns + kNsPerS));
  EXPECT_TRUE(g.referee.Update(kT0_ns + 2 * kNsPerS));
  EXPECT_EQ(g.referee.Status().phase, MissionPhase::kRunning);
  EXPECT_TRUE(g.referee.result().missing_at_start.empty());
  std::string start;
  for (const RefereeEvent& e : g.referee.TakeEvents())
    if (e.kind == "mission_start") start = e.detail;
  EXPECT_EQ(start,
            "every drone ready; pursuers not hearing each other yet: 0-1; 1.0 s after every drone "
            "was ready");
  // AND the other way round: 0 not naming 1 holds the start as well
  Fixture h;
  StateMsg zero = h.State(0, kApart[0], kT0_ns, Health::kReady);
  zero.heard = std::uint64_t{1} << 2;
  h.referee.OnState(zero);
  h.referee.OnState(h.State(1, kApart[1], kT0_ns, Health::kReady));
  h.referee.OnState(h.State(2, kApart[2], kT0_ns, Health::kReady));
  EXPECT_FALSE(h.referee.Update(kT0_ns + kNsPerS));
}

TEST(RefereeTest, AMissingPursuerIsNamedAsMissingNotAsUnheard) {
  // GIVEN a mission of three pursuers where pursuer 2 never comes and 0 and 1 hear each other
  MissionConfig mission = Fixture().mission;
  mission.num_pursuers = 3;
  perception::KdTree tree{test::WallAtX(12.0, 0.0, 25.0)};
  Referee referee{mission, &tree, kT0_ns};
  const std::vector<Eigen::Vector3d> at = {{4, 4, 2}, {4, 20, 2}, {10, 4, 2}, {20, 12, 2.5}};
  for (int id : {0, 1, 3})
    referee.OnState(
        test::StateOf(mission, id, at[static_cast<std::size_t>(id)], kT0_ns, Health::kReady));
  // WHEN the wait runs out THEN the start names 2 as missing, and no pair with it as unheard
  EXPECT_TRUE(referee.Update(kT0_ns + 2 * kNsPerS));
  std::string start;
  for (const RefereeEvent& e : referee.TakeEvents())
    if (e.kind == "mission_start") start = e.detail;
  EXPECT_EQ(start, "starting without drones 2");
}

TEST(RefereeTest, CaptureIsAPursuerWithinTheCaptureRadiusAndNamesIt) {
  Fixture f;
  const std::int64_t epoch = f.Start(kApart);
  std::vector<Eigen::Vector3d> at = kApart;
  // GIVEN pursuer 1 at r_c + 1 cm from the evader: not yet
  at[1] = at[2] + Eigen::Vector3d(0, f.mission.r_capture_m + 0.01, 0);
  f.Report(at, epoch + kNsPerS);
  EXPECT_FALSE(f.referee.ended());
  // WHEN it comes to r_c - 1 cm THEN the mission is captured by drone 1, at that stamp
  at[1] = at[2] + Eigen::Vector3d(0, f.mission.r_capture_m - 0.01, 0);
  f.Report(at, epoch + kNsPerS + kTick_ns);
  ASSERT_EQ(f.referee.Status().phase, MissionPhase::kCaptured);
  EXPECT_EQ(f.referee.result().captured_by, 1);
  EXPECT_NEAR(f.referee.result().capture_time_s, 1.02, 1e-9);
  EXPECT_TRUE(f.referee.result().captured);
  EXPECT_EQ(f.referee.result().separation_breaches, 0);
}

TEST(RefereeTest, CountsEachSeparationAndClearanceBreachOnceWhileItLasts) {
  Fixture f;
  const std::int64_t epoch = f.Start(kApart);
  std::vector<Eigen::Vector3d> at = kApart;
  // GIVEN the pursuers closer than 2 r_s for three samples and pursuer 0 within r_s of the wall
  at[1] = at[0] + Eigen::Vector3d(0, 2 * f.mission.r_safe_m - 0.05, 0);
  for (int k = 1; k <= 3; ++k) f.Report(at, epoch + k * kTick_ns);
  at[1] = kApart[1];
  f.Report(at, epoch + 4 * kTick_ns);
  at[1] = at[0] + Eigen::Vector3d(0, 0.1, 0);  // a second breach
  f.Report(at, epoch + 5 * kTick_ns);
  at = kApart;
  at[0] = Eigen::Vector3d(12.0 - f.mission.r_safe_m + 0.05, 4, 2);
  f.Report(at, epoch + 6 * kTick_ns);
  f.Report(at, epoch + 7 * kTick_ns);
  // THEN two separation breaches and one clearance breach, with the minima seen
  const RefereeResult& r = f.referee.result();
  EXPECT_EQ(r.separation_breaches, 2);
  EXPECT_EQ(r.clearance_breaches, 1);
  EXPECT_NEAR(r.min_pursuer_separation_m, 0.1, 1e-9);
  EXPECT_NEAR(r.min_obstacle_clearance_m, f.mission.r_safe_m - 0.05, 1e-6);
  const std::vector<std::string> kinds = f.EventKinds();
  EXPECT_TRUE(Has(kinds, "separation_breach"));
  EXPECT_TRUE(Has(kinds, "clearance_breach"));
  EXPECT_FALSE(f.referee.ended());  // a breach is recorded, the mission flies on
}

TEST(RefereeTest, ALostDroneIsNotJudgedAndOnlyAnEvaderLostBeyondTheGraceEndsTheMission) {
  Fixture f;
  const std::int64_t epoch = f.Start(kApart);
  std::vector<Eigen::Vector3d> at = kApart;
  f.Report(at, epoch);
  // GIVEN pursuer 1 falls silent; its last sample is stale after peer_lost_after_s
  std::int64_t t = epoch;
  for (int k = 1; k * kTick_ns <= SecondsToNs(f.mission.peer_lost_after_s) + kTick_ns; ++k) {
    t = epoch + k * kTick_ns;
    f.Report(at, t, {1});
  }
  EXPECT_EQ(f.referee.result().lost_drones, std::vector<int>{1});
  EXPECT_TRUE(Has(f.EventKinds(), "drone_lost"));
  // WHEN the evader comes within r_c of where the lost pursuer was THEN that is no capture
  at[2] = at[1] + Eigen::Vector3d(0.1, 0, 0);
  t += kTick_ns;
  f.Report(at, t, {1});
  EXPECT_FALSE(f.referee.ended());
  // AND when the evader falls silent for 2 s (frozen, cut off) the mission goes on, and it is
  // judged again when it is heard
  for (int k = 1; k * kTick_ns <= 2 * kNsPerS; ++k) f.Report(at, t + k * kTick_ns, {1, 2});
  EXPECT_FALSE(f.referee.ended());
  t += 2 * kNsPerS + kTick_ns;
  at[2] = at[0] + Eigen::Vector3d(0.2, 0, 0);
  f.Report(at, t, {1});
  ASSERT_EQ(f.referee.Status().phase, MissionPhase::kCaptured);
  EXPECT_EQ(f.referee.result().captured_by, 0);
  // AND an evader silent for longer than the rejoin grace ends the mission by that rule
  Fixture g;
  const std::int64_t epoch_g = g.Start(kApart);
  std::int64_t tg = epoch_g;
  for (; tg <= epoch_g + SecondsToNs(g.mission.peer_rejoin_s) + kNsPerS; tg += kTick_ns) {
    g.Report(kApart, tg, {2});
    if (g.referee.ended()) break;
  }
  EXPECT_EQ(g.referee.Status().phase, MissionPhase::kAborted);
  EXPECT_NE(g.referee.result().reason.find("peers.rejoin_s"), std::string::npos);
  // (its last word was its ready state, at kT0_ns)
  EXPECT_NEAR(NsToSeconds(tg - kT0_ns), g.mission.peer_rejoin_s, 0.05);
}

TEST(RefereeTest, TimesOutAtTheLimit) {
  Fixture f;
  const std::int64_t epoch = f.Start(kApart);
  f.Report(kApart, epoch + SecondsToNs(f.mission.t_limit_s) - kTick_ns);
  EXPECT_FALSE(f.referee.ended());
  f.Report(kApart, epoch + SecondsToNs(f.mission.t_limit_s));
  EXPECT_EQ(f.referee.Status().phase, MissionPhase::kTimeout);
  EXPECT_FALSE(f.referee.result().captured);
}

/// What a drone accepts from the referee (validate.h), for drone 0.
Validator DroneValidator(const MissionConfig& m) { return Validator(ValidationLimitsFor(m, 0)); }

TEST(RefereeTest, AbortBeforeTheStartPassesTheDronesValidator) {
  // GIVEN a referee whose drones never come
  Fixture f;
  // WHEN the wait runs out, THEN the abort it publishes is one every drone accepts (it was
  // dropped as malformed, for want of an epoch, and the drones timed out instead)
  const std::int64_t now = kT0_ns + 3 * kNsPerS;
  EXPECT_TRUE(f.referee.Update(now));
  ASSERT_EQ(f.referee.Status().phase, MissionPhase::kAborted);
  EXPECT_EQ(DroneValidator(f.mission).Check(f.referee.Status(), now), Reject::kNone);
  // AND a Ctrl-C before the start gives an acceptable abort too
  Fixture g;
  g.referee.Update(kT0_ns + kNsPerS);
  g.referee.Abort(kT0_ns + kNsPerS, "interrupted (Ctrl-C)");
  g.referee.Update(kT0_ns + kNsPerS + kTick_ns);
  EXPECT_EQ(DroneValidator(g.mission).Check(g.referee.Status(), kT0_ns + kNsPerS + kTick_ns),
            Reject::kNone);
}

TEST(RefereeTest, EvaderRegionVolumeIsTheRefereesOwn) {
  // GIVEN a referee of the default mission whose five drones are ready at known places
  const MissionConfig mission = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
  const perception::World world = perception::GenerateWorld({});
  const perception::KdTree tree(world.points);
  Referee referee(mission, &tree, kT0_ns);
  const std::vector<Eigen::Vector3d> at = {
      {4, 4, 2}, {20, 4, 2}, {4, 20, 2}, {20, 20, 2}, {12.5, 12.5, 2.5}};
  const auto state = [&](int id, std::int64_t stamp_ns) {
    return test::StateOf(mission, id, at[static_cast<std::size_t>(id)], stamp_ns, Health::kReady);
  };
  for (int id = 0; id < mission.num_drones(); ++id) referee.OnState(state(id, kT0_ns));
  ASSERT_TRUE(referee.Update(kT0_ns));
  const std::int64_t epoch = referee.Status().epoch_ns;
  // WHEN they report from the running mission
  const std::int64_t now = epoch + kNsPerS;
  for (int id = 0; id < mission.num_drones(); ++id) referee.OnState(state(id, now));
  referee.Update(now);
  // THEN the volume it shows is the evader's SPRR as the referee builds it from the states
  planner::SprrParams params;
  params.world = mission.world;
  params.r_plan_m = mission.r_plan_m();
  params.sensing_range_m = mission.sensing_range_m;
  const planner::SprrBuilder builder(&tree, params);
  std::vector<planner::AgentPosition> pursuers;
  for (int id = 0; id < mission.num_pursuers; ++id)
    pursuers.push_back({id, Role::kPursuer, at[static_cast<std::size_t>(id)], 0});
  planner::Region region;
  builder.Build({mission.evader_id(), Role::kEvader, at.back(), 0}, pursuers, &region);
  ASSERT_FALSE(region.polytope.empty());
  ASSERT_TRUE(referee.has_sample());
  EXPECT_GT(referee.sample().evader_volume_m3, 1.0);
  EXPECT_NEAR(referee.sample().evader_volume_m3, region.polytope.Volume(), 1e-9);
  EXPECT_NEAR(referee.Status().evader_volume_m3, region.polytope.Volume(), 1e-9);
}

}  // namespace
}  // namespace sprr::agents
