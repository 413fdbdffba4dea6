// The receiver's checks of incoming samples (DESIGN.md section 7). Each Check runs the same
// steps in the same order, and the first failing step names the reason:
//   id -> role and enum ranges -> finiteness and unit vectors -> sizes -> Q -> speed -> stamps,
// and for a mission status last its epoch and capturer (kMalformed).
// A rogue peer controls every field, so no check does arithmetic on a received number that
// could overflow before it has been shown finite and in range.

#include "sprr/agents/core/validate.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <limits>
#include <utility>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {

using planner::SprrStatus;
using planner::Trajectory;

/// How far a received attitude quaternion's norm may be from 1.
constexpr double kQuaternionNormTolerance = 1e-3;
/// How far a received halfspace normal's length may be from 1.
constexpr double kNormalLengthTolerance = 1e-6;
/// Instants, evenly spaced over [0, T] and including both ends, at which a received
/// trajectory's speed is sampled.
constexpr int kTrajectorySpeedSamples = 20;
/// RateLimitedLog's "no line written yet for this reason".
constexpr std::int64_t kNeverLogged_ns = std::numeric_limits<std::int64_t>::min();

/// A limit in seconds as nanoseconds; a non-positive (or NaN) limit is 0.
std::int64_t LimitNs(double t_s) { return SecondsToNs(std::max(0.0, t_s)); }

// Enum ranges by exhaustive switch: a value added to an enum makes -Wswitch flag these.
bool Known(Role r) {
  switch (r) {
    case Role::kPursuer:
    case Role::kEvader:
      return true;
  }
  return false;
}

bool Known(Health h) {
  switch (h) {
    case Health::kStarting:
    case Health::kReady:
    case Health::kFlying:
    case Health::kBraking:
    case Health::kHolding:
    case Health::kFault:
    case Health::kDone:
      return true;
  }
  return false;
}

bool Known(SprrStatus s) {
  switch (s) {
    case SprrStatus::kOk:
    case SprrStatus::kInvalidInput:
    case SprrStatus::kOutsideWorld:
    case SprrStatus::kCoincidentPeer:
    case SprrStatus::kTooCloseToObstacle:
    case SprrStatus::kSelfOutside:
    case SprrStatus::kEmpty:
    case SprrStatus::kObstacleBudget:
      return true;
  }
  return false;
}

bool Known(FaceKind k) {
  switch (k) {
    case FaceKind::kWall:
    case FaceKind::kSensing:
    case FaceKind::kObstacle:
    case FaceKind::kPeer:
      return true;
  }
  return false;
}

bool Known(MissionPhase p) {
  switch (p) {
    case MissionPhase::kWaiting:
    case MissionPhase::kRunning:
    case MissionPhase::kCaptured:
    case MissionPhase::kTimeout:
    case MissionPhase::kAborted:
      return true;
  }
  return false;
}

// The id step, shared by the messages that carry a sender id.
Reject CheckId(const ValidationLimits& limits, int id) {
  if (id < 0 || id >= kMaxDrones || id >= static_cast<int>(limits.roles.size())) {
    return Reject::kBadId;
  }
  if (id == limits.self_id) return Reject::kSpoofedId;
  return Reject::kNone;
}

// The role step; id has passed CheckId.
Reject CheckRole(const ValidationLimits& limits, int id, Role role) {
  if (!Known(role)) return Reject::kUnknownRole;
  if (limits.roles[static_cast<std::size_t>(id)] != role) return Reject::kRoleMismatch;
  return Reject::kNone;
}

bool InsideQ(const ValidationLimits& limits, const Eigen::Vector3d& p) {
  return limits.world.Contains(p, limits.outside_tolerance_m);
}

// x <= limit, and false for NaN, which every comparison fails.
bool Within(double x, double limit) { return x <= limit; }

// The stamp step: not beyond the clock tolerance in the future, not older than the stale limit,
// and positive. Only the receiver's own now_ns enters arithmetic.
Reject CheckStamp(const ValidationLimits& limits, std::int64_t stamp_ns, std::int64_t now_ns,
                  double future_tolerance_s) {
  if (stamp_ns > now_ns + LimitNs(future_tolerance_s)) return Reject::kFutureStamp;
  if (stamp_ns <= 0 || stamp_ns < now_ns - LimitNs(limits.stale_after_s)) {
    return Reject::kStaleStamp;
  }
  return Reject::kNone;
}

