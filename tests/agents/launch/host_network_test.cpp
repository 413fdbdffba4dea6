// The hosts of a run and the network faults, as the commands they run (recorded, not run): what
// is made, where every rule goes, and that everything made is removed, also after a failure.
#include "sprr/agents/launch/host_network.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace sprr::agents {
namespace {

class RecordedCommands : public CommandRunner {
 public:
  int Run(const std::vector<std::string>& argv, std::string* output) override {
    std::string line;
    for (const std::string& a : argv) line += (line.empty() ? "" : " ") + a;
    lines.push_back(line);
    if (output != nullptr) output->clear();
    if (!fail_on.empty() && line.find(fail_on) != std::string::npos) {
      if (output != nullptr) *output = "RTNETLINK answers: File exists\n";
      return 2;
    }
    return 0;
  }
  bool Has(const std::string& line) const {
    return std::find(lines.begin(), lines.end(), line) != lines.end();
  }
  std::vector<std::string> lines;
  std::string fail_on;
};

Scenario ThreeHosts() {
  Scenario s;
  s.mission.num_pursuers = 3;
  s.hosts = {{"ground", "10.77.0.1", true, {}, {0, 1}},
             {"relay", "10.77.0.2", false, {}, {2}},
             {"far", "10.77.0.3", false, {}, {3}}};
  return s;
}

std::vector<std::string> Deletions(const RecordedCommands& c) {
  std::vector<std::string> out;
  for (const std::string& l : c.lines)
    if (l.rfind("ip netns del ", 0) == 0) out.push_back(l.substr(13));
  return out;
}

TEST(HostNetworkTest, EachHostIsANamespaceOnTheRunsSwitchAndAllOfItIsRemoved) {
  // GIVEN three hosts
  const Scenario s = ThreeHosts();
  RecordedCommands commands;
  {
    HostNetwork net(s, &commands, "sprr42");
    // WHEN they are made
    net.Up();
    // THEN a switch namespace with a bridge, and per host a namespace whose eth0 is a veth to a
    // bridge port, with its address; nothing is done outside those namespaces
    EXPECT_TRUE(commands.Has("ip netns add sprr42.switch"));
    EXPECT_TRUE(commands.Has("ip -n sprr42.switch link add br0 type bridge"));
    EXPECT_TRUE(commands.Has("ip netns add sprr42-far"));
    EXPECT_TRUE(
        commands.Has("ip -n sprr42.switch link add p2 type veth peer name eth0 netns sprr42-far"));
    EXPECT_TRUE(commands.Has("ip -n sprr42.switch link set p2 master br0"));
    EXPECT_TRUE(commands.Has("ip -n sprr42-far addr add 10.77.0.3/24 dev eth0"));
    EXPECT_TRUE(commands.Has("ip -n sprr42-far link set lo up"));
    for (const std::string& l : commands.lines) {
      const bool listing = l == "ip netns list";
      const bool in_ours =
          l.rfind("ip netns add sprr42", 0) == 0 || l.rfind("ip -n sprr42", 0) == 0;
      EXPECT_TRUE(listing || in_ours) << l;
    }
    // AND each process runs inside its host
    EXPECT_EQ(net.ExecPrefix(2), (std::vector<std::string>{"ip", "netns", "exec", "sprr42-relay"}));
    EXPECT_EQ(net.ExecPrefix(kRefereeMember),
              (std::vector<std::string>{"ip", "netns", "exec", "sprr42-ground"}));
  }
  // AND when it goes, every namespace it made is deleted, the switch last
  EXPECT_EQ(Deletions(commands), (std::vector<std::string>{"sprr42-far", "sprr42-relay",
                                                           "sprr42-ground", "sprr42.switch"}));
}

TEST(HostNetworkTest, AFailedSetUpRemovesWhatItHadMadeAndNamesTheCommand) {
  const Scenario s = ThreeHosts();
  RecordedCommands commands;
  commands.fail_on = "ip netns add sprr42-relay";
  HostNetwork net(s, &commands, "sprr42");
  try {
    net.Up();
    FAIL() << "Up() should have thrown";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'ip netns add sprr42-relay' failed (exit 2): RTNETLINK"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(Deletions(commands), (std::vector<std::string>{"sprr42-ground", "sprr42.switch"}));
}

TEST(HostNetworkTest, PartitionCutAndLossGoWhereTheyShouldAndAreUndoneOneByOne) {
  const Scenario s = ThreeHosts();
  RecordedCommands commands;
  HostNetwork net(s, &commands, "sprr42");
  net.Up();
  commands.lines.clear();
  FaultEvent partition;
  partition.action = FaultEvent::Action::kPartition;
  partition.hosts = {"far"};
  // WHEN far is partitioned from the others (fault 3 of the schedule)
  EXPECT_EQ(net.Apply(partition, 3), "partition: far | ground relay");
  // THEN far drops what comes from ground and relay; ground and relay drop what comes from far
  // (each keeps its own traffic), in a table of this fault's own
  const std::string rule = "add rule inet sprr_fault3 input ip saddr { ";
  EXPECT_TRUE(commands.Has("ip netns exec sprr42-far nft " + rule + "10.77.0.1, 10.77.0.2 } drop"));
  EXPECT_TRUE(commands.Has("ip netns exec sprr42-ground nft " + rule + "10.77.0.3 } drop"));
  EXPECT_TRUE(commands.Has("ip netns exec sprr42-relay nft " + rule + "10.77.0.3 } drop"));
  commands.lines.clear();
  net.Undo(partition, 3);
  for (const char* h : {"ground", "relay", "far"})
    EXPECT_TRUE(commands.Has(std::string("ip netns exec sprr42-") + h +
                             " nft delete table inet sprr_fault3"));
  // AND a cut takes far's switch port down and up again
  FaultEvent cut = partition;
  cut.action = FaultEvent::Action::kCut;
  commands.lines.clear();
  net.Apply(cut, 0);
  net.Undo(cut, 0);
  EXPECT_EQ(commands.lines, (std::vector<std::string>{"ip -n sprr42.switch link set p2 down",
                                                      "ip -n sprr42.switch link set p2 up"}));
  // AND a 12.5 % loss drops that share of the UDP far receives on eth0
  FaultEvent loss = cut;
  loss.action = FaultEvent::Action::kLoss;
  loss.percent = 12.5;
  commands.lines.clear();
  net.Apply(loss, 5);
  EXPECT_TRUE(commands.Has(
      "ip netns exec sprr42-far nft add rule inet sprr_fault5 input iifname eth0 meta l4proto udp "
      "numgen random mod 10000 < 1250 drop"));
}

TEST(HostNetworkTest, NamespacesOfAGoneLauncherAreRemovedOthersKept) {
  // GIVEN a listing with this process's namespace, a dead launcher's and someone else's
  class Listing : public RecordedCommands {
   public:
    int Run(const std::vector<std::string>& argv, std::string* output) override {
      RecordedCommands::Run(argv, output);
      if (argv.size() == 3 && argv[2] == "list" && output != nullptr)
        *output = "sprr" + std::to_string(getpid()) +
                  "-far (id: 3)\nsprr999999999-far\n"
                  "sprr999999999.switch (id: 1)\nother-netns\n";
      return 0;
    }
  } commands;
  // WHEN stale ones are removed
  const std::vector<std::string> removed = HostNetwork::RemoveStale(&commands);
  // THEN only the dead launcher's go
  EXPECT_EQ(removed, (std::vector<std::string>{"sprr999999999-far", "sprr999999999.switch"}));
}

}  // namespace
}  // namespace sprr::agents
