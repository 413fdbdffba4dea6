#include "sprr/agents/core/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace sprr::agents {
namespace {

using planner::SprrStatus;
using planner::Trajectory;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
/// The receiver's clock in every test: some instant in 2001, in ns since the Unix epoch.
constexpr std::int64_t kNow_ns = 1'000'000'000'000'000'000;
constexpr std::int64_t kMs_ns = 1'000'000;
constexpr std::int64_t kS_ns = 1'000'000'000;
constexpr int kSelfId = 1;
constexpr int kEvaderId = 4;
constexpr int kPursuerId = 2;

/// Four pursuers (ids 0..3) and an evader (id 4); the receiver is pursuer 1.
ValidationLimits Limits() {
  ValidationLimits limits;
  limits.roles = {Role::kPursuer, Role::kPursuer, Role::kPursuer, Role::kPursuer, Role::kEvader};
  limits.self_id = kSelfId;
  return limits;
}

StateMsg ValidState() {
  StateMsg m;
  m.id = kPursuerId;
  m.role = Role::kPursuer;
  m.seq = 17;
  m.stamp_ns = kNow_ns - 10 * kMs_ns;
  m.p = Eigen::Vector3d(5.0, 5.0, 2.0);
  m.v = Eigen::Vector3d(1.0, 0.5, 0.0);
  m.a = Eigen::Vector3d(0.0, 0.0, 1.0);
  m.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  m.health = Health::kFlying;
  return m;
}

RegionMsg ValidRegion() {
  RegionMsg m;
  m.id = kPursuerId;
  m.role = Role::kPursuer;
  m.stamp_ns = kNow_ns - 30 * kMs_ns;
  m.status = SprrStatus::kOk;
  const Box cell{Eigen::Vector3d(2.0, 2.0, 0.5), Eigen::Vector3d(8.0, 9.0, 4.0)};
  for (const Halfspace& h : cell.Halfspaces(FaceKind::kSensing)) m.halfspaces.push_back(h);
  Halfspace peer;
  peer.normal = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
  peer.offset = 9.0;
  peer.label = {FaceKind::kPeer, kEvaderId};
  m.halfspaces.push_back(peer);
  m.volume_m3 = 120.0;
  m.has_shared_face = true;
  m.shared_face_area_m2 = 6.5;
  m.shared_face_centroid = Eigen::Vector3d(6.0, 6.7, 2.0);
  m.evader_volume_m3 = 80.0;
  m.goal = Eigen::Vector3d(6.0, 6.5, 2.0);
  return m;
}

/// x(s) = x0 + d (3 (s/T)^2 - 2 (s/T)^3): at rest at both ends, peak speed 1.5 d / T at s = T/2.
Trajectory RestToRest(const Eigen::Vector3d& start, double dx_m, double duration_s) {
  Trajectory::Coeffs c = Trajectory::Coeffs::Zero();
  c.col(0) = start;
  c(0, 2) = 3.0 * dx_m / (duration_s * duration_s);
  c(0, 3) = -2.0 * dx_m / (duration_s * duration_s * duration_s);
  Trajectory traj;
  EXPECT_TRUE(traj.AddPiece(duration_s, c));
  return traj;
}

/// A straight line at constant velocity v over duration_s.
Trajectory Line(const Eigen::Vector3d& start, const Eigen::Vector3d& v, double duration_s) {
  Trajectory::Coeffs c = Trajectory::Coeffs::Zero();
  c.col(0) = start;
  c.col(1) = v;
  Trajectory traj;
  EXPECT_TRUE(traj.AddPiece(duration_s, c));
  return traj;
}

TrajectoryMsg ValidTrajectory() {
  TrajectoryMsg m;
  m.id = kPursuerId;
  m.seq = 3;
  m.stamp_ns = kNow_ns - 200 * kMs_ns;  // t = 0 lies slightly in the past
  m.trajectory = RestToRest(Eigen::Vector3d(5.0, 5.0, 2.0), 4.0, 2.0);
  return m;
}

MissionMsg ValidMission() {
  MissionMsg m;
  m.seq = 40;
  m.stamp_ns = kNow_ns - 5 * kMs_ns;
  m.phase = MissionPhase::kRunning;
  m.epoch_ns = kNow_ns - 12 * kS_ns;
  m.t_s = 12.0;
  m.capture_distance_m = 3.2;
  m.evader_volume_m3 = 45.0;
  m.captured_by = -1;
  return m;
}

/// Applies a change to a valid sample and checks it.
template <typename Msg>
Reject CheckChanged(const Validator& validator, Msg m, const std::function<void(Msg&)>& change) {
  change(m);
  return validator.Check(m, kNow_ns);
}

TEST(ValidatorTest, ValidSampleOfEveryTypeIsAccepted) {
  // GIVEN a pursuer's validator and plausible samples of every type from a peer
  const Validator validator(Limits());
  RegionMsg evader_region = ValidRegion();
  evader_region.id = kEvaderId;
  evader_region.role = Role::kEvader;
  evader_region.has_shared_face = false;
  evader_region.shared_face_centroid = Eigen::Vector3d::Zero();
  // WHEN each is checked THEN it may be used
  EXPECT_EQ(validator.Check(ValidState(), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(ValidRegion(), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(evader_region, kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(ValidTrajectory(), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(ValidMission(), kNow_ns), Reject::kNone);
  MissionMsg waiting = ValidMission();
  waiting.phase = MissionPhase::kWaiting;
  waiting.epoch_ns = 0;
  EXPECT_EQ(validator.Check(waiting, kNow_ns), Reject::kNone);
  MissionMsg captured = ValidMission();
  captured.phase = MissionPhase::kCaptured;
  captured.captured_by = 3;
  captured.reason = "pursuer 3 within r_c";
  EXPECT_EQ(validator.Check(captured, kNow_ns), Reject::kNone);
}

TEST(ValidatorTest, RefereeAcceptsEveryScenarioId) {
  // GIVEN the referee's validator (no own id)
  ValidationLimits limits = Limits();
  limits.self_id = -1;
  const Validator validator(limits);
  // WHEN every drone of the scenario sends its state THEN none is refused
  for (int id = 0; id < static_cast<int>(limits.roles.size()); ++id) {
    StateMsg m = ValidState();
    m.id = id;
    m.role = limits.roles[static_cast<std::size_t>(id)];
    EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNone) << "id " << id;
  }
}

TEST(ValidatorTest, IdsOutsideTheScenarioOrClaimingTheReceiverAreRejected) {
  // GIVEN a scenario of five drones seen by drone 1
  const Validator validator(Limits());
  for (const int id : {-1, 5, kMaxDrones - 1, kMaxDrones, 1000}) {
    // WHEN a sample carries an id that is not in the scenario THEN it is a bad id
    EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(), [&](StateMsg& m) { m.id = id; }),
              Reject::kBadId)
        << id;
    EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(), [&](RegionMsg& m) { m.id = id; }),
              Reject::kBadId)
        << id;
    EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                          [&](TrajectoryMsg& m) { m.id = id; }),
              Reject::kBadId)
        << id;
  }
  // WHEN a sample claims the receiver's own id THEN it is spoofed
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(), [](StateMsg& m) { m.id = kSelfId; }),
            Reject::kSpoofedId);
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(), [](RegionMsg& m) { m.id = kSelfId; }),
            Reject::kSpoofedId);
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) { m.id = kSelfId; }),
            Reject::kSpoofedId);
}

