#pragma once
// A scenario: everything one run of the distributed stack needs, read from one YAML file
// (deploy/scenarios/default.yaml documents every key with its unit). The referee, every drone
// process, the launcher and sprr_sim --scenario read the same file, so they agree on the map,
// the start, the radii and the rates without exchanging them. What the drones fly by is the
// scenario's MissionConfig (core/mission_config.h); the rest says where the map and the start
// come from and how the processes meet and are launched. Every numeric key is a row of
// ScenarioKeyTable(): its unit, range and default (the default is the struct's initialiser).

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/start.h"
#include "sprr/perception/geometry.h"
#include "sprr/perception/world.h"
#include "sprr/planner/strategy.h"

namespace sprr::agents {

/// A scenario that cannot be used. what() names the file and the key (or the file that is
/// missing), e.g. "deploy/scenarios/x.yaml: limits.r_safe_m: must be in (0, 5] m, got -1".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The largest DDS domain id whose RTPS ports (default port mapping) fit in 16 bits.
inline constexpr int kMaxDomainId = 232;
/// The RTPS user multicast port of a domain (port base 7400, domain gain 250, offset d2 = 1).
inline constexpr int UserMulticastPort(int domain_id) { return 7400 + 250 * domain_id + 1; }
/// The discovery server's UDP port of a domain when network.discovery_port is auto: offset 2,
/// between the user multicast port (d2 = 1) and the first unicast one (d1 = 10), a port the
/// default mapping gives no participant id below 121 of any domain (ours go up to
/// kPeerParticipantIds). So each domain has its own server (two
/// runs on one host never share one: Fast DDS 2.9's server relays clients of any domain to each
/// other), and a domain whose server port is taken is busy (the launcher's fresh domain).
/// A second server (network.discovery_servers: 2) takes the next port, offset 3, as free.
inline constexpr int DiscoveryServerPort(int domain_id) { return 7400 + 250 * domain_id + 2; }
/// The most discovery servers of a run (network.discovery_servers). Every process is a client of
/// each, so each server knows the whole team (Fast DDS's "server redundancy"; the servers need
/// no link): one of two lost, a drone started after that still meets everybody through the other
/// (README, "Multi-host runs"). Each server adds a copy of the discovery traffic; two are the
/// redundancy that matters, and offsets 2 and 3 the free ports.
inline constexpr int kMaxDiscoveryServers = 2;

/// The most pursuers a scenario may have (team.pursuers): 32 drones in all with the evader.
inline constexpr int kMaxPursuers = 31;

/// Initial peers are tried at participant ids 0..kPeerParticipantIds-1: every drone plus the
/// referee, the launcher and a spare or two (idl/CONTRACT.md, "Discovery").
inline constexpr int kPeerParticipantIds = kMaxDrones + 4;

/// DDS participant ids: the referee 0, drone k takes k + 1 (so that processes sharing an
/// address find each other through initial peers), tools above every drone.
inline constexpr int kRefereeParticipantId = 0;
inline constexpr int DroneParticipantId(int drone_id) { return drone_id + 1; }
inline constexpr int kToolParticipantId = kMaxDrones + 1;

/// The RTPS well-known port (RTPS 2.x section 9.6.1.1, default mapping) where participant pid
/// of domain d listens for discovery (metatraffic unicast); its user traffic is the next port.
inline constexpr int MetatrafficUnicastPort(int domain_id, int participant_id) {
  return 7400 + 250 * domain_id + 10 + 2 * participant_id;
}

struct NetworkConfig {
  enum class Transport : std::uint8_t {
    kUdp,      ///< UDPv4 only (no shared memory): what multi-host and fault runs need
    kShm,      ///< shared memory only (one host)
    kBuiltin,  ///< Fast DDS's default: shared memory plus UDPv4
  };
  Transport transport = Transport::kUdp;
  /// UDP: the one local address to use (an interface whitelist); empty = every interface.
  std::string interface = "127.0.0.1";
  /// Unicast discovery peers (addresses); empty = multicast discovery.
  std::vector<std::string> initial_peers = {"127.0.0.1"};
  /// DDS domain; -1 lets the launcher pick a fresh one (and pass --domain to every process).
  int domain_id = -1;
  double participant_lease_s = 2.0;     ///< participant liveliness lease
  double announcement_period_s = 0.25;  ///< participant announcements
  /// MANUAL_BY_TOPIC liveliness lease of the state writers (every sample asserts it).
  double liveliness_lease_s = 0.5;
  /// An IPv4 multicast group the state readers also listen on (at the domain's user multicast
  /// port, 7401 + 250 domain_id), so that a drone sends each state sample once instead of once
  /// to each peer; empty = unicast to every reader.
  std::string state_multicast;
  enum class Discovery : std::uint8_t {
    kPeers,   ///< each participant announces itself to the initial peers (or multicast)
    kServer,  ///< Fast DDS discovery server (fast-discovery-server); every process its client
  };
  Discovery discovery = Discovery::kPeers;
  /// kServer: how many servers, [1, kMaxDiscoveryServers]; every process is a client of each.
  int discovery_servers = 1;
  /// kServer: the servers' address without hosts (the network.discovery_server key).
  std::string discovery_server = "127.0.0.1";
  /// kServer with hosts (NetworkFor): server k's address, the address of the host that runs it.
  std::vector<std::string> discovery_addresses;
  /// kServer: the first server's UDP port, server k's is k above it; kAutoDiscoveryPort =
  /// DiscoveryServerPort(domain id).
  int discovery_port = kAutoDiscoveryPort;
  static constexpr int kAutoDiscoveryPort = 0;
  /// Server k's port in domain_id (the run's domain, which may be the launcher's choice).
  int DiscoveryPort(int run_domain_id, int k = 0) const {
    return k + (discovery_port == kAutoDiscoveryPort ? DiscoveryServerPort(run_domain_id)
                                                     : discovery_port);
  }
  /// Server k's address.
  const std::string& DiscoveryAddress(int k) const {
    return static_cast<std::size_t>(k) < discovery_addresses.size()
               ? discovery_addresses[static_cast<std::size_t>(k)]
               : discovery_server;
  }
};

/// Where a process of a multi-host run runs: one simulated host (sprr_launch gives it a network
/// namespace of its own on the run's bridge) or, on real machines, one machine.
struct HostConfig {
  std::string name;     ///< [a-z0-9_-], at most 12 characters (it names the namespace)
  std::string address;  ///< its IPv4 address; default 10.77.0.<position in the list + 1>
  bool referee = false;
  std::vector<int> discovery;  ///< the discovery servers it runs (indices k; discovery: server)
  std::vector<int> drones;     ///< drone ids
};

/// A member of a run that a host can run: a drone id, the referee or a discovery server.
inline constexpr int kRefereeMember = -1;
/// The first discovery server ("discovery"); server k is DiscoveryMember(k) ("discovery2" for
/// the second).
inline constexpr int kDiscoveryMember = -2;
inline constexpr int DiscoveryMember(int k) { return kDiscoveryMember - k; }
inline constexpr bool IsDiscoveryMember(int member) {
  return member <= kDiscoveryMember && member > kDiscoveryMember - kMaxDiscoveryServers;
}
/// k of DiscoveryMember(k).
inline constexpr int DiscoveryIndex(int member) { return kDiscoveryMember - member; }
/// The GUID prefix of discovery server k (fast-discovery-server -i k): Fast DDS's well-known
/// server prefix with k in its third byte, "44.53.00.5f.45.50.52.4f.53.49.4d.41" for the first.
std::string DiscoveryServerGuidPrefix(int k);
/// A member's name in a secured run's PKI (deploy/security/make-pki.sh) and the DDS partition
/// its writers publish in: "droneK" for drone K, "referee" for kRefereeMember; for a discovery
/// server its name in hosts: and faults (and of its files): "discovery", "discovery2".
std::string MemberName(int member);

struct FaultEvent {
  enum class Action : std::uint8_t {
    kKill,    ///< SIGKILL: the drone vanishes without a word
    kStop,    ///< SIGSTOP: the drone freezes
    kResume,  ///< SIGCONT
    /// SIGUSR1: the drone's planner hangs while its control loop flies on (the current
    /// trajectory to its end, then holding there); kReleasePlanner (SIGUSR2) ends it.
    kHangPlanner,
    kReleasePlanner,
    /// A discovery server (process: only) killed by an earlier fault is started again, the
    /// same command, its log appended to.
    kRestart,
    /// The drone's process runs with its clock offset_ms off the host's (sprr_agent
    /// --clock-offset-ms), from its start: a host whose clock is not synchronised. at_s is 0.
    kClockOffset,
    /// Network faults (a hosts: section is needed), applied at at_s and undone at until_s:
    kCut,        ///< each host of hosts loses its link (ip link set down)
    kPartition,  ///< hosts on one side, every other host on the other: no traffic across
    kLoss,       ///< each host of hosts drops percent % of what it receives (nftables)
  };
  double at_s = 0.0;  ///< seconds after the launcher started the drones
  /// Process faults: the drone, or a DiscoveryMember (process: discovery or discovery2; kill,
  /// stop, resume, restart).
  int drone = 0;
  Action action = Action::kKill;
  double offset_ms = 0.0;               ///< kClockOffset only
  double until_s = 0.0;                 ///< network faults: undone at this time (> at_s)
  std::vector<std::string> hosts = {};  ///< network faults: host names
  double percent = 0.0;                 ///< kLoss only, (0, 100]

