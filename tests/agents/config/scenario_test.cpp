#include "sprr/agents/config/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "sprr/perception/kdtree.h"
#include "sprr/perception/map_io.h"
#include "support/repo.h"
#include "support/trunk.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

// A minimal valid scenario: only the required keys.
constexpr const char* kMinimal = "team: {pursuers: 2}\nworld: {map: {seed: 1}}\n";

using test::RepoRoot;

std::string DefaultScenarioPath() {
  return (RepoRoot() / "deploy/scenarios/default.yaml").string();
}

// Each test writes its files into its own fresh folder.
class ScenarioTest : public testing::Test {
 protected:
  void SetUp() override {
    const testing::TestInfo* info = testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(testing::TempDir()) / "sprr_scenario_test" / info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }

  std::string Write(const std::string& name, const std::string& text) const {
    const fs::path path = dir_ / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path) << text;
    return path.string();
  }

  // The message LoadScenario throws for the file name holding text ("" if it does not throw).
  std::string LoadError(const std::string& name, const std::string& text) const {
    const std::string path = Write(name, text);
    try {
      LoadScenario(path);
    } catch (const ScenarioError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(ScenarioTest, DefaultFileLoadsWithTheDocumentedValues) {
  // GIVEN the shipped default scenario
  // WHEN it is loaded
  const Scenario s = LoadScenario(DefaultScenarioPath());
  // THEN every value is the one DESIGN.md section 1 and the scenario file document
  EXPECT_EQ(s.name, "default");
  EXPECT_EQ(s.source_path, DefaultScenarioPath());
  EXPECT_EQ(s.mission.num_pursuers, 4);
  EXPECT_EQ(s.mission.method, planner::PursuerMethod::kSprr);
  EXPECT_EQ(s.mission.policy, planner::EvaderPolicy::kMoveToCentroid);
  EXPECT_TRUE(s.world.bounds.min.isApprox(Eigen::Vector3d::Zero()));
  EXPECT_TRUE(s.world.bounds.max.isApprox(Eigen::Vector3d(25, 25, 5)));
  EXPECT_EQ(s.world.seed, 1u);
  EXPECT_TRUE(s.map_pcd.empty());
  EXPECT_EQ(s.start_seed, 1u);
  EXPECT_TRUE(s.start_positions.empty());
  EXPECT_DOUBLE_EQ(s.mission.r_capture_m, 0.4);
  EXPECT_DOUBLE_EQ(s.mission.r_safe_m, 0.3);
  EXPECT_DOUBLE_EQ(s.mission.planning_margin_m, 0.06);
  EXPECT_DOUBLE_EQ(s.mission.v_max_mps, 1.0);
  EXPECT_DOUBLE_EQ(s.mission.a_max_mps2, 2.0);
  EXPECT_DOUBLE_EQ(s.mission.sensing_range_m, 6.0);
  EXPECT_DOUBLE_EQ(s.mission.t_limit_s, 120.0);
  EXPECT_DOUBLE_EQ(s.mission.goal_lookahead_m, 1.0);
  EXPECT_DOUBLE_EQ(s.mission.control_rate_hz, 500.0);
  EXPECT_DOUBLE_EQ(s.mission.state_rate_hz, 50.0);
  EXPECT_DOUBLE_EQ(s.mission.replan_rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(s.mission.peer_lost_after_s, 0.5);
  EXPECT_DOUBLE_EQ(s.mission.peer_wait_s, 20.0);
  EXPECT_TRUE(fs::equivalent(s.airframe_path, RepoRoot() / "deploy/airframes/default.yaml"));
  EXPECT_EQ(s.network.transport, NetworkConfig::Transport::kUdp);
  EXPECT_EQ(s.network.interface, "127.0.0.1");
  EXPECT_EQ(s.network.initial_peers, std::vector<std::string>{"127.0.0.1"});
  EXPECT_EQ(s.network.domain_id, -1);
  EXPECT_EQ(s.network.DiscoveryPort(30), DiscoveryServerPort(30));  // auto: the domain's own
  EXPECT_DOUBLE_EQ(s.network.participant_lease_s, 2.0);
  EXPECT_DOUBLE_EQ(s.network.announcement_period_s, 0.25);
  EXPECT_DOUBLE_EQ(s.network.liveliness_lease_s, 0.5);
  EXPECT_EQ(s.network.state_multicast, "");
  EXPECT_EQ(s.launch.start_delay_s, std::vector<double>(5, 0.0));
  EXPECT_DOUBLE_EQ(s.launch.shutdown_grace_s, 10.0);
  EXPECT_TRUE(s.launch.faults.empty());
  EXPECT_EQ(s.RoleOf(4), Role::kEvader);
}

TEST_F(ScenarioTest, SecurityIsOnInTheShippedScenariosOffByDefaultAndNamedWhenWrong) {
  // GIVEN the shipped scenarios, a file without the key, and files with each spelling
  EXPECT_TRUE(LoadScenario(DefaultScenarioPath()).security);
  EXPECT_TRUE(LoadScenario((RepoRoot() / "deploy/scenarios/hosts3.yaml").string()).security);
  EXPECT_FALSE(LoadScenario(Write("none.yaml", kMinimal)).security);
  EXPECT_TRUE(LoadScenario(Write("on.yaml", std::string(kMinimal) + "security: on\n")).security);
  EXPECT_FALSE(LoadScenario(Write("off.yaml", std::string(kMinimal) + "security: off\n")).security);
  // THEN anything else names the key and the value
  const std::string error = LoadError("bad.yaml", std::string(kMinimal) + "security: maybe\n");
  EXPECT_NE(error.find("security: must be on or off, got 'maybe'"), std::string::npos) << error;
}

TEST_F(ScenarioTest, ExternalDronesAreListedAndWhatTheLauncherCannotDoToThemIsRefused) {
  // GIVEN a team of 4 pursuers that leaves the evader (4) and pursuer 1 to outside programs
  const Scenario s = LoadScenario(
      Write("ok.yaml", "team: {pursuers: 4, external: [4, 1]}\nworld: {map: {seed: 1}}\n"));
  // THEN they are listed, sorted, and nobody else is external
  EXPECT_EQ(s.external, (std::vector<int>{1, 4}));
  EXPECT_TRUE(s.IsExternal(4));
  EXPECT_FALSE(s.IsExternal(0));
  EXPECT_TRUE(LoadScenario(DefaultScenarioPath()).external.empty());
  // AND a team that discovers through a server may leave a drone outside too (it becomes the
  // servers' client, as external.json names them)
  const std::string team = "team: {pursuers: 2, external: [2]}\nworld: {map: {seed: 1}}\n";
  EXPECT_EQ(LoadError("server.yaml", team + "security: off\nnetwork: {discovery: server}\n"), "");
  // AND each thing the launcher could not do names its key
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"team: {pursuers: 2, external: 2}\nworld: {map: {seed: 1}}\n",
            "team.external: must be a list of drone ids"},
           {"team: {pursuers: 2, external: [3]}\nworld: {map: {seed: 1}}\n", "team.external[0]"},
           {"team: {pursuers: 2, external: [2, 2]}\nworld: {map: {seed: 1}}\n",
            "team.external[1]: duplicate drone id 2"},
           {"team: {pursuers: 1, external: [0, 1]}\nworld: {map: {seed: 1}}\n",
            "team.external: lists every drone"},
           {team + "launch: {start_delay_s: {2: 5}}\n",
            "launch.start_delay_s.2: drone 2 is external"},
           {team + "launch: {faults: [{at_s: 3, drone: 2, action: kill}]}\n",
            "launch.faults[0].drone: drone 2 is external (team.external): the launcher has no "
            "process to fault"},
       }) {
    const std::string error = LoadError("bad.yaml", text);
    EXPECT_NE(error.find(key), std::string::npos) << text << " -> " << error;
  }
}

