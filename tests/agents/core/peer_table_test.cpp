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
  ASSERT_EQ(a.out_of_sight().size(), 1u);
  ASSERT_EQ(b.out_of_sight().size(), 1u);
  // AND both bound themselves by one plane: x = 2, the bisector of where they were when last
  // heard, not of where they are now
  const Plane from_a = PlaneOf(pa, a.out_of_sight()[0]);
  const Plane from_b = PlaneOf(pb, b.out_of_sight()[0]);
  EXPECT_NEAR(from_a.mid.x(), 2.0, 1e-9);
  EXPECT_NEAR(from_b.mid.x(), 2.0, 1e-9);
  EXPECT_NEAR(from_a.n.x(), 1.0, 1e-9);
  EXPECT_NEAR(from_b.n.x(), -1.0, 1e-9);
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

}  // namespace
}  // namespace sprr::agents
