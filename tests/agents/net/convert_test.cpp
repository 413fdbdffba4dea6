// Round trips between the plain messages and the generated IDL types, and every structural
// reject of FromIdl (agents/convert.h).

#include "sprr/agents/net/convert.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace sprr::agents {
namespace {

constexpr std::uint32_t kSeed = 20240505;
constexpr int kRoundTrips = 20;

class ConvertTest : public ::testing::Test {
 protected:
  std::mt19937 rng_{kSeed};

  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  int UniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  Eigen::Vector3d Vec(double lo, double hi) {
    return Eigen::Vector3d(Uniform(lo, hi), Uniform(lo, hi), Uniform(lo, hi));
  }

  StateMsg RandomState(int k) {
    StateMsg m;
    m.id = UniformInt(0, kMaxDrones - 1);
    m.role = k % 2 == 0 ? Role::kPursuer : Role::kEvader;
    m.seq = static_cast<std::uint32_t>(UniformInt(0, 1 << 30));
    m.stamp_ns = 1700000000000000000 + UniformInt(0, 1 << 30);
    m.p = Vec(0.0, 25.0);
    m.v = Vec(-1.0, 1.0);
    m.a = Vec(-2.0, 2.0);
    // Deliberately not unit length: the quaternion travels as it is.
    m.q = Eigen::Quaterniond(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
    m.health = static_cast<Health>(k % kNumHealth);
    // Whom it has heard: bits anywhere in the 64, the top one too.
    m.heard = (static_cast<std::uint64_t>(UniformInt(0, 1 << 30)) << 34) ^
              static_cast<std::uint64_t>(UniformInt(0, 1 << 30)) ^ (std::uint64_t{1} << 63);
    return m;
  }

  RegionMsg RandomRegion(int k, int num_halfspaces) {
    RegionMsg m;
    m.id = UniformInt(0, kMaxDrones - 1);
    m.role = k % 2 == 0 ? Role::kEvader : Role::kPursuer;
    m.seq = static_cast<std::uint32_t>(UniformInt(0, 1 << 30));
    m.stamp_ns = 1700000000000000000 + UniformInt(0, 1 << 30);
    m.status = static_cast<planner::SprrStatus>(k % 8);
    for (int i = 0; i < num_halfspaces; ++i) {
      Halfspace h;
      h.normal = Vec(-1.0, 1.0).normalized();
      h.offset = Uniform(-30.0, 30.0);
      h.label.kind = static_cast<FaceKind>(i % 4);
      h.label.id = UniformInt(0, 1000);
      m.halfspaces.push_back(h);
    }
    m.volume_m3 = Uniform(0.0, 100.0);
    m.has_shared_face = k % 3 != 0;
    m.shared_face_area_m2 = Uniform(0.0, 10.0);
    m.shared_face_centroid = Vec(0.0, 25.0);
    m.evader_volume_m3 = Uniform(0.0, 100.0);
    m.goal = Vec(0.0, 25.0);
    return m;
  }

  TrajectoryMsg RandomTrajectory(int pieces) {
    TrajectoryMsg m;
    m.id = UniformInt(0, kMaxDrones - 1);
    m.seq = static_cast<std::uint32_t>(UniformInt(0, 1 << 30));
    m.stamp_ns = 1700000000000000000 + UniformInt(0, 1 << 30);
    for (int i = 0; i < pieces; ++i) {
      planner::Trajectory::Coeffs c;
      for (int r = 0; r < 3; ++r) {
        for (int col = 0; col < planner::Trajectory::kNumCoeffs; ++col) c(r, col) = Uniform(-3, 3);
      }
      EXPECT_TRUE(m.trajectory.AddPiece(Uniform(0.1, 2.0), c));
    }
    return m;
  }

  MissionMsg RandomMission(int k) {
    MissionMsg m;
    m.seq = static_cast<std::uint32_t>(UniformInt(0, 1 << 30));
    m.stamp_ns = 1700000000000000000 + UniformInt(0, 1 << 30);
    m.phase = static_cast<MissionPhase>(k % kNumMissionPhases);
    m.epoch_ns = 1700000000000000000 - UniformInt(0, 1 << 30);
    m.t_s = Uniform(0.0, 120.0);
    m.capture_distance_m = Uniform(0.0, 30.0);
    m.evader_volume_m3 = Uniform(0.0, 100.0);
    m.captured_by = UniformInt(-1, kMaxDrones - 1);
    m.rejected_messages = static_cast<std::uint32_t>(UniformInt(0, 1000));
    m.reason = "reason " + std::to_string(k);
    return m;
  }
};

void ExpectSame(const StateMsg& a, const StateMsg& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.role, b.role);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.stamp_ns, b.stamp_ns);
  EXPECT_EQ(a.p, b.p);
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.a, b.a);
  EXPECT_EQ(a.q.coeffs(), b.q.coeffs());
  EXPECT_EQ(a.health, b.health);
  EXPECT_EQ(a.heard, b.heard);
}

