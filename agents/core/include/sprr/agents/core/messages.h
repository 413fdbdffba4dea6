#pragma once
// What drones, the referee and the launcher tell each other (DESIGN.md section 7), as plain C++
// over Eigen. The DDS types generated from idl/sprr_msgs.idl mirror these field for field;
// agents/net/convert.h is the one place that translates between the two, and the in-memory
// exchange of the batch simulator passes these structs directly.
//
// Frames and units: positions, velocities, accelerations and halfspaces are in the world frame
// of Q (origin at a corner of the box, z up), SI units (m, m/s, m/s^2). Attitude is the unit
// quaternion rotating body-frame vectors into the world frame (FLU body axes).
// Clock: every stamp_ns is the sender's system clock (UTC) in nanoseconds since the Unix epoch;
// drones on several hosts need synchronised clocks (NTP/PTP). Mission time is
// t = (stamp_ns - MissionMsg::epoch_ns) * 1e-9 s.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/planner/sprr.h"
#include "sprr/planner/trajectory.h"

namespace sprr::agents {

using planner::Role;

/// Bounds on what a message may hold; anything larger is rejected (kOversized).
inline constexpr int kMaxDrones = 64;             ///< ids are 0..kMaxDrones-1
inline constexpr int kMaxRegionHalfspaces = 384;  ///< walls + sensing + peers + obstacles
inline constexpr int kMaxTrajectoryPieces = planner::Trajectory::kMaxPieces;
inline constexpr int kMaxReasonLength = 256;  ///< MissionMsg::reason, bytes

/// A drone's own view of how it is doing, published with its state.
enum class Health : std::uint8_t {
  kStarting = 0,  ///< loading its map, not yet ready to fly
  kReady = 1,     ///< hovering at its start, waiting for the mission to run
  kFlying = 2,    ///< following a checked trajectory
  kBraking = 3,   ///< could not plan safely: braking to a hover inside its region
  kHolding = 4,   ///< no usable region: holding its last trajectory's end
  kFault = 5,     ///< its vehicle model reported a fault
  kDone = 6,      ///< the mission has ended; the drone is shutting down
};
inline constexpr int kNumHealth = 7;

/// Topic "sprr/state": a drone's state from its own model, every state period (50 Hz).
struct StateMsg {
  int id = 0;  ///< the key
  Role role = Role::kPursuer;
  std::uint32_t seq = 0;  ///< per sender, +1 per sample
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< m/s
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  ///< m/s^2
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Health health = Health::kStarting;
  /// Bit k: drone k is accounted for. Before its first plan, a state of drone k has reached this
  /// drone (it holds at its start); from then on, drone k was a live peer of a plan this drone
  /// adopted (Agent). A pursuer whose bit a teammate's states lack keeps to the bisector of their
  /// starts (PeerTable::ExpectTeam), so a pair drops that plane only once both fly plans made
  /// knowing the other.
  std::uint64_t heard = 0;
};
static_assert(kMaxDrones <= 64, "StateMsg::heard has a bit per drone id");

/// Topic "sprr/region": a drone's SPRR after each replan (10-20 Hz).
struct RegionMsg {
  int id = 0;  ///< the key
  Role role = Role::kPursuer;
  std::uint32_t seq = 0;
  std::int64_t stamp_ns = 0;  ///< when the region was built
  planner::SprrStatus status = planner::SprrStatus::kEmpty;
  std::vector<Halfspace> halfspaces;  ///< every bounding halfspace with its label, <= 384
  double volume_m3 = 0.0;
  /// Pursuers: the face of the evader's region this drone shares (eq. 13), if any.
  bool has_shared_face = false;
  double shared_face_area_m2 = 0.0;
  Eigen::Vector3d shared_face_centroid = Eigen::Vector3d::Zero();
  /// Pursuers: the volume of the evader's region as this drone computed it; the evader: its own.
  double evader_volume_m3 = 0.0;
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();  ///< the strategy's goal point
};

/// Topic "sprr/trajectory": the trajectory a drone flies, after each replan.
struct TrajectoryMsg {
  int id = 0;  ///< the key
  std::uint32_t seq = 0;
  std::int64_t stamp_ns = 0;  ///< the instant of the trajectory's t = 0
  planner::Trajectory trajectory;
};

enum class MissionPhase : std::uint8_t {
  kWaiting = 0,   ///< the referee waits for the drones
  kRunning = 1,   ///< flying since epoch_ns
  kCaptured = 2,  ///< ended: a pursuer came within r_c of the evader
  kTimeout = 3,   ///< ended: t_limit reached
  kAborted = 4,   ///< ended: Ctrl-C, a lost evader, or a fatal error (see reason)
};
inline constexpr int kNumMissionPhases = 5;
inline bool Ended(MissionPhase p) { return p >= MissionPhase::kCaptured; }

/// Topic "sprr/mission": the referee's verdict, reliable and transient-local (late joiners
/// learn the epoch and the phase), published on every change and once a second.
struct MissionMsg {
  std::uint32_t seq = 0;
  std::int64_t stamp_ns = 0;
  MissionPhase phase = MissionPhase::kWaiting;
  std::int64_t epoch_ns = 0;  ///< mission time zero; 0 while waiting
  double t_s = 0.0;           ///< mission time of this status
  double capture_distance_m = 0.0;
  double evader_volume_m3 = 0.0;
  int captured_by = -1;                 ///< the capturing pursuer's id, -1 if none
  std::uint32_t rejected_messages = 0;  ///< the referee's own count
  std::string reason;                   ///< why the mission ended, <= 256 bytes
};

/// Lead time between the referee deciding to start and mission time zero, so that every drone
/// has the epoch before it arrives.
inline constexpr double kStartLeadS = 1.0;

/// Why an incoming sample was dropped.
enum class Reject : std::uint8_t {
  kNone = 0,
  kNonFinite,     ///< a NaN or infinity anywhere
  kOutsideWorld,  ///< a position outside Q (beyond a tolerance)
  kSpeed,         ///< an implausible speed or acceleration
  kOversized,     ///< a sequence or string longer than its bound
  kFutureStamp,   ///< stamped after the receiver's now (beyond the clock tolerance)
  kStaleStamp,    ///< older than the stale limit, or older than the sender's last sample
  kUnknownRole,   ///< a role or enum value outside its range
  kBadId,         ///< an id outside 0..kMaxDrones-1 or not in the scenario
  kSpoofedId,     ///< claims the receiver's own id, or a live sender's from another writer
  kRoleMismatch,  ///< a role that contradicts the scenario's role for that id
  kMalformed,     ///< anything else structurally wrong (e.g. a non-positive piece duration)
  kMotion,        ///< moved farther since the sender's previous state than its speed allows
  /// the id a sample claims is not the one its writer may speak for: a state, region or
  /// trajectory of drone K from a writer outside partition "droneK", a mission status from one
  /// outside "referee" (with DDS Security the partition is bound to the writer's certificate);
  /// or any sample of a writer whose QoS breaks the contract where the middleware matched it
  /// all the same (a state writer's liveliness lease longer than the contract's)
  kUnauthorised,
};
inline constexpr int kNumRejects = 14;
const char* ToString(Reject reason);
const char* ToString(Health health);
const char* ToString(MissionPhase phase);

}  // namespace sprr::agents
