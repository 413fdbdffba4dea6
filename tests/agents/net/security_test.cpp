// Who may speak for whom, over real Fast DDS on loopback: the receivers' partition check (with
// and without DDS Security) and DDS Security itself with a PKI made by
// deploy/security/make-pki.sh (PKI-DH, Access-Permissions, AES-GCM-GMAC). Each test uses its own
// domain in 200..209 and its own PKI folder.

#include "sprr/agents/net/security.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/net/dds.h"
#include "support/repo.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

constexpr int kNumTestDrones = 4;  // pursuers 0..2, the evader 3

/// A fresh PKI for drones 0..3 and the referee in the test's own folder; extra shell arguments
/// for make-pki.sh's other modes run after it (e.g. "--member drone9 --expired").
fs::path MakePki(const std::string& name, const std::vector<std::string>& extra = {}) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("sprr_pki_" + name);
  fs::remove_all(dir);
  const std::string script = (test::RepoRoot() / "deploy/security/make-pki.sh").string();
  std::string cmd = script + " --out " + dir.string() + " --drones " +
                    std::to_string(kNumTestDrones) + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) return {};
  for (const std::string& e : extra) {
    cmd = script + " --out " + dir.string() + " " + e + " > /dev/null";
    if (std::system(cmd.c_str()) != 0) return {};
  }
  return dir;
}

ValidationLimits Limits(int self_id) {
  ValidationLimits limits;
  limits.self_id = self_id;
  for (int id = 0; id < kNumTestDrones; ++id)
    limits.roles.push_back(id == kNumTestDrones - 1 ? Role::kEvader : Role::kPursuer);
  return limits;
}

/// A node on loopback that writes in `partition` and, with a PKI, authenticates as `member`.
DdsOptions Node(int domain, const std::string& partition, const fs::path& pki = {},
                const std::string& member = "") {
  DdsOptions o;
  o.network.transport = NetworkConfig::Transport::kUdp;
  o.network.interface = "127.0.0.1";
  o.network.initial_peers = {"127.0.0.1"};
  o.domain_id = domain;
  o.name = partition + (member.empty() || member == partition ? "" : " as " + member);
  o.partition = partition;
  o.pki_dir = pki.string();
  o.member = member;
  return o;
}

StateMsg State(int id, std::uint32_t seq) {
  StateMsg m;
  m.id = id;
  m.role = id == kNumTestDrones - 1 ? Role::kEvader : Role::kPursuer;
  m.seq = seq;
  m.stamp_ns = SystemNowNs();
  m.p = Eigen::Vector3d(3.0 + id, 4.5, 1.25);
  m.health = Health::kFlying;
  return m;
}

MissionMsg Status(std::uint32_t seq, MissionPhase phase) {
  MissionMsg m;
  m.seq = seq;
  m.stamp_ns = SystemNowNs();
  m.phase = phase;
  m.epoch_ns = phase == MissionPhase::kWaiting ? 0 : m.stamp_ns - 1000000000;
  m.t_s = phase == MissionPhase::kWaiting ? 0.0 : 1.0;
  m.captured_by = -1;
  return m;
}

/// The ids of the states a node took, and the phases of its mission statuses; thread-safe.
struct Heard {
  std::mutex mutex;
  std::vector<int> ids;
  std::vector<MissionPhase> phases;
  DdsHandlers Handlers() {
    DdsHandlers h;
    h.on_state = [this](const StateMsg& m, std::int64_t) {
      std::lock_guard<std::mutex> lock(mutex);
      ids.push_back(m.id);
    };
    h.on_mission = [this](const MissionMsg& m, std::int64_t) {
      std::lock_guard<std::mutex> lock(mutex);
      phases.push_back(m.phase);
    };
    return h;
  }
  bool HasId(int id) {
    std::lock_guard<std::mutex> lock(mutex);
    return std::find(ids.begin(), ids.end(), id) != ids.end();
  }
  bool HasPhase(MissionPhase phase) {
    std::lock_guard<std::mutex> lock(mutex);
    return std::find(phases.begin(), phases.end(), phase) != phases.end();
  }
};

/// Calls step every 20 ms until done() holds or `seconds` pass; returns done().
bool Within(double seconds, const std::function<bool()>& done, const std::function<void()>& step) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return done();
    step();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

