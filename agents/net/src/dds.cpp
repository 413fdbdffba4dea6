#include "sprr/agents/net/dds.h"

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fnmatch.h>
#include <pthread.h>
#include <semaphore.h>
#include <sprr_msgsPubSubTypes.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <type_traits>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/intake.h"
#include "sprr/agents/net/convert.h"
#include "sprr/agents/net/multicast_watch.h"
#include "sprr/agents/net/security.h"

namespace sprr::agents {
namespace {

// Fast DDS delivers a process's own samples to its own readers synchronously, inside write():
// a handler that publishes (an echo, a relay) would re-enter its reader and deadlock on the
// reader's lock, and a drone would spend its cycle dropping its own samples. Every sample
// goes through the transport instead; nodes of one process still hear each other that way.
void DisableIntraprocessDelivery() {
  namespace xml = eprosima::fastrtps::xmlparser;
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      xml::XMLProfileManager::library_settings();
  if (settings.intraprocess_delivery == eprosima::fastrtps::INTRAPROCESS_OFF) return;
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  xml::XMLProfileManager::library_settings(settings);
}

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

constexpr std::uint32_t kMaxPort = 65535;

/// Keyed readers hold one sample per drone; room for twice the drones keeps a few rogue ids
/// from crowding out real ones.
constexpr int kMaxReaderInstances = 2 * kMaxDrones;
/// Participants refused by authentication, and writers that can never be heard, that get a
/// log line of their own; participants whose names are remembered.
constexpr std::size_t kMaxLoggedRefusals = 256;
constexpr std::size_t kMaxKnownParticipants = 512;
/// Reliable mission writer: heartbeat period, so a lost status is repaired quickly.
constexpr double kMissionHeartbeatPeriodS = 0.5;

constexpr const char* kStateTopic = "sprr/state";
constexpr const char* kRegionTopic = "sprr/region";
constexpr const char* kTrajectoryTopic = "sprr/trajectory";
constexpr const char* kMissionTopic = "sprr/mission";

eprosima::fastrtps::Duration_t Seconds(double s) {
  return eprosima::fastrtps::Duration_t(static_cast<long double>(s));
}

/// The keyed readers' filter (Fast DDS runs it on a sample before the sample gets an instance in
/// the reader's history): only the team's ids pass. A reader keeps an instance per id for as
/// long as its writer lives, so without it a process writing under hundreds of ids filled the
/// readers (max_instances) and every drone that came after was never heard (a run aborted,
/// "drones missing"). The id is the first field of the payload; a refused sample is counted
/// as kBadId through the node's gate. Thread-safe (Fast DDS calls it from its receive threads).
// Fast DDS's filter interfaces have no virtual destructor; ours are deleted as themselves.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"
class TeamIdFilter final : public dds::IContentFilter {
 public:
  TeamIdFilter(int team_size, std::function<void(int id)> refuse)
      : team_size_(team_size), refuse_(std::move(refuse)) {}
  virtual ~TeamIdFilter() = default;
  TeamIdFilter(const TeamIdFilter&) = delete;
  TeamIdFilter& operator=(const TeamIdFilter&) = delete;
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo& /*info*/,
                const GUID_t& /*reader*/) const override {
    // Encapsulation (RTPS 10.5): 2 bytes of representation, 2 of options, then the fields.
    // Plain CDR and XCDR2 of a final struct put the key first; odd representation = little
    // endian. Parameter lists (mutable types) are not ours: refused as id -1.
    int id = -1;
    if (payload.length >= 8 && payload.data[0] == 0 &&
        (payload.data[1] <= 1 || payload.data[1] == 6 || payload.data[1] == 7)) {
      std::uint8_t b[4];
      std::memcpy(b, payload.data + 4, 4);
      const bool little = (payload.data[1] & 1) != 0;
      const std::uint32_t u = little ? (std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 |
                                        std::uint32_t{b[2]} << 16 | std::uint32_t{b[3]} << 24)
                                     : (std::uint32_t{b[3]} | std::uint32_t{b[2]} << 8 |
                                        std::uint32_t{b[1]} << 16 | std::uint32_t{b[0]} << 24);
      std::memcpy(&id, &u, 4);
    }
    if (id >= 0 && id < team_size_) return true;
    refuse_(id);
    return false;
  }

 private:
  int team_size_;
  std::function<void(int id)> refuse_;
};

/// Makes the TeamIdFilter of each keyed reader (filter class kTeamIdFilter).
class TeamIdFilterFactory final : public dds::IContentFilterFactory {
 public:
  TeamIdFilterFactory(int team_size, std::function<void(const char* topic, int id)> refuse)
      : team_size_(team_size), refuse_(std::move(refuse)) {}
  virtual ~TeamIdFilterFactory() = default;
  TeamIdFilterFactory(const TeamIdFilterFactory&) = delete;
  TeamIdFilterFactory& operator=(const TeamIdFilterFactory&) = delete;
  ReturnCode_t create_content_filter(const char* /*filter_class*/, const char* type_name,
                                     const dds::TopicDataType* /*type*/, const char* /*expression*/,
                                     const ParameterSeq& /*parameters*/,
                                     dds::IContentFilter*& filter) override {
    const std::string what =
        std::string(type_name).find("AgentState") != std::string::npos ? "state"
        : std::string(type_name).find("Region") != std::string::npos   ? "region"
                                                                       : "trajectory";
    delete static_cast<TeamIdFilter*>(filter);  // the old one, when the expression changes
    filter = new TeamIdFilter(team_size_, [this, what](int id) { refuse_(what.c_str(), id); });
    return ReturnCode_t::RETCODE_OK;
  }
  ReturnCode_t delete_content_filter(const char* /*filter_class*/,
                                     dds::IContentFilter* filter) override {
    delete static_cast<TeamIdFilter*>(filter);
    return ReturnCode_t::RETCODE_OK;
  }

 private:
  int team_size_;
  std::function<void(const char* topic, int id)> refuse_;
};
#pragma GCC diagnostic pop

constexpr const char* kTeamIdFilter = "SPRR_TEAM_ID";

/// Forwards the participant's discovery and authentication events to the node.
class ParticipantListener : public dds::DomainParticipantListener {
 public:
  ParticipantListener(std::function<void(const rtps::ParticipantDiscoveryInfo&)> on_participant,
                      std::function<void(const rtps::WriterDiscoveryInfo&)> on_writer,
                      std::function<void(const rtps::ParticipantAuthenticationInfo&)> on_auth)
      : on_participant_(std::move(on_participant)),
        on_writer_(std::move(on_writer)),
        on_auth_(std::move(on_auth)) {}
  void on_participant_discovery(dds::DomainParticipant* /*participant*/,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    on_participant_(info);
  }
  void on_publisher_discovery(dds::DomainParticipant* /*participant*/,
                              rtps::WriterDiscoveryInfo&& info) override {
    on_writer_(info);
  }
  void onParticipantAuthentication(dds::DomainParticipant* /*participant*/,
                                   rtps::ParticipantAuthenticationInfo&& info) override {
    on_auth_(info);
  }

