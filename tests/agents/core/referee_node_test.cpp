// The referee's life cycle on a ManualClock over a fake link (no processes, no DDS): the
// statuses it publishes from waiting to the verdict, its linger, and the run files it leaves.

#include "sprr/agents/core/referee_node.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "sprr/agents/core/mission_config.h"
#include "support/messages.h"
#include "support/scenes.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
constexpr std::int64_t kT0_ns = 1'700'000'000 * kNsPerS;

class FakeLink : public RefereeLink {
 public:
  void Publish(const MissionMsg& m) override { published.push_back(m); }
  RejectCounters Rejected() override { return rejected; }
  int ConnectedDrones() override { return connected; }
  std::vector<MissionMsg> published;
  RejectCounters rejected;
  int connected = 2;
};

struct RefereeRun {
  MissionConfig mission = [] {
    MissionConfig m = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);
    m.num_pursuers = 1;
    m.peer_wait_s = 5.0;
    return m;
  }();
  perception::World world = [] {
    perception::World w;
    w.points = test::WallAtX(20.0, 0.0, 25.0);
    return w;
  }();
  perception::KdTree tree{world.points};
  FakeLink link;
  ManualClock clock{kT0_ns};
  // One folder per test: ctest runs the tests of this file in parallel processes.
  fs::path dir = fs::path(testing::TempDir()) /
                 (std::string("referee_node_test_") +
                  testing::UnitTest::GetInstance()->current_test_info()->name());
  std::unique_ptr<RefereeNode> node;

  explicit RefereeRun(bool files) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    RefereeOptions options;
    options.out = nullptr;
    options.stop = [] { return false; };
    if (files) options.out_dir = dir.string();
    node = std::make_unique<RefereeNode>(mission, world, &tree, &link, &clock, options);
  }
  StateMsg State(int id, const Eigen::Vector3d& p, std::int64_t stamp, Health h) const {
    return test::StateOf(mission, id, p, stamp, h);
  }
};

TEST(RefereeNodeTest, PublishesFromWaitingToCaptureThenLingersUntilTheDronesHaveGone) {
  // GIVEN a pursuer that flies at 1 m/s straight at a hovering evader 5 m away, both ready at
  // 0.5 s, and drones that leave 1 s after the end
  RefereeRun run(true);
  std::int64_t ended_ns = 0;
  run.clock.on_advance = [&](std::int64_t now) {
    if (now < kT0_ns + kNsPerS / 2) return;
    const bool ended = !run.link.published.empty() && Ended(run.link.published.back().phase);
    if (ended && ended_ns == 0) ended_ns = now;
    if (ended && now - ended_ns >= kNsPerS) run.link.connected = 0;
    const std::int64_t epoch = run.link.published.empty() ? 0 : run.link.published.back().epoch_ns;
    const double t = epoch > 0 && now > epoch ? NsToSeconds(now - epoch) : 0.0;
    const Health h = epoch > 0 && now >= epoch ? Health::kFlying : Health::kReady;
    run.node->OnState(run.State(0, Eigen::Vector3d(5.0 + t, 12.0, 2.0), now, h));
    run.node->OnState(run.State(1, Eigen::Vector3d(10.0, 12.0, 2.0), now, h));
  };
  // WHEN the referee runs
  const RefereeReport report = run.node->Run();
  // THEN it published waiting, running, then captured, numbered in order, at least once a
  // second while running
  ASSERT_GE(run.link.published.size(), 4u);
  EXPECT_EQ(run.link.published.front().phase, MissionPhase::kWaiting);
  std::vector<MissionPhase> phases;
  for (std::size_t i = 0; i < run.link.published.size(); ++i) {
    const MissionMsg& m = run.link.published[i];
    if (phases.empty() || phases.back() != m.phase) phases.push_back(m.phase);
    if (i > 0) {
      EXPECT_EQ(m.seq, run.link.published[i - 1].seq + 1);
      EXPECT_LE(m.stamp_ns - run.link.published[i - 1].stamp_ns, kNsPerS + 20'000'000);
    }
  }
  EXPECT_EQ(phases, (std::vector<MissionPhase>{MissionPhase::kWaiting, MissionPhase::kRunning,
                                               MissionPhase::kCaptured}));
  // AND between the start and its epoch a status every 0.2 s, not once: a drone that first
  // hears the referee with the start status has its second (a clock is judged on two) in time
  // to fly from the epoch, not join late (1 in 4 runs of a drone that met the team through a
  // discovery server started again)
  std::vector<std::int64_t> before_epoch;
  for (const MissionMsg& m : run.link.published)
    if (m.phase == MissionPhase::kRunning && m.stamp_ns < m.epoch_ns)
      before_epoch.push_back(m.stamp_ns);
  ASSERT_GE(before_epoch.size(), 5u);
  for (std::size_t i = 1; i < before_epoch.size(); ++i)
    EXPECT_LE(NsToSeconds(before_epoch[i] - before_epoch[i - 1]),
              RefereeNode::kStartStatusPeriodS + RefereeNode::kUpdatePeriodS + 1e-9);
  // AND the verdict: captured by drone 0 once 4.6 m were flown (r_c = 0.4 m), no breach
  EXPECT_TRUE(report.captured);
  EXPECT_EQ(report.captured_by, 0);
  EXPECT_NEAR(report.capture_time_s, 4.62, 0.03);
  EXPECT_EQ(report.phase, "captured");
  ASSERT_TRUE(report.min_obstacle_clearance_m.has_value());
  EXPECT_NEAR(*report.min_obstacle_clearance_m, 10.0, 1e-6);  // the evader, 10 m from the wall
  EXPECT_EQ(report.clearance_breaches, 0);
  // AND it lingered until the drones had gone (1 s), not the whole linger limit
  EXPECT_NEAR(NsToSeconds(run.clock.NowNs() - ended_ns), 1.0, 0.05);
  // AND its files say the same: referee.json reads back to the same verdict
  nlohmann::json j;
  ASSERT_EQ(ReadReport((run.dir / kRefereeReportFile).string(), &j), ReportFile::kOk);
  RefereeReport back;
  ASSERT_TRUE(FromJson(j, &back));
  // (one pursuer: no separation was ever measured, so it is null, not a number)
  EXPECT_EQ(back.absent, std::set<std::string>{"min_pursuer_separation_m"});
  EXPECT_FALSE(report.min_pursuer_separation_m.has_value());
  EXPECT_EQ(back.captured_by, 0);
  EXPECT_DOUBLE_EQ(back.capture_time_s, report.capture_time_s);
  EXPECT_EQ(back.epoch_ns, run.link.published.back().epoch_ns);
  for (const char* f : {kRefereeSeriesFile, kRefereeEventsFile, kMapPointsFile})
    EXPECT_TRUE(fs::exists(run.dir / f)) << f;
  std::ifstream events(run.dir / kRefereeEventsFile);
  const std::string text((std::istreambuf_iterator<char>(events)),
                         std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("mission_captured"), std::string::npos);
}