TEST(ValidatorTest, RoleContradictingTheScenarioIsRejected) {
  // GIVEN drone 2 is a pursuer and drone 4 the evader
  const Validator validator(Limits());
  // WHEN either claims the other role THEN it is a role mismatch
  EXPECT_EQ(
      CheckChanged<StateMsg>(validator, ValidState(), [](StateMsg& m) { m.role = Role::kEvader; }),
      Reject::kRoleMismatch);
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) { m.role = Role::kEvader; }),
            Reject::kRoleMismatch);
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [](StateMsg& m) {
                                     m.id = kEvaderId;
                                     m.role = Role::kPursuer;
                                   }),
            Reject::kRoleMismatch);
}

TEST(ValidatorTest, EnumValuesOutOfRangeAreUnknown) {
  // GIVEN samples whose enum fields hold values no sender can mean
  const Validator validator(Limits());
  // WHEN they are checked THEN they are unknown roles (or enum values)
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [](StateMsg& m) { m.role = static_cast<Role>(7); }),
            Reject::kUnknownRole);
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [](StateMsg& m) { m.health = static_cast<Health>(kNumHealth); }),
            Reject::kUnknownRole);
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) { m.role = static_cast<Role>(2); }),
            Reject::kUnknownRole);
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) { m.status = static_cast<SprrStatus>(200); }),
            Reject::kUnknownRole);
  EXPECT_EQ(CheckChanged<RegionMsg>(
                validator, ValidRegion(),
                [](RegionMsg& m) { m.halfspaces[3].label.kind = static_cast<FaceKind>(9); }),
            Reject::kUnknownRole);
  EXPECT_EQ(CheckChanged<MissionMsg>(
                validator, ValidMission(),
                [](MissionMsg& m) { m.phase = static_cast<MissionPhase>(kNumMissionPhases); }),
            Reject::kUnknownRole);
}