 private:
  std::function<void(const rtps::ParticipantDiscoveryInfo&)> on_participant_;
  std::function<void(const rtps::WriterDiscoveryInfo&)> on_writer_;
  std::function<void(const rtps::ParticipantAuthenticationInfo&)> on_auth_;
};

/// Forwards a reader's events to the node.
class ReaderListener : public dds::DataReaderListener {
 public:
  ReaderListener(std::function<void(dds::DataReader*)> on_data,
                 std::function<void(const dds::SubscriptionMatchedStatus&)> on_match)
      : on_data_(std::move(on_data)), on_match_(std::move(on_match)) {}
  void on_data_available(dds::DataReader* reader) override { on_data_(reader); }
  void on_subscription_matched(dds::DataReader* /*reader*/,
                               const dds::SubscriptionMatchedStatus& info) override {
    if (on_match_) on_match_(info);
  }

 private:
  std::function<void(dds::DataReader*)> on_data_;
  std::function<void(const dds::SubscriptionMatchedStatus&)> on_match_;
};

/// One subscribed topic: its receive buffers. The mutex serialises takes (and so handler calls)
/// of this topic.
template <typename Idl, typename Plain>
struct Inbox {
  std::mutex mutex;
  Idl idl;
  Plain plain;
  std::string why;  ///< a refused sample's detail
};

/// One published topic's writer and its send buffer.
template <typename Idl>
struct Outbox {
  std::mutex mutex;
  Idl idl;
  dds::DataWriter* writer = nullptr;
};

/// The sender id a sample claims, for log lines (also when FromIdl rejected it).
int SenderOf(const msgs::AgentState& m) { return m.id(); }
int SenderOf(const msgs::Region& m) { return m.id(); }
int SenderOf(const msgs::Trajectory& m) { return m.id(); }
int SenderOf(const msgs::MissionStatus& /*m*/) { return -1; }

/// The partition a writer must publish in to speak for the sample's sender.
std::string PartitionFor(const msgs::AgentState& m) { return MemberName(m.id()); }
std::string PartitionFor(const msgs::Region& m) { return MemberName(m.id()); }
std::string PartitionFor(const msgs::Trajectory& m) { return MemberName(m.id()); }
std::string PartitionFor(const msgs::MissionStatus& /*m*/) { return MemberName(kRefereeMember); }

/// Readers' partitions: every drone's and the referee's.
constexpr const char* kDronePartitions = "drone*";
constexpr const char* kRefereePartition = "referee";

template <typename T>
std::string Str(const T& value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

/// The gate's name of a writer: its 16-byte GUID.
WriterId WriterIdOf(const rtps::GUID_t& guid) {
  WriterId id{};
  std::memcpy(id.data(), guid.guidPrefix.value, 12);
  std::memcpy(id.data() + 12, guid.entityId.value, 4);
  return id;
}

/// Whether a node of a run of team_size drones announces itself to participant id pid: the
/// referee's, the team's drones' and the tools' (kToolParticipantId and above).
bool AnnouncesTo(int pid, int team_size) {
  return pid == kRefereeParticipantId ||
         (pid >= DroneParticipantId(0) && pid <= DroneParticipantId(team_size - 1)) ||
         (pid >= kToolParticipantId && pid < kPeerParticipantIds);
}

void AddInitialPeers(const NetworkConfig& network, int domain_id, int team_size,
                     dds::DomainParticipantQos* qos) {
  for (const std::string& address : network.initial_peers) {
    if (!rtps::IPLocator::isIPv4(address)) {
      throw std::runtime_error("DDS: initial peer '" + address + "' is not an IPv4 address");
    }
    for (int pid = 0; pid < kPeerParticipantIds; ++pid) {
      if (!AnnouncesTo(pid, team_size)) continue;
      const auto port = static_cast<std::uint32_t>(MetatrafficUnicastPort(domain_id, pid));
      if (port > kMaxPort) break;
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, address);
      locator.port = port;
      qos->wire_protocol().builtin.initialPeersList.push_back(locator);
    }
  }
}

/// Participant ids set explicitly by DdsNodes of this process. Fast DDS 2.9 refuses a second
/// participant with a taken id, and then deletes the FIRST one too (delete_participant matches
/// by GUID), so a duplicate must never reach it.
class ExplicitIds {
 public:
  static bool Reserve(int id) {
    std::lock_guard<std::mutex> lock(Mutex());
    return Ids().insert(id).second;
  }
  static void Release(int id) {
    std::lock_guard<std::mutex> lock(Mutex());
    Ids().erase(id);
  }