TEST_F(ScenarioTest, DefaultScenarioGivesAValidStart) {
  // GIVEN the default scenario and its generated map
  const Scenario s = LoadScenario(DefaultScenarioPath());
  const perception::World world = LoadScenarioMap(s);
  ASSERT_FALSE(world.points.empty());
  const perception::KdTree tree(world.points);
  // WHEN its start is drawn
  const StartConfig start = ScenarioStart(s, world, tree);
  // THEN every drone is inside Q and clear of obstacles, the pursuers keep 2 (r_s + margin)
  ASSERT_EQ(start.pursuers.size(), 4u);
  const double r_plan_m = s.mission.r_safe_m + s.mission.planning_margin_m;
  std::vector<Eigen::Vector3d> all = start.pursuers;
  all.push_back(start.evader);
  for (const Eigen::Vector3d& p : all) {
    EXPECT_TRUE(world.bounds.Contains(p));
    EXPECT_GE(tree.NearestDistance(p), r_plan_m);
  }
  for (std::size_t i = 0; i < start.pursuers.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_GE((start.pursuers[i] - start.pursuers[j]).norm(), 2 * r_plan_m);
  // AND the same points given explicitly pass the explicit-start checks unchanged
  Scenario explicit_start = s;
  explicit_start.start_positions = all;
  const StartConfig again = ScenarioStart(explicit_start, world, tree);
  EXPECT_TRUE(again.evader.isApprox(start.evader));
}

TEST_F(ScenarioTest, MissingSectionsFallBackToDefaults) {
  // GIVEN a scenario with only the required keys
  const std::string path = Write("minimal.yaml", kMinimal);
  // WHEN it is loaded
  const Scenario s = LoadScenario(path);
  // THEN the rest takes the documented defaults, and no airframe file means the built-in one
  EXPECT_EQ(s.mission.num_pursuers, 2);
  EXPECT_EQ(s.name, "default");
  EXPECT_DOUBLE_EQ(s.mission.r_safe_m, 0.3);
  EXPECT_DOUBLE_EQ(s.mission.control_rate_hz, 500.0);
  EXPECT_TRUE(s.airframe_path.empty());
  EXPECT_EQ(s.launch.start_delay_s.size(), 3u);
}

TEST_F(ScenarioTest, SharedMemoryDiscoversOverSharedMemoryNotTheDefaultUdpPeer) {
  // GIVEN scenarios on shared memory, one naming no peers and one an empty list
  for (const char* network :
       {"network: {transport: shm}\n", "network: {transport: shm, initial_peers: []}\n"}) {
    // WHEN each is loaded
    const Scenario s = LoadScenario(Write("shm.yaml", std::string(kMinimal) + network));
    // THEN no UDP peer is left (a shared-memory participant given one never discovers anybody)
    EXPECT_EQ(s.network.transport, NetworkConfig::Transport::kShm) << network;
    EXPECT_TRUE(s.network.initial_peers.empty()) << network;
  }
}

struct BadCase {
  const char* what;
  std::string yaml;
  std::vector<std::string> expected;  // substrings of the message besides the file name
};

TEST_F(ScenarioTest, EveryErrorNamesTheFileAndTheKey) {
  const std::string base = "world: {map: {seed: 1}}\n";
  const std::string team = "team: {pursuers: 2}\n";
  const std::vector<BadCase> cases = {
      {"missing required pursuers",
       base + "team: {method: sprr}\n",
       {"team.pursuers", "missing required key"}},
      {"missing required map",
       team + "world: {min_m: [0, 0, 0]}\n",
       {"world.map", "missing required key"}},
      {"unknown key with a suggestion",
       team + base + "limits: {r_safe: 0.3}\n",
       {"limits.r_safe", "unknown key", "did you mean r_safe_m?"}},
      {"unknown section", team + base + "limit: {r_safe_m: 0.3}\n", {"limit", "unknown key"}},
      {"wrong type",
       team + base + "limits: {v_max_mps: abc}\n",
       {"limits.v_max_mps", "must be a number", "'abc'"}},
      {"integer expected", "team: {pursuers: 2.5}\n" + base, {"team.pursuers", "integer"}},
      {"out of range",
       team + base + "limits: {r_safe_m: -1}\n",
       {"limits.r_safe_m", "(0, 5) m", "-1 m"}},
      {"too many pursuers", "team: {pursuers: 32}\n" + base, {"team.pursuers", "[1, 31]", "32"}},
      {"sensing range inside the safety radius",
       team + base + "limits: {sensing_range_m: 0.3}\n",
       {"limits.sensing_range_m", "must exceed"}},
      {"bad method",
       "team: {pursuers: 2, method: fast}\n" + base,
       {"team.method", "'fast'", "sprr, bvc-g or b-ecbvc"}},
      {"bad evader policy",
       "team: {pursuers: 2, evader_policy: run}\n" + base,
       {"team.evader_policy", "'run'"}},
      {"bad transport",
       team + base + "network: {transport: tcp}\n",
       {"network.transport", "'tcp'", "udp, shm or builtin"}},
      {"bad domain", team + base + "network: {domain_id: 300}\n", {"network.domain_id", "300"}},
      {"bad discovery port",
       team + base + "network: {discovery_port: 80}\n",
       {"network.discovery_port", "80"}},
      {"a discovery port neither auto nor a number",
       team + base + "network: {discovery_port: Auto}\n",
       {"network.discovery_port", "auto or a UDP port", "'Auto'"}},
      {"state multicast not a multicast group",
       team + base + "network: {state_multicast: 10.0.0.1}\n",
       {"network.state_multicast", "multicast address", "'10.0.0.1'"}},
      {"state multicast over shared memory",
       team + base + "network: {transport: shm, state_multicast: 239.255.0.1}\n",
       {"network.state_multicast", "needs UDP"}},
      {"UDP initial peers over shared memory",
       team + base + "network: {transport: shm, initial_peers: [127.0.0.1]}\n",
       {"network.initial_peers", "UDP addresses", "give []"}},
      {"liveliness lease too long",
       team + base + "network: {liveliness_lease_s: 2}\n",
       {"network.liveliness_lease_s", "[0.05, 1] s"}},
      {"seed and pcd",
       team + "world: {map: {seed: 1, pcd: m.pcd}}\n",
       {"world.map", "exactly one of seed"}},
      {"wrong number of start positions",
       team + base + "start: {positions: [[1, 1, 1], [3, 3, 1]]}\n",
       {"start.positions", "exactly team.pursuers + 1 = 3", "got 2 points"}},
      {"start outside Q",
       team + base + "start: {positions: [[1, 1, 1], [3, 3, 1], [30, 3, 1]]}\n",
       {"start.positions[2]", "outside Q"}},
      {"pursuers too close",
       team + base + "start: {positions: [[1, 1, 1], [1.5, 1, 1], [9, 9, 1]]}\n",
       {"start.positions[1]", "apart"}},
      {"state rate not a divisor",
       team + base + "rates: {control_hz: 500, state_hz: 30}\n",
       {"rates.state_hz", "integer multiple", "30 Hz"}},
      {"replan rate not a divisor",
       team + base + "rates: {control_hz: 500, replan_hz: 3}\n",
       {"rates.replan_hz", "integer multiple"}},
      {"bad fault action",
       team + base + "launch: {faults: [{at_s: 5, drone: 1, action: explode}]}\n",
       {"launch.faults[0].action", "'explode'",
        "kill, stop, resume, restart, hang_planner, release_planner, clock_offset, cut, partition "
        "or loss"}},
      {"fault without a drone",
       team + base + "launch: {faults: [{at_s: 5, action: kill}]}\n",
       {"launch.faults[0].drone", "missing required key", "or process: discovery"}},
      {"fault on an unknown drone",
       team + base + "launch: {faults: [{at_s: 5, drone: 3, action: kill}]}\n",
       {"launch.faults[0].drone", "[0, 2]"}},
      {"delay for an unknown drone",
       team + base + "launch: {start_delay_s: {7: 1.0}}\n",
       {"launch.start_delay_s.7", "[0, 2]"}},
      {"bad name", "name: my run\n" + team + base, {"name", "'my run'"}},
      {"a drone on no host",
       team + base + "hosts: [{name: a, runs: [referee, 0]}, {name: b, runs: [1]}]\n",
       {"hosts", "no host runs drone 2"}},
      {"a drone on two hosts",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1]}, {name: b, runs: [1, 2]}]\n",
       {"hosts[1].runs[0]", "already runs on host 'a'"}},
      {"no referee host",
       team + base + "hosts: [{name: a, runs: [0, 1, 2]}]\n",
       {"hosts", "no host runs the referee"}},
      {"bad host name",
       team + base + "hosts: [{name: Ground, runs: [referee, 0, 1, 2]}]\n",
       {"hosts[0].name", "'Ground'"}},
      {"hosts in two subnets",
       team + base +
           "hosts: [{name: a, runs: [referee, 0]}, {name: b, runs: [1, 2], address: 10.1.2.3}]\n",
       {"hosts", "not in 10.77.0.0/24"}},
      {"hosts on shared memory",
       team + base + "network: {transport: shm}\nhosts: [{name: a, runs: [referee, 0, 1, 2]}]\n",
       {"hosts", "network.transport: udp"}},
      {"a discovery host without server discovery",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}, {name: d, runs: [discovery]}]\n",
       {"hosts[1].runs[0]", "network.discovery: server"}},
      {"server discovery without its host",
       team + base + "network: {discovery: server}\nhosts: [{name: a, runs: [referee, 0, 1, 2]}]\n",
       {"hosts", "no host runs discovery"}},
      {"server discovery with security",
       team + base + "security: on\nnetwork: {discovery: server}\n" +
           "hosts: [{name: a, runs: [referee, discovery, 0, 1, 2]}]\n",
       {"network.discovery", "security: on", "security: off, or network.discovery: peers"}},
      {"a network fault without hosts",
       team + base + "launch: {faults: [{at_s: 5, until_s: 8, hosts: [a], action: cut}]}\n",
       {"launch.faults[0].action", "needs a hosts: section"}},
      {"a network fault on an unknown host",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}]\n" +
           "launch: {faults: [{at_s: 5, until_s: 8, hosts: [b], action: cut}]}\n",
       {"launch.faults[0].hosts[0]", "no host 'b'"}},
      {"a network fault that ends before it starts",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}]\n" +
           "launch: {faults: [{at_s: 5, until_s: 5, hosts: [a], action: cut}]}\n",
       {"launch.faults[0].until_s", "(5, 3600]"}},
      {"a partition with nobody on the other side",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}]\n" +
           "launch: {faults: [{at_s: 5, until_s: 8, hosts: [a], action: partition}]}\n",
       {"launch.faults[0].hosts", "both sides"}},
      {"a loss without its percent",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}]\n" +
           "launch: {faults: [{at_s: 5, until_s: 8, hosts: [a], action: loss}]}\n",
       {"launch.faults[0].percent", "missing required key"}},
      {"a drone on a network fault",
       team + base + "hosts: [{name: a, runs: [referee, 0, 1, 2]}]\n" +
           "launch: {faults: [{at_s: 5, until_s: 8, hosts: [a], drone: 1, action: cut}]}\n",
       {"launch.faults[0].drone", "does not apply to action cut"}},
      {"a fault of a process there is not",
       team + base + "launch: {faults: [{at_s: 5, process: referee, action: kill}]}\n",
       {"launch.faults[0].process", "'referee'", "expected discovery"}},
      {"a fault of a discovery server the run has not",
       team + base + "launch: {faults: [{at_s: 5, process: discovery, action: kill}]}\n",
       {"launch.faults[0].process", "no discovery server"}},
      {"a discovery server with a planner to hang",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 5, process: discovery, action: hang_planner}]}\n",
       {"launch.faults[0].process", "kill, stop, resume or restart, not hang_planner"}},
      {"a discovery server cut like a host",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 5, process: discovery, action: cut}]}\n",
       {"launch.faults[0].process", "kill, stop, resume or restart, not cut"}},
      {"a second discovery server of a run of one",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "hosts: [{name: a, runs: [referee, discovery, discovery2, 0, 1, 2]}]\n",
       {"hosts[0].runs[2]", "'discovery2' needs network.discovery_servers: 2 (it is 1)"}},
      {"two discovery servers and no host for the second",
       team + base + "security: off\nnetwork: {discovery: server, discovery_servers: 2}\n" +
           "hosts: [{name: a, runs: [referee, discovery, 0, 1, 2]}]\n",
       {"hosts", "network.discovery_servers is 2 but no host runs discovery2"}},
      {"a fault of a second discovery server the run has not",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 5, process: discovery2, action: kill}]}\n",
       {"launch.faults[0].process", "no discovery2", "discovery_servers: 1"}},
      {"three discovery servers",
       team + base + "security: off\nnetwork: {discovery: server, discovery_servers: 3}\n",
       {"network.discovery_servers", "[1, 2]", "3"}},
      {"discovery servers without server discovery",
       team + base + "network: {discovery_servers: 2}\n",
       {"network.discovery_servers", "more than one needs network.discovery: server"}},
      {"a fixed port whose second server's port is none",
       team + base + "security: off\n" +
           "network: {discovery: server, discovery_servers: 2, discovery_port: 65535}\n",
       {"network.discovery_port", "at most 65534 with discovery_servers: 2",
        "the second server takes the next port", "got 65535"}},
      {"a drone restarted",
       team + base + "launch: {faults: [{at_s: 5, drone: 1, action: kill}, " +
           "{at_s: 8, drone: 1, action: restart}]}\n",
       {"launch.faults[1].action", "restart takes process: discovery", "not a drone"}},
      {"a discovery server restarted that nothing killed",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 5, process: discovery, action: restart}]}\n",
       {"launch.faults[0]", "restart of discovery at 5 s has no kill of it before"}},
      {"a discovery server restarted twice after one kill",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 9, process: discovery, action: restart}, " +
           "{at_s: 4, process: discovery, action: kill}, " +
           "{at_s: 6, process: discovery, action: restart}]}\n",
       {"launch.faults[0]", "restart of discovery at 9 s has no kill of it before"}},
      {"a discovery server restarted within a lease of its kill",
       team + base + "security: off\nnetwork: {discovery: server, participant_lease_s: 2}\n" +
           "launch: {faults: [{at_s: 5, process: discovery, action: kill}, " +
           "{at_s: 6.5, process: discovery, action: restart}]}\n",
       {"launch.faults[1]", "restart of discovery at 6.5 s is 1.5 s after its kill",
        "network.participant_lease_s = 2 s"}},
      {"a fault of a drone and the server at once",
       team + base + "security: off\nnetwork: {discovery: server}\n" +
           "launch: {faults: [{at_s: 5, drone: 1, process: discovery, action: kill}]}\n",
       {"launch.faults[0].process", "a drone or a process, not both"}},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    // GIVEN a scenario file with one mistake
    // WHEN it is loaded
    const std::string message = LoadError("bad.yaml", c.yaml);
    // THEN the error names the file and the key, and says what is wrong
    EXPECT_NE(message.find((dir_ / "bad.yaml").string() + ": "), std::string::npos) << message;
    for (const std::string& part : c.expected)
      EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
  }
}

