#pragma once
// Every sample that arrives from outside is checked here before anything uses it
// (DESIGN.md section 7): finite numbers, inside Q, plausible speed, known role and id, bounded
// sizes, stamps neither from the future nor stale. A bad sample is dropped and counted by
// reason; RateLimitedLog keeps the log readable when a rogue peer floods.

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "sprr/agents/core/messages.h"

namespace sprr::agents {

/// How far a received attitude quaternion's norm may be from 1.
inline constexpr double kQuaternionNormTolerance = 1e-3;
/// How far a received halfspace normal's length may be from 1.
inline constexpr double kNormalLengthTolerance = 1e-6;

struct ValidationLimits {
  Box world = Box::DefaultWorld();
  double outside_tolerance_m = 0.5;  ///< positions may stray this far outside Q
  double max_speed_mps = 5.0;        ///< plausible, not the limit: v_max plus tracking error
  double max_accel_mps2 = 30.0;
  /// Slack on the motion check (CheckMotion): a stamp taken a little off its state's instant,
  /// and rounding; far below a jump that would matter (2 m in 20 ms was let through before).
  double motion_tolerance_m = 0.05;
  double future_tolerance_s = 0.05;  ///< clock skew allowed between sender and receiver
  /// The same for the mission status: it is read for its phase and epoch, not for motion, and a
  /// drone measures its clock against it before it flies (mission_runner.h), so it must see a
  /// referee whose clock is ahead of its own to tell it so.
  double mission_future_tolerance_s = 1.0;
  double stale_after_s = 2.0;  ///< older samples are dropped
  int self_id = -1;            ///< the receiver's own id (-1: the referee)
  /// Role by drone id as the scenario says; ids outside it are kBadId.
  std::vector<Role> roles;
};

class Validator {
 public:
  explicit Validator(const ValidationLimits& limits);
  const ValidationLimits& limits() const { return limits_; }

  /// kNone if the sample may be used at receiver time now_ns; otherwise the first reason found,
  /// and in *why (when given) the field that broke the rule, its value and the limit, e.g.
  /// "q: (w 0, x 0, y 0, z 0) is not a unit quaternion (...)". Checks in order: id (kBadId,
  /// kSpoofedId), role (kRoleMismatch), finiteness, sizes, Q, speed, stamps. Ordering
  /// (kStaleStamp for seq/stamp going backwards) is per sender and kept by the caller, who
  /// knows what it already took.
  Reject Check(const StateMsg& m, std::int64_t now_ns, std::string* why = nullptr) const;
  Reject Check(const RegionMsg& m, std::int64_t now_ns, std::string* why = nullptr) const;
  Reject Check(const TrajectoryMsg& m, std::int64_t now_ns, std::string* why = nullptr) const;
  Reject Check(const MissionMsg& m, std::int64_t now_ns, std::string* why = nullptr) const;

  /// Motion plausibility between a sender's consecutive state samples: kMotion when `next`
  /// lies farther from prev_p (the position of the previous sample taken from the same writer,
  /// stamped prev_stamp_ns) than max_speed_mps times the elapsed stamp time plus
  /// motion_tolerance_m:  ||p_next - p_prev|| > v_plausible (t_next - t_prev)^+ + tolerance.
  /// A sample's own velocity says nothing about this: an outside evader jumped 2 m in 20 ms
  /// (100 m/s implied) while reporting 1 m/s. Both samples must have passed Check; the caller
  /// keeps prev (and skips the check when the writer changed: a restarted sender starts anew).
  Reject CheckMotion(const Eigen::Vector3d& prev_p, std::int64_t prev_stamp_ns,
                     const StateMsg& next, std::string* why = nullptr) const;

 private:
  ValidationLimits limits_;
};

/// Dropped samples by reason.
class RejectCounters {
 public:
  void Count(Reject reason) { ++counts_[static_cast<std::size_t>(reason)]; }
  std::uint64_t count(Reject reason) const { return counts_[static_cast<std::size_t>(reason)]; }
  /// Every rejected sample (kNone is never counted).
  std::uint64_t total() const;
  void Add(const RejectCounters& other);

 private:
  std::array<std::uint64_t, kNumRejects> counts_{};
};

/// One line per reason per period at most; the next line says how many were suppressed.
/// Writes to the FILE given (stderr by default). Not thread-safe: one per thread or a mutex.
class RateLimitedLog {
 public:
  explicit RateLimitedLog(std::string prefix, double period_s = 1.0, std::FILE* out = stderr);
  /// Logs "prefix: dropped <what> from drone <id>: <reason> (<detail>) (<n> more suppressed)"
  /// unless a line for this reason was written less than period_s ago (by now_ns). Returns
  /// whether a line was written.
  bool Dropped(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
               const char* detail = nullptr);

 private:
  std::string prefix_;
  std::int64_t period_ns_;
  std::FILE* out_;
  std::array<std::int64_t, kNumRejects> last_ns_{};
  std::array<std::uint64_t, kNumRejects> suppressed_{};
};

}  // namespace sprr::agents