TEST_F(ConvertTest, StateRoundTripsExactlyForEveryHealthAndRole) {
  // GIVEN random states covering every health value, both roles and non-unit quaternions
  for (int k = 0; k < kRoundTrips; ++k) {
    const StateMsg sent = RandomState(k);
    // WHEN converted to IDL and back
    msgs::AgentState idl;
    ToIdl(sent, &idl);
    StateMsg received;
    ASSERT_EQ(FromIdl(idl, &received), Reject::kNone);
    // THEN every field is bit-identical (the quaternion is not normalised on the way)
    ExpectSame(sent, received);
  }
}

TEST_F(ConvertTest, RegionRoundTripsHalfspacesWithLabels) {
  // GIVEN regions with every status, every face kind, and up to the bound of halfspaces
  for (int k = 0; k < kRoundTrips; ++k) {
    const int n = k == 0 ? kMaxRegionHalfspaces : UniformInt(0, 40);
    const RegionMsg sent = RandomRegion(k, n);
    // WHEN converted to IDL and back
    msgs::Region idl;
    ToIdl(sent, &idl);
    RegionMsg received;
    ASSERT_EQ(FromIdl(idl, &received), Reject::kNone);
    // THEN the region and every halfspace with its label are unchanged
    EXPECT_EQ(received.id, sent.id);
    EXPECT_EQ(received.role, sent.role);
    EXPECT_EQ(received.seq, sent.seq);
    EXPECT_EQ(received.stamp_ns, sent.stamp_ns);
    EXPECT_EQ(received.status, sent.status);
    ASSERT_EQ(received.halfspaces.size(), sent.halfspaces.size());
    for (std::size_t i = 0; i < sent.halfspaces.size(); ++i) {
      EXPECT_EQ(received.halfspaces[i].normal, sent.halfspaces[i].normal);
      EXPECT_EQ(received.halfspaces[i].offset, sent.halfspaces[i].offset);
      EXPECT_EQ(received.halfspaces[i].label, sent.halfspaces[i].label);
    }
    EXPECT_EQ(received.volume_m3, sent.volume_m3);
    EXPECT_EQ(received.has_shared_face, sent.has_shared_face);
    EXPECT_EQ(received.shared_face_area_m2, sent.shared_face_area_m2);
    EXPECT_EQ(received.shared_face_centroid, sent.shared_face_centroid);
    EXPECT_EQ(received.evader_volume_m3, sent.evader_volume_m3);
    EXPECT_EQ(received.goal, sent.goal);
  }
}

TEST_F(ConvertTest, TrajectoryRoundTripEvaluatesIdentically) {
  // GIVEN a trajectory of several random quintic pieces
  const TrajectoryMsg sent = RandomTrajectory(5);
  // WHEN converted to IDL and back
  msgs::Trajectory idl;
  ToIdl(sent, &idl);
  EXPECT_EQ(idl.coeffs().size(), 18u * 5u);
  TrajectoryMsg received;
  ASSERT_EQ(FromIdl(idl, &received), Reject::kNone);
  // THEN it has the same pieces and evaluates to the same state everywhere
  EXPECT_EQ(received.id, sent.id);
  EXPECT_EQ(received.seq, sent.seq);
  EXPECT_EQ(received.stamp_ns, sent.stamp_ns);
  ASSERT_EQ(received.trajectory.num_pieces(), 5);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(received.trajectory.PieceDuration(i), sent.trajectory.PieceDuration(i));
    EXPECT_EQ(received.trajectory.PieceCoeffs(i), sent.trajectory.PieceCoeffs(i));
  }
  constexpr int kSamples = 50;
  for (int k = 0; k <= kSamples; ++k) {
    const double t_s = sent.trajectory.Duration() * k / kSamples;
    const planner::TrajectoryState a = sent.trajectory.Evaluate(t_s);
    const planner::TrajectoryState b = received.trajectory.Evaluate(t_s);
    EXPECT_EQ(a.p, b.p);
    EXPECT_EQ(a.v, b.v);
    EXPECT_EQ(a.a, b.a);
    EXPECT_EQ(a.j, b.j);
  }
}