TEST(ValidatorTest, NonFiniteNumberAnywhereIsRejected) {
  // GIVEN a validator
  const Validator validator(Limits());
  // WHEN any number of a state is NaN or infinite THEN the state is rejected as non-finite
  const std::vector<std::function<void(StateMsg&)>> state_changes = {
      [](StateMsg& m) { m.p.x() = kNaN; }, [](StateMsg& m) { m.p.z() = -kInf; },
      [](StateMsg& m) { m.v.y() = kNaN; }, [](StateMsg& m) { m.a.z() = kInf; },
      [](StateMsg& m) { m.q.w() = kNaN; }, [](StateMsg& m) { m.q.x() = kInf; },
  };
  for (std::size_t i = 0; i < state_changes.size(); ++i) {
    EXPECT_EQ(CheckChanged(validator, ValidState(), state_changes[i]), Reject::kNonFinite)
        << "state change " << i;
  }
  // AND the same for every number of a region
  const std::vector<std::function<void(RegionMsg&)>> region_changes = {
      [](RegionMsg& m) { m.halfspaces[0].normal.y() = kNaN; },
      [](RegionMsg& m) { m.halfspaces[6].offset = kInf; },
      [](RegionMsg& m) { m.volume_m3 = kNaN; },
      [](RegionMsg& m) { m.shared_face_area_m2 = kInf; },
      [](RegionMsg& m) { m.shared_face_centroid.x() = kNaN; },
      [](RegionMsg& m) {
        m.has_shared_face = false;
        m.shared_face_centroid.z() = kNaN;
      },
      [](RegionMsg& m) { m.evader_volume_m3 = -kInf; },
      [](RegionMsg& m) { m.goal.y() = kNaN; },
  };
  for (std::size_t i = 0; i < region_changes.size(); ++i) {
    EXPECT_EQ(CheckChanged(validator, ValidRegion(), region_changes[i]), Reject::kNonFinite)
        << "region change " << i;
  }
  // AND for a mission status
  const std::vector<std::function<void(MissionMsg&)>> mission_changes = {
      [](MissionMsg& m) { m.t_s = kNaN; },
      [](MissionMsg& m) { m.capture_distance_m = kInf; },
      [](MissionMsg& m) { m.evader_volume_m3 = kNaN; },
  };
  for (std::size_t i = 0; i < mission_changes.size(); ++i) {
    EXPECT_EQ(CheckChanged(validator, ValidMission(), mission_changes[i]), Reject::kNonFinite)
        << "mission change " << i;
  }
}

TEST(ValidatorTest, TrajectoryThatOverflowsWhenEvaluatedIsNonFinite) {
  // GIVEN a trajectory of finite coefficients that a rogue stretched over 1e20 s, so that its
  // end position overflows to infinity
  const Validator validator(Limits());
  Trajectory::Coeffs c = Trajectory::Coeffs::Zero();
  c.col(0) = Eigen::Vector3d(5.0, 5.0, 2.0);
  c(0, 5) = 1e300;
  TrajectoryMsg m = ValidTrajectory();
  m.trajectory.Clear();
  ASSERT_TRUE(m.trajectory.AddPiece(1e20, c));
  // WHEN it is checked THEN it is rejected as non-finite, not merely outside Q
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNonFinite);
}

TEST(ValidatorTest, StructurallyWrongSamplesAreMalformed) {
  // GIVEN a validator
  const Validator validator(Limits());
  // WHEN a state's quaternion is not of unit norm THEN it is malformed; within 1e-3 it is fine
  EXPECT_EQ(
      CheckChanged<StateMsg>(validator, ValidState(), [](StateMsg& m) { m.q.coeffs() *= 1.002; }),
      Reject::kMalformed);
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [](StateMsg& m) { m.q.coeffs() = Eigen::Vector4d::Zero(); }),
            Reject::kMalformed);
  EXPECT_EQ(
      CheckChanged<StateMsg>(validator, ValidState(), [](StateMsg& m) { m.q.coeffs() *= 1.0005; }),
      Reject::kNone);
  // WHEN a region's halfspace normal is not of unit length THEN the region is malformed
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) { m.halfspaces[2].normal *= 1.00001; }),
            Reject::kMalformed);
  EXPECT_EQ(CheckChanged<RegionMsg>(
                validator, ValidRegion(),
                [](RegionMsg& m) { m.halfspaces[2].normal = Eigen::Vector3d::Zero(); }),
            Reject::kMalformed);
  // WHEN a trajectory has no piece THEN it is malformed
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) { m.trajectory.Clear(); }),
            Reject::kMalformed);
  // WHEN a running or ended mission has no epoch THEN it is malformed
  for (const MissionPhase phase : {MissionPhase::kRunning, MissionPhase::kCaptured,
                                   MissionPhase::kTimeout, MissionPhase::kAborted}) {
    EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                       [&](MissionMsg& m) {
                                         m.phase = phase;
                                         m.epoch_ns = 0;
                                       }),
              Reject::kMalformed)
        << ToString(phase);
  }
  // WHEN a mission names a capturer that cannot exist THEN it is malformed
  EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                     [](MissionMsg& m) { m.captured_by = kMaxDrones; }),
            Reject::kMalformed);
  EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                     [](MissionMsg& m) { m.captured_by = -2; }),
            Reject::kMalformed);
}

