#pragma once
// The Fast DDS side of the distributed stack (DESIGN.md section 7): one participant per
// process, the four topics with their QoS, and the checks every incoming sample passes before
// any handler sees it. Only this header's implementation includes Fast DDS; a user sees plain
// message structs (messages.h).
//
// Topics and QoS:
//   "sprr/state"       AgentState     best effort, keep last 1, volatile, MANUAL_BY_TOPIC
//                                     liveliness with lease network.liveliness_lease_s (every
//                                     write asserts it); the readers ask MANUAL_BY_TOPIC with
//                                     no lease and refuse a writer offering a longer one
//   "sprr/region"      Region         best effort, keep last 1
//   "sprr/trajectory"  Trajectory     best effort, keep last 1
//   "sprr/mission"     MissionStatus  reliable, transient local, keep last 1 (late joiners learn
//                                     the mission's epoch and phase)
// Keyed readers hold one sample per drone id and up to 2 kMaxDrones instances.
//
// Discovery: with UDP and initial peers, discovery is unicast only: announcements go to the
// well-known metatraffic ports of the referee, the run's drones (DdsOptions::team_size) and the
// tools (ids kToolParticipantId..kMaxDrones+3) at every peer address, and the node listens on
// its own well-known port only, not on the multicast group. Without peers
// (or with shared memory or the builtin transports) Fast DDS's multicast discovery is used.
//
// Partitions: a node's writers publish in its partition (DdsOptions::partition: "droneK" for
// drone K, "referee" for the referee); readers listen on "drone*" and "referee" (and, without
// security, the default partition, so that a writer in none is heard and refused loudly).
//
// The keyed readers (state, region, trajectory) take only the team's ids: a content filter that
// Fast DDS runs before a sample gets an instance, so a flood of ids cannot fill the readers;
// the rest are counted as kBadId.
//
// An incoming sample passes, in order: (1) it is not the participant's own (dropped silently:
// Fast DDS delivers a participant's publications to its own matching readers), (2) FromIdl's
// structural checks (convert.h), (3) its writer's partition (learnt at discovery, before any
// sample of that writer can arrive) is exactly "droneK" for a sample claiming drone K and
// "referee" for a mission status (Reject::kUnauthorised otherwise), (4) the receiver's gate at
// now = SystemNowNs(), keyed by the writer's GUID (core/intake.h: validation, order per sender,
// impostors, implausible motion, mission authority), the same gate the simulator's memory
// exchange uses. A failure is counted by reason and logged through one RateLimitedLog.
//
// Without security (3) and (4) stop a process on the domain from moving a live drone or ending
// a started mission, but not one that speaks first for an id nobody holds yet, and anybody can
// read every topic. With DdsOptions::pki_dir (security.h) every participant authenticates, the
// permissions let only drone K's certificate write in partition "droneK" and only the
// referee's write the mission status, and everything is encrypted: (3) then binds a sample's
// claimed id to the certificate that signed it. A participant refused by authentication is
// logged once, naming its GUID.
//
// Silence is an error: a remote writer on one of the four topics that can never be heard (QoS
// this node's reader cannot match, a partition no reader listens on, another type, a topic
// name that is not the contract's), a participant whose locators this node cannot reach, and
// a writer whose first kSilencedAfterSamples samples were all dropped each get one log line at
// the receiver naming the writer, its participant, the topic and the reason.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/exchange.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/validate.h"

namespace sprr::agents {

/// Which topics a node writes and reads, and how it joins the network.
struct DdsOptions {
  NetworkConfig network;
  int domain_id = 0;  ///< 0..232 (the RTPS well-known ports run out above)
  /// -1: let Fast DDS choose; set it from the drone id when initial peers are used. Within one
  /// process an explicit id may be used by one node at a time (the constructor throws
  /// otherwise); do not mix explicit and automatic ids in one process, as Fast DDS may have
  /// given the automatic one the same number.
  int participant_id = -1;
  /// Drones of the run (ids 0..team_size-1): discovery announcements go to the initial peers'
  /// ports of the referee, of these drones and of the tools only, not of every id a run could
  /// have (idl/CONTRACT.md, "Discovery"), so that their number grows with the team, not with
  /// kMaxDrones. kMaxDrones: every id.
  int team_size = kMaxDrones;
  std::string name;  ///< the participant's name and the prefix of every log line
  /// The DDS partition of this node's writers: MemberName(K) for drone K, "referee" for the
  /// referee (config/scenario.h); empty = the default partition (which no receiver takes samples
  /// from).
  std::string partition;
  /// DDS Security: the PKI folder (deploy/security/make-pki.sh's layout); empty = off. The node
  /// then authenticates as `member` (empty: the partition's member); the constructor checks
  /// the member's credentials first (CheckCredentials) and throws InputError naming the file.
  std::string pki_dir;
  std::string member;
  /// Instances (ids) the state writer can hold; 0 = Fast DDS's default (10). A drone writes one;
  /// a tool that writes under many ids needs more.
  int state_writer_instances = 0;
  bool publish_state = false;
  bool publish_region = false;
  bool publish_trajectory = false;
  bool publish_mission = false;
  bool subscribe_state = false;
  bool subscribe_region = false;
  bool subscribe_trajectory = false;
  bool subscribe_mission = false;
  /// Listen on the domain's multicast discovery port and log every participant announcing
  /// itself there (multicast_watch.h): one this unicast team never hears. The referee's.
  bool watch_multicast = false;
};

/// What a node does with the samples that passed every check. Each handler runs on a Fast DDS
/// listener thread (one topic's handler is never run concurrently with itself; different
/// topics' may be); received_ns is the system clock (SystemNowNs) when the sample was taken.
/// An empty handler drops the topic's valid samples. A handler must not block for long and
/// must not destroy the node.
struct DdsHandlers {
  std::function<void(const StateMsg&, std::int64_t received_ns)> on_state;
  std::function<void(const RegionMsg&, std::int64_t received_ns)> on_region;
  std::function<void(const TrajectoryMsg&, std::int64_t received_ns)> on_trajectory;
  std::function<void(const MissionMsg&, std::int64_t received_ns)> on_mission;
};

/// One DDS participant with the writers and readers options asks for. Handlers are taken at
/// construction and the readers are created last, so no sample arrives before they are set.
class DdsNode {
 public:
  /// Throws std::runtime_error naming what failed, e.g. "DDS: domain id 300 is outside
  /// 0..232" or "DDS: cannot create participant on domain 7".
  DdsNode(const DdsOptions& options, const ValidationLimits& limits, DdsHandlers handlers = {});
  /// Deletes every entity; no handler runs after it returns.
  ~DdsNode();
  DdsNode(const DdsNode&) = delete;
  DdsNode& operator=(const DdsNode&) = delete;