  bool IsNetwork() const {
    return action == Action::kCut || action == Action::kPartition || action == Action::kLoss;
  }
};
const char* ToString(FaultEvent::Action action);

struct LaunchConfig {
  /// Per drone id, seconds after the others before its process is started (absent = 0).
  std::vector<double> start_delay_s;
  /// After the mission ends, how long processes get to exit before they are killed.
  double shutdown_grace_s = 10.0;
  std::vector<FaultEvent> faults;
};

struct Scenario {
  std::string name = "default";
  std::string source_path;  ///< the file it was read from (for messages and copies)

  /// What the drones fly by: team, method, policy, radii, limits, rates, the peers' lost limit
  /// and the referee's wait; at full fidelity (the processes fly the rigid-body model). Its
  /// world is Q, the same box as world.bounds; its vehicle airframe is the airframe file's.
  MissionConfig mission = MissionConfig::ForFidelity(dynamics::Fidelity::kFull);

  /// The map: generated from world.seed, or, when map_pcd is set, read from that PCD file
  /// (a path relative to the scenario file's folder, or absolute). world.bounds is Q.
  perception::WorldConfig world;
  std::string map_pcd;

  /// The start: sampled from start_seed (SampleStart), unless start_positions is given
  /// (num_pursuers + 1 points, pursuers by id, then the evader).
  std::uint64_t start_seed = 1;
  std::vector<Eigen::Vector3d> start_positions;