TEST(ValidatorTest, SequencesAndStringsBeyondTheirBoundAreOversized) {
  // GIVEN a validator
  const Validator validator(Limits());
  const auto region_with = [](std::size_t n) {
    RegionMsg m = ValidRegion();
    m.halfspaces.resize(n, m.halfspaces.front());
    return m;
  };
  const auto mission_with = [](std::size_t n) {
    MissionMsg m = ValidMission();
    m.reason.assign(n, 'x');
    return m;
  };
  // WHEN a region holds exactly kMaxRegionHalfspaces THEN it is fine; one more is oversized
  EXPECT_EQ(validator.Check(region_with(kMaxRegionHalfspaces), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(region_with(kMaxRegionHalfspaces + 1), kNow_ns), Reject::kOversized);
  // WHEN a mission's reason is exactly kMaxReasonLength bytes THEN fine; one more is oversized
  EXPECT_EQ(validator.Check(mission_with(kMaxReasonLength), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(mission_with(kMaxReasonLength + 1), kNow_ns), Reject::kOversized);
}

TEST(ValidatorTest, PositionsAreCheckedAgainstQGrownByItsTolerance) {
  // GIVEN Q = [0, 25] x [0, 25] x [0, 5] and a 0.5 m tolerance
  const Validator validator(Limits());
  const double tol_m = validator.limits().outside_tolerance_m;
  const Box& q = validator.limits().world;
  const auto state_at = [](const Eigen::Vector3d& p) {
    StateMsg m = ValidState();
    m.p = p;
    return m;
  };
  // WHEN a state lies exactly on the grown boundary THEN it is accepted
  EXPECT_EQ(validator.Check(state_at({q.max.x() + tol_m, 5.0, 2.0}), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(state_at({5.0, q.min.y() - tol_m, 2.0}), kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(state_at({5.0, 5.0, q.min.z() - tol_m}), kNow_ns), Reject::kNone);
  // WHEN it lies just beyond THEN it is outside Q
  EXPECT_EQ(validator.Check(state_at({q.max.x() + tol_m + 1e-9, 5.0, 2.0}), kNow_ns),
            Reject::kOutsideWorld);
  EXPECT_EQ(validator.Check(state_at({5.0, 5.0, q.max.z() + tol_m + 1e-9}), kNow_ns),
            Reject::kOutsideWorld);
  EXPECT_EQ(validator.Check(state_at({-1.0, 5.0, 2.0}), kNow_ns), Reject::kOutsideWorld);

  // WHEN a trajectory starts outside, or ends outside, THEN it is outside Q
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) {
                                          m.trajectory = Line({-0.7, 5, 2}, {1.0, 0, 0}, 2.0);
                                        }),
            Reject::kOutsideWorld);
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) {
                                          m.trajectory = Line({5, 24, 2}, {0, 1.0, 0}, 2.0);
                                        }),
            Reject::kOutsideWorld);
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) {
                                          m.trajectory = Line({5, 24, 2}, {0, 0.75, 0}, 2.0);
                                        }),
            Reject::kNone);

  // WHEN a region's goal, or its shared face's centroid, is outside THEN it is outside Q
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) {
                                      m.goal = {5, 5, 6};
                                    }),
            Reject::kOutsideWorld);
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) {
                                      m.shared_face_centroid = {30, 5, 2};
                                    }),
            Reject::kOutsideWorld);
  // AND a centroid that the region says it does not have is not looked at
  EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                    [](RegionMsg& m) {
                                      m.has_shared_face = false;
                                      m.shared_face_centroid = {30, 5, 2};
                                    }),
            Reject::kNone);
}

