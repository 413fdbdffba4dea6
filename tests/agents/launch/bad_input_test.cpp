// Bad input through the real binaries (issue 13): every case exits 2 with a short message that
// names the file and the key, line or point (or the option), never a signal, never a silent
// default, and the launcher refuses before it starts any process. None of these joins a DDS
// domain: each is refused first.

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/config/scenario.h"
#include "sprr/perception/map_io.h"
#include "sprr/perception/world.h"
#include "support/process.h"
#include "support/trunk.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

/// A command that ran past this is killed and counts as hung.
constexpr auto kCommandTimeout = std::chrono::seconds(60);

struct Outcome {
  int code = -1;  ///< exit code, 128 + signal if killed, -2 if hung
  std::string output;
  int lines = 0;
};

Outcome RunBinary(const std::vector<std::string>& args, const fs::path& log) {
  Outcome out;
  out.code = test::RunProcess(args, log, kCommandTimeout);
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  out.output = ss.str();
  for (char c : out.output) out.lines += c == '\n' ? 1 : 0;
  return out;
}

class BadInputTest : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(testing::TempDir()) / "sprr_bad_input" /
           testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return (dir_ / name).string();
  }
  /// sprr_launch on a scenario text: must refuse with exit 2, one line holding every `what`,
  /// before it starts a process (no run folder content).
  void ExpectLaunchRefuses(const std::string& name, const std::string& scenario_text,
                           const std::vector<std::string>& what) const {
    const std::string scenario = Write(name + ".yaml", scenario_text);
    const fs::path run = dir_ / (name + "_run");
    const Outcome o = RunBinary({(test::BinDir() / "sprr_launch").string(), scenario, "--out",
                                 run.string(), "--domain", "229"},
                                dir_ / (name + ".log"));
    EXPECT_EQ(o.code, 2) << name << ": " << o.output;
    EXPECT_EQ(o.lines, 1) << name << ": " << o.output;
    EXPECT_LT(o.output.size(), 1000u) << name;
    EXPECT_NE(o.output.find(scenario), std::string::npos) << name << ": " << o.output;
    for (const std::string& w : what)
      EXPECT_NE(o.output.find(w), std::string::npos) << name << ": " << o.output;
    EXPECT_FALSE(fs::exists(run / "launch_events.csv")) << name << ": a process was started";
  }
  fs::path dir_;
};

const char* kPcdHead = "VERSION 0.7\nFIELDS x y z\n";

TEST_F(BadInputTest, LauncherRefusesABadMapBeforeItStartsAnything) {
  const std::string u8 = Write("u8.pcd", std::string(kPcdHead) +
                                             "SIZE 1 4 4\nTYPE U F F\nWIDTH 1\nHEIGHT 1\n"
                                             "POINTS 1\nDATA ascii\n1 2 3\n");
  ExpectLaunchRefuses("u8", "team: {pursuers: 1}\nworld: {map: {pcd: " + u8 + "}}\n",
                      {"world.map.pcd", u8, "field 'x' is TYPE U"});
  // This one crashed every process with SIGSEGV inside PCL.
  const std::string wide =
      Write("wide.pcd", std::string(kPcdHead) +
                            "SIZE 4 4 4\nTYPE F F F\nWIDTH 2147483648\nHEIGHT 2\nPOINTS 0\n"
                            "VIEWPOINT 0 0 0 1 0 0 0\nDATA ascii\n");
  ExpectLaunchRefuses("wide", "team: {pursuers: 1}\nworld: {map: {pcd: " + wide + "}}\n",
                      {"line 7: WIDTH x HEIGHT"});
  const std::string xml = Write("xml.pcd", std::string(kPcdHead) +
                                               "SIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\n"
                                               "POINTS 1\nDATA xml\n1 2 3\n");
  ExpectLaunchRefuses("xml", "team: {pursuers: 1}\nworld: {map: {pcd: " + xml + "}}\n",
                      {"DATA 'xml' is not ascii or binary"});
}