 private:
  static std::mutex& Mutex() {
    static std::mutex mutex;
    return mutex;
  }
  static std::set<int>& Ids() {
    static std::set<int> ids;
    return ids;
  }
};

// Best effort, the newest sample only: what a periodic topic wants (state, region, trajectory).
template <typename Qos>
Qos KeepLastBestEffort(Qos qos) {
  qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  return qos;
}

// One sample per drone, for every drone a scenario may have (the default is 10 instances).
dds::DataReaderQos PerDroneReader(dds::DataReaderQos qos) {
  qos.resource_limits().max_instances = kMaxReaderInstances;
  qos.resource_limits().max_samples_per_instance = 1;
  qos.resource_limits().max_samples = kMaxReaderInstances;
  qos.resource_limits().allocated_samples = kMaxDrones;
  return qos;
}

// How many messages a writer (and a participant) encrypts with one session key before it derives
// the next, where Fast DDS 2.9 would derive one every 32. Deriving one makes an OpenSSL key
// (EVP_PKEY_new), which takes a global lock of OpenSSL's for writing; the receive threads derive
// one for every sample they decrypt. A drone's send thread is real time and shares its core with
// them: in three of eleven secured default runs it met that lock held, spun on it (glibc's
// rwlock: perf had all its samples there) for about 0.9 s at priority 19, and starved the
// drone's planner and receive threads, and those of the other drones on its core, until the
// holder got to run (the kernel's fair server gives normal threads 50 ms a second). At 2^16 a
// session spans minutes of a drone's samples, and its 64-bit random IV suffixes stay far from
// colliding (about 2^-33 within one session).
constexpr const char* kSessionBlocksProperty = "dds.sec.crypto.maxblockspersession";
constexpr int kSessionBlocks = 1 << 16;

// MANUAL_BY_TOPIC: every write asserts liveliness (AUTOMATIC is broken in Fast DDS 2.9).
template <typename Qos>
Qos ManualByTopic(Qos qos, const NetworkConfig& network) {
  qos.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  qos.liveliness().lease_duration = Seconds(network.liveliness_lease_s);
  return qos;
}

dds::DataWriterQos StateWriterQos(const NetworkConfig& network) {
  return ManualByTopic(KeepLastBestEffort(dds::DATAWRITER_QOS_DEFAULT), network);
}

// The readers ask MANUAL_BY_TOPIC with no lease. With a finite one, Fast DDS 2.9 restarts a
// lease timer on every sample it receives (two wake-ups of its event thread, six futex calls),
// a tenth of a drone's CPU at 16 pursuers; and nothing here uses it: a drone and the referee
// tell a lost peer by the age of its newest state. The contract's lease is still enforced: a
// writer offering a longer one is matched by Fast DDS, but named and refused by this node
// (ReaderNeeds::max_lease_s).
dds::DataReaderQos StateReaderQos(const NetworkConfig& network, int domain_id) {
  dds::DataReaderQos qos =
      PerDroneReader(ManualByTopic(KeepLastBestEffort(dds::DATAREADER_QOS_DEFAULT), network));
  qos.liveliness().lease_duration = eprosima::fastrtps::c_TimeInfinite;
  if (!network.state_multicast.empty()) {
    // Every state reader announces the same group, and a writer whose readers share a multicast
    // locator sends each sample there once (Fast DDS prefers a locator shared by several
    // readers); a reader without it, an outside drone, still gets its own unicast copy.
    rtps::Locator_t group;
    if (!rtps::IPLocator::setIPv4(group, network.state_multicast) ||
        !rtps::IPLocator::isMulticast(group))
      throw std::runtime_error("DDS: state multicast group '" + network.state_multicast +
                               "' is not an IPv4 multicast address");
    group.port = static_cast<std::uint32_t>(UserMulticastPort(domain_id));
    qos.endpoint().multicast_locator_list.push_back(group);
  }
  return qos;
}

dds::DataWriterQos BestEffortWriterQos() { return KeepLastBestEffort(dds::DATAWRITER_QOS_DEFAULT); }

dds::DataReaderQos BestEffortReaderQos() {
  return PerDroneReader(KeepLastBestEffort(dds::DATAREADER_QOS_DEFAULT));
}

dds::DataWriterQos MissionWriterQos() {
  dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
  qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  qos.reliable_writer_qos().times.heartbeatPeriod = Seconds(kMissionHeartbeatPeriodS);
  return qos;
}

dds::DataReaderQos MissionReaderQos() {
  dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  return qos;
}

/// Discovery by initial peers or a server only (no multicast): how ParticipantQos sets it up.
bool UnicastDiscovery(const NetworkConfig& net) {
  return net.transport == NetworkConfig::Transport::kUdp &&
         (net.discovery == NetworkConfig::Discovery::kServer || !net.initial_peers.empty());
}

/// The contract's topic a reader's topic description reads ("sprr/state/team" -> "sprr/state").
std::string ContractTopic(const std::string& name) {
  const std::string suffix = "/team";
  if (name.size() > suffix.size() &&
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    return name.substr(0, name.size() - suffix.size());
  return name;
}

/// What one of this node's readers takes: its QoS, its type's name and the longest liveliness
/// lease a writer may offer (the contract's, which the QoS itself need not ask).
struct ReaderNeeds {
  dds::DataReaderQos qos;
  std::string type;
  double max_lease_s = std::numeric_limits<double>::infinity();
};

double DurationS(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return std::numeric_limits<double>::infinity();
  return static_cast<double>(d.seconds) + 1e-9 * static_cast<double>(d.nanosec);
}

const char* LivelinessName(dds::LivelinessQosPolicyKind k) {
  switch (k) {
    case dds::AUTOMATIC_LIVELINESS_QOS:
      return "AUTOMATIC";
    case dds::MANUAL_BY_PARTICIPANT_LIVELINESS_QOS:
      return "MANUAL_BY_PARTICIPANT";
    case dds::MANUAL_BY_TOPIC_LIVELINESS_QOS:
      return "MANUAL_BY_TOPIC";
  }
  return "?";
}

const char* DurabilityName(dds::DurabilityQosPolicyKind k) {
  switch (k) {
    case dds::VOLATILE_DURABILITY_QOS:
      return "VOLATILE";
    case dds::TRANSIENT_LOCAL_DURABILITY_QOS:
      return "TRANSIENT_LOCAL";
    case dds::TRANSIENT_DURABILITY_QOS:
      return "TRANSIENT";
    case dds::PERSISTENT_DURABILITY_QOS:
      return "PERSISTENT";
  }
  return "?";
}

std::string Quoted(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out.empty() ? "the default partition" : out;
}

/// Why a remote writer can never be matched by a reader that needs `need` and listens on
/// `partitions`; empty when it can (DDS 1.4 2.2.3, request vs offered: reliability, durability,
/// liveliness, deadline, ownership; then type and partition, which fail as silently).
std::string WhyUnmatched(const rtps::WriterProxyData& w, const ReaderNeeds& need,
                         const std::vector<std::string>& partitions) {
  const dds::WriterQos& offered = w.m_qos;
  const dds::DataReaderQos& asked = need.qos;
  char text[256];
  if (asked.reliability().kind == dds::RELIABLE_RELIABILITY_QOS &&
      offered.m_reliability.kind != dds::RELIABLE_RELIABILITY_QOS)
    return "reliability BEST_EFFORT; the readers need RELIABLE";
  if (offered.m_durability.kind < asked.durability().kind)
    return std::string("durability ") + DurabilityName(offered.m_durability.kind) +
           "; the readers need " + DurabilityName(asked.durability().kind) + " or stronger";
  const double offered_lease = DurationS(offered.m_liveliness.lease_duration);
  const double asked_lease =
      std::min(DurationS(asked.liveliness().lease_duration), need.max_lease_s);
  if (offered.m_liveliness.kind < asked.liveliness().kind || offered_lease > asked_lease) {
    std::snprintf(text, sizeof(text),
                  "liveliness %s with lease %.3g s; the readers need %s with a lease <= %.3g s",
                  LivelinessName(offered.m_liveliness.kind), offered_lease,
                  LivelinessName(asked.liveliness().kind), asked_lease);
    return text;
  }
  if (DurationS(offered.m_deadline.period) > DurationS(asked.deadline().period)) {
    std::snprintf(text, sizeof(text), "deadline %.3g s; the readers need <= %.3g s",
                  DurationS(offered.m_deadline.period), DurationS(asked.deadline().period));
    return text;
  }
  if (offered.m_ownership.kind != asked.ownership().kind)
    return offered.m_ownership.kind == dds::EXCLUSIVE_OWNERSHIP_QOS
               ? "ownership EXCLUSIVE; the readers are SHARED"
               : "ownership SHARED; the readers are EXCLUSIVE";
  if (w.typeName().to_string() != need.type)
    return "type '" + w.typeName().to_string() + "'; the topic's is '" + need.type + "'";
  std::vector<std::string> names = offered.m_partition.getNames();
  if (names.empty()) names.push_back("");
  for (const std::string& theirs : names)
    for (const std::string& ours : partitions)
      if (theirs == ours || fnmatch(ours.c_str(), theirs.c_str(), 0) == 0 ||
          fnmatch(theirs.c_str(), ours.c_str(), 0) == 0)
        return "";
  return "partition " + Quoted(offered.m_partition.getNames()) +
         ", where no reader listens (they listen on " + Quoted(partitions) + ")";
}

}  // namespace

struct DdsNode::Impl {
  Impl(const DdsOptions& o, const ValidationLimits& limits, DdsHandlers h)
      : options(o), gate(limits, o.name), handlers(std::move(h)) {}

  DdsOptions options;
  SampleGate gate;
  DdsHandlers handlers;
  std::atomic<bool> closing{false};
  bool reserved_id = false;  // options.participant_id is reserved in ExplicitIds

  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  dds::DataReader* state_reader = nullptr;
  std::vector<std::unique_ptr<ReaderListener>> listeners;
  std::unique_ptr<ParticipantListener> participant_listener;
  std::unique_ptr<TeamIdFilterFactory> filter_factory;  // outlives the participant
  rtps::GuidPrefix_t own_prefix;