TEST(ValidatorTest, ImplausibleSpeedOrAccelerationIsRejected) {
  // GIVEN a 5 m/s speed bound and a 30 m/s^2 acceleration bound
  const Validator validator(Limits());
  const double v_mps = validator.limits().max_speed_mps;
  const double a_mps2 = validator.limits().max_accel_mps2;
  // WHEN a state moves exactly at the bounds THEN it is accepted; beyond, rejected
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [&](StateMsg& m) {
                                     m.v = Eigen::Vector3d(0.6, 0.0, 0.8) * v_mps;
                                     m.a = Eigen::Vector3d(0.0, 0.6, 0.8) * a_mps2;
                                   }),
            Reject::kNone);
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [&](StateMsg& m) {
                                     m.v = {0.0, v_mps + 0.01, 0.0};
                                   }),
            Reject::kSpeed);
  EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                   [&](StateMsg& m) {
                                     m.a = {0.0, 0.0, -a_mps2 - 0.01};
                                   }),
            Reject::kSpeed);
  // WHEN a trajectory at rest at both ends peaks at 7.5 m/s mid-way THEN it is rejected
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) {
                                          m.trajectory = RestToRest({5, 5, 2}, 10.0, 2.0);
                                        }),
            Reject::kSpeed);
  // WHEN it peaks at 4.5 m/s THEN it is accepted
  EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                        [](TrajectoryMsg& m) {
                                          m.trajectory = RestToRest({5, 5, 2}, 6.0, 2.0);
                                        }),
            Reject::kNone);
}

TEST(ValidatorTest, MotionBetweenConsecutiveSamplesMustFitThePlausibleSpeed) {
  // GIVEN a sender's previous sample and a plausible speed of 5 m/s with 5 cm of slack
  const Validator v(Limits());
  const StateMsg prev = ValidState();
  StateMsg next = prev;
  next.seq++;
  next.stamp_ns = prev.stamp_ns + 20 * kMs_ns;
  // THEN within 20 ms it may move 5 m/s x 0.02 s + 0.05 m = 0.15 m, and not more
  next.p = prev.p + Eigen::Vector3d(0.149, 0.0, 0.0);
  EXPECT_EQ(v.CheckMotion(prev.p, prev.stamp_ns, next), Reject::kNone);
  next.p = prev.p + Eigen::Vector3d(0.0, 0.151, 0.0);
  EXPECT_EQ(v.CheckMotion(prev.p, prev.stamp_ns, next), Reject::kMotion);
  // AND the jump seen from an outside evader, 2 m in 20 ms while it reported 1 m/s, is refused
  next.p = prev.p + Eigen::Vector3d(2.0, 0.0, 0.0);
  ASSERT_EQ(v.Check(next, kNow_ns), Reject::kNone);  // each sample alone looks fine
  EXPECT_EQ(v.CheckMotion(prev.p, prev.stamp_ns, next), Reject::kMotion);
  // AND after a silence the reach grows with the elapsed time (a drone heard again is taken)
  next.stamp_ns = prev.stamp_ns + 500 * kMs_ns;
  EXPECT_EQ(v.CheckMotion(prev.p, prev.stamp_ns, next), Reject::kNone);
  // AND a stamp that went backwards allows only the slack
  next.stamp_ns = prev.stamp_ns - 100 * kMs_ns;
  next.p = prev.p + Eigen::Vector3d(0.06, 0.0, 0.0);
  EXPECT_EQ(v.CheckMotion(prev.p, prev.stamp_ns, next), Reject::kMotion);
  EXPECT_STREQ(ToString(Reject::kMotion), "implausible_motion");
}