TEST_F(BadInputTest, LauncherRefusesABadStartBeforeItStartsAnything) {
  // GIVEN a map of one hollow trunk (radius 0.8 m at (12, 12), sampled every 0.1 m)
  const std::string map = (dir_ / "trunk.pcd").string();
  perception::SavePcd(map, test::HollowTrunk({12.0, 12.0}, 0.8, 5.0));
  const std::string head = "team: {pursuers: 1}\nworld: {map: {pcd: " + map + "}}\n";
  ExpectLaunchRefuses("inside", head + "start: {positions: [[3, 3, 2], [12, 12, 2.5]]}\n",
                      {"start.positions[1]", "close off"});
  ExpectLaunchRefuses("floor", head + "start: {positions: [[0.05, 0.05, 0.05], [9, 9, 2]]}\n",
                      {"start.positions[0]", "from a wall of Q"});
  ExpectLaunchRefuses("crowd",
                      "team: {pursuers: 16}\nworld: {max_m: [6, 6, 3], map: {seed: 1}}\n"
                      "limits: {r_safe_m: 0.9}\n",
                      {"start.seed: no start found for 17 drones"});
}

TEST_F(BadInputTest, LauncherRefusesBadFilesOfTheScenario) {
  Write("empty_frame.yaml", "");
  ExpectLaunchRefuses("airframe",
                      "team: {pursuers: 1}\nworld: {map: {seed: 1}}\n"
                      "airframe: empty_frame.yaml\n",
                      {"airframe:", "is empty"});
  ExpectLaunchRefuses("two_docs",
                      "team: {pursuers: 1}\nworld: {map: {seed: 1}}\n---\nteam: {pursuers: 3}\n",
                      {"one YAML document"});
  ExpectLaunchRefuses("octal", "team: {pursuers: 010}\nworld: {map: {seed: 1}}\n",
                      {"team.pursuers: must be a plain decimal integer"});
}

TEST_F(BadInputTest, LauncherRefusesADiscoveryServerPortSomebodyHolds) {
  // GIVEN the discovery server's port of domain 229 held on loopback (as another run's server)
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(DiscoveryServerPort(229)));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
  // THEN a server run there is refused, naming the key and the port, whatever its port says
  const std::string head = "team: {pursuers: 1}\nworld: {map: {seed: 1}}\nsecurity: off\n";
  ExpectLaunchRefuses(
      "auto_port", head + "network: {discovery: server}\n",
      {"network.discovery_port", std::to_string(DiscoveryServerPort(229)), "another --domain"});
  ExpectLaunchRefuses("fixed_port",
                      head + "network: {discovery: server, discovery_port: " +
                          std::to_string(DiscoveryServerPort(229)) + "}\n",
                      {"network.discovery_port", "discovery_port: auto"});
  // AND so is a run of two servers whose second's port (the first's + 1) is held
  ExpectLaunchRefuses("second_port",
                      head + "network: {discovery: server, discovery_servers: 2, discovery_port: " +
                          std::to_string(DiscoveryServerPort(229) - 1) + "}\n",
                      {"network.discovery_port", "'discovery2'", "free with the next one"});
  close(fd);
}

TEST_F(BadInputTest, UnusableOutFolderIsBadInput) {
  const std::string scenario = Write("s.yaml", "team: {pursuers: 1}\nworld: {map: {seed: 1}}\n");
  const std::string missing = (dir_ / "no" / "such").string();
  const std::string file = Write("a_file", "x");
  for (const std::string& out : {missing, file}) {
    const Outcome agent =
        RunBinary({(test::BinDir() / "sprr_agent").string(), "--id", "0", "--role", "pursuer",
                   "--scenario", scenario, "--domain", "229", "--out", out},
                  dir_ / "agent.log");
    EXPECT_EQ(agent.code, 2) << agent.output;
    EXPECT_EQ(agent.lines, 1) << agent.output;
    EXPECT_NE(agent.output.find("--out " + out), std::string::npos) << agent.output;
    const Outcome referee = RunBinary({(test::BinDir() / "sprr_referee").string(), "--scenario",
                                       scenario, "--domain", "229", "--out", out},
                                      dir_ / "referee.log");
    EXPECT_EQ(referee.code, 2) << referee.output;
    EXPECT_NE(referee.output.find("--out " + out), std::string::npos) << referee.output;
  }
}