TEST_F(ScenarioTest, SyntaxErrorGivesFileLineAndColumn) {
  // GIVEN a file whose third line is broken YAML
  const std::string message =
      LoadError("syntax.yaml", "team: {pursuers: 2}\nworld:\n  map: [1, 2\n");
  // WHEN it is loaded THEN the message starts with file:line and says it is a syntax error
  const std::string path = (dir_ / "syntax.yaml").string();
  EXPECT_EQ(message.rfind(path + ":", 0), 0u) << message;
  EXPECT_NE(message.find("YAML syntax error"), std::string::npos) << message;
  const int line = std::stoi(message.substr(path.size() + 1));
  EXPECT_GE(line, 3) << message;
}

TEST_F(ScenarioTest, MissingFilesAreNamed) {
  // GIVEN no scenario file WHEN it is loaded THEN the error says it cannot be opened
  const std::string absent = (dir_ / "absent.yaml").string();
  try {
    LoadScenario(absent);
    ADD_FAILURE() << "no error for a missing scenario file";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()), absent + ": cannot open scenario file");
  }
  // GIVEN a scenario naming a map file that does not exist
  // THEN the error names the key and the resolved path
  std::string message =
      LoadError("a.yaml", "team: {pursuers: 2}\nworld: {map: {pcd: maps/x.pcd}}\n");
  EXPECT_NE(message.find("a.yaml: world.map.pcd: map file '" + (dir_ / "maps/x.pcd").string() +
                         "' does not exist"),
            std::string::npos)
      << message;
  // GIVEN a scenario naming an airframe file that does not exist: the same
  message = LoadError("b.yaml", std::string(kMinimal) + "airframe: frames/none.yaml\n");
  EXPECT_NE(message.find("b.yaml: airframe: airframe file '" +
                         (dir_ / "frames/none.yaml").string() + "' does not exist"),
            std::string::npos)
      << message;
  // GIVEN an airframe file with a bad value THEN loading the scenario already fails, naming both
  Write("frames/heavy.yaml", "mass_kg: 500\n");
  message = LoadError("c.yaml", std::string(kMinimal) + "airframe: frames/heavy.yaml\n");
  EXPECT_NE(message.find("c.yaml: airframe:"), std::string::npos) << message;
  EXPECT_NE(message.find("mass_kg"), std::string::npos) << message;
}

