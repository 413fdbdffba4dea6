// A lost peer keeps bounding the own region by the plane both drones can compute from their
// positions at the same instant, so the two sides of a cut keep apart without hearing each other.
#include "sprr/agents/core/peer_table.h"

#include <gtest/gtest.h>

#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/mission_config.h"
#include "support/messages.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kT0_ns = 1'700'000'000 * kNsPerS;
constexpr double kVMax = 1.0;
constexpr double kLostAfterS = 0.5;
constexpr double kRPlan = 0.36;
constexpr std::int64_t kStepNs = 20'000'000;  // the state period

MissionConfig Mission() {
  MissionConfig m = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
  m.num_pursuers = 2;
  return m;
}

/// The plane a ghost stands for: the bisector of self and ghost, as the builder makes it
/// (normal toward the ghost, through the midpoint).
struct Plane {
  Eigen::Vector3d n;
  Eigen::Vector3d mid;
};
Plane PlaneOf(const Eigen::Vector3d& self, const planner::AgentPosition& ghost) {
  return {(ghost.position - self).normalized(), 0.5 * (ghost.position + self)};
}

/// Both tables are bounded out of sight by one plane, x = x_plane, each from its side: a (at pa)
/// below it, b (at pb) above.
void ExpectOnePlaneAtX(const PeerTable& a, const Eigen::Vector3d& pa, const PeerTable& b,
                       const Eigen::Vector3d& pb, double x_plane) {
  ASSERT_EQ(a.out_of_sight().size(), 1u);
  ASSERT_EQ(b.out_of_sight().size(), 1u);
  const Plane from_a = PlaneOf(pa, a.out_of_sight()[0]);
  const Plane from_b = PlaneOf(pb, b.out_of_sight()[0]);
  EXPECT_NEAR(from_a.mid.x(), x_plane, 1e-9);
  EXPECT_NEAR(from_b.mid.x(), x_plane, 1e-9);
  EXPECT_NEAR(from_a.n.x(), 1.0, 1e-9);
  EXPECT_NEAR(from_b.n.x(), -1.0, 1e-9);
}

TEST(PeerTableTest, ALostPeerKeepsTheBisectorOfTheLastCommonInstant) {
  // GIVEN pursuers 0 at x = 0 and 1 at x = 4 that hear each other until t0 + 1 s, then are cut
  // off from each other, and both fly on toward each other
  const MissionConfig mission = Mission();
  PeerTable a(0, kVMax, kLostAfterS);
  PeerTable b(1, kVMax, kLostAfterS);
  Eigen::Vector3d pa(0.0, 0.0, 1.0);
  Eigen::Vector3d pb(4.0, 0.0, 1.0);
  StateMsg last_a, last_b;
  std::int64_t now = kT0_ns;
  for (; now <= kT0_ns + kNsPerS; now += kStepNs) {
    last_a = test::StateOf(mission, 0, pa, now);
    last_b = test::StateOf(mission, 1, pb, now);
    a.Update({last_b}, 0.0, now, &pa, kRPlan);
    b.Update({last_a}, 0.0, now, &pb, kRPlan);
  }
  EXPECT_EQ(a.live().size(), 1u);
  EXPECT_TRUE(a.out_of_sight().empty());
  // WHEN each moves 0.8 m toward the other, hearing nothing for a second
  for (int k = 0; k < 50; ++k, now += kStepNs) {
    pa.x() += 0.016;
    pb.x() -= 0.016;
    a.Update({last_b}, 0.0, now, &pa, kRPlan);
    b.Update({last_a}, 0.0, now, &pb, kRPlan);
  }
  // THEN each lost the other and keeps it as a bound out of sight, not as a live peer
  EXPECT_TRUE(a.live().empty());
  // AND both bound themselves by one plane: x = 2, the bisector of where they were when last
  // heard, not of where they are now
  ASSERT_NO_FATAL_FAILURE(ExpectOnePlaneAtX(a, pa, b, pb, 2.0));
  // AND the plane does not move while they stay lost, also long after the drone's own
  // history of that instant is gone (10 s later, 0.5 m back from it, it is the same plane)
  pa.x() -= 0.5;
  for (int k = 0; k < 500; ++k, now += kStepNs) a.Update({last_b}, 0.0, now, &pa, kRPlan);
  EXPECT_NEAR(PlaneOf(pa, a.out_of_sight()[0]).mid.x(), 2.0, 1e-9);
  EXPECT_NEAR(PlaneOf(pa, a.out_of_sight()[0]).n.x(), 1.0, 1e-9);
}

