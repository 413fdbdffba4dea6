// DdsNode and DdsExchange over real Fast DDS: two or more participants in this process on
// loopback UDP. With initial peers the nodes discover each other by unicast only (they do not
// join the multicast group), so these tests show that the peers list suffices. Each test uses
// its own domain in 210..219 so that tests run in parallel do not hear each other.

#include "sprr/agents/net/dds.h"

#include <arpa/inet.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sched.h>
#include <sprr_msgsPubSubTypes.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/net/convert.h"
#include "support/threads.h"

namespace sprr::agents {
namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

constexpr auto kDeadline = std::chrono::seconds(5);
constexpr auto kRetryPeriod = std::chrono::milliseconds(20);
constexpr int kNumTestDrones = 4;  // pursuers 0..2, the evader 3

NetworkConfig LoopbackUdp() {
  NetworkConfig net;
  net.transport = NetworkConfig::Transport::kUdp;
  net.interface = "127.0.0.1";
  net.initial_peers = {"127.0.0.1"};
  return net;
}

// A node named as a member ("drone2", "referee") writes in that member's partition.
DdsOptions Options(int domain, const std::string& name) {
  DdsOptions o;
  o.network = LoopbackUdp();
  o.domain_id = domain;
  o.name = name;
  o.partition = name;
  return o;
}

Role RoleOf(int id) { return id == kNumTestDrones - 1 ? Role::kEvader : Role::kPursuer; }

ValidationLimits Limits(int self_id) {
  ValidationLimits limits;
  limits.self_id = self_id;
  for (int id = 0; id < kNumTestDrones; ++id) limits.roles.push_back(RoleOf(id));
  return limits;
}

StateMsg GoodState(int id, std::uint32_t seq) {
  StateMsg m;
  m.id = id;
  m.role = RoleOf(id);
  m.seq = seq;
  m.stamp_ns = SystemNowNs();
  m.p = Eigen::Vector3d(3.0 + id, 4.5, 1.25);
  m.v = Eigen::Vector3d(0.5, -0.25, 0.125);
  m.a = Eigen::Vector3d(0.1, 0.2, -0.3);
  m.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  m.health = Health::kFlying;
  return m;
}

/// Calls step every kRetryPeriod until done() holds or kDeadline passes; returns done().
bool RetryUntil(const std::function<bool()>& done, const std::function<void()>& step = {}) {
  const auto deadline = std::chrono::steady_clock::now() + kDeadline;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return done();
    if (step) step();
    std::this_thread::sleep_for(kRetryPeriod);
  }
  return true;
}

/// What a node's handlers received, thread-safe.
struct Received {
  std::mutex mutex;
  std::vector<StateMsg> states;
  std::vector<std::int64_t> state_received_ns;
  std::vector<RegionMsg> regions;
  std::vector<MissionMsg> missions;

  DdsHandlers Handlers() {
    DdsHandlers h;
    h.on_state = [this](const StateMsg& m, std::int64_t received_ns) {
      std::lock_guard<std::mutex> lock(mutex);
      states.push_back(m);
      state_received_ns.push_back(received_ns);
    };
    h.on_region = [this](const RegionMsg& m, std::int64_t) {
      std::lock_guard<std::mutex> lock(mutex);
      regions.push_back(m);
    };
    h.on_mission = [this](const MissionMsg& m, std::int64_t) {
      std::lock_guard<std::mutex> lock(mutex);
      missions.push_back(m);
    };
    return h;
  }
  std::size_t NumStates() {
    std::lock_guard<std::mutex> lock(mutex);
    return states.size();
  }
  bool HasStateFrom(int id) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const StateMsg& s : states) {
      if (s.id == id) return true;
    }
    return false;
  }
  std::size_t NumRegions() {
    std::lock_guard<std::mutex> lock(mutex);
    return regions.size();
  }
  std::size_t NumMissions() {
    std::lock_guard<std::mutex> lock(mutex);
    return missions.size();
  }
};