TEST(ValidatorTest, StampsFromTheFutureOrStaleAreRejected) {
  // GIVEN a 50 ms clock tolerance and a 2 s stale limit
  const Validator validator(Limits());
  const std::int64_t future_ns = std::llround(validator.limits().future_tolerance_s * 1e9);
  const std::int64_t stale_ns = std::llround(validator.limits().stale_after_s * 1e9);
  struct Case {
    std::int64_t stamp_ns;
    Reject expected;
  };
  const std::vector<Case> cases = {
      {kNow_ns, Reject::kNone},
      {kNow_ns + future_ns, Reject::kNone},
      {kNow_ns + future_ns + 1, Reject::kFutureStamp},
      {kNow_ns + 3600 * kS_ns, Reject::kFutureStamp},
      {std::numeric_limits<std::int64_t>::max(), Reject::kFutureStamp},
      {kNow_ns - stale_ns, Reject::kNone},
      {kNow_ns - stale_ns - 1, Reject::kStaleStamp},
      {0, Reject::kStaleStamp},
      {-5, Reject::kStaleStamp},
      {std::numeric_limits<std::int64_t>::min(), Reject::kStaleStamp},
  };
  for (const Case& c : cases) {
    // WHEN a sample of each type carries the stamp THEN the verdict is the same for all types
    EXPECT_EQ(CheckChanged<StateMsg>(validator, ValidState(),
                                     [&](StateMsg& m) { m.stamp_ns = c.stamp_ns; }),
              c.expected)
        << "state " << c.stamp_ns;
    EXPECT_EQ(CheckChanged<RegionMsg>(validator, ValidRegion(),
                                      [&](RegionMsg& m) { m.stamp_ns = c.stamp_ns; }),
              c.expected)
        << "region " << c.stamp_ns;
    EXPECT_EQ(CheckChanged<TrajectoryMsg>(validator, ValidTrajectory(),
                                          [&](TrajectoryMsg& m) { m.stamp_ns = c.stamp_ns; }),
              c.expected)
        << "trajectory " << c.stamp_ns;
    // (the mission status has its own, wider future tolerance: below)
    if (c.stamp_ns <= kNow_ns + future_ns || c.stamp_ns > kNow_ns + 3 * kS_ns) {
      EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                         [&](MissionMsg& m) { m.stamp_ns = c.stamp_ns; }),
                c.expected)
          << "mission " << c.stamp_ns;
    }
  }
  // AND a mission status up to mission_future_tolerance_s ahead is taken, so that a drone whose
  // clock is behind the referee's hears it and can say so (mission_runner.h), not beyond
  const std::int64_t mission_future_ns =
      std::llround(validator.limits().mission_future_tolerance_s * 1e9);
  EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                     [&](MissionMsg& m) {
                                       m.stamp_ns = kNow_ns + future_ns + 1;
                                       m.epoch_ns = m.stamp_ns;
                                     }),
            Reject::kNone);
  EXPECT_EQ(CheckChanged<MissionMsg>(validator, ValidMission(),
                                     [&](MissionMsg& m) {
                                       m.stamp_ns = kNow_ns + mission_future_ns + 1;
                                       m.epoch_ns = m.stamp_ns;
                                     }),
            Reject::kFutureStamp);
  // AND a receiver's limits are its own: with a 10 s stale limit, an 8 s old sample is used
  ValidationLimits patient = Limits();
  patient.stale_after_s = 10.0;
  StateMsg old = ValidState();
  old.stamp_ns = kNow_ns - 8 * kS_ns;
  EXPECT_EQ(validator.Check(old, kNow_ns), Reject::kStaleStamp);
  EXPECT_EQ(Validator(patient).Check(old, kNow_ns), Reject::kNone);
}

TEST(ValidatorTest, FirstFailingCheckNamesTheReasonForAState) {
  // GIVEN a state wrong in every way: id, role, numbers, place, speed and stamp
  const Validator validator(Limits());
  StateMsg m = ValidState();
  m.id = 9;
  m.role = Role::kEvader;
  m.q.w() = kNaN;
  m.p = {40.0, 5.0, 2.0};
  m.v = {50.0, 0.0, 0.0};
  m.stamp_ns = kNow_ns + 60 * kS_ns;
  // WHEN the faults are mended one at a time in the documented order
  // THEN each check reports the first fault still present
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kBadId);
  m.id = kSelfId;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kSpoofedId);
  m.id = kPursuerId;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kRoleMismatch);
  m.role = Role::kPursuer;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNonFinite);
  m.q = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kMalformed);
  m.q = Eigen::Quaterniond::Identity();
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kOutsideWorld);
  m.p = {5.0, 5.0, 2.0};
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kSpeed);
  m.v = {1.0, 0.0, 0.0};
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kFutureStamp);
  m.stamp_ns = kNow_ns;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNone);
}

TEST(ValidatorTest, FirstFailingCheckNamesTheReasonForARegion) {
  // GIVEN a region wrong in every way: id, role, enum, numbers, normals, size, place and stamp
  const Validator validator(Limits());
  RegionMsg m = ValidRegion();
  const Halfspace good = m.halfspaces.front();
  m.halfspaces.resize(kMaxRegionHalfspaces + 1, good);
  m.id = -3;
  m.role = Role::kEvader;
  m.status = static_cast<SprrStatus>(99);
  m.volume_m3 = kNaN;
  m.halfspaces[1].normal *= 2.0;
  m.goal = {5.0, 5.0, -3.0};
  m.stamp_ns = kNow_ns - 30 * kS_ns;
  // WHEN the faults are mended one at a time in the documented order
  // THEN each check reports the first fault still present
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kBadId);
  m.id = kSelfId;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kSpoofedId);
  m.id = kPursuerId;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kRoleMismatch);
  m.role = Role::kPursuer;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kUnknownRole);
  m.status = SprrStatus::kObstacleBudget;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNonFinite);
  m.volume_m3 = 100.0;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kMalformed);
  m.halfspaces[1] = good;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kOversized);
  m.halfspaces.resize(kMaxRegionHalfspaces);
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kOutsideWorld);
  m.goal = {5.0, 5.0, 2.0};
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kStaleStamp);
  m.stamp_ns = kNow_ns;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNone);
}