  std::string airframe_path;  ///< resolved; empty = dynamics defaults
  NetworkConfig network;
  /// Empty: every process on this host (the default). Else each of the referee and the drones
  /// (and each discovery server, if used) on exactly one host; see NetworkFor.
  std::vector<HostConfig> hosts;
  LaunchConfig launch;
  /// DDS Security (README "Security"): every process authenticates with its own certificate,
  /// may publish only as itself, and every topic is encrypted. Off: plain DDS, where the
  /// receivers' checks are the only wall.
  bool security = false;

  /// Drones flown by outside processes (team.external): the launcher starts everything else,
  /// tells how to join (external.json) and the referee judges them like the others. Sorted.
  std::vector<int> external;

  int num_drones() const { return mission.num_drones(); }
  bool IsExternal(int id) const {
    return std::find(external.begin(), external.end(), id) != external.end();
  }
  int evader_id() const { return mission.evader_id(); }
  Role RoleOf(int id) const { return mission.RoleOf(id); }
};

/// One numeric key of a scenario file: its dotted name, unit, range, what it means, and the
/// field it sets. The default is that field in a default Scenario.
struct ScenarioKey {
  const char* key;  ///< e.g. "limits.r_safe_m"
  const char* unit;
  double lo;
  double hi;
  bool lo_open;  ///< the range excludes lo
  bool hi_open;  ///< the range excludes hi
  const char* description;
  double& (*field)(Scenario&);
};

/// Every numeric key, section by section in file order. Keys whose range depends on another
/// key (rates.state_hz <= rates.control_hz, network.announcement_period_s < the lease,
/// limits.sensing_range_m > r_safe_m + planning_margin_m) are also checked across after reading.
const std::vector<ScenarioKey>& ScenarioKeyTable();
/// The default of a key of the table.
double DefaultOf(const ScenarioKey& key);

/// Reads and checks a scenario. Throws ScenarioError (naming file and key) on a missing or
/// unreadable file, a YAML syntax error, an unknown key, a missing required key, a value of
/// the wrong type or outside its range, or a map file that does not exist.
Scenario LoadScenario(const std::string& path);

/// The host that runs member (a drone id, kRefereeMember or a DiscoveryMember), or null when the
/// scenario has no hosts: section (or, for a DiscoveryMember, no such discovery server).
const HostConfig* HostOf(const Scenario& scenario, int member);
/// The network settings of member's process: network: as written when there are no hosts;
/// with hosts, the interface is its host's address, the initial peers are every host's address
/// and each discovery server's address is its host's. A real multi-host run uses this too: every
/// machine reads the same scenario and each process takes its own host's part.
NetworkConfig NetworkFor(const Scenario& scenario, int member);
/// The drone ids running on the given hosts.
std::vector<int> DronesOnHosts(const Scenario& scenario, const std::vector<std::string>& hosts);

/// The scenario's mission at another fidelity (sprr_sim --scenario --fidelity): that fidelity's
/// rates and planning margin (MissionConfig::ForFidelity), everything else the scenario's.
MissionConfig MissionAtFidelity(const Scenario& scenario, dynamics::Fidelity fidelity);

/// The map the scenario names: generated from the seed, or loaded from the PCD file (Q is then
/// scenario.world.bounds). Throws ScenarioError naming the file if it cannot be read.
perception::World LoadScenarioMap(const Scenario& scenario);

/// How a start is sampled for this scenario: StartSampling's defaults raised to what the
/// scenario's radii need (clearance r_safe_m + planning_margin_m from the map and Q's walls,
/// pursuers 2 (r_safe_m + planning_margin_m) apart, the evader 2 r_capture_m from every
/// pursuer), so a larger r_safe_m never samples a start its own checks would refuse.
StartSampling StartSamplingFor(const Scenario& scenario);

/// The start positions: scenario.start_positions, or SampleStart(seed, StartSamplingFor).
/// Either way every drone is r_safe_m + planning_margin_m from the map and from Q's walls, and
/// in the map's main free space (free_space.h: never inside a closed obstacle). Throws
/// ScenarioError naming start.positions[i] or start.seed, and saying plainly when no start
/// exists.
StartConfig ScenarioStart(const Scenario& scenario, const perception::World& world,
                          const perception::KdTree& tree);

}  // namespace sprr::agents
