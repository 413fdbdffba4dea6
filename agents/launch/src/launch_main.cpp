// sprr_launch: runs one scenario of the distributed stack on this host, or on simulated hosts
// (agents/launch/launcher.h, host_network.h).

#include <string>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/launch/launcher.h"

namespace {

constexpr const char* kDescription =
    "sprr_launch: run one scenario of the distributed pursuit stack on this host.\n"
    "Starts `sprr_referee` (its output on this terminal), then one `sprr_agent` per drone\n"
    "(ids 0..n-1 pursuers, id n the evader; output in DIR/drone_<K>.log), each drone after its\n"
    "launch.start_delay_s; with network.discovery: server, `fast-discovery-server` first\n"
    "(one per network.discovery_servers: discovery, discovery2).\n"
    "With a hosts: section (run as root), every host is a network namespace of its own on a\n"
    "bridge, each process runs inside its host, and everything made is removed at the end\n"
    "(DIR/hosts.json says what). Applies launch.faults at at_s seconds after the drones were\n"
    "started: kill = SIGKILL, stop = SIGSTOP, resume = SIGCONT (to a drone, or to a\n"
    "discovery server with process: discovery or discovery2; restart starts a killed server\n"
    "again, its log appended to), hang_planner = SIGUSR1 (the drone's planner hangs, its\n"
    "control loop flies on), release_planner = SIGUSR2; with hosts\n"
    "also cut (a host's link down), partition (two groups of hosts apart) and loss (a share\n"
    "of a host's input dropped), each undone at its until_s. When the referee ends, the drones\n"
    "get launch.shutdown_grace_s to exit, then SIGTERM, then SIGKILL 3 s later; the same\n"
    "escalation follows Ctrl-C and the safety timeout (peers.wait_s + limits.t_limit_s + 60 s).\n"
    "Ctrl-C once: SIGINT to every process; twice: SIGKILL to every process.\n"
    "With security: on, every process authenticates with its own keys from --pki (default a\n"
    "fresh PKI in DIR/pki; with hosts, each host gets a bundle of only its own members' keys).\n"
    "Drones in team.external are left to outside programs (idl/CONTRACT.md): for each, one\n"
    "line says how to join, and DIR/external.json (with DIR/map.pcd) holds it all.\n"
    "Writes DIR/scenario.yaml, DIR/launch_events.csv and DIR/summary.json, and prints a table.";

constexpr const char* kFooter =
    "Exit codes:\n"
    "  0  captured, and no process crashed\n"
    "  1  the mission ended without capture (no process crashed)\n"
    "  2  bad input: command line, scenario file, missing binaries, unusable run folder\n"
    "  3  a process failed, crashed or hung, whatever the mission's outcome: it exited\n"
    "     non-zero (but a drone's exit 3, \"no verdict from the referee\", is a reason, listed\n"
    "     in summary.json's without_verdict), died by a signal nobody scheduled, or outlived the\n"
    "     shutdown grace and needed the launcher's SIGTERM/SIGKILL\n"
    "Domain: --domain, else network.domain_id of the scenario, else a fresh one in [1, 200]\n"
    "derived from the launcher's pid and the time: 1 + (pid * 7919 + unix_seconds) mod 200,\n"
    "or the next after it that no process on this host holds a port of (a busy domain given by\n"
    "hand is used with a warning).";

}  // namespace

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  CLI::App app{kDescription, "sprr_launch"};
  agents::LaunchArgs args;
  app.add_option("scenario", args.scenario, "the scenario YAML file (deploy/scenarios/*.yaml)")
      ->required();
  app.add_option("--out", args.out,
                 "run folder (created if absent); default runs/<name>-<YYYYmmdd-HHMMSS> under "
                 "the current directory");
  app.add_option("--domain", args.domain,
                 "DDS domain id for every process; default network.domain_id, else a fresh one")
      ->check(CLI::Range(0, agents::kMaxDomainId));
  app.add_option("--bin-dir", args.bin_dir,
                 "folder holding sprr_agent and sprr_referee; default the folder of sprr_launch");
  app.add_flag("--quiet", args.quiet,
               "no progress lines; the referee's output goes to DIR/referee.log; the result "
               "table is still printed");
  app.add_option("--pki", args.pki,
                 "security: on only: an existing PKI folder (deploy/security/make-pki.sh), e.g. "
                 "the one shared by several machines; default a fresh one in DIR/pki")
      ->check(CLI::ExistingDirectory);
  app.add_option("--control-priority", args.control_priority,
                 "every drone's SCHED_FIFO control-loop priority, 1..99, 0 for the normal "
                 "scheduler (default: sprr_agent's, 20)")
      ->check(CLI::Range(0, 99));
  std::string pin = "auto";
  app.add_option("--pin", pin,
                 "each drone's process on one CPU (drone k on the k-th of this host's, modulo "
                 "their number): auto (while the control loops run real time), on or off "
                 "(default auto)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  std::string tick_group = "auto";
  app.add_option("--tick-group", tick_group,
                 "pinned drones tick this many of a core at a time, each group at its own phase "
                 "of the period: fewer wake-ups, a group's later drones a little later; 1: each "
                 "drone its own phase; auto: 1 up to " +
                     std::to_string(agents::kOwnPhaseDronesPerCore) +
                     " drones a core, else a core's drones on the fewest phases of at most " +
                     std::to_string(agents::kMaxAutoTickGroup) + " each (README, Deadlines)")
      ->check(CLI::IsMember({"auto"}) | CLI::Range(1, agents::kMaxDrones))
      ->capture_default_str();
  std::string cpu_latency = "off";
  app.add_option("--cpu-latency-us", cpu_latency,
                 "while they fly, the drones hold the kernel's CPU latency QoS at this many "
                 "microseconds (sprr_agent --cpu-latency-us); 0: idle cores poll instead of "
                 "halting: less CPU a drone, but the cores never sleep and on a virtual machine "
                 "the host stops them more often (README, Deadlines); off: the kernel's own idle "
                 "states")
      ->check(CLI::IsMember({"off"}) | CLI::Range(0, 1000000))
      ->capture_default_str();
  app.footer(kFooter);
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  args.tick_group = tick_group == "auto" ? agents::kAutoTickGroup : std::stoi(tick_group);
  args.cpu_latency_us = cpu_latency == "off" ? agents::kNoCpuLatency : std::stoi(cpu_latency);
  args.pin = pin == "on"    ? agents::LaunchArgs::Pin::kOn
             : pin == "off" ? agents::LaunchArgs::Pin::kOff
                            : agents::LaunchArgs::Pin::kAuto;
  agents::InstallStopHandlers();
  return agents::LaunchRun(args);
}