std::string InputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PartitionCheck, WithoutSecurityAWriterSpeaksOnlyForItsPartition) {
  // GIVEN drone 0 listening, and writers in drone 2's partition, in no partition, and in
  // drone 3's partition claiming the mission status
  constexpr int kDomain = 200;
  DdsOptions sub = Node(kDomain, "drone0");
  sub.subscribe_state = sub.subscribe_mission = true;
  Heard heard;
  DdsNode drone0(sub, Limits(0), heard.Handlers());
  DdsOptions two = Node(kDomain, "drone2");
  two.publish_state = true;
  DdsNode drone2(two, Limits(2));
  DdsOptions none = Node(kDomain, "");
  none.publish_state = true;
  DdsNode nobody(none, Limits(-1));
  DdsOptions three = Node(kDomain, "drone3");
  three.publish_mission = true;
  DdsNode fake_referee(three, Limits(3));

  // WHEN drone 2's writer sends drone 2's and drone 1's states, the partition-less one drone
  // 1's, and drone 3 an abort
  std::uint32_t seq = 0;
  const bool counted = Within(
      5.0, [&] { return heard.HasId(2) && drone0.Rejected().count(Reject::kUnauthorised) >= 3; },
      [&] {
        ++seq;
        drone2.Publish(State(2, 2 * seq));
        drone2.Publish(State(1, 2 * seq + 1));
        nobody.Publish(State(1, seq));
        fake_referee.Publish(Status(seq, MissionPhase::kAborted));
      });

  // THEN drone 2's own state is taken, and everything else is refused as unauthorised
  EXPECT_TRUE(counted) << drone0.Rejected().count(Reject::kUnauthorised);
  EXPECT_FALSE(heard.HasId(1));
  EXPECT_FALSE(heard.HasPhase(MissionPhase::kAborted));
  const RejectCounters r = drone0.Rejected();
  EXPECT_EQ(r.total(), r.count(Reject::kUnauthorised));
}

