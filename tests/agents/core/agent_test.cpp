#include "sprr/agents/core/agent.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/start.h"
#include "support/default_map.h"
#include "support/messages.h"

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

/// The evader's sample a scripted exchange hands a pursuer (stamp it each tick).
StateMsg ScriptedEvader(int id, const Eigen::Vector3d& p) {
  StateMsg evader;
  evader.id = id;
  evader.role = Role::kEvader;
  evader.p = p;
  return evader;
}

/// The start of seed 1 on the default map.
StartConfig DefaultStart(const MissionConfig& trial) {
  return SampleStart(test::Map().world, test::Map().map.tree, trial.num_pursuers, 1);
}

TEST(AgentTest, PublishesStateAtItsRateAndRegionsAtEachReplan) {
  // GIVEN a pursuer alone with a scripted evader far away
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start = DefaultStart(trial);
  ScriptedExchange ex;
  StateMsg evader = ScriptedEvader(trial.num_pursuers, start.evader);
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
  // AND its states name the evader as heard, and nobody else
  EXPECT_EQ(ex.published.front().heard, 0u);
  EXPECT_EQ(ex.published.back().heard, std::uint64_t{1} << trial.num_pursuers);
  EXPECT_GT((ex.published.back().p - start.pursuers[0]).norm(), 0.1);
  EXPECT_EQ(agent.timing().size(), 10u);
}

