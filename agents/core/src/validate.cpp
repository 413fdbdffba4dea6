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
#include <cstdarg>
#include <initializer_list>
#include <limits>
#include <utility>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {

using planner::SprrStatus;
using planner::Trajectory;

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

/// Returns r; when why is given, it says which field broke which rule (printf format).
__attribute__((format(printf, 3, 4))) Reject Fail(std::string* why, Reject r, const char* fmt,
                                                  ...) {
  if (why == nullptr) return r;
  char text[192];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(text, sizeof(text), fmt, args);
  va_end(args);
  *why = text;
  return r;
}

/// The name of the first non-finite vector among (name, vector) pairs, or null.
const char* NonFinite(std::initializer_list<std::pair<const char*, const Eigen::Vector3d*>> vs) {
  for (const auto& [name, v] : vs)
    if (!v->allFinite()) return name;
  return nullptr;
}

// The id step, shared by the messages that carry a sender id.
Reject CheckId(const ValidationLimits& limits, int id, std::string* why) {
  if (id < 0 || id >= kMaxDrones || id >= static_cast<int>(limits.roles.size())) {
    return Fail(why, Reject::kBadId, "id: %d is not a drone of this team of %zu", id,
                limits.roles.size());
  }
  if (id == limits.self_id)
    return Fail(why, Reject::kSpoofedId, "id: %d is the receiver's own", id);
  return Reject::kNone;
}

// The role step; id has passed CheckId.
Reject CheckRole(const ValidationLimits& limits, int id, Role role, std::string* why) {
  if (!Known(role))
    return Fail(why, Reject::kUnknownRole, "role: %d (0 pursuer, 1 evader)",
                static_cast<int>(role));
  const Role expected = limits.roles[static_cast<std::size_t>(id)];
  if (expected != role)
    return Fail(why, Reject::kRoleMismatch, "role: %d, but drone %d is %s in the scenario",
                static_cast<int>(role), id, expected == Role::kEvader ? "the evader" : "a pursuer");
  return Reject::kNone;
}

bool InsideQ(const ValidationLimits& limits, const Eigen::Vector3d& p) {
  return limits.world.Contains(p, limits.outside_tolerance_m);
}

Reject CheckInsideQ(const ValidationLimits& limits, const char* field, const Eigen::Vector3d& p,
                    std::string* why) {
  if (InsideQ(limits, p)) return Reject::kNone;
  return Fail(why, Reject::kOutsideWorld, "%s: (%.2f, %.2f, %.2f) m is more than %.2f m outside Q",
              field, p.x(), p.y(), p.z(), limits.outside_tolerance_m);
}

// x <= limit, and false for NaN, which every comparison fails.
bool Within(double x, double limit) { return x <= limit; }

// The stamp step: not beyond the clock tolerance in the future, not older than the stale limit,
// and positive. Only the receiver's own now_ns enters arithmetic.
Reject CheckStamp(const ValidationLimits& limits, std::int64_t stamp_ns, std::int64_t now_ns,
                  double future_tolerance_s, std::string* why) {
  if (stamp_ns > now_ns + LimitNs(future_tolerance_s)) {
    return Fail(why, Reject::kFutureStamp,
                "stamp_ns: %.3f s ahead of the receiver's clock (at most %.3f s)",
                NsToSeconds(stamp_ns - now_ns), future_tolerance_s);
  }
  if (stamp_ns <= 0) return Fail(why, Reject::kStaleStamp, "stamp_ns: %" PRId64, stamp_ns);
  if (stamp_ns < now_ns - LimitNs(limits.stale_after_s)) {
    return Fail(why, Reject::kStaleStamp, "stamp_ns: %.3f s old (at most %.3f s)",
                NsToSeconds(now_ns) - NsToSeconds(stamp_ns), limits.stale_after_s);
  }
  return Reject::kNone;
}

bool Finite(const Eigen::Quaterniond& q) { return q.coeffs().allFinite(); }

}  // namespace

Validator::Validator(const ValidationLimits& limits) : limits_(limits) {}