bool Finite(const Eigen::Quaterniond& q) { return q.coeffs().allFinite(); }

bool UnitQuaternion(const Eigen::Quaterniond& q) {
  return std::abs(q.norm() - 1.0) <= kQuaternionNormTolerance;
}

}  // namespace

Validator::Validator(const ValidationLimits& limits) : limits_(limits) {}

Reject Validator::Check(const StateMsg& m, std::int64_t now_ns) const {
  if (const Reject r = CheckId(limits_, m.id); r != Reject::kNone) return r;
  if (const Reject r = CheckRole(limits_, m.id, m.role); r != Reject::kNone) return r;
  if (!Known(m.health)) return Reject::kUnknownRole;

  if (!m.p.allFinite() || !m.v.allFinite() || !m.a.allFinite() || !Finite(m.q)) {
    return Reject::kNonFinite;
  }
  if (!UnitQuaternion(m.q)) return Reject::kMalformed;

  if (!InsideQ(limits_, m.p)) return Reject::kOutsideWorld;

  if (!Within(m.v.norm(), limits_.max_speed_mps) || !Within(m.a.norm(), limits_.max_accel_mps2)) {
    return Reject::kSpeed;
  }

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s);
}

Reject Validator::Check(const RegionMsg& m, std::int64_t now_ns) const {
  if (const Reject r = CheckId(limits_, m.id); r != Reject::kNone) return r;
  if (const Reject r = CheckRole(limits_, m.id, m.role); r != Reject::kNone) return r;
  if (!Known(m.status)) return Reject::kUnknownRole;
  for (const Halfspace& h : m.halfspaces) {
    if (!Known(h.label.kind)) return Reject::kUnknownRole;
  }

  for (const Halfspace& h : m.halfspaces) {
    if (!h.normal.allFinite() || !std::isfinite(h.offset)) return Reject::kNonFinite;
  }
  if (!std::isfinite(m.volume_m3) || !std::isfinite(m.shared_face_area_m2) ||
      !m.shared_face_centroid.allFinite() || !std::isfinite(m.evader_volume_m3) ||
      !m.goal.allFinite()) {
    return Reject::kNonFinite;
  }
  for (const Halfspace& h : m.halfspaces) {
    if (std::abs(h.normal.norm() - 1.0) > kNormalLengthTolerance) return Reject::kMalformed;
  }

  if (m.halfspaces.size() > static_cast<std::size_t>(kMaxRegionHalfspaces)) {
    return Reject::kOversized;
  }

  if (m.has_shared_face && !InsideQ(limits_, m.shared_face_centroid)) {
    return Reject::kOutsideWorld;
  }
  if (!InsideQ(limits_, m.goal)) return Reject::kOutsideWorld;

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s);
}

Reject Validator::Check(const TrajectoryMsg& m, std::int64_t now_ns) const {
  if (const Reject r = CheckId(limits_, m.id); r != Reject::kNone) return r;

  const Trajectory& traj = m.trajectory;
  const int pieces = traj.num_pieces();
  // Ahead of its place in the order: the loops below index fixed arrays by piece.
  if (pieces > kMaxTrajectoryPieces) return Reject::kOversized;

  for (int i = 0; i < pieces; ++i) {
    if (!std::isfinite(traj.PieceDuration(i)) || !traj.PieceCoeffs(i).allFinite()) {
      return Reject::kNonFinite;
    }
  }
  const double duration_s = traj.Duration();
  const Eigen::Vector3d start = traj.Position(0.0);
  const Eigen::Vector3d end = traj.Position(duration_s);
  // Finite coefficients may still overflow when evaluated over a long piece.
  if (!std::isfinite(duration_s) || !start.allFinite() || !end.allFinite()) {
    return Reject::kNonFinite;
  }
  if (pieces == 0) return Reject::kMalformed;
  for (int i = 0; i < pieces; ++i) {
    if (!(traj.PieceDuration(i) > 0.0)) return Reject::kMalformed;
  }

  if (!InsideQ(limits_, start) || !InsideQ(limits_, end)) return Reject::kOutsideWorld;

  for (int k = 0; k < kTrajectorySpeedSamples; ++k) {
    const double t_s = duration_s * k / (kTrajectorySpeedSamples - 1);
    if (!Within(traj.Velocity(t_s).norm(), limits_.max_speed_mps)) return Reject::kSpeed;
  }

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s);
}