TEST(ValidatorTest, FirstFailingCheckNamesTheReasonForATrajectoryAndAMission) {
  // GIVEN a trajectory that starts outside Q, far too fast, stamped in the future, under a
  // spoofed id
  const Validator validator(Limits());
  TrajectoryMsg t = ValidTrajectory();
  t.id = kSelfId;
  t.trajectory = Line({-5.0, 5.0, 2.0}, {20.0, 0.0, 0.0}, 1.0);
  t.stamp_ns = kNow_ns + kS_ns;
  // WHEN mended one fault at a time THEN the reasons come in the documented order
  EXPECT_EQ(validator.Check(t, kNow_ns), Reject::kSpoofedId);
  t.id = kEvaderId;
  EXPECT_EQ(validator.Check(t, kNow_ns), Reject::kOutsideWorld);
  t.trajectory = Line({1.0, 5.0, 2.0}, {20.0, 0.0, 0.0}, 1.0);
  EXPECT_EQ(validator.Check(t, kNow_ns), Reject::kSpeed);
  t.trajectory = Line({1.0, 5.0, 2.0}, {2.0, 0.0, 0.0}, 1.0);
  EXPECT_EQ(validator.Check(t, kNow_ns), Reject::kFutureStamp);
  t.stamp_ns = kNow_ns;
  EXPECT_EQ(validator.Check(t, kNow_ns), Reject::kNone);

  // GIVEN a mission status with an unknown phase, a NaN, an overlong reason and no stamp
  MissionMsg m = ValidMission();
  m.phase = static_cast<MissionPhase>(42);
  m.t_s = kNaN;
  m.reason.assign(kMaxReasonLength + 10, 'r');
  m.stamp_ns = 0;
  m.epoch_ns = 0;
  // WHEN mended one fault at a time THEN the reasons come in the documented order
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kUnknownRole);
  m.phase = MissionPhase::kAborted;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNonFinite);
  m.t_s = 1.0;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kOversized);
  m.reason = "operator abort";
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kStaleStamp);
  m.stamp_ns = kNow_ns;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kMalformed);
  m.epoch_ns = kNow_ns - kS_ns;
  EXPECT_EQ(validator.Check(m, kNow_ns), Reject::kNone);
}

TEST(ValidatorTest, EveryRejectionNamesTheFieldItsValueAndTheLimit) {
  // GIVEN a pursuer's validator and samples each broken in one field
  const Validator validator(Limits());
  const auto why = [&](auto m, auto change) {
    change(m);
    std::string text;
    EXPECT_NE(validator.Check(m, kNow_ns, &text), Reject::kNone);
    return text;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {why(ValidState(), [](StateMsg& m) { m.q = Eigen::Quaterniond(0, 0, 0, 0); }),
       "q: (w 0, x 0, y 0, z 0) is not a unit quaternion (norm 0.0000"},
      {why(ValidState(), [](StateMsg& m) { m.v = Eigen::Vector3d(9, 0, 0); }),
       "v: 9.00 m/s is above the plausible"},
      {why(ValidState(), [](StateMsg& m) { m.a.z() = std::nan(""); }), "a: not finite"},
      {why(ValidState(), [](StateMsg& m) { m.p.x() = -3.0; }), "p: (-3.00"},
      {why(ValidState(), [](StateMsg& m) { m.stamp_ns = kNow_ns + kS_ns; }),
       "stamp_ns: 1.000 s ahead of the receiver's clock (at most 0.050 s)"},
      {why(ValidState(), [](StateMsg& m) { m.role = Role::kEvader; }),
       "role: 1, but drone 2 is a pursuer in the scenario"},
      {why(ValidState(), [](StateMsg& m) { m.id = 40; }), "id: 40 is not a drone of this team"},
      {why(ValidRegion(), [](RegionMsg& m) { m.halfspaces[1].normal *= 2.0; }),
       "halfspaces[1].normal: length 2.000000, not 1"},
      {why(ValidMission(), [](MissionMsg& m) { m.captured_by = 99; }),
       "captured_by: 99 (-1 or a drone id)"},
  };
  // THEN each says which field broke which rule
  for (const auto& [text, expected] : cases)
    EXPECT_NE(text.find(expected), std::string::npos)
        << "'" << text << "' lacks '" << expected << "'";
}

TEST(ValidatorTest, MissionEpochMustLieNearItsStatus) {
  // GIVEN a running mission whose epoch lies far ahead of (or behind) its stamp
  const Validator validator(Limits());
  MissionMsg ahead = ValidMission();
  ahead.epoch_ns = ahead.stamp_ns + 3 * kS_ns;  // more than twice the 1 s start lead
  MissionMsg near = ValidMission();
  near.epoch_ns = near.stamp_ns + kS_ns;  // the referee's own lead
  MissionMsg ancient = ValidMission();
  ancient.epoch_ns = ancient.stamp_ns - 5000 * kS_ns;
  MissionMsg extreme = ValidMission();
  extreme.epoch_ns = std::numeric_limits<std::int64_t>::max();
  // THEN only the epoch a referee could have sent passes: a far-future one would keep every
  // drone waiting for ever
  EXPECT_EQ(validator.Check(near, kNow_ns), Reject::kNone);
  EXPECT_EQ(validator.Check(ahead, kNow_ns), Reject::kMalformed);
  EXPECT_EQ(validator.Check(ancient, kNow_ns), Reject::kMalformed);
  EXPECT_EQ(validator.Check(extreme, kNow_ns), Reject::kMalformed);
}