TEST_F(ConvertTest, EmptyTrajectoryRoundTrips) {
  // GIVEN a trajectory without pieces (structurally fine; the Validator judges it)
  TrajectoryMsg sent;
  sent.id = 3;
  msgs::Trajectory idl;
  ToIdl(sent, &idl);
  TrajectoryMsg received = RandomTrajectory(2);
  // WHEN converted back over a message that held pieces
  // THEN it is accepted and empty
  ASSERT_EQ(FromIdl(idl, &received), Reject::kNone);
  EXPECT_TRUE(received.trajectory.empty());
}

TEST_F(ConvertTest, MissionRoundTripsForEveryPhase) {
  // GIVEN mission statuses of every phase, one with a reason of exactly the bound
  for (int k = 0; k < kRoundTrips; ++k) {
    MissionMsg sent = RandomMission(k);
    if (k == 0) sent.reason = std::string(kMaxReasonLength, 'r');
    // WHEN converted to IDL and back
    msgs::MissionStatus idl;
    ToIdl(sent, &idl);
    MissionMsg received;
    ASSERT_EQ(FromIdl(idl, &received), Reject::kNone);
    // THEN every field is unchanged
    EXPECT_EQ(received.seq, sent.seq);
    EXPECT_EQ(received.stamp_ns, sent.stamp_ns);
    EXPECT_EQ(received.phase, sent.phase);
    EXPECT_EQ(received.epoch_ns, sent.epoch_ns);
    EXPECT_EQ(received.t_s, sent.t_s);
    EXPECT_EQ(received.capture_distance_m, sent.capture_distance_m);
    EXPECT_EQ(received.evader_volume_m3, sent.evader_volume_m3);
    EXPECT_EQ(received.captured_by, sent.captured_by);
    EXPECT_EQ(received.rejected_messages, sent.rejected_messages);
    EXPECT_EQ(received.reason, sent.reason);
  }
}

TEST_F(ConvertTest, StateStructuralRejects) {
  // GIVEN a valid state on the wire
  msgs::AgentState idl;
  ToIdl(RandomState(0), &idl);
  StateMsg out;
  // WHEN one field is out of its range THEN FromIdl names the reason
  msgs::AgentState bad = idl;
  bad.role(7);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
  bad = idl;
  bad.health(9);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
  bad = idl;
  bad.id(-1);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
  bad = idl;
  bad.id(kMaxDrones);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
  bad = idl;
  bad.id(kMaxDrones - 1);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kNone);
}

TEST_F(ConvertTest, RegionStructuralRejects) {
  // GIVEN a valid region on the wire
  msgs::Region idl;
  ToIdl(RandomRegion(0, 10), &idl);
  RegionMsg out;
  // WHEN the halfspaces exceed the bound by one THEN it is oversized
  msgs::Region bad;
  ToIdl(RandomRegion(0, kMaxRegionHalfspaces + 1), &bad);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kOversized);
  // WHEN a role, status or face kind octet is unknown THEN it is an unknown role
  bad = idl;
  bad.role(7);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
  bad = idl;
  bad.status(8);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
  bad = idl;
  bad.halfspaces()[3].face_kind(4);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
  // WHEN the id is out of range THEN it is a bad id
  bad = idl;
  bad.id(kMaxDrones);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
  bad = idl;
  bad.id(-1);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
}