  /// Every remote writer's partitions, from its discovery data (access control checked them
  /// against its permissions before matching, with security on).
  mutable std::mutex writers_mutex;
  std::map<rtps::GUID_t, std::vector<std::string>> writer_partitions;  // under writers_mutex
  std::set<std::string> refused_participants;                          // under writers_mutex
  std::map<rtps::GuidPrefix_t, std::string> participant_names;         // under writers_mutex
  std::set<rtps::GUID_t> unheard_writers;  // logged as never heard; under writers_mutex
  /// Writers the contract refuses though Fast DDS may match them (a state writer's lease
  /// longer than the contract's): their samples are dropped. Under writers_mutex.
  std::map<rtps::GUID_t, std::string> unmatched_writers;
  std::set<rtps::GuidPrefix_t> unreachable_participants;  // logged; under writers_mutex
  /// What this node's readers ask for, by topic (for the writers that can never match).
  std::map<std::string, ReaderNeeds> readers;  // under writers_mutex
  std::vector<std::string> reader_partitions;  // the subscriber's; set before any reader
  std::unique_ptr<MulticastWatch> multicast_watch;

  Outbox<msgs::AgentState> state_out;
  Outbox<msgs::Region> region_out;
  Outbox<msgs::Trajectory> trajectory_out;
  Outbox<msgs::MissionStatus> mission_out;
  Inbox<msgs::AgentState, StateMsg> state_in;
  Inbox<msgs::Region, RegionMsg> region_in;
  Inbox<msgs::Trajectory, TrajectoryMsg> trajectory_in;
  Inbox<msgs::MissionStatus, MissionMsg> mission_in;

  mutable std::mutex match_mutex;
  std::vector<rtps::GUID_t> matched_state_writers;  // under match_mutex

  void Create();
  void Destroy();
  dds::DomainParticipantQos ParticipantQos() const;
  dds::Topic* MakeTopic(dds::TopicDataType* type, const char* name);
  dds::DataWriter* MakeWriter(dds::Topic* topic, const dds::DataWriterQos& qos);
  dds::TopicDescription* TeamOnly(dds::Topic* topic);
  template <typename Idl, typename Plain, typename Handler>
  void MakeReader(dds::TopicDescription* topic, const dds::DataReaderQos& qos,
                  Inbox<Idl, Plain>* box, const char* what, const Handler* handler,
                  dds::DataReader** out);
  template <typename Idl, typename Plain, typename Handler>
  void Drain(dds::DataReader* reader, Inbox<Idl, Plain>* box, const char* what,
             const Handler& handler);
  void OnStateMatched(const dds::SubscriptionMatchedStatus& info);
  void OnParticipantDiscovery(const rtps::ParticipantDiscoveryInfo& info);
  void OnWriterDiscovery(const rtps::WriterDiscoveryInfo& info);
  /// "writer G of participant 'name'", for log lines.
  std::string DescribeWriter(const rtps::GUID_t& writer) const;
  void ReportUnheard(const rtps::WriterProxyData& writer, const std::string& why);
  void OnAuthentication(const rtps::ParticipantAuthenticationInfo& info);
  /// Empty if `writer` may speak in `partition`; otherwise why not: it publishes elsewhere, or
  /// its QoS breaks the contract where Fast DDS matched it all the same.
  std::string WriterRefusal(const rtps::GUID_t& writer, const std::string& partition) const;
  void AddSecurity(dds::DomainParticipantQos* qos) const;
  template <typename Idl, typename Plain>
  bool Write(Outbox<Idl>* box, const Plain& m);
};

dds::DomainParticipantQos DdsNode::Impl::ParticipantQos() const {
  const NetworkConfig& net = options.network;
  dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
  qos.name(options.name);
  qos.wire_protocol().builtin.discovery_config.leaseDuration = Seconds(net.participant_lease_s);
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod =
      Seconds(net.announcement_period_s);
  if (options.participant_id >= 0) qos.wire_protocol().participant_id = options.participant_id;
  if (!options.pki_dir.empty()) AddSecurity(&qos);
  switch (net.transport) {
    case NetworkConfig::Transport::kUdp: {
      auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
      // A send that would block is dropped instead: a link without carrier (a pulled cable;
      // the cut fault) filled the socket buffer and held a drone's whole loop for the 3 s of
      // the cut when the control thread wrote its own samples; now it would hold the send
      // thread, and every sample queued behind it.
      udp->non_blocking_send = true;
      if (!net.interface.empty()) {
        if (!rtps::IPLocator::isIPv4(net.interface)) {
          throw std::runtime_error("DDS: interface '" + net.interface + "' is not an IPv4 address");
        }
        udp->interfaceWhiteList.push_back(net.interface);
      }
      qos.transport().use_builtin_transports = false;
      qos.transport().user_transports.push_back(udp);
      break;
    }
    case NetworkConfig::Transport::kShm:
      qos.transport().use_builtin_transports = false;
      qos.transport().user_transports.push_back(
          std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
      break;
    case NetworkConfig::Transport::kBuiltin:
      break;
  }
  const bool server = net.discovery == NetworkConfig::Discovery::kServer;
  if (server) {
    // A client of the discovery servers: it announces itself to the servers only and learns
    // every other participant from them (DESIGN.md section 7), so discovery traffic grows with
    // the team, not with its square. Any one of the servers up is enough.
    auto& discovery = qos.wire_protocol().builtin.discovery_config;
    discovery.discoveryProtocol = rtps::DiscoveryProtocol_t::CLIENT;
    for (int k = 0; k < net.discovery_servers; ++k) {
      const std::string& address = net.DiscoveryAddress(k);
      if (!rtps::IPLocator::isIPv4(address))
        throw std::runtime_error("DDS: discovery server '" + address + "' is not an IPv4 address");
      eprosima::fastdds::rtps::RemoteServerAttributes remote;
      remote.ReadguidPrefix(DiscoveryServerGuidPrefix(k).c_str());
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, address);
      locator.port = static_cast<std::uint32_t>(net.DiscoveryPort(options.domain_id, k));
      remote.metatrafficUnicastLocatorList.push_back(locator);
      discovery.m_DiscoveryServers.push_back(remote);
    }
  } else {
    AddInitialPeers(net, options.domain_id, options.team_size, &qos);
  }
  if (UnicastDiscovery(net)) {
    // Unicast discovery only: an explicit metatraffic unicast locator keeps Fast DDS from
    // listening on (and announcing to) the multicast group, so the peers list is the whole
    // truth and a cut link really cuts discovery too.
    rtps::Locator_t locator;
    rtps::IPLocator::setIPv4(locator, net.interface.empty() ? "0.0.0.0" : net.interface);
    locator.port = options.participant_id >= 0 ? static_cast<std::uint32_t>(MetatrafficUnicastPort(
                                                     options.domain_id, options.participant_id))
                                               : 0;
    qos.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(locator);
  }
  return qos;
}

void DdsNode::Impl::AddSecurity(dds::DomainParticipantQos* qos) const {
  const std::string member = options.member.empty() ? options.partition : options.member;
  const SecurityFiles files = SecurityFilesFor(options.pki_dir, member);
  CheckCredentials(files, member);
  auto& properties = qos->properties().properties();
  const auto set = [&](const char* name, const std::string& value) {
    properties.emplace_back(name, value);
  };
  const auto file = [](const std::string& path) { return "file://" + path; };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", file(files.identity_ca));
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(files.certificate));
  set("dds.sec.auth.builtin.PKI-DH.private_key", file(files.private_key));
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca", file(files.permissions_ca));
  set("dds.sec.access.builtin.Access-Permissions.governance", file(files.governance));
  set("dds.sec.access.builtin.Access-Permissions.permissions", file(files.permissions));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  set(kSessionBlocksProperty, std::to_string(kSessionBlocks));
}