TEST(RejectCountersTest, CountsByReasonTotalAndAdd) {
  // GIVEN two receivers' counters
  RejectCounters a;
  RejectCounters b;
  EXPECT_EQ(a.total(), 0u);
  a.Count(Reject::kNonFinite);
  a.Count(Reject::kNonFinite);
  a.Count(Reject::kSpoofedId);
  b.Count(Reject::kNonFinite);
  b.Count(Reject::kMalformed);
  // WHEN one is added to the other
  a.Add(b);
  // THEN every reason sums and the total counts every rejected sample
  EXPECT_EQ(a.count(Reject::kNonFinite), 3u);
  EXPECT_EQ(a.count(Reject::kSpoofedId), 1u);
  EXPECT_EQ(a.count(Reject::kMalformed), 1u);
  EXPECT_EQ(a.count(Reject::kSpeed), 0u);
  EXPECT_EQ(a.total(), 5u);
  // AND the added-from counters are unchanged
  EXPECT_EQ(b.total(), 2u);
}

/// Everything written to a temporary FILE so far, as lines.
std::vector<std::string> Lines(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::vector<std::string> lines;
  std::string line;
  for (int c = std::fgetc(f); c != EOF; c = std::fgetc(f)) {
    if (c == '\n') {
      lines.push_back(line);
      line.clear();
    } else {
      line.push_back(static_cast<char>(c));
    }
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

TEST(RateLimitedLogTest, OneLinePerPeriodPerReasonWithTheSuppressedCount) {
  // GIVEN a log with a 1 s period writing to a temporary file
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  RateLimitedLog log("sprr_agent 1", 1.0, f);
  const std::int64_t t0 = kNow_ns;
  // WHEN a rogue floods NaN states every 100 ms for 2 s, and one speed rejection arrives
  int written = 0;
  for (int k = 0; k <= 20; ++k) {
    if (log.Dropped(Reject::kNonFinite, "state", 7, t0 + k * 100 * kMs_ns)) ++written;
    if (k == 3) {
      EXPECT_TRUE(log.Dropped(Reject::kSpeed, "trajectory", 2, t0 + k * 100 * kMs_ns));
    }
  }
  // THEN NaN lines came at 0, 1 and 2 s, each later one counting the nine it held back, and
  // the speed line was not held back by the NaN lines
  EXPECT_EQ(written, 3);
  const std::vector<std::string> lines = Lines(f);
  const std::vector<std::string> expected = {
      "sprr_agent 1: dropped state from drone 7: nan",
      "sprr_agent 1: dropped trajectory from drone 2: speed",
      "sprr_agent 1: dropped state from drone 7: nan (9 more suppressed)",
      "sprr_agent 1: dropped state from drone 7: nan (9 more suppressed)",
  };
  EXPECT_EQ(lines, expected);
  // AND when nothing was held back since, the next line mentions no suppressed samples
  EXPECT_TRUE(log.Dropped(Reject::kNonFinite, "state", 7, t0 + 10 * kS_ns));
  EXPECT_EQ(Lines(f).back(), "sprr_agent 1: dropped state from drone 7: nan");
  std::fclose(f);
}

TEST(RateLimitedLogTest, FirstLineAtTimeZeroStillStartsAPeriod) {
  // GIVEN a log whose clock starts at zero
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  RateLimitedLog log("referee", 0.5, f);
  // WHEN samples are dropped at 0, 0.2 s and 0.5 s
  // THEN the first and the third are logged, the third counting the second
  EXPECT_TRUE(log.Dropped(Reject::kBadId, "region", 99, 0));
  EXPECT_FALSE(log.Dropped(Reject::kBadId, "region", 99, 200 * kMs_ns));
  EXPECT_TRUE(log.Dropped(Reject::kBadId, "region", 99, 500 * kMs_ns));
  const std::vector<std::string> expected = {
      "referee: dropped region from drone 99: bad_id",
      "referee: dropped region from drone 99: bad_id (1 more suppressed)",
  };
  EXPECT_EQ(Lines(f), expected);
  std::fclose(f);
}

}  // namespace
}  // namespace sprr::agents