TEST(PeerTableTest, ADroneAlreadyPastThePlaneMayOnlyMoveAway) {
  // GIVEN pursuer 0 that flew to 0.1 m short of the plane x = 2 while pursuer 1's sample aged
  const MissionConfig mission = Mission();
  PeerTable a(0, kVMax, kLostAfterS);
  Eigen::Vector3d pa(0.0, 0.0, 1.0);
  const StateMsg b = test::StateOf(mission, 1, Eigen::Vector3d(4.0, 0.0, 1.0), kT0_ns);
  a.Update({b}, 0.0, kT0_ns, &pa, kRPlan);
  pa.x() = 1.9;
  a.Update({b}, 0.0, kT0_ns + kNsPerS, &pa, kRPlan);
  // THEN the plane kept is r_plan ahead of it: the region's edge (r_plan short of the plane)
  // passes through it, so it can hold or move away but not toward the peer
  ASSERT_EQ(a.out_of_sight().size(), 1u);
  const Plane p = PlaneOf(pa, a.out_of_sight()[0]);
  EXPECT_NEAR(p.mid.x() - kRPlan, pa.x(), 1e-9);
}

TEST(PeerTableTest, ARegainedPeerIsLiveAgainAndNoLongerAGhost) {
  const MissionConfig mission = Mission();
  PeerTable a(0, kVMax, kLostAfterS);
  const Eigen::Vector3d pa(0.0, 0.0, 1.0);
  StateMsg b = test::StateOf(mission, 1, Eigen::Vector3d(4.0, 0.0, 1.0), kT0_ns);
  a.Update({b}, 0.0, kT0_ns, &pa, kRPlan);
  a.Update({b}, 1.0, kT0_ns + kNsPerS, &pa, kRPlan);
  ASSERT_EQ(a.out_of_sight().size(), 1u);
  b.stamp_ns = kT0_ns + kNsPerS;
  a.Update({b}, 1.0, kT0_ns + kNsPerS, &pa, kRPlan);
  EXPECT_TRUE(a.out_of_sight().empty());
  ASSERT_EQ(a.live().size(), 1u);
  std::vector<PeerEvent::Kind> kinds;
  for (const PeerEvent& e : a.TakeEvents()) kinds.push_back(e.kind);
  EXPECT_EQ(kinds, (std::vector<PeerEvent::Kind>{PeerEvent::Kind::kJoined, PeerEvent::Kind::kLost,
                                                 PeerEvent::Kind::kRegained}));
}

TEST(PeerTableTest, ATeammateNotHeardYetKeepsTheBisectorOfTheStarts) {
  // GIVEN pursuers 0 (start x = 0) and 1 (start x = 4) that know the team's starts but have not
  // heard each other (discovery between their hosts is still under way), flying toward each
  // other
  const MissionConfig mission = Mission();
  const Eigen::Vector3d start_a(0.0, 0.0, 1.0), start_b(4.0, 0.0, 1.0);
  // (the team of pursuers, as Agent::ExpectTeam gives it; the evader is heard)
  const std::vector<Teammate> team = {{0, Role::kPursuer, start_a}, {1, Role::kPursuer, start_b}};
  PeerTable a(0, kVMax, kLostAfterS);
  PeerTable b(1, kVMax, kLostAfterS);
  a.ExpectTeam(start_a, team);
  b.ExpectTeam(start_b, team);
  const Eigen::Vector3d pa(1.2, 0.5, 1.0), pb(2.9, -0.5, 1.0);
  const StateMsg evader = test::StateOf(mission, 2, Eigen::Vector3d(2.0, 6.0, 1.0), kT0_ns);
  a.Update({evader}, 0.0, kT0_ns, &pa, kRPlan);
  b.Update({evader}, 0.0, kT0_ns, &pb, kRPlan);
  // THEN each is bounded by the other out of sight, by one plane, x = 2, the bisector of the
  // starts, from either side; the heard evader by nothing of the kind
  ASSERT_NO_FATAL_FAILURE(ExpectOnePlaneAtX(a, pa, b, pb, 2.0));
  EXPECT_EQ(a.out_of_sight()[0].id, 1);
  EXPECT_EQ(b.out_of_sight()[0].id, 0);
  EXPECT_EQ(a.live().size(), 1u);
  // WHEN pursuer 1's first state reaches pursuer 0, naming 0 as heard
  StateMsg b_state = test::StateOf(mission, 1, pb, kT0_ns);
  b_state.heard = std::uint64_t{1} << 0;
  a.Update({evader, b_state}, 0.1, kT0_ns, &pa, kRPlan);
  // THEN it is a live peer like any other, and bounds no longer by the plane
  EXPECT_TRUE(a.out_of_sight().empty());
  EXPECT_EQ(a.live().size(), 2u);
  // AND a table that was never told the team is bounded by nothing it has not heard
  PeerTable alone(0, kVMax, kLostAfterS);
  alone.Update({evader}, 0.0, kT0_ns, &pa, kRPlan);
  EXPECT_TRUE(alone.out_of_sight().empty());
}