dds::Topic* DdsNode::Impl::MakeTopic(dds::TopicDataType* type, const char* name) {
  dds::TypeSupport support(type);
  if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error(std::string("DDS: cannot register type ") + support.get_type_name());
  }
  dds::Topic* topic =
      participant->create_topic(name, support.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw std::runtime_error(std::string("DDS: cannot create topic ") + name);
  return topic;
}

dds::DataWriter* DdsNode::Impl::MakeWriter(dds::Topic* topic, const dds::DataWriterQos& qos) {
  dds::DataWriterQos secured = qos;
  if (!options.pki_dir.empty())
    secured.properties().properties().emplace_back(kSessionBlocksProperty,
                                                   std::to_string(kSessionBlocks));
  dds::DataWriter* writer = publisher->create_datawriter(topic, secured, nullptr);
  if (writer == nullptr && !options.pki_dir.empty()) {
    const std::string member = options.member.empty() ? options.partition : options.member;
    throw InputError("security: the permissions of " + member + " (" +
                     SecurityFilesFor(options.pki_dir, member).permissions +
                     ") do not allow writing " + topic->get_name() + " in partition '" +
                     options.partition + "'");
  }
  if (writer == nullptr) {
    throw std::runtime_error("DDS: cannot create writer on " + topic->get_name());
  }
  return writer;
}

dds::TopicDescription* DdsNode::Impl::TeamOnly(dds::Topic* topic) {
  if (!filter_factory) {
    const int team =
        gate.limits().roles.empty() ? kMaxDrones : static_cast<int>(gate.limits().roles.size());
    filter_factory = std::make_unique<TeamIdFilterFactory>(team, [this](const char* what, int id) {
      gate.Refuse(Reject::kBadId, what, id, SystemNowNs(), "not a drone of the team; filtered");
    });
    if (participant->register_content_filter_factory(kTeamIdFilter, filter_factory.get()) !=
        ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("DDS: cannot register the team id filter");
  }
  dds::ContentFilteredTopic* filtered = participant->create_contentfilteredtopic(
      topic->get_name() + "/team", topic, "id in team", {}, kTeamIdFilter);
  if (filtered == nullptr)
    throw std::runtime_error("DDS: cannot filter " + topic->get_name() + " by team id");
  return filtered;
}

template <typename Idl, typename Plain, typename Handler>
void DdsNode::Impl::MakeReader(dds::TopicDescription* topic, const dds::DataReaderQos& qos,
                               Inbox<Idl, Plain>* box, const char* what, const Handler* handler,
                               dds::DataReader** out) {
  std::function<void(const dds::SubscriptionMatchedStatus&)> on_match;
  if (out == &state_reader) {
    on_match = [this](const dds::SubscriptionMatchedStatus& info) { OnStateMatched(info); };
  }
  listeners.push_back(std::make_unique<ReaderListener>(
      [this, box, what, handler](dds::DataReader* reader) { Drain(reader, box, what, *handler); },
      std::move(on_match)));
  {
    std::lock_guard<std::mutex> lock(writers_mutex);
    ReaderNeeds needs{qos, topic->get_type_name()};
    if (out == &state_reader) needs.max_lease_s = options.network.liveliness_lease_s;
    readers[ContractTopic(topic->get_name())] = needs;
  }
  dds::DataReader* reader = subscriber->create_datareader(
      topic, qos, listeners.back().get(),
      dds::StatusMask::data_available() << dds::StatusMask::subscription_matched());
  if (reader == nullptr) {
    throw std::runtime_error("DDS: cannot create reader on " + topic->get_name());
  }
  *out = reader;
}

void DdsNode::Impl::Create() {
  const int domain = options.domain_id;
  if (domain < 0 || domain > kMaxDomainId) {
    throw std::runtime_error("DDS: domain id " + std::to_string(domain) + " is outside 0.." +
                             std::to_string(kMaxDomainId));
  }
  if (options.participant_id >= 0 &&
      static_cast<std::uint32_t>(MetatrafficUnicastPort(domain, options.participant_id)) + 1 >
          kMaxPort) {
    throw std::runtime_error("DDS: participant id " + std::to_string(options.participant_id) +
                             " on domain " + std::to_string(domain) +
                             " is beyond the UDP port range");
  }
  const dds::DomainParticipantQos participant_qos = ParticipantQos();
  if (options.participant_id >= 0) {
    if (!ExplicitIds::Reserve(options.participant_id)) {
      throw std::runtime_error("DDS: participant id " + std::to_string(options.participant_id) +
                               " is already used by another node of this process");
    }
    reserved_id = true;
  }
  DisableIntraprocessDelivery();
  participant_listener = std::make_unique<ParticipantListener>(
      [this](const rtps::ParticipantDiscoveryInfo& info) { OnParticipantDiscovery(info); },
      [this](const rtps::WriterDiscoveryInfo& info) { OnWriterDiscovery(info); },
      [this](const rtps::ParticipantAuthenticationInfo& info) { OnAuthentication(info); });
  participant = dds::DomainParticipantFactory::get_instance()->create_participant(
      static_cast<dds::DomainId_t>(domain), participant_qos, participant_listener.get(),
      dds::StatusMask::none());
  gate.DescribeWritersWith([this](const WriterId& id) {
    rtps::GUID_t guid;
    std::memcpy(guid.guidPrefix.value, id.data(), 12);
    std::memcpy(guid.entityId.value, id.data() + 12, 4);
    return DescribeWriter(guid);
  });
  if (participant == nullptr) {
    std::string what = "DDS: cannot create participant";
    if (!options.pki_dir.empty()) what = "DDS Security refused the credentials: " + what;
    if (!options.name.empty()) what += " '" + options.name + "'";
    what += " on domain " + std::to_string(domain);
    if (options.participant_id >= 0) {
      what += " with participant id " + std::to_string(options.participant_id);
    }
    throw std::runtime_error(what);
  }
  own_prefix = participant->guid().guidPrefix;

  dds::Topic* state = MakeTopic(new msgs::AgentStatePubSubType(), kStateTopic);
  dds::Topic* region = MakeTopic(new msgs::RegionPubSubType(), kRegionTopic);
  dds::Topic* trajectory = MakeTopic(new msgs::TrajectoryPubSubType(), kTrajectoryTopic);
  dds::Topic* mission = MakeTopic(new msgs::MissionStatusPubSubType(), kMissionTopic);

  dds::PublisherQos publisher_qos = dds::PUBLISHER_QOS_DEFAULT;
  if (!options.partition.empty()) publisher_qos.partition().push_back(options.partition.c_str());
  dds::SubscriberQos subscriber_qos = dds::SUBSCRIBER_QOS_DEFAULT;
  subscriber_qos.partition().push_back(kDronePartitions);
  subscriber_qos.partition().push_back(kRefereePartition);
  // Without security a writer in the default partition is heard too, and refused loudly
  // (kUnauthorised) rather than never matched in silence; with it, every writer is a member.
  if (options.pki_dir.empty()) subscriber_qos.partition().push_back("");
  reader_partitions = subscriber_qos.partition().getNames();
  publisher = participant->create_publisher(publisher_qos, nullptr);
  subscriber = participant->create_subscriber(subscriber_qos, nullptr);
  if (publisher == nullptr || subscriber == nullptr) {
    throw std::runtime_error("DDS: cannot create publisher or subscriber on domain " +
                             std::to_string(domain));
  }
  const NetworkConfig& net = options.network;
  if (options.publish_state) {
    dds::DataWriterQos qos = StateWriterQos(net);
    if (options.state_writer_instances > 0) {
      qos.resource_limits().max_instances = options.state_writer_instances;
      qos.resource_limits().max_samples_per_instance = 1;
      qos.resource_limits().max_samples = options.state_writer_instances;
    }
    state_out.writer = MakeWriter(state, qos);
  }
  if (options.publish_region) region_out.writer = MakeWriter(region, BestEffortWriterQos());
  if (options.publish_trajectory) {
    trajectory_out.writer = MakeWriter(trajectory, BestEffortWriterQos());
  }
  if (options.publish_mission) mission_out.writer = MakeWriter(mission, MissionWriterQos());

  // Readers last: from here on samples flow, and everything they touch exists.
  dds::DataReader* unused = nullptr;
  if (options.subscribe_state) {
    MakeReader(TeamOnly(state), StateReaderQos(net, options.domain_id), &state_in, "state",
               &handlers.on_state, &state_reader);
  }
  if (options.subscribe_region) {
    MakeReader(TeamOnly(region), BestEffortReaderQos(), &region_in, "region", &handlers.on_region,
               &unused);
  }
  if (options.subscribe_trajectory) {
    MakeReader(TeamOnly(trajectory), BestEffortReaderQos(), &trajectory_in, "trajectory",
               &handlers.on_trajectory, &unused);
  }
  if (options.subscribe_mission) {
    MakeReader(mission, MissionReaderQos(), &mission_in, "mission", &handlers.on_mission, &unused);
  }
  if (options.watch_multicast && UnicastDiscovery(net)) {
    try {
      multicast_watch = std::make_unique<MulticastWatch>(domain, net.interface, options.name);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s (participants left at multicast discovery go unreported)\n",
                   options.name.c_str(), e.what());
    }
  }
}

