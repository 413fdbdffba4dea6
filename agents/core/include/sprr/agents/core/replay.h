#pragma once
// A drone's replay record (README, "Replay records"): what a 3-D replay of a run needs of one
// drone, in one compact binary file of the run folder, drone_<K>_replay.bin. The drone's
// process and sprr_sim's recorded trial write it with this same code, from the Agent (every
// published state, every adopted replan), so both kinds of run open the same way.
//
// Layout (little-endian):
//   "SPRRRPL1"                        8 bytes, the magic and format version
//   u32 n, then n bytes of JSON       the header: drone id, role, quantum_m, origin_m
//   frames until the end of the file, each
//     u8 kind (1 state, 2 plan), u32 size, then size bytes of payload
// Positions are quantised to quantum_m as unsigned 16-bit integers relative to origin_m (Q's
// minimum corner): 1 mm, or Q's longest side / 65535 in a box longer than 65.5 m; velocities to 1
// mm/s and the attitude quaternion to 1/32767 as signed 16-bit integers; times are mission seconds
// as float64.
//   state: f64 t_s, u16 p[3], i16 v[3], i16 q[4] (w x y z), u8 health
//   plan:  f64 t_s, u8 health, u8 goal kind, u16 goal[3], i16 shared face (index into the
//          evader polytope's faces, -1 if none), own polytope, evader polytope (empty for the
//          evader), u16 n, n path points u16[3] (the trajectory flown, every path_dt_s from the
//          replan, to its end), f32 trajectory duration (s)
//   polytope: u16 vertices, each u16[3]; u16 faces, each u8 kind (perception::FaceKind),
//          i16 label id, u8 loop size, loop size vertex indices (counter-clockwise seen from
//          outside), u8 each when the polytope has at most 255 vertices, else u16
// A killed process loses at most the last flush period of frames; a frame cut off at the end
// is dropped by the reader, which reports it.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sprr/agents/core/log_file.h"
#include "sprr/agents/core/messages.h"
#include "sprr/perception/geometry.h"
#include "sprr/planner/polytope.h"
#include "sprr/planner/strategy.h"
#include "sprr/planner/trajectory.h"

namespace sprr::agents {

inline constexpr char kReplayMagic[9] = "SPRRRPL1";
inline constexpr double kReplayQuantumM = 0.001;
inline constexpr double kReplayPathDtS = 0.1;  ///< spacing of a plan's path points
inline constexpr int kReplayMaxPathPoints = 200;
inline constexpr std::size_t kReplayNarrowLoopVertices = 255;

enum class ReplayFrameKind : std::uint8_t { kState = 1, kPlan = 2 };

/// A polytope as the replay keeps it: vertices and labelled faces with their loops.
struct ReplayPolytope {
  struct Face {
    FaceKind kind = FaceKind::kWall;
    int id = 0;
    std::vector<int> loop;
  };
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Face> faces;
  void Assign(const planner::Polytope& p);
  bool empty() const { return faces.empty(); }
};

struct ReplayState {
  double t_s = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Health health = Health::kStarting;
};

struct ReplayPlan {
  double t_s = 0.0;
  Health health = Health::kFlying;
  planner::GoalKind goal_kind = planner::GoalKind::kHold;
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
  int shared_face = -1;
  ReplayPolytope own;
  ReplayPolytope evader;  ///< the evader's region as this pursuer built it
  std::vector<Eigen::Vector3d> path;
  double trajectory_s = 0.0;
  /// Samples the trajectory (planned at this plan's t_s) every kReplayPathDtS into path.
  void SamplePath(const planner::Trajectory& trajectory);
};

struct ReplayHeader {
  int id = 0;
  Role role = Role::kPursuer;
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  double quantum_m = kReplayQuantumM;
  /// The header of a drone flying in box q: origin at q's minimum corner, the finest quantum
  /// that spans q's longest side.
  static ReplayHeader For(int id, Role role, const Box& q);
};

/// Appends a drone's frames to its replay file, flushed at most every flush_period_s. The
/// frames are encoded into a reused buffer: no allocation once it has grown.
class ReplayWriter {
 public:
  /// Throws std::runtime_error naming the file if it cannot be created. Drained (LogFile): a
  /// real-time loop writes it without a system call, the drain thread flushes it.
  ReplayWriter(const std::string& path, const ReplayHeader& header, double flush_period_s = 1.0,
               LogFile::Mode mode = LogFile::Mode::kDirect);
  ReplayWriter(const ReplayWriter&) = delete;
  ReplayWriter& operator=(const ReplayWriter&) = delete;
  void State(const ReplayState& s);
  /// p's own t_s and health are replaced by these (the adopting tick decides them).
  void Plan(const ReplayPlan& p, double t_s, Health health);
  void Flush();
  std::uint64_t bytes() const { return bytes_; }
  /// Drained: how many writes found the ring full and wrote to the file themselves.
  std::uint64_t waits() const { return file_.waits(); }

 private:
  void Emit(ReplayFrameKind kind);
  LogFile file_;
  ReplayHeader header_;
  std::string buffer_;
  std::uint64_t bytes_ = 0;
};

/// A replay file read back (tests and tools; the viewer has its own reader).
struct ReplayFile {
  ReplayHeader header;
  std::vector<ReplayState> states;
  std::vector<ReplayPlan> plans;
  bool cut_off = false;  ///< the last frame was incomplete (a killed writer) and is dropped
};
/// False with *error naming the file and what is wrong if it is not a replay file.
bool ReadReplay(const std::string& path, ReplayFile* out, std::string* error);

}  // namespace sprr::agents