/// The chase of the test above, after whose end the drones fall silent at 0.5 s, each with a
/// goodbye (health done) if `goodbye` says so, while the link goes on counting their writers
/// (a drone leaves its participant to the peers' leases). Sets *ended_ns at the end.
void ChaseThenSilence(RefereeRun* run, std::array<bool, 2> goodbye, std::int64_t* ended_ns) {
  run->clock.on_advance = [run, goodbye, ended_ns](std::int64_t now) {
    if (now < kT0_ns + kNsPerS / 2) return;
    const bool ended = !run->link.published.empty() && Ended(run->link.published.back().phase);
    if (ended && *ended_ns == 0) *ended_ns = now;
    const bool last = ended && now - *ended_ns >= kNsPerS / 2;
    if (last && now - *ended_ns > kNsPerS / 2) return;
    const std::int64_t epoch =
        run->link.published.empty() ? 0 : run->link.published.back().epoch_ns;
    const double t = epoch > 0 && now > epoch ? NsToSeconds(now - epoch) : 0.0;
    const Health h = epoch > 0 && now >= epoch ? Health::kFlying : Health::kReady;
    run->node->OnState(run->State(0, Eigen::Vector3d(5.0 + t, 12.0, 2.0), now,
                                  last && goodbye[0] ? Health::kDone : h));
    run->node->OnState(run->State(1, Eigen::Vector3d(10.0, 12.0, 2.0), now,
                                  last && goodbye[1] ? Health::kDone : h));
  };
}

TEST(RefereeNodeTest, LeavesOnceEveryDroneSaidGoodbyeThoughItsWriterIsStillMatched) {
  // GIVEN drones that both say goodbye 0.5 s after the end
  RefereeRun run(false);
  std::int64_t ended_ns = 0;
  ChaseThenSilence(&run, {true, true}, &ended_ns);
  const RefereeReport report = run.node->Run();
  EXPECT_TRUE(report.captured);
  // THEN it left at the goodbyes, though the link still counts two drones
  EXPECT_EQ(run.link.connected, 2);
  EXPECT_NEAR(NsToSeconds(run.clock.NowNs() - ended_ns), 0.5, 0.05);
}

TEST(RefereeNodeTest, LingersForADroneThatHasNotSaidGoodbye) {
  // GIVEN drone 1's goodbye never arrives (it may still be flying, unheard)
  RefereeRun run(false);
  std::int64_t ended_ns = 0;
  ChaseThenSilence(&run, {true, false}, &ended_ns);
  const RefereeReport report = run.node->Run();
  EXPECT_TRUE(report.captured);
  // THEN it kept its status up past the goodbye, until drone 1 was lost or the linger limit
  const double lingered_s = NsToSeconds(run.clock.NowNs() - ended_ns);
  EXPECT_GT(lingered_s, 0.5 + 2 * RefereeNode::kUpdatePeriodS);
  EXPECT_LE(lingered_s, RefereeNode::kLingerS + 0.05);
}

TEST(RefereeNodeTest, WithoutDronesItAbortsAfterTheWaitAndStopsAfterTheLinger) {
  // GIVEN nobody ever comes, and a link that keeps saying two drones are connected
  RefereeRun run(false);
  const RefereeReport report = run.node->Run();
  // THEN it aborts once the wait is over and leaves after the linger limit
  EXPECT_EQ(report.phase, "aborted");
  EXPECT_FALSE(report.captured);
  EXPECT_FALSE(report.min_pursuer_separation_m.has_value());
  EXPECT_NEAR(NsToSeconds(run.clock.NowNs() - kT0_ns),
              run.mission.peer_wait_s + RefereeNode::kLingerS, 0.05);
  EXPECT_EQ(run.link.published.back().phase, MissionPhase::kAborted);
  EXPECT_NE(run.link.published.back().epoch_ns, 0);  // an ended status carries an epoch
}

}  // namespace
}  // namespace sprr::agents