TEST(DdsNode, PublishedStateArrivesIntact) {
  // GIVEN a drone publishing its state and a referee subscribing, on loopback UDP
  constexpr int kDomain = 210;
  DdsOptions pub = Options(kDomain, "drone0");
  pub.publish_state = true;
  DdsNode drone(pub, Limits(0));
  DdsOptions sub = Options(kDomain, "referee");
  sub.subscribe_state = true;
  Received got;
  DdsNode referee(sub, Limits(-1), got.Handlers());
  ASSERT_TRUE(RetryUntil([&] { return referee.MatchedPeers() == 1; }));

  // WHEN the drone publishes (again until one arrives: the path is best effort)
  std::map<std::uint32_t, StateMsg> sent;
  std::uint32_t seq = 0;
  const bool arrived = RetryUntil([&] { return got.NumStates() > 0; },
                                  [&] {
                                    const StateMsg m = GoodState(0, ++seq);
                                    sent[m.seq] = m;
                                    EXPECT_TRUE(drone.Publish(m));
                                  });

  // THEN the referee receives it with every field unchanged, stamped on arrival
  ASSERT_TRUE(arrived);
  std::lock_guard<std::mutex> lock(got.mutex);
  const StateMsg& r = got.states.front();
  ASSERT_EQ(sent.count(r.seq), 1u);
  const StateMsg& s = sent[r.seq];
  EXPECT_EQ(r.id, s.id);
  EXPECT_EQ(r.role, s.role);
  EXPECT_EQ(r.stamp_ns, s.stamp_ns);
  EXPECT_EQ(r.p, s.p);
  EXPECT_EQ(r.v, s.v);
  EXPECT_EQ(r.a, s.a);
  EXPECT_EQ(r.q.coeffs(), s.q.coeffs());
  EXPECT_EQ(r.health, s.health);
  EXPECT_GE(got.state_received_ns.front(), s.stamp_ns);
  EXPECT_EQ(referee.Rejected().total(), 0u);
}

TEST(DdsNode, MaximalRegionArrivesOverUdp) {
  // GIVEN a region of kMaxRegionHalfspaces (384) halfspaces, about 18 KB on the wire
  constexpr int kDomain = 211;
  DdsOptions pub = Options(kDomain, "drone2");
  pub.publish_region = true;
  DdsNode drone(pub, Limits(2));
  DdsOptions sub = Options(kDomain, "referee");
  sub.subscribe_region = true;
  Received got;
  DdsNode referee(sub, Limits(-1), got.Handlers());

  RegionMsg region;
  region.id = 2;
  region.role = RoleOf(2);
  region.status = planner::SprrStatus::kObstacleBudget;
  region.goal = Eigen::Vector3d(10.0, 10.0, 2.0);
  for (int i = 0; i < kMaxRegionHalfspaces; ++i) {
    Halfspace h;
    const double angle = 0.01 * i;
    h.normal = Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.0);
    h.offset = 5.0 + 0.001 * i;
    h.label = {static_cast<FaceKind>(i % 4), i};
    region.halfspaces.push_back(h);
  }

  // WHEN it is published (again until one arrives)
  const bool arrived = RetryUntil([&] { return got.NumRegions() > 0; },
                                  [&] {
                                    ++region.seq;
                                    region.stamp_ns = SystemNowNs();
                                    EXPECT_TRUE(drone.Publish(region));
                                  });

  // THEN it arrives whole, every label intact
  ASSERT_TRUE(arrived);
  std::lock_guard<std::mutex> lock(got.mutex);
  const RegionMsg& r = got.regions.front();
  ASSERT_EQ(r.halfspaces.size(), static_cast<std::size_t>(kMaxRegionHalfspaces));
  for (int i = 0; i < kMaxRegionHalfspaces; ++i) {
    EXPECT_EQ(r.halfspaces[static_cast<std::size_t>(i)].label, region.halfspaces[i].label);
    EXPECT_EQ(r.halfspaces[static_cast<std::size_t>(i)].normal, region.halfspaces[i].normal);
  }
  EXPECT_EQ(r.status, planner::SprrStatus::kObstacleBudget);
  EXPECT_EQ(referee.Rejected().total(), 0u);
}