  /// Writes a sample. Returns false, without throwing, when the topic is not published by this
  /// node or Fast DDS refused the write. Thread-safe.
  bool Publish(const StateMsg& m);
  bool Publish(const RegionMsg& m);
  bool Publish(const TrajectoryMsg& m);
  bool Publish(const MissionMsg& m);

  /// Samples dropped so far, by reason (own samples are not counted). Thread-safe.
  RejectCounters Rejected() const;
  /// Remote state writers currently matched by the state reader (0 without one); for waits.
  int MatchedPeers() const;
  const DdsOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The exchange a drone flies with (exchange.h): a DdsNode publishing state, region and
/// trajectory and subscribing state and mission, which keeps the newest valid state of every
/// peer and the newest mission status. The options' publish and subscribe flags are ignored.
/// Publish never waits for the middleware: it leaves the sample for a send thread of the
/// exchange's own (normally scheduled, started with the exchange) and returns. A write takes
/// locks of Fast DDS's that its normally scheduled threads hold, and on a core shared by
/// real-time loops those wait for every loop of the core: a control loop writing its state
/// itself waited up to milliseconds (README, "Deadlines"). The destructor sends what is left,
/// then lingers kTeardownLinger before the participant goes: a reader whose participant hears
/// of the writer's end first drops the samples of it that it had not yet taken (Fast DDS 2.9,
/// DataReaderHistory::writer_unmatched), and on a loaded host the last state (the goodbye)
/// lost that race to its own participant's removal: `DdsExchange.SendsWhatItWasHandedBeforeItGoes`
/// failed in 6 of 7 runs of its module under `ctest -j2` beside two busy loops, none of 5 since.
class DdsExchange : public Exchange {
 public:
  static constexpr std::chrono::milliseconds kTeardownLinger{100};

  /// Throws std::runtime_error as DdsNode does.
  DdsExchange(const DdsOptions& options, const ValidationLimits& limits);
  ~DdsExchange() override;

  void Publish(const StateMsg& m) override;
  void Publish(const RegionMsg& m) override;
  void Publish(const TrajectoryMsg& m) override;
  void PeerStates(std::vector<StateMsg>* out) override;
  std::optional<MissionMsg> Mission() override;
  std::optional<MissionMsg> MissionReceived(std::int64_t* received_ns) override;
  RejectCounters Rejected() override;
  /// With security on: a new participant (a new GUID, authenticated afresh) in place of the
  /// old one, which the peers dropped while this process was frozen and would not take back
  /// (Fast DDS 2.9 never re-authenticates it). Without security: nothing, a resumed participant
  /// is taken back as it is. Throws as the constructor does.
  void Rejoin() override;
  /// The send thread's scheduling (exchange.h).
  bool SetSendPriority(int priority, std::string* error) override;
  bool OnStateSent(StateSent sent) override;
  /// Each topic keeps its newest four samples until they are sent (dds.cpp, Sender).
  std::uint64_t SupersededSends() override;
  std::uint64_t SupersededStates() override;

  /// Sends what it was handed and lingers kTeardownLinger for the readers to take it; the
  /// destructor does it too. Nothing may be published after it.
  void Finish();

  /// The node underneath (for waits on discovery).
  const DdsNode& node() const { return *node_; }

 private:
  struct Store;
  class Sender;
  std::unique_ptr<Store> store_;  // written by the node's handlers, so it outlives node_
  DdsOptions options_;
  ValidationLimits limits_;
  DdsHandlers handlers_;
  RejectCounters retired_;  ///< what the nodes replaced by Rejoin rejected
  std::unique_ptr<DdsNode> node_;
  std::unique_ptr<Sender> sender_;  // last: it writes through node_ until it is destroyed
};

/// Ends this process with `code` without deleting its participants, which the peers then
/// drop when their lease runs out. For a process whose files are closed and whose last samples
/// are out (DdsExchange::Finish): stdout, stderr and Fast DDS's log are flushed, nothing else.
/// A deleted participant announces its end, and a peer that handles that announcement just as
/// its lease check on the participant comes due aborts inside Fast DDS 2.9 (the assertion in
/// PDP::check_remote_participant_liveliness, PDP.cpp:1140; README, "Large swarms"); a lease
/// running out is handled on the thread of that check, where the race cannot happen. With
/// shared memory (`network.transport` shm or builtin) it returns `code` instead: only a deleted
/// participant removes its segments, so the usual teardown must run.
int LeaveQuietly(const NetworkConfig& network, int code);

}  // namespace sprr::agents