void DdsNode::Impl::Destroy() {
  closing = true;
  multicast_watch.reset();
  if (reserved_id) {
    ExplicitIds::Release(options.participant_id);
    reserved_id = false;
  }
  if (participant == nullptr) return;
  // Deleting a reader waits for a listener call in progress; Drain returns early once closing.
  participant->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  participant = nullptr;
}

void DdsNode::Impl::OnStateMatched(const dds::SubscriptionMatchedStatus& info) {
  const rtps::GUID_t writer = rtps::iHandle2GUID(info.last_publication_handle);
  if (writer.guidPrefix == own_prefix) return;
  std::lock_guard<std::mutex> lock(match_mutex);
  auto it = std::find(matched_state_writers.begin(), matched_state_writers.end(), writer);
  if (info.current_count_change > 0 && it == matched_state_writers.end()) {
    matched_state_writers.push_back(writer);
  } else if (info.current_count_change < 0 && it != matched_state_writers.end()) {
    matched_state_writers.erase(it);
  }
}

void DdsNode::Impl::OnParticipantDiscovery(const rtps::ParticipantDiscoveryInfo& info) {
  const rtps::GuidPrefix_t prefix = info.info.m_guid.guidPrefix;
  if (prefix == own_prefix) return;
  const std::string name = info.info.m_participantName.to_string();
  if (info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
      info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT) {
    std::lock_guard<std::mutex> lock(writers_mutex);
    participant_names.erase(prefix);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(writers_mutex);
    if (participant_names.size() < kMaxKnownParticipants || participant_names.count(prefix) > 0)
      participant_names[prefix] = name;
  }
  // A participant this node heard but cannot answer: none of its unicast UDPv4 locators is at
  // an address this node reaches (the initial peers, through the one interface it may use).
  // Left at Fast DDS's defaults, a participant announces shared memory and its external
  // address only, never 127.0.0.1.
  const NetworkConfig& net = options.network;
  if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
      net.transport != NetworkConfig::Transport::kUdp || net.interface.empty() ||
      net.initial_peers.empty() || net.discovery == NetworkConfig::Discovery::kServer)
    return;
  std::string announced;
  for (const rtps::Locator_t& l : info.info.metatraffic_locators.unicast) {
    if (l.kind != LOCATOR_KIND_UDPv4) {
      announced +=
          (announced.empty() ? "" : ", ") +
          std::string(l.kind == LOCATOR_KIND_SHM ? "shared memory" : "a non-UDPv4 locator");
      continue;
    }
    const std::string address = rtps::IPLocator::toIPv4string(l);
    if (std::find(net.initial_peers.begin(), net.initial_peers.end(), address) !=
        net.initial_peers.end())
      return;
    announced += (announced.empty() ? "" : ", ") + address + ":" + std::to_string(l.port);
  }
  {
    std::lock_guard<std::mutex> lock(writers_mutex);
    if (unreachable_participants.size() >= kMaxLoggedRefusals ||
        !unreachable_participants.insert(prefix).second)
      return;
  }
  std::string peers;
  for (const std::string& a : net.initial_peers) peers += (peers.empty() ? "" : ", ") + a;
  // Fast DDS has already left out the locators no transport of this node can use (shared
  // memory, addresses outside the interface's reach): what is left is all it could try.
  std::fprintf(stderr,
               "%s: participant %s ('%s') is heard but cannot be answered: none of its locators "
               "is UDPv4 at %s (%s%s); this team talks UDPv4 only, on those addresses (a UDPv4 "
               "transport on that address, no shared memory; idl/CONTRACT.md, \"Discovery\")\n",
               options.name.c_str(), Str(prefix).c_str(), name.c_str(), peers.c_str(),
               announced.empty() ? "it has shared memory or other addresses only" : "it announces ",
               announced.c_str());
  std::fflush(stderr);
}

void DdsNode::Impl::OnWriterDiscovery(const rtps::WriterDiscoveryInfo& info) {
  const rtps::GUID_t guid = info.info.guid();
  if (guid.guidPrefix == own_prefix) return;
  std::string unheard;
  {
    std::lock_guard<std::mutex> lock(writers_mutex);
    if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER) {
      writer_partitions.erase(guid);
      unmatched_writers.erase(guid);
      return;
    }
    writer_partitions[guid] = info.info.m_qos.m_partition.getNames();
    const std::string topic = info.info.topicName().to_string();
    const auto reader = readers.find(topic);
    if (reader != readers.end()) {
      unheard = WhyUnmatched(info.info, reader->second, reader_partitions);
      if (unheard.empty()) {
        unmatched_writers.erase(guid);
      } else {
        unmatched_writers[guid] = unheard;
      }
    } else if (topic.rfind("sprr", 0) == 0 && topic != kStateTopic && topic != kRegionTopic &&
               topic != kTrajectoryTopic && topic != kMissionTopic) {
      unheard =
          "no such topic in the contract (sprr/state, sprr/region, sprr/trajectory, "
          "sprr/mission)";
    }
  }
  if (!unheard.empty()) ReportUnheard(info.info, unheard);
}