TEST(DdsNode, LateJoinerReceivesMissionStatus) {
  // GIVEN a referee that published the mission status before any reader existed
  constexpr int kDomain = 212;
  DdsOptions pub = Options(kDomain, "referee");
  pub.publish_mission = true;
  DdsNode referee(pub, Limits(-1));
  MissionMsg status;
  status.seq = 7;
  status.stamp_ns = SystemNowNs();
  status.phase = MissionPhase::kRunning;
  status.epoch_ns = status.stamp_ns - 1000000000;
  status.t_s = 1.0;
  status.captured_by = -1;
  status.reason = "late joiner test";
  ASSERT_TRUE(referee.Publish(status));

  // WHEN a drone joins afterwards
  DdsOptions sub = Options(kDomain, "drone1");
  sub.subscribe_mission = true;
  Received got;
  DdsNode drone(sub, Limits(1), got.Handlers());

  // THEN it receives that status without a new publication (transient local, reliable)
  ASSERT_TRUE(RetryUntil([&] { return got.NumMissions() > 0; }));
  std::lock_guard<std::mutex> lock(got.mutex);
  EXPECT_EQ(got.missions.front().seq, 7u);
  EXPECT_EQ(got.missions.front().phase, MissionPhase::kRunning);
  EXPECT_EQ(got.missions.front().epoch_ns, status.epoch_ns);
  EXPECT_EQ(got.missions.front().reason, "late joiner test");
}

/// A participant that writes raw generated samples, as a rogue process would.
class RogueWriter {
 public:
  /// partition: its publisher's (empty = the default partition).
  RogueWriter(int domain, const NetworkConfig& net, const std::string& partition) {
    dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
    qos.name("rogue");
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.push_back(net.interface);
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(udp);
    for (int pid = 0; pid < 8; ++pid) {
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, net.initial_peers.front());
      locator.port = static_cast<std::uint32_t>(7400 + 250 * domain + 10 + 2 * pid);
      qos.wire_protocol().builtin.initialPeersList.push_back(locator);
    }
    participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(
        static_cast<dds::DomainId_t>(domain), qos);
    if (participant_ == nullptr) throw std::runtime_error("rogue: no participant");
    dds::TypeSupport state_type(new msgs::AgentStatePubSubType());
    dds::TypeSupport region_type(new msgs::RegionPubSubType());
    state_type.register_type(participant_);
    region_type.register_type(participant_);
    dds::Topic* state = participant_->create_topic("sprr/state", state_type.get_type_name(),
                                                   dds::TOPIC_QOS_DEFAULT);
    dds::Topic* region = participant_->create_topic("sprr/region", region_type.get_type_name(),
                                                    dds::TOPIC_QOS_DEFAULT);
    dds::PublisherQos pqos = dds::PUBLISHER_QOS_DEFAULT;
    if (!partition.empty()) pqos.partition().push_back(partition.c_str());
    dds::Publisher* publisher = participant_->create_publisher(pqos);
    dds::DataWriterQos wqos = dds::DATAWRITER_QOS_DEFAULT;
    wqos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    wqos.history().depth = 1;
    wqos.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    wqos.liveliness().lease_duration =
        eprosima::fastrtps::Duration_t(static_cast<long double>(net.liveliness_lease_s));
    state_ = publisher->create_datawriter(state, wqos);
    dds::DataWriterQos rqos = dds::DATAWRITER_QOS_DEFAULT;
    rqos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    rqos.history().depth = 1;
    region_ = publisher->create_datawriter(region, rqos);
    if (state_ == nullptr || region_ == nullptr) throw std::runtime_error("rogue: no writer");
  }
  ~RogueWriter() {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  void Write(msgs::AgentState m) { state_->write(&m); }
  void Write(msgs::Region m) { region_->write(&m); }

 private:
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* state_ = nullptr;
  dds::DataWriter* region_ = nullptr;
};

