// The wire contract (idl/CONTRACT.md): its numbers are the code's, and a participant that breaks
// it is named at the receiver instead of going unheard. The outside participants here are raw
// Fast DDS, written as another team would from the IDL and the contract. Domains 203, 204,
// 216..219.

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sprr_msgsPubSubTypes.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/intake.h"
#include "sprr/agents/core/mission_runner.h"
#include "sprr/agents/core/referee_node.h"
#include "sprr/agents/core/validate.h"
#include "sprr/agents/net/dds.h"
#include "sprr/agents/net/multicast_watch.h"
#include "support/process.h"
#include "support/repo.h"

namespace sprr::agents {
namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// --- The document and the code agree -----------------------------------------------------

/// Every `name = value` of the contract, by name (a name given twice must agree with itself).
std::map<std::string, std::vector<double>> ContractNumbers() {
  std::ifstream file(test::RepoRoot() / "idl/CONTRACT.md");
  std::stringstream text;
  text << file.rdbuf();
  const std::string doc = text.str();
  std::map<std::string, std::vector<double>> out;
  // A `name =` broken across lines would silently not count.
  const std::regex broken("`[a-z][a-z0-9_]* =\\s*\n");
  if (std::regex_search(doc, broken)) out["(a `name = value` broken across two lines)"] = {};
  const std::regex marker("`([a-z][a-z0-9_]*) = (-?[0-9][0-9.e+-]*)[^`]*`");
  for (auto it = std::sregex_iterator(doc.begin(), doc.end(), marker); it != std::sregex_iterator();
       ++it)
    out[(*it)[1]].push_back(std::stod((*it)[2]));
  return out;
}

/// The numbers the contract must give, from the constants and defaults the code uses.
std::map<std::string, double> CodeNumbers() {
  const Scenario scenario;
  const MissionConfig& m = scenario.mission;
  const NetworkConfig& net = scenario.network;
  const ValidationLimits limits;
  return {
      {"peer_wait_s", m.peer_wait_s},
      {"peer_participant_ids", kPeerParticipantIds},
      {"metatraffic_unicast_port_d0_p0", MetatrafficUnicastPort(0, 0)},
      {"domain_gain", MetatrafficUnicastPort(1, 0) - MetatrafficUnicastPort(0, 0)},
      {"participant_gain", MetatrafficUnicastPort(0, 1) - MetatrafficUnicastPort(0, 0)},
      {"referee_participant_id", kRefereeParticipantId},
      {"drone_participant_id_offset", DroneParticipantId(0)},
      {"tool_participant_id", kToolParticipantId},
      {"max_domain_id", kMaxDomainId},
      {"participant_lease_s", net.participant_lease_s},
      {"announcement_period_s", net.announcement_period_s},
      {"liveliness_lease_s", net.liveliness_lease_s},
      {"state_hz", m.state_rate_hz},
      {"replan_hz", m.replan_rate_hz},
      {"max_drones", kMaxDrones},
      {"quaternion_norm_tolerance", kQuaternionNormTolerance},
      {"normal_length_tolerance", kNormalLengthTolerance},
      {"max_region_halfspaces", kMaxRegionHalfspaces},
      {"max_trajectory_pieces", kMaxTrajectoryPieces},
      {"max_reason_bytes", kMaxReasonLength},
      {"outside_tolerance_m", limits.outside_tolerance_m},
      {"plausible_speed_factor", kPlausibleSpeedFactor},
      {"plausible_accel_factor", kPlausibleAccelFactor},
      {"future_tolerance_s", limits.future_tolerance_s},
      {"mission_future_tolerance_s", limits.mission_future_tolerance_s},
      {"stale_after_s", limits.stale_after_s},
      {"takeover_silence_s", kTakeoverSilenceS},
      {"motion_tolerance_m", limits.motion_tolerance_m},
      {"silenced_after_samples", kSilencedAfterSamples},
      {"status_period_s", RefereeNode::kStatusPeriodS},
      {"start_status_period_s", RefereeNode::kStartStatusPeriodS},
      {"start_lead_s", kStartLeadS},
      {"max_epoch_lead_s", 2 * kStartLeadS},
      {"peer_lost_after_s", m.peer_lost_after_s},
      {"referee_silence_s", kRefereeSilenceS},
  };
}

TEST(Contract, EveryNumberOfTheDocumentIsTheCodesAndTheCodeHasNoOther) {
  const auto doc = ContractNumbers();
  const auto code = CodeNumbers();
  ASSERT_FALSE(doc.empty()) << "idl/CONTRACT.md has no `name = value`";
  for (const auto& [name, values] : doc) {
    const auto it = code.find(name);
    ASSERT_NE(it, code.end()) << "idl/CONTRACT.md gives `" << name
                              << "`, which the code (this test's CodeNumbers) does not have";
    for (const double v : values)
      EXPECT_NEAR(v, it->second, 1e-9 * std::max(1.0, std::abs(it->second)))
          << "idl/CONTRACT.md: `" << name << " = " << v << "`, the code says " << it->second;
  }
  for (const auto& [name, value] : code)
    EXPECT_EQ(doc.count(name), 1u)
        << "idl/CONTRACT.md does not give `" << name << " = " << value << "`";
}

// --- Outside participants are named when unheard ------------------------------------------

/// Redirects this process's stderr (fd 2) into a file while it lives; Text() reads what was
/// written so far. The DDS nodes log there from their own threads.
class StderrTap {
 public:
  StderrTap() : path_(::testing::TempDir() + "sprr_contract_stderr_" + std::to_string(getpid())) {
    std::fflush(stderr);
    saved_ = dup(2);
    std::FILE* f = std::fopen(path_.c_str(), "w");
    dup2(fileno(f), 2);
    std::fclose(f);
  }
  ~StderrTap() {
    std::fflush(stderr);
    dup2(saved_, 2);
    close(saved_);
    std::fprintf(stderr, "%s", Text().c_str());  // the test's log keeps it
    std::remove(path_.c_str());
  }
  std::string Text() const {
    std::fflush(stderr);
    std::ifstream in(path_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  /// Waits up to `seconds` for a line containing every one of `parts`; returns it or "".
  std::string WaitForLine(const std::vector<std::string>& parts, double seconds) const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (true) {
      std::istringstream lines(Text());
      std::string line;
      while (std::getline(lines, line)) {
        bool all = true;
        for (const std::string& p : parts) all = all && line.find(p) != std::string::npos;
        if (all) return line;
      }
      if (std::chrono::steady_clock::now() > deadline) return "";
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

 private:
  std::string path_;
  int saved_ = -1;
};

constexpr int kTeam = 2;  // pursuer 0, the evader 1

ValidationLimits Limits() {
  ValidationLimits limits;
  limits.roles = {Role::kPursuer, Role::kEvader};
  return limits;
}

/// The team's receiver: a referee-like node reading states on loopback.
DdsOptions Receiver(int domain) {
  DdsOptions o;
  o.network.interface = "127.0.0.1";
  o.network.initial_peers = {"127.0.0.1"};
  o.domain_id = domain;
  o.participant_id = kRefereeParticipantId;
  o.name = "receiver";
  o.partition = "referee";
  o.subscribe_state = true;
  o.watch_multicast = true;
  return o;
}

/// An outside participant written from the contract: UDPv4 on loopback, the initial peers, its
/// own well-known port; `tweak` changes what the test breaks. Owns its entities.
class Outsider {
 public:
  Outsider(int domain, int participant_id, const std::string& name,
           const std::function<void(dds::DomainParticipantQos*)>& tweak_participant = {},
           dds::DomainParticipantListener* listener = nullptr) {
    dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
    qos.name(name);
    qos.wire_protocol().participant_id = participant_id;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.push_back("127.0.0.1");
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(udp);
    for (int p = 0; p < kPeerParticipantIds; ++p) {
      rtps::Locator_t peer;
      rtps::IPLocator::setIPv4(peer, "127.0.0.1");
      peer.port = static_cast<std::uint32_t>(MetatrafficUnicastPort(domain, p));
      qos.wire_protocol().builtin.initialPeersList.push_back(peer);
    }
    rtps::Locator_t own;
    rtps::IPLocator::setIPv4(own, "127.0.0.1");
    own.port = static_cast<std::uint32_t>(MetatrafficUnicastPort(domain, participant_id));
    qos.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(own);
    if (tweak_participant) tweak_participant(&qos);
    participant_ =
        dds::DomainParticipantFactory::get_instance()->create_participant(domain, qos, listener);
  }
  ~Outsider() {
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  bool ok() const { return participant_ != nullptr; }

  /// A state writer in `partition` with the contract's QoS, changed by `tweak`.
  bool MakeStateWriter(const std::string& partition,
                       const std::function<void(dds::DataWriterQos*)>& tweak = {}) {
    dds::TypeSupport type(new msgs::AgentStatePubSubType());
    type.register_type(participant_);
    dds::Topic* topic =
        participant_->create_topic("sprr/state", type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    dds::PublisherQos pub = dds::PUBLISHER_QOS_DEFAULT;
    pub.partition().push_back(partition.c_str());
    dds::Publisher* publisher = participant_->create_publisher(pub);
    dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 1;
    qos.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    qos.liveliness().lease_duration = eprosima::fastrtps::Duration_t(0.5);
    if (tweak) tweak(&qos);
    writer_ = topic == nullptr || publisher == nullptr ? nullptr
                                                       : publisher->create_datawriter(topic, qos);
    return writer_ != nullptr;
  }

  /// Writes the evader's (id 1) state at (5, 5, 1.5) m with quaternion q.
  void WriteState(const msgs::Quat& q) {
    msgs::AgentState s;
    s.id(1);
    s.role(1);
    s.seq(++seq_);
    s.stamp_ns(SystemNowNs());
    msgs::Vec3 p;
    p.x(5.0);
    p.y(5.0);
    p.z(1.5);
    s.p(p);
    s.q(q);
    s.health(1);
    writer_->write(&s);
  }

 private:
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  std::uint32_t seq_ = 0;
};

msgs::Quat Identity() {
  msgs::Quat q;
  q.w(1.0);
  return q;
}

TEST(UnheardOutsider, AStateWriterWithDefaultLivelinessIsNamedWithThePolicy) {
  constexpr int kDomain = 216;
  StderrTap tap;
  // GIVEN the team's receiver, and an outside evader whose state writer keeps the default
  // (AUTOMATIC, infinite) liveliness
  DdsNode receiver(Receiver(kDomain), Limits());
  Outsider outsider(kDomain, 5, "wrong-liveliness");
  ASSERT_TRUE(outsider.ok());
  ASSERT_TRUE(outsider.MakeStateWriter(
      "drone1", [](dds::DataWriterQos* q) { q->liveliness() = dds::LivelinessQosPolicy(); }));
  // THEN the receiver names the writer, its participant, the topic and the policy, once
  const std::string line =
      tap.WaitForLine({"receiver:", "'wrong-liveliness'", "sprr/state", "never heard",
                       "liveliness AUTOMATIC", "MANUAL_BY_TOPIC with a lease <= 0.5 s"},
                      10.0);
  EXPECT_FALSE(line.empty()) << tap.Text();
}

TEST(UnheardOutsider, AStateWriterWithALongerLeaseIsNamedAndNotHeard) {
  constexpr int kDomain = 203;
  StderrTap tap;
  // GIVEN the team's receiver, and an outside evader whose state writer is MANUAL_BY_TOPIC but
  // promises liveliness only every 2 s, four times the contract's lease (the receiver asks no
  // lease of its own, so Fast DDS matches it)
  std::atomic<int> taken{0};
  DdsHandlers handlers;
  handlers.on_state = [&taken](const StateMsg&, std::int64_t) { ++taken; };
  DdsNode receiver(Receiver(kDomain), Limits(), handlers);
  Outsider outsider(kDomain, 5, "long-lease");
  ASSERT_TRUE(outsider.ok());
  ASSERT_TRUE(outsider.MakeStateWriter("drone1", [](dds::DataWriterQos* q) {
    q->liveliness().lease_duration = eprosima::fastrtps::Duration_t(2.0);
  }));
  // THEN the receiver names the writer, its participant, the topic and the policy, once
  EXPECT_FALSE(
      tap.WaitForLine({"receiver:", "'long-lease'", "sprr/state", "never heard",
                       "MANUAL_BY_TOPIC with lease 2 s", "MANUAL_BY_TOPIC with a lease <= 0.5 s"},
                      10.0)
          .empty())
      << tap.Text();
  // AND each of its samples, valid as it is, is dropped as unauthorised, none taken
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (receiver.Rejected().count(Reject::kUnauthorised) < 5 &&
         std::chrono::steady_clock::now() < deadline) {
    outsider.WriteState(Identity());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_GE(receiver.Rejected().count(Reject::kUnauthorised), 5u);
  EXPECT_EQ(receiver.Rejected().total(), receiver.Rejected().count(Reject::kUnauthorised));
  EXPECT_EQ(taken.load(), 0);
  EXPECT_FALSE(
      tap.WaitForLine({"dropped state from drone 1: unauthorised", "offers liveliness"}, 1.0)
          .empty())
      << tap.Text();
}

TEST(UnheardOutsider, AZeroQuaternionNamesTheFieldAndTheSilencedWriterGetsALine) {
  constexpr int kDomain = 217;
  StderrTap tap;
  // GIVEN an outside evader that follows the contract but leaves q at the IDL's (0, 0, 0, 0)
  DdsNode receiver(Receiver(kDomain), Limits());
  Outsider outsider(kDomain, 5, "zero-quaternion");
  ASSERT_TRUE(outsider.ok());
  ASSERT_TRUE(outsider.MakeStateWriter("drone1"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (receiver.Rejected().count(Reject::kMalformed) <
             static_cast<std::uint64_t>(kSilencedAfterSamples) &&
         std::chrono::steady_clock::now() < deadline) {
    outsider.WriteState(msgs::Quat());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // THEN each drop names the field and says what is wrong with it
  EXPECT_FALSE(tap.WaitForLine({"dropped state from drone 1: malformed",
                                "q: (w 0, x 0, y 0, z 0) is not "
                                "a unit quaternion",
                                "identity is w 1"},
                               1.0)
                   .empty())
      << tap.Text();
  // AND once every one of its first samples was dropped, the writer itself is named
  EXPECT_FALSE(
      tap.WaitForLine({"every sample of writer", "of participant 'zero-quaternion'",
                       "on sprr/state", "has been dropped", "it is not heard", "malformed"},
                      2.0)
          .empty())
      << tap.Text();
  // AND with w = 1 it is heard from then on
  const std::uint64_t before = receiver.Rejected().total();
  for (int i = 0; i < 10; ++i) {
    outsider.WriteState(Identity());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(receiver.Rejected().total(), before);
}

/// Moves this test's process into a network namespace of its own with only loopback up (a
/// participant at Fast DDS's defaults would otherwise announce itself on every interface of
/// the machine). The namespace goes with the process. False where namespaces cannot be made.
bool OwnNetworkNamespace(bool with_outer_address) {
  if (unshare(CLONE_NEWNET) != 0) return false;
  if (std::system("ip link set lo up") != 0) return false;
  if (with_outer_address &&
      std::system("ip link add sprr0 type veth peer name sprr1 && "
                  "ip addr add 10.77.9.1/24 dev sprr0 && ip link set sprr0 up && "
                  "ip link set sprr1 up") != 0)
    return false;
  return true;
}

TEST(UnheardOutsider, AParticipantLeftAtMulticastDiscoveryIsNamedByTheReferee) {
  constexpr int kDomain = 218;
  ASSERT_TRUE(OwnNetworkNamespace(false)) << "needs root (unshare, ip)";
  StderrTap tap;
  // GIVEN the referee's node (it watches the multicast group), and a participant with Fast
  // DDS's defaults (multicast discovery, shared memory and UDPv4)
  DdsNode receiver(Receiver(kDomain), Limits());
  dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
  qos.name("all-defaults");
  dds::DomainParticipant* defaults =
      dds::DomainParticipantFactory::get_instance()->create_participant(kDomain, qos);
  ASSERT_NE(defaults, nullptr);
  // THEN the referee names it and says how the team discovers
  const std::string line = tap.WaitForLine(
      {"receiver: participant", "('all-defaults')", "announces itself by multicast on domain 218",
       "unicast only", "idl/CONTRACT.md"},
      10.0);
  dds::DomainParticipantFactory::get_instance()->delete_participant(defaults);
  EXPECT_FALSE(line.empty()) << tap.Text();
}

TEST(UnheardOutsider, AParticipantWithSharedMemoryAndPeersIsNamedAsUnanswerable) {
  constexpr int kDomain = 219;
  ASSERT_TRUE(OwnNetworkNamespace(true)) << "needs root (unshare, ip)";
  StderrTap tap;
  // GIVEN the team's receiver, and a participant that found the initial peers but kept Fast
  // DDS's builtin transports (shared memory, UDPv4 on the host's outer address)
  DdsNode receiver(Receiver(kDomain), Limits());
  Outsider outsider(kDomain, 5, "builtin-transports", [](dds::DomainParticipantQos* q) {
    q->transport().user_transports.clear();
    q->transport().use_builtin_transports = true;
    q->wire_protocol().builtin.metatrafficUnicastLocatorList.clear();
  });
  ASSERT_TRUE(outsider.ok());
  // THEN the receiver names it and what it announced
  const std::string line = tap.WaitForLine(
      {"receiver: participant", "('builtin-transports')", "cannot be answered", "UDPv4 only"},
      10.0);
  EXPECT_FALSE(line.empty()) << tap.Text();
  EXPECT_EQ(line.find("127.0.0.1:"), std::string::npos) << line;
}

// --- The RTPS parser of the watch --------------------------------------------------------

TEST(MulticastWatchParser, ReadsThePrefixAndNameAndNeverReadsPastTheEnd) {
  // GIVEN an SPDP announcement as Fast DDS sends it: header, INFO_TS, DATA(p) with the name
  std::vector<std::uint8_t> m = {'R', 'T', 'P', 'S', 2, 3, 1, 15};
  for (int i = 0; i < 12; ++i) m.push_back(static_cast<std::uint8_t>(0xa0 + i));
  m.insert(m.end(), {0x09, 0x01, 8, 0, 1, 2, 3, 4, 5, 6, 7, 8});  // INFO_TS, 8 bytes
  std::vector<std::uint8_t> data = {0,    0,   16,  0,            // extra flags, to inline QoS
                                    0,    1,   0,   0xc7, 0, 1, 0, 0xc2,  // reader, writer (SPDP)
                                    0,    0,   0,   0,    1, 0, 0, 0,     // sequence number
                                    0,    3,   0,   0,                    // PL_CDR_LE
                                    0x62, 0,   12,  0,    6, 0, 0, 0,    'r', 'o',
                                    'g',  'u', 'e', 0,    0, 0, 1, 0,    0,   0};  // PID_SENTINEL
  m.insert(m.end(), {0x15, 0x05, static_cast<std::uint8_t>(data.size()), 0});
  m.insert(m.end(), data.begin(), data.end());
  const auto a = ParseRtps(m.data(), m.size());
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->participant_announcement);
  EXPECT_EQ(a->guid_prefix, "a0.a1.a2.a3.a4.a5.a6.a7.a8.a9.aa.ab");
  EXPECT_EQ(a->name, "rogue");
  // AND cut anywhere, it never reads past the end (ASan would say) and never invents a name
  for (std::size_t n = 0; n < m.size(); ++n) {
    const auto cut = ParseRtps(m.data(), n);
    if (cut && !cut->name.empty()) {
      EXPECT_EQ(cut->name, "rogue");
    }
  }
  EXPECT_FALSE(ParseRtps(reinterpret_cast<const std::uint8_t*>("RTPX"), 4));
}

// --- How a drone leaves ------------------------------------------------------------------

/// What a raw participant hears of the others' ends, by participant name.
class DiscoveryLog : public dds::DomainParticipantListener {
 public:
  using Status = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  void on_participant_discovery(dds::DomainParticipant* /*participant*/,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex_);
    statuses_[info.info.m_participantName.to_string()].push_back(info.status);
  }
  std::vector<Status> Of(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = statuses_.find(name);
    return it == statuses_.end() ? std::vector<Status>{} : it->second;
  }
  /// Waits up to `seconds` for `name` to have at least `count` statuses.
  bool WaitFor(const std::string& name, std::size_t count, double seconds) const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (Of(name).size() < count) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<Status>> statuses_;
};

TEST(DroneEnd, ADroneThatEndsFallsSilentAndIsDroppedByTheLeaseNotRemoved) {
  constexpr int kDomain = 204;
  using Status = DiscoveryLog::Status;
  // GIVEN an observer at a tool's participant id, and drone 0 of a run without security,
  // waiting for a start that does not come
  DiscoveryLog log;
  Outsider observer(kDomain, kToolParticipantId, "observer", {}, &log);
  ASSERT_TRUE(observer.ok());
  const std::filesystem::path dir = testing::TempDir();
  const std::filesystem::path out = dir / "drone_end.log";
  const std::string scenario = (dir / "drone_end.yaml").string();
  std::ofstream(scenario) << "team: {pursuers: 1}\nworld: {map: {seed: 1}}\nsecurity: off\n";
  const pid_t drone =
      test::StartProcess({(test::BinDir() / "sprr_agent").string(), "--id", "0", "--role",
                          "pursuer", "--scenario", scenario, "--domain", std::to_string(kDomain)},
                         out);
  ASSERT_GT(drone, 0);
  const bool heard = log.WaitFor("drone 0", 1, 15.0);
  // WHEN it ends (Ctrl-C before the start leaves by the same way as a finished flight)
  kill(drone, SIGINT);
  const int code = test::WaitProcess(drone, std::chrono::seconds(10));
  ASSERT_TRUE(heard) << "drone 0 was never discovered";
  EXPECT_EQ(code, 0);
  // THEN it announced no end: the observer drops it when its lease runs out, no sooner
  const auto ended = std::chrono::steady_clock::now();
  const double lease_s = Scenario().network.participant_lease_s;
  ASSERT_TRUE(log.WaitFor("drone 0", 2, lease_s + 3.0));
  const double after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - ended).count();
  EXPECT_EQ(log.Of("drone 0"),
            (std::vector<Status>{Status::DISCOVERED_PARTICIPANT, Status::DROPPED_PARTICIPANT}));
  EXPECT_GT(after_s, 0.5 * lease_s);
}

}  // namespace
}  // namespace sprr::agents