Reject Validator::Check(const StateMsg& m, std::int64_t now_ns, std::string* why) const {
  if (const Reject r = CheckId(limits_, m.id, why); r != Reject::kNone) return r;
  if (const Reject r = CheckRole(limits_, m.id, m.role, why); r != Reject::kNone) return r;
  if (!Known(m.health))
    return Fail(why, Reject::kUnknownRole, "health: %d (0 starting .. 6 done)",
                static_cast<int>(m.health));

  if (const char* field = NonFinite({{"p", &m.p}, {"v", &m.v}, {"a", &m.a}}))
    return Fail(why, Reject::kNonFinite, "%s: not finite", field);
  if (!Finite(m.q)) return Fail(why, Reject::kNonFinite, "q: not finite");
  if (std::abs(m.q.norm() - 1.0) > kQuaternionNormTolerance) {
    return Fail(why, Reject::kMalformed,
                "q: (w %.3g, x %.3g, y %.3g, z %.3g) is not a unit quaternion (norm %.4f, "
                "allowed 1 +- %g; identity is w 1)",
                m.q.w(), m.q.x(), m.q.y(), m.q.z(), m.q.norm(), kQuaternionNormTolerance);
  }

  if (const Reject r = CheckInsideQ(limits_, "p", m.p, why); r != Reject::kNone) return r;

  if (!Within(m.v.norm(), limits_.max_speed_mps)) {
    return Fail(why, Reject::kSpeed, "v: %.2f m/s is above the plausible %.2f m/s", m.v.norm(),
                limits_.max_speed_mps);
  }
  if (!Within(m.a.norm(), limits_.max_accel_mps2)) {
    return Fail(why, Reject::kSpeed, "a: %.2f m/s^2 is above the plausible %.2f m/s^2", m.a.norm(),
                limits_.max_accel_mps2);
  }

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s, why);
}

Reject Validator::Check(const RegionMsg& m, std::int64_t now_ns, std::string* why) const {
  if (const Reject r = CheckId(limits_, m.id, why); r != Reject::kNone) return r;
  if (const Reject r = CheckRole(limits_, m.id, m.role, why); r != Reject::kNone) return r;
  if (!Known(m.status))
    return Fail(why, Reject::kUnknownRole, "status: %d (0 ok .. 7)", static_cast<int>(m.status));
  for (std::size_t i = 0; i < m.halfspaces.size(); ++i) {
    if (!Known(m.halfspaces[i].label.kind))
      return Fail(why, Reject::kUnknownRole, "halfspaces[%zu].face_kind: %d (0..3)", i,
                  static_cast<int>(m.halfspaces[i].label.kind));
  }

  for (std::size_t i = 0; i < m.halfspaces.size(); ++i) {
    const Halfspace& h = m.halfspaces[i];
    if (!h.normal.allFinite() || !std::isfinite(h.offset))
      return Fail(why, Reject::kNonFinite, "halfspaces[%zu]: not finite", i);
  }
  if (!std::isfinite(m.volume_m3)) return Fail(why, Reject::kNonFinite, "volume_m3: not finite");
  if (!std::isfinite(m.shared_face_area_m2))
    return Fail(why, Reject::kNonFinite, "shared_face_area_m2: not finite");
  if (!std::isfinite(m.evader_volume_m3))
    return Fail(why, Reject::kNonFinite, "evader_volume_m3: not finite");
  if (const char* field =
          NonFinite({{"shared_face_centroid", &m.shared_face_centroid}, {"goal", &m.goal}}))
    return Fail(why, Reject::kNonFinite, "%s: not finite", field);
  for (std::size_t i = 0; i < m.halfspaces.size(); ++i) {
    const double length = m.halfspaces[i].normal.norm();
    if (std::abs(length - 1.0) > kNormalLengthTolerance)
      return Fail(why, Reject::kMalformed, "halfspaces[%zu].normal: length %.6f, not 1", i, length);
  }

  if (m.halfspaces.size() > static_cast<std::size_t>(kMaxRegionHalfspaces)) {
    return Fail(why, Reject::kOversized, "halfspaces: %zu (at most %d)", m.halfspaces.size(),
                kMaxRegionHalfspaces);
  }

  if (m.has_shared_face) {
    if (const Reject r = CheckInsideQ(limits_, "shared_face_centroid", m.shared_face_centroid, why);
        r != Reject::kNone)
      return r;
  }
  if (const Reject r = CheckInsideQ(limits_, "goal", m.goal, why); r != Reject::kNone) return r;

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s, why);
}