TEST(DdsNode, RogueSamplesAreCountedByReasonAndGoodOnesStillFlow) {
  // GIVEN drone 1 subscribing state and region, and a rogue writer on the same domain, in
  // drone 2's partition
  constexpr int kDomain = 213;
  DdsOptions sub = Options(kDomain, "drone1");
  sub.subscribe_state = true;
  sub.subscribe_region = true;
  Received got;
  DdsNode drone(sub, Limits(1), got.Handlers());
  RogueWriter rogue(kDomain, sub.network, "drone2");
  ASSERT_TRUE(RetryUntil([&] { return drone.MatchedPeers() == 1; }));

  std::uint32_t seq = 100;
  const auto rejects_until_counted = [&](Reject reason, const std::function<void()>& write) {
    return RetryUntil([&] { return drone.Rejected().count(reason) > 0; }, write);
  };
  const auto bad_state = [&](const std::function<void(msgs::AgentState*)>& spoil) {
    return [&, spoil] {
      msgs::AgentState idl;
      ToIdl(GoodState(2, ++seq), &idl);
      spoil(&idl);
      rogue.Write(idl);
    };
  };

  // WHEN the rogue sends a role of 7, a region of 1000 halfspaces, the receiver's own id (not
  // its partition's), id 99 and a NaN position
  // THEN each is dropped and counted under its own reason
  EXPECT_TRUE(rejects_until_counted(Reject::kUnknownRole,
                                    bad_state([](msgs::AgentState* m) { m->role(7); })));
  EXPECT_TRUE(rejects_until_counted(Reject::kOversized, [&] {
    RegionMsg region;
    region.id = 2;
    region.seq = ++seq;
    region.stamp_ns = SystemNowNs();
    region.halfspaces.resize(1000);
    msgs::Region idl;
    ToIdl(region, &idl);
    rogue.Write(idl);
  }));
  EXPECT_TRUE(rejects_until_counted(Reject::kUnauthorised,
                                    bad_state([](msgs::AgentState* m) { m->id(1); })));
  EXPECT_TRUE(
      rejects_until_counted(Reject::kBadId, bad_state([](msgs::AgentState* m) { m->id(99); })));
  EXPECT_TRUE(rejects_until_counted(Reject::kNonFinite, bad_state([](msgs::AgentState* m) {
                                      m->p().y(std::numeric_limits<double>::quiet_NaN());
                                    })));
  EXPECT_EQ(got.NumStates() + got.NumRegions(), 0u);

  // WHEN it then sends a good state
  // THEN that one is delivered
  EXPECT_TRUE(RetryUntil([&] { return got.HasStateFrom(2); },
                         [&] {
                           msgs::AgentState idl;
                           ToIdl(GoodState(2, ++seq), &idl);
                           rogue.Write(idl);
                         }));

  // WHEN it replays an older sequence number from the same writer
  // THEN it is dropped as stale
  EXPECT_TRUE(rejects_until_counted(Reject::kStaleStamp, [&] {
    msgs::AgentState idl;
    ToIdl(GoodState(2, 1), &idl);
    rogue.Write(idl);
  }));

  // AND no sample was counted under any other reason
  const RejectCounters r = drone.Rejected();
  EXPECT_EQ(r.total(), r.count(Reject::kUnknownRole) + r.count(Reject::kOversized) +
                           r.count(Reject::kUnauthorised) + r.count(Reject::kBadId) +
                           r.count(Reject::kNonFinite) + r.count(Reject::kStaleStamp));
}

TEST(DdsExchange, ReturnsPeersAndMissionButNeverItsOwnState) {
  // GIVEN two drones' exchanges and a referee on one domain, with participant ids set as the
  // processes set them (unicast discovery to well-known ports)
  constexpr int kDomain = 214;
  DdsOptions options0 = Options(kDomain, "drone0");
  options0.participant_id = 0;
  DdsOptions options1 = Options(kDomain, "drone1");
  options1.participant_id = 1;
  DdsExchange drone0(options0, Limits(0));
  DdsExchange drone1(options1, Limits(1));
  DdsOptions ref = Options(kDomain, "referee");
  ref.participant_id = kMaxDrones;
  ref.publish_mission = true;
  DdsNode referee(ref, Limits(-1));

  // WHEN both publish their states and the referee its status
  std::uint32_t seq = 0;
  std::vector<StateMsg> peers0;
  std::vector<StateMsg> peers1;
  const bool heard = RetryUntil(
      [&] {
        drone0.PeerStates(&peers0);
        drone1.PeerStates(&peers1);
        return peers0.size() == 1 && peers1.size() == 1 && drone0.Mission() && drone1.Mission();
      },
      [&] {
        ++seq;
        drone0.Publish(GoodState(0, seq));
        drone1.Publish(GoodState(1, seq));
        MissionMsg status;
        status.seq = seq;
        status.stamp_ns = SystemNowNs();
        referee.Publish(status);
      });

  // THEN each sees the other and the mission, never itself, and nothing was counted as spoofed
  ASSERT_TRUE(heard);
  EXPECT_EQ(peers0.front().id, 1);
  EXPECT_EQ(peers1.front().id, 0);
  EXPECT_EQ(drone0.Rejected().total(), 0u);
  EXPECT_EQ(drone1.Rejected().total(), 0u);
  EXPECT_EQ(drone0.node().MatchedPeers(), 1);
  // AND each says when its status arrived: after it was stamped, not after now
  std::int64_t received_ns = -1;
  const std::optional<MissionMsg> status = drone0.MissionReceived(&received_ns);
  ASSERT_TRUE(status);
  EXPECT_GE(received_ns, status->stamp_ns);
  EXPECT_LE(received_ns, SystemNowNs());
}