Reject Validator::Check(const MissionMsg& m, std::int64_t now_ns) const {
  if (!Known(m.phase)) return Reject::kUnknownRole;

  if (!std::isfinite(m.t_s) || !std::isfinite(m.capture_distance_m) ||
      !std::isfinite(m.evader_volume_m3)) {
    return Reject::kNonFinite;
  }

  if (m.reason.size() > static_cast<std::size_t>(kMaxReasonLength)) return Reject::kOversized;

  if (const Reject r = CheckStamp(limits_, m.stamp_ns, now_ns, limits_.mission_future_tolerance_s);
      r != Reject::kNone)
    return r;
  if (m.phase != MissionPhase::kWaiting && m.epoch_ns <= 0) return Reject::kMalformed;
  // Mission time zero lies at most the start lead ahead of the status, and no further back
  // than the longest mission (a far-future epoch would keep a drone waiting for ever).
  const std::int64_t max_lead_ns = SecondsToNs(2 * kStartLeadS);
  constexpr std::int64_t kMaxMissionNs = 4'200'000'000'000;  // t_limit <= 3600 s, + waits
  if (m.epoch_ns > 0 &&
      (m.epoch_ns > m.stamp_ns + max_lead_ns || m.epoch_ns < m.stamp_ns - kMaxMissionNs))
    return Reject::kMalformed;
  if (m.captured_by < -1 || m.captured_by >= kMaxDrones) return Reject::kMalformed;
  return Reject::kNone;
}

Reject Validator::CheckMotion(const Eigen::Vector3d& prev_p, std::int64_t prev_stamp_ns,
                              const StateMsg& next) const {
  // Both stamps passed CheckStamp, so their difference is within a few seconds.
  const double elapsed_s = std::max(0.0, NsToSeconds(next.stamp_ns - prev_stamp_ns));
  const double reach_m = limits_.max_speed_mps * elapsed_s + limits_.motion_tolerance_m;
  return Within((next.p - prev_p).norm(), reach_m) ? Reject::kNone : Reject::kMotion;
}

std::uint64_t RejectCounters::total() const {
  std::uint64_t sum = 0;
  for (std::size_t i = static_cast<std::size_t>(Reject::kNone) + 1; i < counts_.size(); ++i) {
    sum += counts_[i];
  }
  return sum;
}

void RejectCounters::Add(const RejectCounters& other) {
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
}

RateLimitedLog::RateLimitedLog(std::string prefix, double period_s, std::FILE* out)
    : prefix_(std::move(prefix)), period_ns_(LimitNs(period_s)), out_(out) {
  last_ns_.fill(kNeverLogged_ns);
}

bool RateLimitedLog::Dropped(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
                             const char* detail) {
  const auto r = static_cast<std::size_t>(reason);
  if (r >= last_ns_.size()) return false;
  // A clock that jumped backwards restarts the period rather than silencing the log.
  if (last_ns_[r] != kNeverLogged_ns && now_ns >= last_ns_[r] &&
      now_ns - last_ns_[r] < period_ns_) {
    ++suppressed_[r];
    return false;
  }
  last_ns_[r] = now_ns;
  if (out_ == nullptr) {
    suppressed_[r] = 0;
    return false;
  }
  std::fprintf(out_, "%s: dropped %s from drone %d: %s", prefix_.c_str(),
               what != nullptr ? what : "sample", sender_id, ToString(reason));
  if (detail != nullptr && *detail != '\0') std::fprintf(out_, " (%s)", detail);
  if (suppressed_[r] > 0) std::fprintf(out_, " (%" PRIu64 " more suppressed)", suppressed_[r]);
  std::fputc('\n', out_);
  std::fflush(out_);
  suppressed_[r] = 0;
  return true;
}

}  // namespace sprr::agents