TEST(PeerTableTest, ATeammateThatDoesNotNameThisDroneAsHeardKeepsThePlaneToo) {
  // GIVEN pursuer 0 that hears pursuer 1, whose states do not yet name 0 as heard (discovery
  // came through one way first)
  const MissionConfig mission = Mission();
  const Eigen::Vector3d start_a(0.0, 0.0, 1.0), start_b(4.0, 0.0, 1.0);
  const std::vector<Teammate> team = {{0, Role::kPursuer, start_a}, {1, Role::kPursuer, start_b}};
  PeerTable a(0, kVMax, kLostAfterS);
  a.ExpectTeam(start_a, team);
  const Eigen::Vector3d pa(1.0, 0.0, 1.0), pb(3.5, 0.0, 1.0);
  StateMsg b = test::StateOf(mission, 1, pb, kT0_ns);
  b.heard = 0;
  a.Update({b}, 0.0, kT0_ns, &pa, kRPlan);
  // THEN 0 names 1 as heard, and is bounded by 1's position and by the plane of the starts,
  // which 1, not hearing 0, keeps from its side
  EXPECT_EQ(a.heard(), std::uint64_t{1} << 1);
  ASSERT_EQ(a.live().size(), 1u);
  ASSERT_EQ(a.out_of_sight().size(), 1u);
  EXPECT_NEAR(PlaneOf(pa, a.out_of_sight()[0]).mid.x(), 2.0, 1e-9);
  // WHEN 1's next state names 0
  b.heard = std::uint64_t{1} << 0;
  b.stamp_ns += kStepNs;
  a.Update({b}, 0.02, kT0_ns + kStepNs, &pa, kRPlan);
  // THEN only its position bounds 0
  EXPECT_EQ(a.live().size(), 1u);
  EXPECT_TRUE(a.out_of_sight().empty());
  // AND a teammate lost before it named 0 keeps bounding 0 by the plane of the starts, which it
  // keeps from its side, besides the lost peer's plane
  PeerTable d(0, kVMax, kLostAfterS);
  d.ExpectTeam(start_a, team);
  b.heard = 0;
  d.Update({b}, 0.0, b.stamp_ns, &pa, kRPlan);
  d.Update({b}, 1.0, b.stamp_ns + kNsPerS, &pa, kRPlan);
  EXPECT_TRUE(d.live().empty());
  ASSERT_EQ(d.out_of_sight().size(), 2u);
  EXPECT_NEAR(PlaneOf(pa, d.out_of_sight()[1]).mid.x(), 2.0, 1e-9);
  // AND Note marks senders as heard without judging them (the states of the wait)
  PeerTable c(2, kVMax, kLostAfterS);
  c.Note({b, test::StateOf(mission, 0, pa, kT0_ns)});
  EXPECT_EQ(c.heard(), (std::uint64_t{1} << 0) | (std::uint64_t{1} << 1));
  EXPECT_TRUE(c.live().empty());
}

}  // namespace
}  // namespace sprr::agents