// The seqs of the states *got holds from drone `id`.
std::set<std::uint32_t> SeqsFrom(Received* got, int id) {
  std::lock_guard<std::mutex> lock(got->mutex);
  std::set<std::uint32_t> seqs;
  for (const StateMsg& m : got->states)
    if (m.id == id) seqs.insert(m.seq);
  return seqs;
}

// A referee's node that records the states it hears.
DdsOptions StateListener(int domain) {
  DdsOptions o = Options(domain, "referee");
  o.subscribe_state = true;
  return o;
}

TEST(DdsExchange, SendsWhatItWasHandedBeforeItGoes) {
  // GIVEN a drone's exchange that a referee hears
  constexpr int kDomain = 227;
  Received got;
  DdsNode referee(StateListener(kDomain), Limits(-1), got.Handlers());
  std::mutex mutex;  // before the drone: its destructor still reports the goodbye's send
  std::map<std::uint32_t, std::int64_t> sent_after_stamp_ns;  // what the send thread reported
  auto drone = std::make_unique<DdsExchange>(Options(kDomain, "drone0"), Limits(0));
  ASSERT_TRUE(drone->OnStateSent([&](const StateMsg& m, std::int64_t sent_ns) {
    std::lock_guard<std::mutex> lock(mutex);
    sent_after_stamp_ns[m.seq] = sent_ns - m.stamp_ns;
  }));
  std::uint32_t seq = 0;
  ASSERT_TRUE(RetryUntil([&] { return got.NumStates() > 0; },
                         [&] { drone->Publish(GoodState(0, ++seq)); }));
  // WHEN it publishes its goodbye and is destroyed at once, as a drone's process ends
  StateMsg goodbye = GoodState(0, 1000);
  goodbye.health = Health::kDone;
  drone->Publish(goodbye);
  drone.reset();
  // THEN the goodbye went out all the same: its send thread sent what it had before it went
  EXPECT_TRUE(RetryUntil([&] { return SeqsFrom(&got, 0).count(1000) == 1; }));
  // AND it said when it sent each state the referee heard, the goodbye too, never before the
  // state was stamped
  std::lock_guard<std::mutex> lock(mutex);
  for (const std::uint32_t s : SeqsFrom(&got, 0)) EXPECT_EQ(sent_after_stamp_ns.count(s), 1u) << s;
  ASSERT_EQ(sent_after_stamp_ns.count(1000), 1u);
  for (const auto& [s, after_ns] : sent_after_stamp_ns) EXPECT_GE(after_ns, 0) << s;
}

TEST(DdsExchange, PublishLeavesTheSendToItsThreadAndCountsTheSamplesThatGaveWay) {
  // GIVEN a drone's exchange, every thread of it on the CPU of a caller that can run real time
  constexpr int kDomain = 228;
  Received got;
  DdsNode referee(StateListener(kDomain), Limits(-1), got.Handlers());
  std::string error;
  bool heard = false, realtime = false;
  std::uint64_t before = 0, after_burst = 0, after_burst_states = 0, after_all = 0;
  std::thread caller([&] {
    if (!PinToCpu(AllowedCpus().back(), &error)) return;  // first: the exchange's threads too
    DdsExchange drone(Options(kDomain, "drone0"), Limits(0));
    std::uint32_t seq = 0;
    heard = RetryUntil([&] { return got.NumStates() > 0; },
                       [&] { drone.Publish(GoodState(0, ++seq)); });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // its send thread idle
    before = drone.SupersededSends();
    realtime = heard && SetRealtimePriority(10, &error);
    if (!realtime) return;
    // WHEN the caller publishes ten states back to back under SCHED_FIFO, so that the normally
    // scheduled send thread cannot run on the CPU until it is done
    for (std::uint32_t i = 0; i < 10; ++i) drone.Publish(GoodState(0, 1000 + i));
    after_burst = drone.SupersededSends();
    after_burst_states = drone.SupersededStates();
    SetRealtimePriority(0, &error);
    RetryUntil([&] { return SeqsFrom(&got, 0).count(1009) == 1; });
    after_all = drone.SupersededSends();
  });
  caller.join();
  ASSERT_TRUE(heard);
  if (!realtime) GTEST_SKIP() << "this process may not use SCHED_FIFO (" << error << ")";
  // THEN every Publish returned with nothing sent (a send on the caller's thread would have
  // left nothing waiting), and the queue kept the newest four: the six before them gave way
  // and were counted
  EXPECT_EQ(before, 0u);
  EXPECT_EQ(after_burst, 6u);
  EXPECT_EQ(after_burst_states, 6u);
  EXPECT_EQ(after_all, 6u);
  // AND once the caller let go the send thread sent those four, never the six
  const std::set<std::uint32_t> seqs = SeqsFrom(&got, 0);
  EXPECT_EQ(seqs.count(1009), 1u);
  for (std::uint32_t s = 1000; s < 1006; ++s) EXPECT_EQ(seqs.count(s), 0u) << s;
}