TEST_F(ScenarioTest, PcdMapIsResolvedAgainstTheScenarioFolder) {
  // GIVEN a PCD map next to a scenario that names it by a relative path
  const perception::PointCloud points = {
      {5.0f, 5.0f, 1.0f}, {5.0f, 5.1f, 1.0f}, {8.0f, 2.0f, 2.0f}};
  fs::create_directories(dir_ / "maps");
  perception::SavePcd((dir_ / "maps/small.pcd").string(), points);
  const std::string path =
      Write("sc/run.yaml",
            "team: {pursuers: 1}\n"
            "world: {min_m: [0, 0, 0], max_m: [10, 10, 3], map: {pcd: ../maps/small.pcd}}\n"
            "start: {positions: [[1, 1, 1], [9, 9, 2]]}\n");
  // WHEN the scenario and its map are loaded
  const Scenario s = LoadScenario(path);
  const perception::World world = LoadScenarioMap(s);
  // THEN the map is that file's points in the scenario's Q
  EXPECT_TRUE(fs::equivalent(s.map_pcd, dir_ / "maps/small.pcd"));
  ASSERT_EQ(world.points.size(), points.size());
  EXPECT_TRUE(world.bounds.max.isApprox(Eigen::Vector3d(10, 10, 3)));
  // AND the explicit start is used as given
  const perception::KdTree tree(world.points);
  const StartConfig start = ScenarioStart(s, world, tree);
  ASSERT_EQ(start.pursuers.size(), 1u);
  EXPECT_TRUE(start.pursuers[0].isApprox(Eigen::Vector3d(1, 1, 1)));
  EXPECT_TRUE(start.evader.isApprox(Eigen::Vector3d(9, 9, 2)));
}

TEST_F(ScenarioTest, StartTooCloseToAnObstacleIsRejected) {
  // GIVEN a map with a point 0.2 m from the evader's given start (r_s + margin = 0.36 m)
  perception::SavePcd((dir_ / "m.pcd").string(), {{5.0f, 5.0f, 1.0f}});
  const Scenario s = LoadScenario(Write("s.yaml",
                                        "team: {pursuers: 1}\n"
                                        "world: {map: {pcd: m.pcd}}\n"
                                        "start: {positions: [[1, 1, 1], [5.2, 5, 1]]}\n"));
  const perception::World world = LoadScenarioMap(s);
  const perception::KdTree tree(world.points);
  // WHEN the start is taken THEN the error names the offending point and the clearance needed
  try {
    ScenarioStart(s, world, tree);
    ADD_FAILURE() << "no error for a start inside the safety radius of an obstacle";
  } catch (const ScenarioError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("s.yaml: start.positions[1]:"), std::string::npos) << message;
    EXPECT_NE(message.find("0.36 m"), std::string::npos) << message;
  }
}

TEST_F(ScenarioTest, UnreadableMapFileNamesKeyAndFile) {
  // GIVEN a PCD map with a point outside the scenario's Q
  perception::SavePcd((dir_ / "far.pcd").string(), {{50.0f, 5.0f, 1.0f}});
  const Scenario s =
      LoadScenario(Write("s.yaml", "team: {pursuers: 1}\nworld: {map: {pcd: far.pcd}}\n"));
  // WHEN the map is loaded THEN the error names the scenario, the key and the map file
  try {
    LoadScenarioMap(s);
    ADD_FAILURE() << "no error for a map point outside Q";
  } catch (const ScenarioError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("s.yaml: world.map.pcd:"), std::string::npos) << message;
    EXPECT_NE(message.find("far.pcd"), std::string::npos) << message;
  }
}