TEST_F(BadInputTest, CommandLineRangesRefuseNaNAndNonsense) {
  const std::string sim = (test::BinDir() / "sprr_sim").string();
  const std::string out = (dir_ / "sim").string();
  const std::vector<std::vector<std::string>> cases = {
      {sim, "--out", out, "--t-limit", "nan"},
      {sim, "--out", out, "--threads", "0"},
      {sim, "--out", out, "--threads", "-1"},
      {sim, "--out", out, "--threads", "100000"},
      {sim, "--out", out, "--seed0", "-1"},
      {sim, "--out", out, "--map-seed", "-1"},
      {sim, "--out", out, "--record", "-1"},
      {sim, "--out", out, "--trials", "3", "--record", "3"},
      {(test::BinDir() / "sprr_rogue").string(), "--scenario", "x.yaml", "--rate", "nan"},
      {(test::BinDir() / "sprr_rogue").string(), "--scenario", "x.yaml", "--duration", "nan"},
      {(test::BinDir() / "sprr_bench").string(), "--no-such-option"},
      {(test::BinDir() / "sprr_bench").string(), "--configs", "-3"},
      {(test::BinDir() / "sprr_launch").string(), "x.yaml", "--cpu-latency-us", "-1"},
      {(test::BinDir() / "sprr_launch").string(), "x.yaml", "--cpu-latency-us", "auto"},
      {(test::BinDir() / "sprr_agent").string(), "--id", "0", "--role", "pursuer", "--scenario",
       "x.yaml", "--cpu-latency-us", "nan"},
  };
  for (const auto& args : cases) {
    const Outcome o = RunBinary(args, dir_ / "cli.log");
    EXPECT_EQ(o.code, 2) << args[1] << " " << args.back() << ": " << o.output;
    EXPECT_LE(o.lines, 3) << o.output;
    // the option at fault is named
    const std::string& option = args[args.size() - 2];
    if (option.rfind("--", 0) == 0) {
      EXPECT_NE(o.output.find(option), std::string::npos) << o.output;
    }
  }
  EXPECT_FALSE(fs::exists(out)) << "sprr_sim ran";
  // a trial to record that the batch does not have is named with the trials it has
  const Outcome record =
      RunBinary({sim, "--out", out, "--trials", "3", "--record", "3"}, dir_ / "record.log");
  EXPECT_NE(record.output.find("--record 3: the batch has trials 0..2"), std::string::npos)
      << record.output;
}

TEST_F(BadInputTest, BenchEchoAloneEndsOnItsOwn) {
  // GIVEN sprr_bench's internal echo process started by hand (it used to wait for ever)
  const Outcome o =
      RunBinary({(test::BinDir() / "sprr_bench").string(), "--dds-echo"}, dir_ / "echo.log");
  // THEN it gives up after its idle limit (the runner would report -2 for a hang)
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_NE(o.output.find("no ping"), std::string::npos) << o.output;
}

TEST_F(BadInputTest, Float64CopyOfTheDefaultMapFliesTheSameTrial) {
  // GIVEN the default map written as float32 (SavePcd) and as float64 (ASCII, as many tools
  // write it), which the old loader read as N copies of (0, 0, 0)
  const perception::World world = perception::GenerateWorld(perception::WorldConfig{});
  const std::string f4 = (dir_ / "f4.pcd").string();
  perception::SavePcd(f4, world.points);
  std::ostringstream rows;
  rows.precision(17);
  for (const Eigen::Vector3f& p : world.points)
    rows << double{p.x()} << " " << double{p.y()} << " " << double{p.z()} << "\n";
  const std::string n = std::to_string(world.points.size());
  const std::string f8 = Write("f8.pcd",
                               "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\n"
                               "TYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                                   n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n +
                                   "\nDATA ascii\n" + rows.str());
  // WHEN sprr_sim flies the same full-fidelity trial on each
  std::vector<std::string> trial[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path out = dir_ / (k == 0 ? "sim_f4" : "sim_f8");
    const Outcome o =
        RunBinary({(test::BinDir() / "sprr_sim").string(), "--fidelity", "full", "--trials", "1",
                   "--seed0", "3", "--map", k == 0 ? f4 : f8, "--quiet", "--out", out.string()},
                  dir_ / "sim.log");
    ASSERT_EQ(o.code, 0) << o.output;
    std::ifstream csv(out / "trials.csv");
    std::string header, row;
    std::getline(csv, header);
    std::getline(csv, row);
    std::stringstream fields(row);
    for (std::string f; std::getline(fields, f, ',');) trial[k].push_back(f);
    ASSERT_EQ(trial[k].size(), 17u) << row;
  }
  // THEN the two trials are the same to the last digit (but for their timings), and the
  // clearance they report, measured against the loaded points, respects r_s
  for (const int timing : {13, 14, 15}) trial[0][timing] = trial[1][timing] = "";  // ms, wall_s
  EXPECT_EQ(trial[0], trial[1]);
  EXPECT_GE(std::stod(trial[1][8]), 0.3);  // min_obstacle_clearance_m
  EXPECT_LT(std::stod(trial[1][8]), 1.0);  // the obstacles are there: a drone passed near one
}

}  // namespace
}  // namespace sprr::agents
