#include "sprr/agents/core/agent.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/start.h"
#include "support/default_map.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kEpochNs = 1'700'000'000'000'000'000;

// A scripted exchange: the test decides what the peers look like.
class ScriptedExchange : public Exchange {
 public:
  void Publish(const StateMsg& m) override { published.push_back(m); }
  void Publish(const RegionMsg& m) override { regions.push_back(m); }
  void Publish(const TrajectoryMsg&) override { ++trajectories; }
  void PeerStates(std::vector<StateMsg>* out) override { *out = peers; }
  std::optional<MissionMsg> Mission() override { return std::nullopt; }
  RejectCounters Rejected() override { return {}; }

  std::vector<StateMsg> peers;
  std::vector<StateMsg> published;
  std::vector<RegionMsg> regions;
  int trajectories = 0;
};

MissionConfig FullTrial() {
  MissionConfig trial = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
  trial.num_pursuers = 4;
  trial.policy = planner::EvaderPolicy::kMoveToCentroid;
  return trial;
}

TEST(AgentTest, PublishesStateAtItsRateAndRegionsAtEachReplan) {
  // GIVEN a pursuer alone with a scripted evader far away
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start =
      SampleStart(test::Map().world, test::Map().map.tree, trial.num_pursuers, 1);
  ScriptedExchange ex;
  StateMsg evader;
  evader.id = trial.num_pursuers;
  evader.role = Role::kEvader;
  evader.p = start.evader;
  Agent agent(AgentConfigFor(trial, 0, start.pursuers[0]), &map, &ex);
  // WHEN it runs one second of ticks, the evader's sample always fresh
  const int ticks = 500;
  for (int k = 0; k < ticks; ++k) {
    evader.stamp_ns = kEpochNs + k * 2'000'000;
    ex.peers = {evader};
    agent.Tick(k, kEpochNs);
  }
  // THEN it published 50 states stamped on the 20 ms grid and 10 regions, and it is flying
  ASSERT_EQ(ex.published.size(), 50u);
  EXPECT_EQ(ex.published[1].stamp_ns - ex.published[0].stamp_ns, 20'000'000);
  EXPECT_EQ(ex.published.back().seq, 50u);
  EXPECT_EQ(ex.regions.size(), 10u);
  EXPECT_GT(ex.trajectories, 0);
  EXPECT_EQ(ex.published.back().health, Health::kFlying);
  EXPECT_GT((ex.published.back().p - start.pursuers[0]).norm(), 0.1);
  EXPECT_EQ(agent.timing().size(), 10u);
}

TEST(AgentTest, NoticesALostPeerAndGrowsAStaleOne) {
  // GIVEN a pursuer whose peer pursuer stops publishing at t = 1 s
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start =
      SampleStart(test::Map().world, test::Map().map.tree, trial.num_pursuers, 1);
  ScriptedExchange ex;
  StateMsg peer;
  peer.id = 1;
  peer.role = Role::kPursuer;
  peer.p = start.pursuers[1];
  AgentConfig config = AgentConfigFor(trial, 0, start.pursuers[0]);
  Agent agent(config, &map, &ex);
  std::vector<PeerEvent> events;
  double volume_fresh = 0.0, volume_stale = 0.0;
  for (int k = 0; k < 1500; ++k) {
    if (k <= 500) peer.stamp_ns = kEpochNs + k * 2'000'000;
    ex.peers = {peer};
    agent.Tick(k, kEpochNs);
    if (k == 452) volume_fresh = agent.region_volume_m3();
    if (k == 652) volume_stale = agent.region_volume_m3();
    for (const PeerEvent& e : agent.TakeEvents()) events.push_back(e);
  }
  // THEN the peer joined, was lost within one replan period after peer_lost_after_s, and a
  // stale (not yet lost) peer shrank the region
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, PeerEvent::Kind::kJoined);
  EXPECT_EQ(events[1].kind, PeerEvent::Kind::kLost);
  EXPECT_EQ(events[1].id, 1);
  EXPECT_GT(events[1].t_s - 1.0, config.peer_lost_after_s);
  EXPECT_LE(events[1].t_s - 1.0, config.peer_lost_after_s + 0.1 + 1e-9);
  EXPECT_GT(volume_fresh, 0.0);
  EXPECT_LT(volume_stale, volume_fresh);
}

}  // namespace
}  // namespace sprr::agents