TEST_F(ScenarioTest, LaunchScheduleIsRead) {
  // GIVEN a scenario that delays drone 2, schedules a freeze and a resume of drone 1 and a
  // hung planner of drone 0
  const Scenario s = LoadScenario(
      Write("s.yaml", std::string(kMinimal) + "launch:\n"
                                              "  start_delay_s: {2: 5.5}\n"
                                              "  faults:\n"
                                              "    - {at_s: 10, drone: 1, action: stop}\n"
                                              "    - {at_s: 12.5, drone: 1, action: resume}\n"
                                              "    - {at_s: 14, drone: 0, action: hang_planner}\n"
                                              "    - {at_s: 16, drone: 0, action: "
                                              "release_planner}\n"
                                              "network: {domain_id: 7, initial_peers: [], "
                                              "discovery_port: 12000}\n"));
  // THEN the delays are per drone id and the faults keep their order
  EXPECT_EQ(s.launch.start_delay_s, (std::vector<double>{0.0, 0.0, 5.5}));
  ASSERT_EQ(s.launch.faults.size(), 4u);
  EXPECT_EQ(s.launch.faults[2].action, FaultEvent::Action::kHangPlanner);
  EXPECT_EQ(s.launch.faults[3].action, FaultEvent::Action::kReleasePlanner);
  EXPECT_EQ(s.launch.faults[3].drone, 0);
  EXPECT_EQ(s.launch.faults[0].action, FaultEvent::Action::kStop);
  EXPECT_EQ(s.launch.faults[1].action, FaultEvent::Action::kResume);
  EXPECT_DOUBLE_EQ(s.launch.faults[1].at_s, 12.5);
  EXPECT_EQ(s.launch.faults[1].drone, 1);
  EXPECT_EQ(s.network.domain_id, 7);
  EXPECT_TRUE(s.network.initial_peers.empty());
  EXPECT_EQ(s.network.DiscoveryPort(7), 12000);
  // AND a run with a discovery server may fault it (process: discovery), and start it again
  // after a kill, in any order of the list
  const Scenario served =
      LoadScenario(Write("served.yaml",
                         "team: {pursuers: 2}\nworld: {map: {seed: 1}}\nsecurity: off\n"
                         "network: {discovery: server}\n"
                         "launch: {faults: [{at_s: 12, process: discovery, action: restart}, "
                         "{at_s: 8, process: discovery, action: kill}]}\n"));
  ASSERT_EQ(served.launch.faults.size(), 2u);
  EXPECT_EQ(served.launch.faults[0].drone, kDiscoveryMember);
  EXPECT_EQ(served.launch.faults[0].action, FaultEvent::Action::kRestart);
  EXPECT_EQ(served.launch.faults[1].action, FaultEvent::Action::kKill);
  EXPECT_EQ(served.network.discovery_servers, 1);
}

TEST_F(ScenarioTest, TwoDiscoveryServersOnTwoHostsAreEveryProcesssServers) {
  // GIVEN network.discovery_servers: 2, the first on host ds, the second beside the referee,
  // and a fault that kills the first
  const Scenario s =
      LoadScenario(Write("two.yaml",
                         "team: {pursuers: 2}\nworld: {map: {seed: 1}}\nsecurity: off\n"
                         "network: {discovery: server, discovery_servers: 2}\n"
                         "hosts:\n"
                         "  - {name: ground, runs: [referee, discovery2, 0]}\n"
                         "  - {name: ds, runs: [discovery]}\n"
                         "  - {name: far, runs: [1, 2]}\n"
                         "launch: {faults: [{at_s: 5, process: discovery, action: kill}]}\n"));
  // THEN each server is on its host, named discovery and discovery2
  EXPECT_EQ(MemberName(DiscoveryMember(0)), "discovery");
  EXPECT_EQ(MemberName(DiscoveryMember(1)), "discovery2");
  EXPECT_EQ(HostOf(s, DiscoveryMember(0))->name, "ds");
  EXPECT_EQ(HostOf(s, DiscoveryMember(1))->name, "ground");
  EXPECT_EQ(s.hosts[0].discovery, (std::vector<int>{1}));
  // AND every process knows both: each at its host's address, the second one port above the
  // first, each with its own GUID prefix
  for (int member : {kRefereeMember, 0, 2, DiscoveryMember(0), DiscoveryMember(1)}) {
    const NetworkConfig net = NetworkFor(s, member);
    EXPECT_EQ(net.discovery_servers, 2) << member;
    EXPECT_EQ(net.DiscoveryAddress(0), "10.77.0.2") << member;
    EXPECT_EQ(net.DiscoveryAddress(1), "10.77.0.1") << member;
  }
  EXPECT_EQ(s.network.DiscoveryPort(9, 0), DiscoveryServerPort(9));
  EXPECT_EQ(s.network.DiscoveryPort(9, 1), DiscoveryServerPort(9) + 1);
  EXPECT_EQ(DiscoveryServerGuidPrefix(0), "44.53.00.5f.45.50.52.4f.53.49.4d.41");
  EXPECT_EQ(DiscoveryServerGuidPrefix(1), "44.53.01.5f.45.50.52.4f.53.49.4d.41");
  // AND the fault names the first server
  ASSERT_EQ(s.launch.faults.size(), 1u);
  EXPECT_EQ(s.launch.faults[0].drone, DiscoveryMember(0));
  // AND neither server's port is a participant's: the last domain's second server fits in 16
  // bits, and no participant id we use in the domain before has it (the domain's own start
  // at offset 10)
  EXPECT_LE(DiscoveryServerPort(kMaxDomainId) + kMaxDiscoveryServers - 1, 65535);
  for (int d = 1; d <= kMaxDomainId; ++d) {
    for (int pid = 0; pid < kPeerParticipantIds; ++pid) {
      for (int k = 0; k < kMaxDiscoveryServers; ++k) {
        const int port = DiscoveryServerPort(d) + k;
        ASSERT_NE(MetatrafficUnicastPort(d - 1, pid), port);
        ASSERT_NE(MetatrafficUnicastPort(d - 1, pid) + 1, port);
      }
    }
  }
}

