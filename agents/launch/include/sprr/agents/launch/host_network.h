#pragma once
// The simulated hosts of a multi-host run (scenario hosts:) and the network faults on them.
//
// Every host is a network namespace of its own, sprr<launcher pid>-<host>, with lo and one
// interface eth0 holding the host's address (/24). The eth0s are veth pairs whose other ends
// are ports p<i> of a bridge br0 in one more namespace, sprr<pid>.switch: the run's switch.
// Nothing is made or changed outside these namespaces (the root namespace keeps its links,
// addresses, routes and rules), so a run can neither reach nor disturb anything but itself.
//
// Faults (scenario launch.faults), each applied at at_s and undone at until_s:
//   cut        the switch's port of each host goes down: the host's eth0 loses its carrier;
//              processes on the host still reach each other over its own address
//   partition  nftables in every host's namespace drops, on its input hook, what comes from
//              the hosts of the other side (both sides keep their own traffic)
//   loss       nftables in each named host's namespace drops percent % of the UDP it receives
//              on eth0 (numgen random; the kernel here has no netem)
// Each fault's nftables rules are a table of its own (sprr_fault<index>) so that faults that
// overlap in time are undone one by one.
//
// A launcher killed with SIGKILL cannot clean up: the next HostNetwork removes namespaces named
// sprr<pid>-* or sprr<pid>.switch whose launcher pid no longer runs (RemoveStale).

#include <string>
#include <vector>

#include "sprr/agents/config/scenario.h"

namespace sprr::agents {

/// Runs one command to its end. The system's runs argv[0] from PATH; a test's records.
class CommandRunner {
 public:
  virtual ~CommandRunner() = default;
  /// Exit code (-1 if it could not be run or was killed); output gets stdout and stderr.
  virtual int Run(const std::vector<std::string>& argv, std::string* output) = 0;
};

/// fork + execvp with stdout and stderr into a pipe; waits for that one pid only.
class SystemCommands final : public CommandRunner {
 public:
  int Run(const std::vector<std::string>& argv, std::string* output) override;
};

/// What the Launcher needs for network faults (a fake in its tests).
class NetworkFaults {
 public:
  virtual ~NetworkFaults() = default;
  /// Applies fault number index of launch.faults; returns what was done, for the event log.
  /// Throws std::runtime_error naming the command that failed.
  virtual std::string Apply(const FaultEvent& fault, int index) = 0;
  virtual std::string Undo(const FaultEvent& fault, int index) = 0;
};

class HostNetwork final : public NetworkFaults {
 public:
  /// Nothing is made until Up(). tag is the name prefix, "sprr<pid>" by default.
  HostNetwork(const Scenario& scenario, CommandRunner* commands, std::string tag);
  /// Down().
  ~HostNetwork() override;
  HostNetwork(const HostNetwork&) = delete;
  HostNetwork& operator=(const HostNetwork&) = delete;

  /// Makes the switch and every host. Throws std::runtime_error with the failing command and
  /// its output (after removing what it had made).
  void Up();
  /// Removes every namespace Up() made (their links and rules go with them). Idempotent;
  /// returns the commands that failed (empty when everything was removed).
  std::vector<std::string> Down();

  /// The command prefix that runs a program inside the host of member (a drone id,
  /// kRefereeMember or a DiscoveryMember): {"ip", "netns", "exec", <namespace>}.
  std::vector<std::string> ExecPrefix(int member) const;
  std::string NamespaceOf(const std::string& host) const;
  std::string SwitchNamespace() const;

  std::string Apply(const FaultEvent& fault, int index) override;
  std::string Undo(const FaultEvent& fault, int index) override;

  /// Removes namespaces of earlier runs whose launcher (the pid in the name) is gone. Returns
  /// their names.
  static std::vector<std::string> RemoveStale(CommandRunner* commands);

 private:
  void Must(const std::vector<std::string>& argv);
  /// nft -f - style: runs "ip netns exec <ns> nft <words...>".
  void Nft(const std::string& ns, const std::vector<std::string>& words);
  int PortOf(const std::string& host) const;

  const Scenario& scenario_;
  CommandRunner* commands_;
  std::string tag_;
  std::vector<std::string> made_;  ///< namespaces made, in order
};

}  // namespace sprr::agents