TEST_F(ConvertTest, TrajectoryStructuralRejects) {
  // GIVEN a valid trajectory of 3 pieces on the wire
  msgs::Trajectory idl;
  ToIdl(RandomTrajectory(3), &idl);
  TrajectoryMsg out;
  // WHEN it has 17 pieces THEN it is oversized
  msgs::Trajectory bad = idl;
  bad.durations_s().assign(kMaxTrajectoryPieces + 1, 0.5);
  bad.coeffs().assign(18u * (kMaxTrajectoryPieces + 1), 0.0);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kOversized);
  // WHEN the coefficient count is not 18 per piece THEN it is malformed
  bad = idl;
  bad.coeffs().pop_back();
  EXPECT_EQ(FromIdl(bad, &out), Reject::kMalformed);
  // WHEN a piece has a zero, negative or non-finite duration or a NaN coefficient THEN it is
  // malformed
  for (double duration : {0.0, -1.0, std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::quiet_NaN()}) {
    bad = idl;
    bad.durations_s()[1] = duration;
    EXPECT_EQ(FromIdl(bad, &out), Reject::kMalformed) << duration;
  }
  bad = idl;
  bad.coeffs()[20] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(FromIdl(bad, &out), Reject::kMalformed);
  // WHEN the id is out of range THEN it is a bad id
  bad = idl;
  bad.id(-1);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
  bad = idl;
  bad.id(kMaxDrones);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kBadId);
}

TEST_F(ConvertTest, MissionStructuralRejects) {
  // GIVEN a valid mission status on the wire
  msgs::MissionStatus idl;
  ToIdl(RandomMission(1), &idl);
  MissionMsg out;
  // WHEN the reason is one byte over the bound THEN it is oversized
  msgs::MissionStatus bad = idl;
  bad.reason(std::string(kMaxReasonLength + 1, 'x'));
  EXPECT_EQ(FromIdl(bad, &out), Reject::kOversized);
  // WHEN the phase octet is unknown THEN it is an unknown role
  bad = idl;
  bad.phase(9);
  EXPECT_EQ(FromIdl(bad, &out), Reject::kUnknownRole);
}

TEST(SystemNowNs, IsTheSystemClockInNanoseconds) {
  // GIVEN the system clock read around a call
  const auto before = std::chrono::system_clock::now().time_since_epoch();
  const std::int64_t now_ns = SystemNowNs();
  const auto after = std::chrono::system_clock::now().time_since_epoch();
  // THEN the stamp lies between, in nanoseconds since the epoch
  EXPECT_GE(now_ns, std::chrono::duration_cast<std::chrono::nanoseconds>(before).count());
  EXPECT_LE(now_ns, std::chrono::duration_cast<std::chrono::nanoseconds>(after).count());
}

TEST(MessageNames, AreShortSnakeCaseWords) {
  // GIVEN every reject, health and phase THEN each has its log / CSV / summary.json name
  EXPECT_STREQ(ToString(Reject::kNone), "none");
  EXPECT_STREQ(ToString(Reject::kNonFinite), "nan");
  EXPECT_STREQ(ToString(Reject::kOutsideWorld), "outside_q");
  EXPECT_STREQ(ToString(Reject::kSpeed), "speed");
  EXPECT_STREQ(ToString(Reject::kOversized), "oversized");
  EXPECT_STREQ(ToString(Reject::kFutureStamp), "future_stamp");
  EXPECT_STREQ(ToString(Reject::kStaleStamp), "stale_stamp");
  EXPECT_STREQ(ToString(Reject::kUnknownRole), "unknown_role");
  EXPECT_STREQ(ToString(Reject::kBadId), "bad_id");
  EXPECT_STREQ(ToString(Reject::kSpoofedId), "spoofed_id");
  EXPECT_STREQ(ToString(Reject::kRoleMismatch), "role_mismatch");
  EXPECT_STREQ(ToString(Reject::kMalformed), "malformed");
  const char* health[] = {"starting", "ready", "flying", "braking", "holding", "fault", "done"};
  for (int h = 0; h < kNumHealth; ++h) EXPECT_STREQ(ToString(static_cast<Health>(h)), health[h]);
  const char* phase[] = {"waiting", "running", "captured", "timeout", "aborted"};
  for (int p = 0; p < kNumMissionPhases; ++p) {
    EXPECT_STREQ(ToString(static_cast<MissionPhase>(p)), phase[p]);
  }
}

}  // namespace
}  // namespace sprr::agents