TEST(DdsExchange, RunsItsSendThreadAtThePriorityAsked) {
  // GIVEN a drone's exchange
  DdsExchange drone(Options(229, "drone0"), Limits(0));
  const auto send_policy = [] { return test::ThreadPolicy(kSendThreadName); };

  // THEN its send thread is a thread of its own, normally scheduled
  EXPECT_EQ(send_policy(), SCHED_OTHER);
  // WHEN asked for SCHED_FIFO 5 THEN it runs so, or says why not; and back on 0
  std::string error;
  if (!drone.SetSendPriority(5, &error)) {
    EXPECT_FALSE(error.empty());
    GTEST_SKIP() << "this process may not use SCHED_FIFO (" << error << ")";
  }
  EXPECT_EQ(send_policy(), SCHED_FIFO);
  EXPECT_TRUE(drone.SetSendPriority(0, &error)) << error;
  EXPECT_EQ(send_policy(), SCHED_OTHER);
}

/// A plain UDP socket that joins `group` on loopback at `port`, as a state reader's multicast
/// channel does (Fast DDS binds it with SO_REUSEADDR too, so both get every datagram).
class GroupListener {
 public:
  GroupListener(const std::string& group, int port) : fd_(socket(AF_INET, SOCK_DGRAM, 0)) {
    const int on = 1;
    setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on));
    sockaddr_in any{};
    any.sin_family = AF_INET;
    any.sin_port = htons(static_cast<std::uint16_t>(port));
    ip_mreq join{};
    inet_pton(AF_INET, group.c_str(), &join.imr_multiaddr);
    inet_pton(AF_INET, "127.0.0.1", &join.imr_interface);
    ok_ = fd_ >= 0 && bind(fd_, reinterpret_cast<sockaddr*>(&any), sizeof(any)) == 0 &&
          setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &join, sizeof(join)) == 0;
  }
  ~GroupListener() {
    if (fd_ >= 0) close(fd_);
  }
  GroupListener(const GroupListener&) = delete;
  GroupListener& operator=(const GroupListener&) = delete;
  bool ok() const { return ok_; }
  /// RTPS messages waiting on the socket (read without blocking).
  int TakeRtpsMessages() {
    int n = 0;
    char buffer[65536];
    for (ssize_t got; (got = recv(fd_, buffer, sizeof(buffer), MSG_DONTWAIT)) > 0;)
      n += got >= 4 && std::memcmp(buffer, "RTPS", 4) == 0;
    return n;
  }

 private:
  int fd_;
  bool ok_ = false;
};