std::string DdsNode::Impl::DescribeWriter(const rtps::GUID_t& writer) const {
  std::lock_guard<std::mutex> lock(writers_mutex);
  const auto it = participant_names.find(writer.guidPrefix);
  std::string out = "writer " + Str(writer);
  if (it != participant_names.end()) out += " of participant '" + it->second + "'";
  return out;
}

void DdsNode::Impl::ReportUnheard(const rtps::WriterProxyData& writer, const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(writers_mutex);
    if (unheard_writers.size() >= kMaxLoggedRefusals ||
        !unheard_writers.insert(writer.guid()).second)
      return;
  }
  std::fprintf(stderr, "%s: %s on %s is never heard: %s (idl/CONTRACT.md, \"QoS\")\n",
               options.name.c_str(), DescribeWriter(writer.guid()).c_str(),
               writer.topicName().c_str(), why.c_str());
  std::fflush(stderr);
}

void DdsNode::Impl::OnAuthentication(const rtps::ParticipantAuthenticationInfo& info) {
  if (info.status != rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
  const std::string who = Str(info.guid.guidPrefix);
  {
    // One line per participant, for the first kMaxLoggedRefusals (an attacker making new
    // participants does not grow the set for ever).
    std::lock_guard<std::mutex> lock(writers_mutex);
    if (refused_participants.size() >= kMaxLoggedRefusals ||
        !refused_participants.insert(who).second)
      return;
  }
  std::fprintf(stderr,
               "%s: refused participant %s: authentication failed (no valid certificate of "
               "this run's identity CA)\n",
               options.name.c_str(), who.c_str());
  std::fflush(stderr);
}

std::string DdsNode::Impl::WriterRefusal(const rtps::GUID_t& writer,
                                         const std::string& partition) const {
  std::lock_guard<std::mutex> lock(writers_mutex);
  const auto it = writer_partitions.find(writer);
  if (it == writer_partitions.end()) return "writer " + Str(writer) + " was never discovered";
  const auto unmatched = unmatched_writers.find(writer);
  if (unmatched != unmatched_writers.end())
    return "writer " + Str(writer) + " offers " + unmatched->second;
  const std::vector<std::string>& names = it->second;
  if (names.size() == 1 && names.front() == partition) return "";
  std::string in;
  for (const std::string& n : names) in += (in.empty() ? "'" : ", '") + n + "'";
  if (in.empty() || in == "''") in = "the default partition";
  return "writer " + Str(writer) + " publishes in " + in + ", not '" + partition + "'";
}

template <typename Idl, typename Plain, typename Handler>
void DdsNode::Impl::Drain(dds::DataReader* reader, Inbox<Idl, Plain>* box, const char* what,
                          const Handler& handler) {
  std::lock_guard<std::mutex> lock(box->mutex);
  dds::SampleInfo info;
  while (!closing && reader->take_next_sample(&box->idl, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const rtps::GUID_t writer = rtps::iHandle2GUID(info.publication_handle);
    if (writer.guidPrefix == own_prefix) continue;
    const std::int64_t now_ns = SystemNowNs();
    const WriterId writer_id = WriterIdOf(writer);
    const Reject converted = FromIdl(box->idl, &box->plain, &box->why);
    if (converted != Reject::kNone) {
      gate.Refuse(converted, what, SenderOf(box->idl), now_ns, box->why.c_str(), &writer_id);
      continue;
    }
    const std::string refusal = WriterRefusal(writer, PartitionFor(box->idl));
    if (!refusal.empty()) {
      gate.Refuse(Reject::kUnauthorised, what, SenderOf(box->idl), now_ns, refusal.c_str(),
                  &writer_id);
      continue;
    }
    if (gate.Admit(box->plain, writer_id, now_ns) != Reject::kNone) continue;
    if (handler) handler(box->plain, now_ns);
  }
}

template <typename Idl, typename Plain>
bool DdsNode::Impl::Write(Outbox<Idl>* box, const Plain& m) {
  if (box->writer == nullptr || closing) return false;
  std::lock_guard<std::mutex> lock(box->mutex);
  ToIdl(m, &box->idl);
  return box->writer->write(&box->idl);
}

DdsNode::DdsNode(const DdsOptions& options, const ValidationLimits& limits, DdsHandlers handlers)
    : impl_(std::make_unique<Impl>(options, limits, std::move(handlers))) {
  try {
    impl_->Create();
  } catch (...) {
    impl_->Destroy();
    throw;
  }
}

DdsNode::~DdsNode() { impl_->Destroy(); }

bool DdsNode::Publish(const StateMsg& m) { return impl_->Write(&impl_->state_out, m); }
bool DdsNode::Publish(const RegionMsg& m) { return impl_->Write(&impl_->region_out, m); }
bool DdsNode::Publish(const TrajectoryMsg& m) { return impl_->Write(&impl_->trajectory_out, m); }
bool DdsNode::Publish(const MissionMsg& m) { return impl_->Write(&impl_->mission_out, m); }

RejectCounters DdsNode::Rejected() const { return impl_->gate.rejected(); }

int DdsNode::MatchedPeers() const {
  std::lock_guard<std::mutex> lock(impl_->match_mutex);
  return static_cast<int>(impl_->matched_state_writers.size());
}

const DdsOptions& DdsNode::options() const { return impl_->options; }

/// The send thread of DdsExchange: a few samples of each topic in the order posted, taken
/// topic by topic. The queues' lock inherits priority, so a control loop that finds the thread
/// taking them waits for a few copies, never for the thread's preemption.
class DdsExchange::Sender {
 public:
  explicit Sender(DdsExchange* exchange) : exchange_(exchange) {
    if (sem_init(&wake_, 0, 0) != 0)
      throw std::system_error(errno, std::generic_category(), "sem_init");
    thread_ = std::thread([this] { Loop(); });
    pthread_setname_np(thread_.native_handle(), kSendThreadName);
  }
  ~Sender() {
    {
      std::lock_guard<PiMutex> lock(mutex_);
      stop_ = true;
    }
    sem_post(&wake_);
    thread_.join();
    sem_destroy(&wake_);
  }
  Sender(const Sender&) = delete;
  Sender& operator=(const Sender&) = delete;

  template <typename Msg>
  void Post(const Msg& m) {
    {
      std::lock_guard<PiMutex> lock(mutex_);
      Queue<Msg>& q = QueueOf<Msg>(&posted_);
      if (q.count == kDepth) {  // the oldest gives way
        q.head = (q.head + 1) % kDepth;
        --q.count;
        CountUnsent<Msg>();
      }
      // Into the element's own buffers: no allocation once they have grown.
      q.items[(q.head + q.count) % kDepth] = m;
      ++q.count;
    }
    sem_post(&wake_);  // never blocks
  }
  std::uint64_t superseded() {
    std::lock_guard<PiMutex> lock(mutex_);
    return superseded_;
  }
  std::uint64_t superseded_states() {
    std::lock_guard<PiMutex> lock(mutex_);
    return superseded_states_;
  }
  pthread_t native_handle() { return thread_.native_handle(); }
  /// Held while writing through the exchange's node (Rejoin replaces the node under it).
  std::mutex& node_mutex() { return node_mutex_; }
  void OnStateSent(StateSent sent) {
    std::lock_guard<std::mutex> lock(node_mutex_);
    state_sent_ = std::move(sent);
  }

 private:
  /// Samples a topic may have waiting: a thread stuck that long (four state periods) is
  /// counted, not queued behind.
  static constexpr std::size_t kDepth = 4;
  template <typename Msg>
  struct Queue {
    std::array<Msg, kDepth> items;
    std::size_t head = 0;
    std::size_t count = 0;
  };
  struct Queues {
    Queue<StateMsg> state;
    Queue<RegionMsg> region;
    Queue<TrajectoryMsg> trajectory;
  };
  template <typename Msg>
  static Queue<Msg>& QueueOf(Queues* queues) {
    if constexpr (std::is_same_v<Msg, StateMsg>) return queues->state;
    if constexpr (std::is_same_v<Msg, RegionMsg>) return queues->region;
    if constexpr (std::is_same_v<Msg, TrajectoryMsg>) return queues->trajectory;
  }
  /// Moves what `from` holds into the empty `to`, swapping elements, not copying them: each
  /// side keeps reusing the buffers it gets back.
  template <typename Msg>
  static void Take(Queue<Msg>* from, Queue<Msg>* to) {
    for (std::size_t i = 0; i < from->count; ++i)
      std::swap(from->items[(from->head + i) % kDepth], to->items[i]);
    to->head = 0;
    to->count = from->count;
    from->head = from->count = 0;
  }
  /// With mutex_ held.
  template <typename Msg>
  void CountUnsent() {
    ++superseded_;
    if constexpr (std::is_same_v<Msg, StateMsg>) ++superseded_states_;
  }
  template <typename Msg>
  void Send(Queue<Msg>* q) {
    std::lock_guard<std::mutex> lock(node_mutex_);
    for (std::size_t i = 0; i < q->count; ++i) {
      // A sample the middleware would not take (no node after a failed Rejoin, a write that
      // failed or threw) is counted with the ones that gave way, and the thread goes on.
      bool sent = false;
      try {
        sent = exchange_->node_ != nullptr && exchange_->node_->Publish(q->items[i]);
        if constexpr (std::is_same_v<Msg, StateMsg>) {
          if (sent && state_sent_) state_sent_(q->items[i], SystemNowNs());
        }
      } catch (const std::exception&) {
        sent = false;
      }
      if (!sent) {
        std::lock_guard<PiMutex> count_lock(mutex_);
        CountUnsent<Msg>();
      }
    }
    q->count = 0;
  }
  void Loop() {
    while (true) {
      while (sem_wait(&wake_) != 0 && errno == EINTR) {
      }
      // One wake-up takes everything posted so far: the posts it takes need no more.
      while (sem_trywait(&wake_) == 0) {
      }
      bool stop = false;
      {
        std::lock_guard<PiMutex> lock(mutex_);
        Take(&posted_.state, &sending_.state);
        Take(&posted_.region, &sending_.region);
        Take(&posted_.trajectory, &sending_.trajectory);
        stop = stop_;
      }
      Send(&sending_.state);
      Send(&sending_.region);
      Send(&sending_.trajectory);
      if (stop) return;  // after sending what was posted before the stop (the goodbye)
    }
  }

  DdsExchange* exchange_;
  PiMutex mutex_;  ///< posted_, superseded_, superseded_states_, stop_
  Queues posted_;
  std::uint64_t superseded_ = 0;
  std::uint64_t superseded_states_ = 0;
  bool stop_ = false;
  Queues sending_;         ///< the thread's own
  std::mutex node_mutex_;  ///< and state_sent_
  StateSent state_sent_;
  sem_t wake_;
  std::thread thread_;
};

struct DdsExchange::Store {
  PiMutex mutex;  ///< the control loop's reads against the middleware's receive thread
  std::array<std::optional<StateMsg>, kMaxDrones> peers;
  std::optional<MissionMsg> mission;
  std::int64_t mission_received_ns = 0;
};

namespace {

DdsOptions DroneOptions(DdsOptions options) {
  options.publish_state = options.publish_region = options.publish_trajectory = true;
  options.publish_mission = false;
  options.subscribe_state = options.subscribe_mission = true;
  options.subscribe_region = options.subscribe_trajectory = false;
  return options;
}

}  // namespace

DdsExchange::DdsExchange(const DdsOptions& options, const ValidationLimits& limits)
    : store_(std::make_unique<Store>()), options_(DroneOptions(options)), limits_(limits) {
  Store* store = store_.get();
  DdsHandlers& handlers = handlers_;
  handlers.on_state = [store](const StateMsg& m, std::int64_t /*received_ns*/) {
    std::lock_guard<PiMutex> lock(store->mutex);
    store->peers[static_cast<std::size_t>(m.id)] = m;
  };
  handlers.on_mission = [store](const MissionMsg& m, std::int64_t received_ns) {
    std::lock_guard<PiMutex> lock(store->mutex);
    store->mission = m;
    store->mission_received_ns = received_ns;
  };
  node_ = std::make_unique<DdsNode>(options_, limits_, handlers_);
  sender_ = std::make_unique<Sender>(this);
}

void DdsExchange::Rejoin() {
  if (options_.pki_dir.empty()) return;
  std::lock_guard<std::mutex> lock(sender_->node_mutex());
  retired_.Add(node_->Rejected());
  node_.reset();  // first: its participant id and ports are the new one's
  node_ = std::make_unique<DdsNode>(options_, limits_, handlers_);
}

void DdsExchange::Finish() {
  if (sender_ == nullptr) return;
  sender_.reset();                               // first: it sends what is left through the node
  std::this_thread::sleep_for(kTeardownLinger);  // for the readers to take it (dds.h)
}

DdsExchange::~DdsExchange() {
  Finish();
  node_.reset();
}

int LeaveQuietly(const NetworkConfig& network, int code) {
  if (network.transport != NetworkConfig::Transport::kUdp) return code;
  eprosima::fastdds::dds::Log::Flush();
  std::fflush(nullptr);
  std::_Exit(code);
}

void DdsExchange::Publish(const StateMsg& m) { sender_->Post(m); }
void DdsExchange::Publish(const RegionMsg& m) { sender_->Post(m); }
void DdsExchange::Publish(const TrajectoryMsg& m) { sender_->Post(m); }
std::uint64_t DdsExchange::SupersededSends() { return sender_->superseded(); }
std::uint64_t DdsExchange::SupersededStates() { return sender_->superseded_states(); }
bool DdsExchange::OnStateSent(StateSent sent) {
  sender_->OnStateSent(std::move(sent));
  return true;
}
bool DdsExchange::SetSendPriority(int priority, std::string* error) {
  return SetThreadRealtimePriority(sender_->native_handle(), priority, error);
}

void DdsExchange::PeerStates(std::vector<StateMsg>* out) {
  out->clear();
  std::lock_guard<PiMutex> lock(store_->mutex);
  for (const std::optional<StateMsg>& s : store_->peers) {
    if (s) out->push_back(*s);
  }
}

std::optional<MissionMsg> DdsExchange::Mission() {
  std::int64_t received_ns = 0;
  return MissionReceived(&received_ns);
}

std::optional<MissionMsg> DdsExchange::MissionReceived(std::int64_t* received_ns) {
  std::lock_guard<PiMutex> lock(store_->mutex);
  if (store_->mission) *received_ns = store_->mission_received_ns;
  return store_->mission;
}

RejectCounters DdsExchange::Rejected() {
  RejectCounters all = retired_;
  if (node_ != nullptr) all.Add(node_->Rejected());  // none after a failed Rejoin
  return all;
}

}  // namespace sprr::agents