TEST(AgentTest, APlannerThreadFliesTheMissionAndDropsAReplanStartedBeforeAReset) {
  // GIVEN two copies of a pursuer with a scripted evader, one planning inline, one on its own
  // planner thread
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start = DefaultStart(trial);
  StateMsg evader = ScriptedEvader(trial.num_pursuers, start.evader);
  AgentConfig background = AgentConfigFor(trial, 0, start.pursuers[0]);
  background.plan_in_background = true;
  ScriptedExchange inline_ex, background_ex;
  Agent inline_agent(AgentConfigFor(trial, 0, start.pursuers[0]), &map, &inline_ex);
  Agent background_agent(background, &map, &background_ex);
  // WHEN both fly two seconds of ticks, the background one given 1 ms a tick (a 500 Hz loop
  // that has slack)
  for (int k = 0; k < 1000; ++k) {
    evader.stamp_ns = kEpochNs + k * 2'000'000;
    inline_ex.peers = background_ex.peers = {evader};
    inline_agent.Tick(k, kEpochNs);
    background_agent.Tick(k, kEpochNs);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // THEN the background drone replanned at the replan ticks (each trajectory starting at its
  // own tick's time), flew, and its regions went out as the inline drone's did
  ASSERT_GE(background_agent.timing().size(), 15u);
  const double replan_period_s = background.replan_every_ticks * background.control_dt_s;
  for (const ReplanTiming& t : background_agent.timing()) {
    const double phase = std::fmod(t.t_s, replan_period_s) / background.control_dt_s;
    EXPECT_NEAR(phase, background.replan_phase_ticks, 1e-6) << t.t_s;
  }
  EXPECT_EQ(background_ex.regions.size(), background_agent.timing().size());
  EXPECT_EQ(background_agent.stats().replans + background_agent.stats().skipped_replans, 20);
  EXPECT_EQ(background_ex.published.back().health, Health::kFlying);
  EXPECT_LT((background_ex.published.back().p - inline_ex.published.back().p).norm(), 0.1);
  // AND a reset while a replan runs drops its result (it started from the old state)
  background_agent.Tick(1002, kEpochNs);  // a replan tick: handed over
  background_agent.ResetAt(1003, start.pursuers[0]);
  const std::size_t before = background_agent.timing().size();
  for (int k = 1003; k < 1010; ++k) {
    background_agent.Tick(k, kEpochNs);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(background_agent.timing().size(), before);
  EXPECT_TRUE(background_agent.trajectory().empty());
}

TEST(AgentTest, ItsMinimumClearanceIsTheMinimumOverEveryTickAndItsClearanceExact) {
  // GIVEN each pursuer of the default start chasing a scripted evader, inline
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start = DefaultStart(trial);
  StateMsg evader = ScriptedEvader(trial.num_pursuers, start.evader);
  int fell = 0;
  for (int id = 0; id < trial.num_pursuers; ++id) {
    ScriptedExchange ex;
    Agent agent(AgentConfigFor(trial, id, start.pursuers[static_cast<std::size_t>(id)]), &map, &ex);
    // (its start counts: the minimum is measured there before the first tick)
    double running_min = map.tree.NearestDistance(start.pursuers[static_cast<std::size_t>(id)]);
    double first_min = 0.0;
    // WHEN it flies six seconds, tick by tick
    for (int k = 0; k < 3000; ++k) {
      evader.stamp_ns = kEpochNs + std::int64_t{k} * 2'000'000;
      ex.peers = {evader};
      agent.Tick(k, kEpochNs);
      // THEN after every tick its minimum is the minimum of the exact clearances so far, to
      // the bit, though most ticks measure nothing and the rest search only a small ball
      const double exact = map.tree.NearestDistance(agent.position());
      running_min = std::min(running_min, exact);
      ASSERT_EQ(agent.stats().min_obstacle_clearance_m, running_min)
          << "drone " << id << " tick " << k;
      if (k == 0) first_min = running_min;
      // AND the clearance it reports (its state log's) is the exact one where it is
      ASSERT_EQ(agent.clearance_m(), exact) << "drone " << id << " tick " << k;
    }
    fell += running_min < first_min ? 1 : 0;
  }
  // (the minimum fell in flight for the team)
  EXPECT_GT(fell, 0);
}

TEST(AgentTest, AClearanceSearchThatFindsNothingInItsBallLeavesTheMinimumAndNoFalseClearance) {
  // GIVEN a pursuer whose minimum so far is about 0.5 m (its start beside an obstacle), reset
  // into open space 2 m or more from everything, with the evader 4 m on along a line that
  // keeps 1.3 m from everything: its first search there, after flying its clearance less the
  // minimum, finds nothing within minimum + 0.5 m
  const PlanningMap& map = test::Map().map;
  const perception::World& world = test::Map().world;
  const auto clear = [&](const Eigen::Vector3d& p) {
    return world.InsideObstacle(p) ? 0.0 : map.tree.NearestDistance(p);
  };
  std::optional<Eigen::Vector3d> near, open, goal;
  for (double x = 1.0; x <= 24.0 && !(near && goal); x += 0.25)
    for (double y = 1.0; y <= 24.0 && !(near && goal); y += 0.25) {
      const Eigen::Vector3d p(x, y, 2.0);
      const double c = clear(p);
      if (!near && c >= 0.45 && c <= 0.6) near = p;
      if (goal || c < 2.0) continue;
      for (const Eigen::Vector3d& dir :
           std::vector<Eigen::Vector3d>{Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                        Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY()}) {
        const Eigen::Vector3d g = p + 4.0 * dir;
        if ((g.array() < 1.0).any() || (g.array() > 24.0).any()) continue;
        bool free = true;
        for (double s = 0.0; s <= 4.0 && free; s += 0.05) free = clear(p + s * dir) >= 1.3;
        if (free) {
          open = p;
          goal = g;
          break;
        }
      }
    }
  ASSERT_TRUE(near && goal) << "the default map has no such places";
  MissionConfig trial = FullTrial();
  trial.num_pursuers = 1;
  ScriptedExchange ex;
  Agent agent(AgentConfigFor(trial, 0, *near), &map, &ex);
  agent.ResetAt(1, *open);
  const double minimum = map.tree.NearestDistance(*near);
  ASSERT_EQ(agent.stats().min_obstacle_clearance_m, minimum);
  StateMsg evader = ScriptedEvader(1, *goal);
  // WHEN it flies four seconds toward the evader
  const double open_clearance = map.tree.NearestDistance(*open);
  bool searched = false;
  for (int k = 1; k < 2000; ++k) {
    evader.stamp_ns = kEpochNs + std::int64_t{k} * 2'000'000;
    ex.peers = {evader};
    agent.Tick(k, kEpochNs);
    // THEN its minimum stays where it was
    const double exact = map.tree.NearestDistance(agent.position());
    ASSERT_GT(exact, minimum + 0.5) << "tick " << k;
    ASSERT_EQ(agent.stats().min_obstacle_clearance_m, minimum) << "tick " << k;
    // AND at the tick its clearance at the reset less the distance flown since came down to
    // the minimum (it searched, and found nothing), the clearance it reports is the exact one
    // where it is, not the bound the search left (asked at that tick only: asking measures)
    if (!searched && open_clearance - (agent.position() - *open).norm() <= minimum) {
      ASSERT_EQ(agent.clearance_m(), exact) << "tick " << k;
      searched = true;
    }
  }
  EXPECT_TRUE(searched);
}

TEST(AgentTest, NoticesALostPeerAndGrowsAStaleOne) {
  // GIVEN a pursuer whose peer pursuer stops publishing at t = 1 s
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start = DefaultStart(trial);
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

TEST(AgentTest, ItsStatesNameAPeerOnceItFliesAPlanMadeKnowingIt) {
  // GIVEN a pursuer (replans on the control thread, every 50 ticks from tick 0) hearing the
  // evader from the start and pursuer 1 from tick 60 on
  const PlanningMap& map = test::Map().map;
  const MissionConfig trial = FullTrial();
  const StartConfig start = DefaultStart(trial);
  ScriptedExchange ex;
  StateMsg evader = test::StateOf(trial, trial.num_pursuers, start.evader, kEpochNs);
  StateMsg peer = test::StateOf(trial, 1, start.pursuers[1], kEpochNs);
  const AgentConfig config = AgentConfigFor(trial, 0, start.pursuers[0]);
  ASSERT_EQ(config.replan_every_ticks, 50);
  ASSERT_EQ(config.state_every_ticks, 10);
  Agent agent(config, &map, &ex);
  // WHEN it waits at its start, then flies 150 ticks
  ex.peers = {evader};
  agent.PublishWaiting(kEpochNs - kNsPerS);
  ex.peers = {evader, peer};
  agent.PublishWaiting(kEpochNs - kNsPerS / 2);
  for (int k = 0; k < 150; ++k) {
    evader.stamp_ns = peer.stamp_ns = kEpochNs + k * 2'000'000;
    ex.peers = k >= 60 ? std::vector<StateMsg>{evader, peer} : std::vector<StateMsg>{evader};
    agent.Tick(k, kEpochNs);
  }
  // THEN the ready states named whom it had heard, and so did the state of tick 0, before any
  // plan; from the plan of tick 0 (made without 1) on, its states name pursuer 1 from the first
  // state after the replan of tick 100 was adopted, not from when 1 was heard again (tick 60)
  const std::uint64_t e = std::uint64_t{1} << trial.num_pursuers, one = std::uint64_t{1} << 1;
  ASSERT_EQ(ex.published.size(), 2u + 15u);
  EXPECT_EQ(ex.published[0].heard, e);
  EXPECT_EQ(ex.published[1].heard, e | one);
  for (std::size_t i = 2; i < ex.published.size(); ++i) {
    const int tick = static_cast<int>(i - 2) * 10;
    EXPECT_EQ(ex.published[i].heard, tick == 0 || tick > 100 ? e | one : e)
        << "state of tick " << tick;
  }
}

TEST(AgentTest, PursuersThatNeverHearEachOtherStayApartByTheBisectorOfTheirStarts) {
  // GIVEN two pursuers 4 m apart, one each side of the evader's x, in an empty world, that hear
  // the evader but never each other (the referee heard both, discovery between them has not
  // finished), both told the team's starts
  MissionConfig trial = MissionConfig::ForFidelity(dynamics::Fidelity::kKinematic);
  trial.num_pursuers = 2;
  const PlanningMap empty({Eigen::Vector3f(0.2f, 0.2f, 0.2f)}, trial.world);
  StartConfig start;
  start.pursuers = {Eigen::Vector3d(10.5, 10.0, 2.5), Eigen::Vector3d(14.5, 10.0, 2.5)};
  start.evader = Eigen::Vector3d(12.5, 14.0, 2.5);
  StateMsg evader = ScriptedEvader(trial.num_pursuers, start.evader);
  std::vector<std::unique_ptr<ScriptedExchange>> exchanges;
  std::vector<std::unique_ptr<Agent>> pursuers;
  for (int id = 0; id < 2; ++id) {
    exchanges.push_back(std::make_unique<ScriptedExchange>());
    pursuers.push_back(std::make_unique<Agent>(
        AgentConfigFor(trial, id, start.pursuers[static_cast<std::size_t>(id)]), &empty,
        exchanges.back().get()));
    pursuers.back()->ExpectTeam(start);
  }
  // WHEN both close in on the standing evader for 10 s
  double closest_m = std::numeric_limits<double>::infinity();
  const AgentConfig& config = pursuers[0]->config();
  const auto ticks = static_cast<int>(10.0 / config.control_dt_s);
  for (int k = 0; k < ticks; ++k) {
    evader.stamp_ns = StampNs(kEpochNs, k * config.control_dt_s);
    for (int id = 0; id < 2; ++id) {
      exchanges[static_cast<std::size_t>(id)]->peers = {evader};
      pursuers[static_cast<std::size_t>(id)]->Tick(k, kEpochNs);
    }
    closest_m = std::min(closest_m, (pursuers[0]->position() - pursuers[1]->position()).norm());
  }
  // THEN they came up to the evader, and never nearer each other than 2 r_plan: each kept to its
  // side of x = 12.5, the plane the other kept too
  const double r_plan = trial.r_plan_m();
  EXPECT_LT((pursuers[0]->position() - start.evader).norm(), 2.5);
  EXPECT_LT((pursuers[1]->position() - start.evader).norm(), 2.5);
  EXPECT_GE(closest_m, 2.0 * r_plan - 1e-6);
  EXPECT_LE(pursuers[0]->position().x(), 12.5 - r_plan + 1e-6);
  EXPECT_GE(pursuers[1]->position().x(), 12.5 + r_plan - 1e-6);
}

}  // namespace
}  // namespace sprr::agents
