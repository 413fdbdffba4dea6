#include "sprr/agents/agent.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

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

TrialConfig FullTrial() {
  TrialConfig trial = TrialConfig::ForFidelity(dynamics::Fidelity::kFull);
  trial.num_pursuers = 4;
  trial.policy = planner::EvaderPolicy::kMoveToCentroid;
  return trial;
}

TEST(AgentTest, PublishesStateAtItsRateAndRegionsAtEachReplan) {
  // GIVEN a pursuer alone with a scripted evader far away
  const PlanningMap& map = test::Map().map;
  const TrialConfig trial = FullTrial();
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
  const TrialConfig trial = FullTrial();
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

// Plays a full-fidelity trial with Agents over the in-memory board; returns the safety figures.
struct LockstepResult {
  bool captured = false;
  double t_s = 0.0;
  double min_separation_m = std::numeric_limits<double>::infinity();
  double min_clearance_m = std::numeric_limits<double>::infinity();
  int vehicle_faults = 0;
};

LockstepResult RunLockstep(const TrialConfig& trial, const StartConfig& start) {
  const PlanningMap& map = test::Map().map;
  const int n = trial.num_pursuers;
  MemoryBoard board(n + 1);
  std::vector<std::unique_ptr<MemoryExchange>> exchanges;
  std::vector<std::unique_ptr<Agent>> agents;
  for (int id = 0; id <= n; ++id) {
    exchanges.push_back(std::make_unique<MemoryExchange>(&board, id));
    const Eigen::Vector3d p = id < n ? start.pursuers[static_cast<std::size_t>(id)] : start.evader;
    agents.push_back(
        std::make_unique<Agent>(AgentConfigFor(trial, id, p), &map, exchanges.back().get()));
  }
  LockstepResult r;
  const auto ticks = static_cast<std::int64_t>(trial.t_limit_s / trial.sim_dt_s);
  for (std::int64_t k = 0; k < ticks && !r.captured; ++k) {
    for (auto& a : agents) a->Tick(k, kEpochNs);
    double capture = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d pi = agents[static_cast<std::size_t>(i)]->state().p;
      capture = std::min(capture, (pi - agents.back()->state().p).norm());
      for (int j = i + 1; j < n; ++j)
        r.min_separation_m = std::min(r.min_separation_m,
                                      (pi - agents[static_cast<std::size_t>(j)]->state().p).norm());
    }
    r.t_s = static_cast<double>(k) * trial.sim_dt_s;
    r.captured = capture < trial.r_capture_m;
  }
  for (auto& a : agents) {
    r.min_clearance_m = std::min(r.min_clearance_m, a->stats().min_obstacle_clearance_m);
    r.vehicle_faults += a->stats().vehicle_faults;
  }
  return r;
}

TEST(AgentTest, FiveAgentsOverTheMemoryBoardCaptureSafely) {
  // GIVEN the default team at full fidelity, each drone an Agent on the in-memory exchange
  const TrialConfig trial = FullTrial();
  const StartConfig start =
      SampleStart(test::Map().world, test::Map().map.tree, trial.num_pursuers, 1);
  // WHEN they fly until capture
  const LockstepResult r = RunLockstep(trial, start);
  // THEN they capture within the limit, and the states they published (every 20 ms) kept
  // 2 r_s between pursuers; the models kept r_s from the map at every tick
  EXPECT_TRUE(r.captured) << "t = " << r.t_s;
  EXPECT_GE(r.min_separation_m, 2 * trial.r_safe_m);
  EXPECT_GE(r.min_clearance_m, trial.r_safe_m);
  EXPECT_EQ(r.vehicle_faults, 0);
}

}  // namespace
}  // namespace sprr::agents