TEST(DdsExchange, WithStateMulticastAStateGoesToTheGroupOnceAndReachesEveryPeer) {
  // GIVEN three drones whose state readers also listen on a multicast group
  // (network.state_multicast), and a socket of the test's own in that group
  constexpr int kDomain = 226;
  const std::string group = "239.255.0.77";
  GroupListener listener(group, UserMulticastPort(kDomain));
  ASSERT_TRUE(listener.ok()) << std::strerror(errno);
  std::vector<std::unique_ptr<DdsExchange>> drones;
  for (int id = 0; id < 3; ++id) {
    DdsOptions o = Options(kDomain, "drone" + std::to_string(id));
    o.participant_id = id;
    o.network.state_multicast = group;
    drones.push_back(std::make_unique<DdsExchange>(o, Limits(id)));
  }
  ASSERT_TRUE(RetryUntil([&] { return drones[0]->node().MatchedPeers() == 2; }));
  listener.TakeRtpsMessages();

  // WHEN only drone 0 publishes (again until both peers have it: the path is best effort)
  std::uint32_t seq = 0;
  std::vector<StateMsg> peers1, peers2;
  int sent = 0, on_group = 0;
  const bool heard = RetryUntil(
      [&] {
        drones[1]->PeerStates(&peers1);
        drones[2]->PeerStates(&peers2);
        return peers1.size() == 1 && peers2.size() == 1;
      },
      [&] {
        ++sent;
        drones[0]->Publish(GoodState(0, ++seq));
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        on_group += listener.TakeRtpsMessages();
      });

  // THEN both peers have drone 0's state, and its samples went out on the group, at most one
  // datagram a sample for both readers (without the key, nothing reaches the group)
  ASSERT_TRUE(heard);
  EXPECT_EQ(peers1.front().id, 0);
  EXPECT_EQ(peers2.front().id, 0);
  EXPECT_GE(on_group, 1);
  EXPECT_LE(on_group, sent);
  EXPECT_EQ(drones[1]->Rejected().total(), 0u);
  EXPECT_EQ(drones[2]->Rejected().total(), 0u);
}

/// Whether two drones' exchanges at participant ids a and b, built for teams of team_a and team_b
/// drones, hear each other's states within the deadline.
bool HearEachOther(int domain, int a, int team_a, int b, int team_b) {
  DdsOptions options_a = Options(domain, "drone0");
  options_a.participant_id = a;
  options_a.team_size = team_a;
  DdsOptions options_b = Options(domain, "drone1");
  options_b.participant_id = b;
  options_b.team_size = team_b;
  DdsExchange drone_a(options_a, Limits(0));
  DdsExchange drone_b(options_b, Limits(1));
  std::uint32_t seq = 0;
  std::vector<StateMsg> peers_a;
  std::vector<StateMsg> peers_b;
  return RetryUntil(
      [&] {
        drone_a.PeerStates(&peers_a);
        drone_b.PeerStates(&peers_b);
        return peers_a.size() == 1 && peers_b.size() == 1;
      },
      [&] {
        ++seq;
        drone_a.Publish(GoodState(0, seq));
        drone_b.Publish(GoodState(1, seq));
      });
}

TEST(DdsExchange, AnnouncesToItsTeamsParticipantIdsOnlyAndAnswersWhoeverItHears) {
  // GIVEN the nodes of a 2-drone team, which announce themselves to the referee's id 0, the
  // drones' ids 1..2 and the tools' ids only (not to every id a run could have)
  // WHEN two of them sit at ids outside those (20 and 21) THEN neither ever hears the other:
  // the announcements really are bounded by the team
  EXPECT_FALSE(HearEachOther(224, 20, 2, 21, 2));
  // WHEN one sits at id 1, inside the team's ids, and the other at id 20 announces to every id
  // (an outside program that follows the contract) THEN they hear each other: a participant
  // is answered once heard, wherever it sits
  EXPECT_TRUE(HearEachOther(225, 1, 2, 20, kMaxDrones));
}

TEST(DdsNode, InvalidConstructionThrowsNamingTheProblem) {
  // GIVEN a domain id outside 0..232 THEN construction throws naming it
  try {
    DdsNode node(Options(233, "x"), Limits(0));
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("domain id 233"), std::string::npos) << e.what();
  }
  // GIVEN a participant id already taken in this process THEN the second node is refused,
  // and the first one still works
  constexpr int kDomain = 215;
  DdsOptions options = Options(kDomain, "dup");
  options.participant_id = 5;
  options.publish_state = true;
  DdsNode first(options, Limits(0));
  try {
    DdsNode second(options, Limits(0));
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("participant id 5 is already used"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(first.Publish(GoodState(0, 1)));
  // GIVEN an initial peer that is not an address THEN construction throws naming it
  options.participant_id = -1;
  options.network.initial_peers = {"not-an-address"};
  EXPECT_THROW(DdsNode bad(options, Limits(0)), std::runtime_error);
}

}  // namespace
}  // namespace sprr::agents