TEST(Credentials, EachWayTheyCanBeWrongIsOneLineNamingTheFile) {
  // GIVEN the run's PKI with an expired drone 9, and a foreign PKI
  const fs::path pki = MakePki("credentials", {"--member drone9 --expired"});
  const fs::path foreign = MakePki("credentials_foreign");
  ASSERT_FALSE(pki.empty());
  ASSERT_FALSE(foreign.empty());
  // THEN the run's own members pass
  EXPECT_NO_THROW(CheckCredentials(SecurityFilesFor(pki.string(), "drone2"), "drone2"));
  EXPECT_NO_THROW(CheckCredentials(SecurityFilesFor(pki.string(), "referee"), "referee"));
  // AND an expired certificate says so and when
  const std::string expired =
      InputErrorOf([&] { CheckCredentials(SecurityFilesFor(pki.string(), "drone9"), "drone9"); });
  EXPECT_NE(expired.find("drone9/cert.pem expired on Jan  1 00:00:00 2021"), std::string::npos)
      << expired;
  // AND a certificate of another CA names the run's identity CA
  SecurityFiles mixed = SecurityFilesFor(pki.string(), "drone2");
  const SecurityFiles stranger = SecurityFilesFor(foreign.string(), "drone2");
  mixed.certificate = stranger.certificate;
  mixed.private_key = stranger.private_key;
  const std::string foreign_ca = InputErrorOf([&] { CheckCredentials(mixed, "drone2"); });
  EXPECT_NE(
      foreign_ca.find("was not issued by the identity CA " + (pki / "identity_ca.pem").string()),
      std::string::npos)
      << foreign_ca;
  // AND drone 2's certificate used as drone 3 names both
  SecurityFiles borrowed = SecurityFilesFor(pki.string(), "drone3");
  const SecurityFiles two = SecurityFilesFor(pki.string(), "drone2");
  borrowed.certificate = two.certificate;
  const std::string wrong = InputErrorOf([&] { CheckCredentials(borrowed, "drone3"); });
  EXPECT_NE(wrong.find("belongs to drone2, not to drone3"), std::string::npos) << wrong;
  // AND a key that is not the certificate's, and a missing file, are named
  borrowed.certificate = SecurityFilesFor(pki.string(), "drone3").certificate;
  borrowed.private_key = two.private_key;
  EXPECT_NE(InputErrorOf([&] { CheckCredentials(borrowed, "drone3"); }).find("is not the key of"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([&] {
              CheckCredentials(SecurityFilesFor(pki.string(), "drone7"), "drone7");
            }).find("drone7/cert.pem is missing"),
            std::string::npos);
}

TEST(DdsSecurity, MembersTalkAndNobodyElseIsHeard) {
  // GIVEN a secured referee and drone 0 of one PKI, an unsecured participant, and drone 1 of a
  // foreign PKI, all on one domain
  constexpr int kDomain = 201;
  const fs::path pki = MakePki("members");
  const fs::path foreign = MakePki("members_foreign");
  ASSERT_FALSE(pki.empty());
  ASSERT_FALSE(foreign.empty());
  DdsOptions ref = Node(kDomain, "referee", pki);
  ref.publish_mission = true;
  ref.subscribe_state = true;
  Heard referee_heard;
  DdsNode referee(ref, Limits(-1), referee_heard.Handlers());
  DdsOptions zero = Node(kDomain, "drone0", pki);
  zero.publish_state = zero.subscribe_state = zero.subscribe_mission = true;
  Heard drone0_heard;
  DdsNode drone0(zero, Limits(0), drone0_heard.Handlers());
  DdsOptions open = Node(kDomain, "drone2");
  open.publish_state = open.publish_mission = true;
  DdsNode outsider(open, Limits(2));
  DdsOptions alien = Node(kDomain, "drone1", foreign);
  alien.publish_state = true;
  DdsNode stranger(alien, Limits(1));

  // WHEN everybody publishes for 3 s after the members have heard each other
  std::uint32_t seq = 0;
  const auto publish = [&] {
    ++seq;
    drone0.Publish(State(0, seq));
    referee.Publish(Status(seq, MissionPhase::kWaiting));
    outsider.Publish(State(2, seq));
    outsider.Publish(Status(seq, MissionPhase::kAborted));
    stranger.Publish(State(1, seq));
  };
  ASSERT_TRUE(Within(
      10.0, [&] { return referee_heard.HasId(0) && drone0_heard.HasPhase(MissionPhase::kWaiting); },
      publish));
  Within(
      3.0, [] { return false; }, publish);

  // THEN the members heard each other only: no outsider's sample reached them, not even to be
  // refused (they never matched)
  EXPECT_FALSE(referee_heard.HasId(1));
  EXPECT_FALSE(referee_heard.HasId(2));
  EXPECT_FALSE(drone0_heard.HasId(1));
  EXPECT_FALSE(drone0_heard.HasId(2));
  EXPECT_FALSE(drone0_heard.HasPhase(MissionPhase::kAborted));
  EXPECT_EQ(referee.Rejected().total(), 0u);
  EXPECT_EQ(drone0.Rejected().total(), 0u);
  EXPECT_EQ(drone0.MatchedPeers(), 0);  // the referee writes no state; nobody else matched
}

TEST(DdsSecurity, AMemberMaySpeakOnlyAsItself) {
  // GIVEN a secured drone 0 listening, and drone 2's keys in an impostor's hands
  constexpr int kDomain = 202;
  const fs::path pki = MakePki("insider");
  ASSERT_FALSE(pki.empty());
  DdsOptions zero = Node(kDomain, "drone0", pki);
  zero.subscribe_state = zero.subscribe_mission = true;
  Heard heard;
  DdsNode drone0(zero, Limits(0), heard.Handlers());

  // WHEN it tries to write in drone 3's partition, or the mission status
  DdsOptions as3 = Node(kDomain, "drone3", pki, "drone2");
  as3.publish_state = true;
  const std::string as3_error = InputErrorOf([&] { DdsNode n(as3, Limits(2)); });
  DdsOptions mission = Node(kDomain, "referee", pki, "drone2");
  mission.publish_mission = true;
  const std::string mission_error = InputErrorOf([&] { DdsNode n(mission, Limits(2)); });
  // THEN its own access control refuses the writers, naming the permissions
  EXPECT_NE(as3_error.find("permissions of drone2"), std::string::npos) << as3_error;
  EXPECT_NE(as3_error.find("sprr/state in partition 'drone3'"), std::string::npos) << as3_error;
  EXPECT_NE(mission_error.find("sprr/mission in partition 'referee'"), std::string::npos)
      << mission_error;

  // WHEN it writes in its own partition but claims drone 3
  DdsOptions own = Node(kDomain, "drone2", pki);
  own.publish_state = true;
  DdsNode drone2(own, Limits(2));
  std::uint32_t seq = 0;
  const bool refused = Within(
      10.0, [&] { return drone0.Rejected().count(Reject::kUnauthorised) > 0; },
      [&] {
        ++seq;
        drone2.Publish(State(3, 2 * seq));
        drone2.Publish(State(2, 2 * seq + 1));
      });
  // THEN drone 0 refuses the claim and takes drone 2's own states
  EXPECT_TRUE(refused);
  EXPECT_FALSE(heard.HasId(3));
  EXPECT_TRUE(heard.HasId(2));
}

}  // namespace
}  // namespace sprr::agents