TEST_F(ScenarioTest, ItsMissionIsWhatEveryDroneFlies) {
  // GIVEN a scenario with non-default values and its own airframe
  Write("frames/light.yaml", "mass_kg: 0.5\n");
  const Scenario s = LoadScenario(Write(
      "s.yaml",
      "team: {pursuers: 3, method: b-ecbvc, evader_policy: PFP}\n"
      "world: {min_m: [0, 0, 0], max_m: [20, 15, 4], map: {seed: 3}}\n"
      "limits: {r_capture_m: 0.5, r_safe_m: 0.25, planning_margin_m: 0.05, v_max_mps: 1.5,\n"
      "         a_max_mps2: 3.0, sensing_range_m: 5.0, t_limit_s: 60, goal_lookahead_m: 1.0}\n"
      "rates: {control_hz: 400, state_hz: 40, replan_hz: 20}\n"
      "peers: {lost_after_s: 0.3, wait_s: 7}\n"
      "airframe: frames/light.yaml\n"));
  // THEN its mission flies the scenario at full fidelity with its values
  const MissionConfig& m = s.mission;
  EXPECT_EQ(m.fidelity, dynamics::Fidelity::kFull);
  EXPECT_EQ(m.num_pursuers, 3);
  EXPECT_EQ(m.method, planner::PursuerMethod::kBEcbvc);
  EXPECT_EQ(m.policy, planner::EvaderPolicy::kPotentialField);
  EXPECT_TRUE(m.world.max.isApprox(Eigen::Vector3d(20, 15, 4)));
  EXPECT_DOUBLE_EQ(m.r_capture_m, 0.5);
  EXPECT_DOUBLE_EQ(m.r_plan_m(), 0.30);
  EXPECT_DOUBLE_EQ(m.t_limit_s, 60.0);
  EXPECT_DOUBLE_EQ(m.peer_wait_s, 7.0);
  EXPECT_DOUBLE_EQ(m.vehicle.airframe.mass_kg, 0.5);
  // AND each drone's settings come from it in one place: rates become ticks there, v_max and
  // a_max reach every planner and the vehicle, the regions use the planning radius
  const AgentConfig a = AgentConfigFor(m, 1, Eigen::Vector3d(5, 5, 2));
  EXPECT_DOUBLE_EQ(a.control_dt_s, 1.0 / 400.0);
  EXPECT_EQ(a.state_every_ticks, 10);
  EXPECT_EQ(a.replan_every_ticks, 20);
  EXPECT_DOUBLE_EQ(a.peer_lost_after_s, 0.3);
  EXPECT_DOUBLE_EQ(a.vehicle.control_rate_hz, 400.0);
  EXPECT_DOUBLE_EQ(a.vehicle.airframe.mass_kg, 0.5);
  EXPECT_DOUBLE_EQ(a.vehicle.kinematic.v_max_mps, 1.5);
  for (const double v : {a.local.front_end.v_max_mps, a.local.back_end.v_max_mps,
                         a.drone.evasion.v_max_mps, a.v_max_mps})
    EXPECT_DOUBLE_EQ(v, 1.5);
  EXPECT_DOUBLE_EQ(a.local.front_end.a_max_mps2, 3.0);
  EXPECT_DOUBLE_EQ(a.local.back_end.a_max_mps2, 3.0);
  EXPECT_DOUBLE_EQ(a.drone.sprr.r_plan_m, 0.30);
  EXPECT_DOUBLE_EQ(a.drone.sprr.sensing_range_m, 5.0);
  // AND the same scenario at kinematic fidelity (sprr_sim --scenario --fidelity kinematic)
  // keeps the scenario's radii and limits but steps at the fidelity's 10 Hz with its margin
  const MissionConfig k = MissionAtFidelity(s, dynamics::Fidelity::kKinematic);
  EXPECT_DOUBLE_EQ(k.r_safe_m, 0.25);
  EXPECT_DOUBLE_EQ(k.v_max_mps, 1.5);
  EXPECT_EQ(k.policy, planner::EvaderPolicy::kPotentialField);
  EXPECT_DOUBLE_EQ(k.control_rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(k.planning_margin_m, MissionConfig::ForFidelity(k.fidelity).planning_margin_m);
}

TEST_F(ScenarioTest, AClockOffsetFaultNeedsItsOffsetAndAppliesFromTheStart) {
  const std::string base = "team: {pursuers: 2}\nworld: {map: {seed: 1}}\n";
  const Scenario s = LoadScenario(
      Write("ok.yaml", base + "launch: {faults: [{at_s: 0, drone: 1, action: clock_offset, "
                              "offset_ms: -100}]}\n"));
  ASSERT_EQ(s.launch.faults.size(), 1u);
  EXPECT_EQ(s.launch.faults[0].action, FaultEvent::Action::kClockOffset);
  EXPECT_DOUBLE_EQ(s.launch.faults[0].offset_ms, -100.0);
  EXPECT_STREQ(ToString(s.launch.faults[0].action), "clock_offset");
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"[{at_s: 0, drone: 1, action: clock_offset}]", "launch.faults[0].offset_ms"},
           {"[{at_s: 2, drone: 1, action: clock_offset, offset_ms: 5}]", "launch.faults[0].at_s"},
           {"[{at_s: 2, drone: 1, action: kill, offset_ms: 5}]", "launch.faults[0].offset_ms"},
           {"[{at_s: 0, drone: 1, action: clock_offset, offset_ms: 1e9}]",
            "launch.faults[0].offset_ms"}}) {
    try {
      LoadScenario(Write("bad.yaml", base + "launch: {faults: " + text + "}\n"));
      ADD_FAILURE() << text << " was accepted";
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

TEST_F(ScenarioTest, EachProcessOfAMultiHostRunTakesItsHostsAddress) {
  // GIVEN three hosts, the third with its own address, and server discovery on the second
  const std::string path = Write("hosts.yaml",
                                 "team: {pursuers: 2}\nworld: {map: {seed: 1}}\n"
                                 "network: {discovery: server}\n"
                                 "hosts:\n"
                                 "  - {name: ground, runs: [referee, 0]}\n"
                                 "  - {name: ds, runs: [discovery]}\n"
                                 "  - {name: far, runs: [1, 2], address: 10.77.0.9}\n"
                                 "launch: {faults: [{at_s: 4, until_s: 7.5, hosts: [far], "
                                 "action: loss, percent: 12.5}]}\n");
  const Scenario s = LoadScenario(path);
  // THEN every member is on its host, addresses by position unless given
  ASSERT_EQ(s.hosts.size(), 3u);
  EXPECT_EQ(HostOf(s, kRefereeMember)->name, "ground");
  EXPECT_EQ(HostOf(s, kDiscoveryMember)->address, "10.77.0.2");
  EXPECT_EQ(HostOf(s, 2)->name, "far");
  EXPECT_EQ(DronesOnHosts(s, {"far"}), (std::vector<int>{1, 2}));
  // AND drone 2's process uses its host's address, every host as a peer, the server's address
  const NetworkConfig net = NetworkFor(s, 2);
  EXPECT_EQ(net.interface, "10.77.0.9");
  EXPECT_EQ(net.initial_peers, (std::vector<std::string>{"10.77.0.1", "10.77.0.2", "10.77.0.9"}));
  EXPECT_EQ(net.discovery, NetworkConfig::Discovery::kServer);
  EXPECT_EQ(net.DiscoveryAddress(0), "10.77.0.2");
  // AND the loss fault is read with its window and share
  ASSERT_EQ(s.launch.faults.size(), 1u);
  const FaultEvent& f = s.launch.faults[0];
  EXPECT_EQ(f.action, FaultEvent::Action::kLoss);
  EXPECT_TRUE(f.IsNetwork());
  EXPECT_DOUBLE_EQ(f.until_s, 7.5);
  EXPECT_DOUBLE_EQ(f.percent, 12.5);
  EXPECT_EQ(f.hosts, (std::vector<std::string>{"far"}));
  // AND without hosts a process keeps network: as written (loopback)
  const Scenario plain =
      LoadScenario(Write("plain.yaml", "team: {pursuers: 2}\nworld: {map: {seed: 1}}\n"));
  EXPECT_EQ(HostOf(plain, 0), nullptr);
  EXPECT_EQ(NetworkFor(plain, 0).interface, "127.0.0.1");
  EXPECT_EQ(NetworkFor(plain, 0).initial_peers, (std::vector<std::string>{"127.0.0.1"}));
}

TEST_F(ScenarioTest, TheShippedMultiHostScenarioLoads) {
  const Scenario s = LoadScenario((test::RepoRoot() / "deploy/scenarios/hosts3.yaml").string());
  ASSERT_EQ(s.hosts.size(), 3u);
  EXPECT_EQ(HostOf(s, s.evader_id())->name, "far");
}

TEST_F(ScenarioTest, TheShippedSwarmScenarioIsTheLargestTeamOnFourHosts) {
  // GIVEN deploy/scenarios/swarm32.yaml THEN it loads: 31 pursuers (the cap) and the evader,
  // eight drones on each of four hosts, states at 20 Hz
  const Scenario s = LoadScenario((test::RepoRoot() / "deploy/scenarios/swarm32.yaml").string());
  EXPECT_EQ(s.mission.num_pursuers, kMaxPursuers);
  EXPECT_EQ(s.num_drones(), 32);
  ASSERT_EQ(s.hosts.size(), 4u);
  for (const auto& host : s.hosts) EXPECT_EQ(host.drones.size(), 8u) << host.name;
  EXPECT_DOUBLE_EQ(s.mission.state_rate_hz, 20.0);
  // AND each state goes to the peers as one multicast datagram, participants announce 1 s apart
  EXPECT_EQ(s.network.state_multicast, "239.255.0.1");
  EXPECT_DOUBLE_EQ(s.network.announcement_period_s, 1.0);
  // AND discovery goes through a server on the referee's host (a drone checks the servers'
  // leases alone, and the launcher runs the loops real time: README, "Large swarms") and a
  // second on charlie, so that neither is a single point of failure
  EXPECT_EQ(s.network.discovery, NetworkConfig::Discovery::kServer);
  EXPECT_EQ(s.hosts.front().discovery, (std::vector<int>{0}));
  EXPECT_TRUE(s.hosts.front().referee);
  EXPECT_EQ(s.network.discovery_servers, 2);
  EXPECT_EQ(HostOf(s, DiscoveryMember(1))->name, "charlie");
}

TEST_F(ScenarioTest, TheShippedSixteenPursuerScenarioIsOneLoopbackHost) {
  // GIVEN deploy/scenarios/swarm16.yaml THEN it loads: 16 pursuers and the evader, no hosts
  // (every process on this one), states at 20 Hz, security off
  const Scenario s = LoadScenario((test::RepoRoot() / "deploy/scenarios/swarm16.yaml").string());
  EXPECT_EQ(s.mission.num_pursuers, 16);
  EXPECT_EQ(s.num_drones(), 17);
  EXPECT_TRUE(s.hosts.empty());
  EXPECT_DOUBLE_EQ(s.mission.state_rate_hz, 20.0);
  EXPECT_FALSE(s.security);
  EXPECT_EQ(s.network.state_multicast, "239.255.0.1");
  EXPECT_DOUBLE_EQ(s.network.announcement_period_s, 1.0);
}

TEST_F(ScenarioTest, TheDefaultScenarioDocumentsEveryNumericKeyWithItsDefault) {
  // GIVEN the reference scenario file and the key table
  std::ifstream in(DefaultScenarioPath());
  ASSERT_TRUE(in) << "deploy/scenarios/default.yaml";
  std::map<std::string, std::string> values;  // "section.key" -> value text
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::size_t indent = line.find_first_not_of(' ');
    const std::string key = line.substr(indent, colon - indent);
    std::string value = line.substr(colon + 1);
    value = value.substr(0, value.find('#'));
    value.erase(0, value.find_first_not_of(' '));
    value.erase(value.find_last_not_of(' ') + 1);
    if (indent == 0)
      section = key;
    else if (indent == 2)
      values[section + "." + key] = value;
  }
  // THEN every numeric key is there with the default the code uses, and a scenario file that
  // sets every key of the table to its default reads back as the default scenario
  for (const ScenarioKey& k : ScenarioKeyTable()) {
    ASSERT_TRUE(values.count(k.key)) << k.key << " is not documented in default.yaml";
    EXPECT_DOUBLE_EQ(std::stod(values[k.key]), DefaultOf(k)) << k.key;
    EXPECT_TRUE(k.lo < k.hi) << k.key;
    EXPECT_GE(DefaultOf(k), k.lo) << k.key;
    EXPECT_LE(DefaultOf(k), k.hi) << k.key;
  }
}

using test::HollowTrunk;

// ScenarioStart's error for a scenario file text ("" if it gives a start).
std::string StartError(const Scenario& s) {
  const perception::World world = LoadScenarioMap(s);
  const perception::KdTree tree(world.points);
  try {
    ScenarioStart(s, world, tree);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST_F(ScenarioTest, StartInsideAClosedObstacleIsRefused) {
  // GIVEN a PCD map of one hollow trunk and an evader started at its centre, 0.8 m from its
  // surface (clear by distance alone)
  perception::SavePcd((dir_ / "trunk.pcd").string(), HollowTrunk({12, 12}, 0.8, 5.0));
  const Scenario s = LoadScenario(Write("s.yaml",
                                        "team: {pursuers: 1}\n"
                                        "world: {map: {pcd: trunk.pcd}}\n"
                                        "start: {positions: [[3, 3, 2], [12, 12, 2.5]]}\n"));
  // THEN the start is refused, naming the point, and the same evader outside the trunk is not
  const std::string message = StartError(s);
  EXPECT_NE(message.find("s.yaml: start.positions[1]:"), std::string::npos) << message;
  EXPECT_NE(message.find("close off"), std::string::npos) << message;
  Scenario outside = s;
  outside.start_positions.back() = Eigen::Vector3d(14, 14, 2.5);
  EXPECT_EQ(StartError(outside), "");
}

TEST_F(ScenarioTest, SampledStartNeverLandsInsideAClosedObstacle) {
  // GIVEN a 12 m x 12 m x 3 m Q around a hollow trunk of radius 3.5 m: a third of the places
  // 1 m clear of the map and the walls lie inside it
  perception::SavePcd((dir_ / "trunk.pcd").string(), HollowTrunk({6, 6}, 3.5, 3.0));
  Scenario s = LoadScenario(Write("s.yaml",
                                  "team: {pursuers: 2}\n"
                                  "world: {max_m: [12, 12, 3], map: {pcd: trunk.pcd}}\n"));
  const perception::World world = LoadScenarioMap(s);
  const perception::KdTree tree(world.points);
  // WHEN starts are sampled from ten seeds (without the free-space rule, about three in four
  // seeds put a drone inside)
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    s.start_seed = seed;
    const StartConfig start = ScenarioStart(s, world, tree);
    // THEN every drone starts outside the trunk
    std::vector<Eigen::Vector3d> all = start.pursuers;
    all.push_back(start.evader);
    for (const Eigen::Vector3d& p : all)
      EXPECT_GT((p.head<2>() - Eigen::Vector2d(6, 6)).norm(), 3.5) << "seed " << seed;
  }
}

TEST_F(ScenarioTest, WallsOfQCountForTheClearanceOfAnExplicitStart) {
  // GIVEN a pursuer given 5 cm from the floor and from two walls of Q
  const std::string message = StartError(LoadScenario(
      Write("s.yaml", std::string(kMinimal) + "start: {positions: [[0.05, 0.05, 0.05], "
                                              "[5, 5, 2], [10, 10, 2]]}\n")));
  // THEN it is refused like a start next to an obstacle
  EXPECT_NE(message.find("start.positions[0]:"), std::string::npos) << message;
  EXPECT_NE(message.find("0.05 m from a wall of Q"), std::string::npos) << message;
}

TEST_F(ScenarioTest, SampledStartHonoursTheScenarioRadii) {
  // GIVEN 16 pursuers with r_safe_m 1.2 (r_s + margin = 1.26 m): the old sampler kept 2 m
  // spacing and 1 m clearance whatever the radii, and the referee saw breaches from t = 0
  const Scenario s = LoadScenario(
      Write("s.yaml", "team: {pursuers: 16}\nworld: {map: {seed: 1}}\nlimits: {r_safe_m: 1.2}\n"));
  const perception::World world = LoadScenarioMap(s);
  const perception::KdTree tree(world.points);
  const StartConfig start = ScenarioStart(s, world, tree);
  // THEN every drone keeps r_s + margin from the map and Q's walls, the pursuers 2 (r_s + margin)
  const double r_plan_m = 1.26;
  std::vector<Eigen::Vector3d> all = start.pursuers;
  all.push_back(start.evader);
  for (const Eigen::Vector3d& p : all) {
    EXPECT_GE(tree.NearestDistance(p), r_plan_m);
    EXPECT_GE(std::min((p - world.bounds.min).minCoeff(), (world.bounds.max - p).minCoeff()),
              r_plan_m);
  }
  for (std::size_t i = 0; i < start.pursuers.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_GE((start.pursuers[i] - start.pursuers[j]).norm(), 2 * r_plan_m);
  // AND the same points given explicitly pass the explicit checks
  Scenario given = s;
  given.start_positions = all;
  EXPECT_EQ(StartError(given), "");
}

TEST_F(ScenarioTest, NoStartIsSaidPlainly) {
  // GIVEN radii too large for Q's height
  const std::string tall = StartError(
      LoadScenario(Write("tall.yaml",
                         "team: {pursuers: 2}\nworld: {max_m: [25, 25, 2], map: {seed: 1}}\n"
                         "limits: {r_safe_m: 1.0, sensing_range_m: 6}\n")));
  EXPECT_NE(tall.find("start.seed: no start exists"), std::string::npos) << tall;
  // GIVEN more pursuers than fit at their spacing
  const std::string crowded = StartError(
      LoadScenario(Write("crowd.yaml",
                         "team: {pursuers: 16}\nworld: {max_m: [6, 6, 3], map: {seed: 1}}\n"
                         "limits: {r_safe_m: 0.9}\n")));
  EXPECT_NE(crowded.find("start.seed: no start found for 17 drones"), std::string::npos) << crowded;
}

TEST_F(ScenarioTest, IntegersArePlainDecimal) {
  // yaml-cpp read 010 as octal 8 for one key and as 10 for another
  EXPECT_NE(LoadError("a.yaml", "team: {pursuers: 010}\nworld: {map: {seed: 1}}\n")
                .find("team.pursuers: must be a plain decimal integer"),
            std::string::npos);
  EXPECT_NE(LoadError("b.yaml", "team: {pursuers: 0x3}\nworld: {map: {seed: 1}}\n")
                .find("team.pursuers: must be a plain decimal integer"),
            std::string::npos);
  EXPECT_NE(LoadError("c.yaml", "team: {pursuers: 2}\nworld: {map: {seed: 010}}\n")
                .find("world.map.seed: must be a plain decimal integer"),
            std::string::npos);
  EXPECT_EQ(LoadError("d.yaml", "team: {pursuers: 10}\nworld: {map: {seed: 0}}\n"), "");
}

TEST_F(ScenarioTest, ErrorLinesStayShort) {
  // GIVEN a 1 MB-long name (the loader echoed it whole)
  const std::string name(1000000, 'n');
  const std::string message = LoadError("s.yaml", std::string(kMinimal) + "name: " + name + "\n");
  // THEN the error is one short line that says how long the value was
  EXPECT_LT(message.size(), 400u) << message.substr(0, 400);
  EXPECT_NE(message.find("(1000000 bytes)"), std::string::npos) << message.substr(0, 400);
  EXPECT_EQ(message.find('\n'), std::string::npos);
  // AND a YAML error that echoes a raw control character (a fuzz finding) too
  const std::string escape =
      LoadError("e.yaml", std::string(kMinimal) + std::string("\xff\xff_\x80\0\n\0\xf6", 8));
  EXPECT_NE(escape.find("YAML syntax error"), std::string::npos) << escape;
  EXPECT_EQ(escape.find('\n'), std::string::npos) << escape;
}

TEST_F(ScenarioTest, OversizedFileIsRefusedBeforeParsing) {
  std::string text = std::string(kMinimal) + "network: {initial_peers: [";
  while (text.size() < 2 * 1024 * 1024) text += "127.0.0.1, ";
  text += "127.0.0.1]}\n";
  const std::string message = LoadError("big.yaml", text);
  EXPECT_NE(message.find("more than the 1048576 a scenario may be"), std::string::npos) << message;
}

TEST_F(ScenarioTest, SecondYamlDocumentIsRefused) {
  const std::string message =
      LoadError("two.yaml", std::string(kMinimal) + "---\nteam: {pursuers: 9}\n");
  EXPECT_NE(message.find("two.yaml:3: a scenario file holds one YAML document"), std::string::npos)
      << message;
}

TEST_F(ScenarioTest, EmptyAirframeFileIsAnError) {
  Write("empty.yaml", "");
  const std::string message = LoadError("s.yaml", std::string(kMinimal) + "airframe: empty.yaml\n");
  EXPECT_NE(message.find("s.yaml: airframe:"), std::string::npos) << message;
  EXPECT_NE(message.find("is empty"), std::string::npos) << message;
}

TEST_F(ScenarioTest, QFarFromTheOriginIsRefused) {
  const std::string message = LoadError("utm.yaml",
                                        "team: {pursuers: 2}\nworld: {min_m: [500000, 4000000, 0], "
                                        "max_m: [500025, 4000025, 5], map: {seed: 1}}\n");
  EXPECT_NE(message.find("world.min_m: every coordinate must be within +-16384 m"),
            std::string::npos)
      << message;
  const std::string huge = LoadError(
      "huge.yaml", "team: {pursuers: 2}\nworld: {max_m: [1000, 1000, 100], map: {seed: 1}}\n");
  EXPECT_NE(huge.find("world.max_m: Q of"), std::string::npos) << huge;
  EXPECT_NE(huge.find("voxels"), std::string::npos) << huge;
}

}  // namespace
}  // namespace sprr::agents