Reject Validator::Check(const TrajectoryMsg& m, std::int64_t now_ns, std::string* why) const {
  if (const Reject r = CheckId(limits_, m.id, why); r != Reject::kNone) return r;

  const Trajectory& traj = m.trajectory;
  const int pieces = traj.num_pieces();
  // Ahead of its place in the order: the loops below index fixed arrays by piece.
  if (pieces > kMaxTrajectoryPieces)
    return Fail(why, Reject::kOversized, "durations_s: %d pieces (at most %d)", pieces,
                kMaxTrajectoryPieces);

  for (int i = 0; i < pieces; ++i) {
    if (!std::isfinite(traj.PieceDuration(i)) || !traj.PieceCoeffs(i).allFinite()) {
      return Fail(why, Reject::kNonFinite, "piece %d: not finite", i);
    }
  }
  const double duration_s = traj.Duration();
  const Eigen::Vector3d start = traj.Position(0.0);
  const Eigen::Vector3d end = traj.Position(duration_s);
  // Finite coefficients may still overflow when evaluated over a long piece.
  if (!std::isfinite(duration_s) || !start.allFinite() || !end.allFinite()) {
    return Fail(why, Reject::kNonFinite, "coeffs: the trajectory overflows over %g s", duration_s);
  }
  if (pieces == 0) return Fail(why, Reject::kMalformed, "durations_s: no pieces");
  for (int i = 0; i < pieces; ++i) {
    if (!(traj.PieceDuration(i) > 0.0))
      return Fail(why, Reject::kMalformed, "durations_s[%d]: %g s, must be > 0", i,
                  traj.PieceDuration(i));
  }

  if (const Reject r = CheckInsideQ(limits_, "start", start, why); r != Reject::kNone) return r;
  if (const Reject r = CheckInsideQ(limits_, "end", end, why); r != Reject::kNone) return r;

  for (int k = 0; k < kTrajectorySpeedSamples; ++k) {
    const double t_s = duration_s * k / (kTrajectorySpeedSamples - 1);
    const double speed = traj.Velocity(t_s).norm();
    if (!Within(speed, limits_.max_speed_mps))
      return Fail(why, Reject::kSpeed, "coeffs: %.2f m/s at t = %.2f s, above the plausible %.2f",
                  speed, t_s, limits_.max_speed_mps);
  }

  return CheckStamp(limits_, m.stamp_ns, now_ns, limits_.future_tolerance_s, why);
}

Reject Validator::Check(const MissionMsg& m, std::int64_t now_ns, std::string* why) const {
  if (!Known(m.phase))
    return Fail(why, Reject::kUnknownRole, "phase: %d (0 waiting .. 4 aborted)",
                static_cast<int>(m.phase));

  if (!std::isfinite(m.t_s)) return Fail(why, Reject::kNonFinite, "t_s: not finite");
  if (!std::isfinite(m.capture_distance_m))
    return Fail(why, Reject::kNonFinite, "capture_distance_m: not finite");
  if (!std::isfinite(m.evader_volume_m3))
    return Fail(why, Reject::kNonFinite, "evader_volume_m3: not finite");

  if (m.reason.size() > static_cast<std::size_t>(kMaxReasonLength))
    return Fail(why, Reject::kOversized, "reason: %zu bytes (at most %d)", m.reason.size(),
                kMaxReasonLength);

  if (const Reject r =
          CheckStamp(limits_, m.stamp_ns, now_ns, limits_.mission_future_tolerance_s, why);
      r != Reject::kNone)
    return r;
  if (m.phase != MissionPhase::kWaiting && m.epoch_ns <= 0)
    return Fail(why, Reject::kMalformed, "epoch_ns: %" PRId64 " in phase %s", m.epoch_ns,
                ToString(m.phase));
  // Mission time zero lies at most the start lead ahead of the status, and no further back
  // than the longest mission (a far-future epoch would keep a drone waiting for ever).
  const std::int64_t max_lead_ns = SecondsToNs(2 * kStartLeadS);
  constexpr std::int64_t kMaxMissionNs = 4'200'000'000'000;  // t_limit <= 3600 s, + waits
  if (m.epoch_ns > 0 &&
      (m.epoch_ns > m.stamp_ns + max_lead_ns || m.epoch_ns < m.stamp_ns - kMaxMissionNs))
    return Fail(why, Reject::kMalformed,
                "epoch_ns: %.3f s from stamp_ns (at most %.1f s ahead, %.0f s back)",
                NsToSeconds(m.epoch_ns) - NsToSeconds(m.stamp_ns), 2 * kStartLeadS,
                NsToSeconds(kMaxMissionNs));
  if (m.captured_by < -1 || m.captured_by >= kMaxDrones)
    return Fail(why, Reject::kMalformed, "captured_by: %d (-1 or a drone id)", m.captured_by);
  return Reject::kNone;
}

Reject Validator::CheckMotion(const Eigen::Vector3d& prev_p, std::int64_t prev_stamp_ns,
                              const StateMsg& next, std::string* why) const {
  // Both stamps passed CheckStamp, so their difference is within a few seconds.
  const double elapsed_s = std::max(0.0, NsToSeconds(next.stamp_ns - prev_stamp_ns));
  const double reach_m = limits_.max_speed_mps * elapsed_s + limits_.motion_tolerance_m;
  const double moved_m = (next.p - prev_p).norm();
  if (Within(moved_m, reach_m)) return Reject::kNone;
  return Fail(why, Reject::kMotion,
              "p: moved %.2f m in %.3f s since the previous state (at most %.2f m)", moved_m,
              elapsed_s, reach_m);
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
