#pragma once
// One drone's whole cycle (DESIGN.md section 3) behind the exchange interface: read the peers'
// newest states, build its SPRR (and a pursuer the evader's), pick a goal, plan Hybrid-A* +
// MINCO inside its region, and track the trajectory on its own vehicle model at the control
// rate, publishing its state, region and trajectory. The per-drone DDS process and the
// in-memory lockstep simulation drive this same class, one control tick at a time; it reads
// no clock but for measuring its own stages, so a lockstep run is reproducible.
//
// Fidelity: kFull flies the rigid-body model under the tracking controller, kTrajectory follows
// the planned trajectory exactly, kKinematic is the paper's single integrator
// (dynamics::KinematicVehicle): every tick a decision and a step toward the goal of at most
// v_max dt, projected into the region.
//
// Time: tick k is mission time t_k = k * control_dt_s, stamped epoch_ns + t_k. At tick k the
// model is at t_k; Tick(k) publishes what is due, replans if due, then steps the model to
// t_{k+1}. A replan takes no model time: its trajectory starts at t_k (the DDS process catches
// the model up with the wall clock afterwards).
//
// Peers: see peer_table.h. Replans run replan_phase_ticks into the replan period
// (StaggeredReplanPhase in mission_config.h, which also builds an AgentConfig from a mission).

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/core/drone_logic.h"
#include "sprr/agents/core/exchange.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/peer_table.h"
#include "sprr/agents/core/planning_map.h"
#include "sprr/agents/core/replay.h"
#include "sprr/agents/core/start.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/planner/local_planner.h"

namespace sprr::agents {

struct AgentConfig {
  DroneConfig drone;  ///< id, role, method or policy, region radius (r_s + margin), lookahead
  planner::LocalPlannerConfig local;
  dynamics::VehicleConfig vehicle;
  dynamics::Fidelity fidelity = dynamics::Fidelity::kFull;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  double control_dt_s = 0.002;
  int state_every_ticks = 10;   ///< 50 Hz at 500 Hz control
  int replan_every_ticks = 50;  ///< 10 Hz
  int replan_phase_ticks = 2;   ///< replan at ticks k with k % replan_every == this
  /// A replan starts from the reference being flown while the measured position is within this
  /// of it, from the measured state otherwise (see sim/closed_loop.h).
  double replan_from_measured_m = 0.1;
  double v_max_mps = 1.0;  ///< peer growth and the kinematic step
  double peer_lost_after_s = 0.5;
  /// Replans on a planner thread of the agent's own (the per-drone process): the control tick
  /// hands a due replan over with the state of its tick and flies the current trajectory until
  /// the new one is done; a replan due while the last still runs is skipped. Off (the lockstep
  /// simulation), a replan runs inside its tick, so a trial is reproducible.
  bool plan_in_background = false;
};

/// The wall-clock cost of one replan's stages, in milliseconds.
struct ReplanTiming {
  double t_s = 0.0;  ///< mission time of the replan
  double own_region_ms = 0.0;
  double evader_region_ms = 0.0;
  double strategy_ms = 0.0;
  double route_ms = 0.0;
  double front_end_ms = 0.0;     ///< Hybrid-A*
  double back_end_ms = 0.0;      ///< MINCO
  double replan_cycle_ms = 0.0;  ///< the whole replan: peers, decision, plan, publication
};

/// Counters over the agent's flight.
struct AgentStats {
  int replans = 0;
  int unusable_regions = 0;  ///< no usable region: kept flying the last trajectory
  int failed_plans = 0;      ///< no checked trajectory: kept the last one
  /// Background planning: replans due while the previous one was still running (not made).
  int skipped_replans = 0;
  int braking_plans = 0;
  int vehicle_faults = 0;
  double min_obstacle_clearance_m = 0.0;  ///< of the model, every control tick
  /// Wall time spent in the vehicle model's steps, s: the SUNDIALS model standing in for the
  /// hardware, a cost a real drone does not pay.
  double vehicle_model_s = 0.0;
};

/// The replay file of the drone of `config` in run folder `dir` (run_files.h names it), its
/// positions relative to the corner of Q. Throws std::runtime_error naming the file.
std::unique_ptr<ReplayWriter> MakeReplayWriter(const std::string& dir, const AgentConfig& config,
                                               LogFile::Mode mode = LogFile::Mode::kDirect);

/// The controller's reference at a point of a planned trajectory (yaw held at 0).
dynamics::Reference ReferenceOf(const planner::TrajectoryState& s);

class Agent {
 public:
  /// map and exchange must outlive the agent. Throws std::invalid_argument on a bad config.
  Agent(const AgentConfig& config, const PlanningMap* map, Exchange* exchange);
  ~Agent();
  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  const AgentConfig& config() const { return config_; }

  /// Puts the model at rest at the start, at mission tick `tick` (a late joiner starts later).
  void Reset(std::int64_t tick);
  /// Puts the model at rest at `position` at mission tick `tick`, dropping its trajectory: a
  /// drone whose process was frozen resumes hovering where it was. Counters are kept unless
  /// tick is 0.
  void ResetAt(std::int64_t tick, const Eigen::Vector3d& position);

  /// One control tick: Publish() then Advance(); see the header comment. Never throws.
  void Tick(std::int64_t tick, std::int64_t epoch_ns);
  /// The first half of a tick: publishes the state if due. A lockstep simulation runs this for
  /// every drone before any drone's Advance(), so that all decide from the same snapshot.
  void Publish(std::int64_t tick, std::int64_t epoch_ns);
  /// The second half: replans if due, then steps the model to the next tick.
  void Advance(std::int64_t tick, std::int64_t epoch_ns);

  /// Before the mission runs: publishes the drone at rest at its start, health kReady, stamped
  /// now_ns (so the referee sees it is there), naming the peers it has heard so far.
  void PublishWaiting(std::int64_t now_ns);

  /// The newest published state (what a log row records).
  const StateMsg& state() const { return state_msg_; }
  /// Whether the last Tick published a state.
  bool published_state() const { return published_state_; }
  /// The last adopted replan's decision.
  const Decision& decision() const { return decision_; }
  double region_volume_m3() const { return region_volume_m3_; }
  /// The model's position and velocity now (world frame).
  const Eigen::Vector3d& position() const;
  const Eigen::Vector3d& velocity() const;
  /// Obstacle clearance of the model at the last tick (measured when first asked).
  double clearance_m() const;
  const AgentStats& stats() const { return stats_; }
  /// Every replan's timing, in order (reserved for the whole mission).
  const std::vector<ReplanTiming>& timing() const { return timing_; }
  /// Peer events not yet taken; TakeEvents clears them.
  std::vector<PeerEvent> TakeEvents();
  /// The trajectory being flown and its start tick (empty before the first plan).
  const planner::Trajectory& trajectory() const { return flying_; }
  /// Fault injection (a hung planner): while stalled, due replans are skipped (counted) and a
  /// replan the planner thread has not started waits, while the control loop keeps flying the
  /// current trajectory. Any thread may call it.
  void StallPlanner(bool stalled) { planner_stalled_.store(stalled, std::memory_order_relaxed); }
  bool planner_stalled() const { return planner_stalled_.load(std::memory_order_relaxed); }
  /// Puts the planner thread (plan_in_background) under SCHED_FIFO at `priority`, 0 back to
  /// the normal scheduler (SetThreadRealtimePriority). False with *error when it cannot, or
  /// when there is no planner thread.
  bool SetPlannerPriority(int priority, std::string* error);
  /// The mission's start layout, which holds this drone's own start: a pursuer keeps to its side
  /// of the bisector of its start and a teammate pursuer's until each names the other in its
  /// states (StateMsg::heard; PeerTable::ExpectTeam); the evader ignores it. Call it before the
  /// flight. Throws std::invalid_argument when a pursuer's id is not in the layout.
  void ExpectTeam(const StartConfig& start);
  /// Records every published state and adopted replan into replay (replay.h) from now on;
  /// null stops. Set it before the flight: the planner thread reads it.
  void SetReplay(ReplayWriter* replay) { replay_ = replay; }

 private:
  /// What a replan starts from, taken on the control thread at its tick.
  struct ReplanInput {
    // Room for every peer once: the copies into it on the control thread never allocate.
    ReplanInput() {
      live.reserve(kMaxDrones);
      out_of_sight.reserve(kMaxDrones);
    }
    std::int64_t tick = 0;
    double t_s = 0.0;
    std::int64_t now_ns = 0;
    std::uint64_t generation = 0;                 ///< ResetAt drops replans of an older generation
    Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< the model at the tick
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    Eigen::Vector3d start_p = Eigen::Vector3d::Zero();  ///< where the trajectory starts
    Eigen::Vector3d start_v = Eigen::Vector3d::Zero();
    Eigen::Vector3d start_a = Eigen::Vector3d::Zero();
    std::vector<planner::AgentPosition> live;
    std::vector<planner::AgentPosition> out_of_sight;
  };
  /// What it decided and planned: all the control thread adopts.
  struct ReplanOutput {
    Decision decision;
    bool usable = false;
    planner::SprrStatus sprr_status = planner::SprrStatus::kEmpty;
    std::vector<Halfspace> halfspaces;  ///< the own SPRR's, at most kMaxRegionHalfspaces
    double volume_m3 = 0.0;
    bool has_shared_face = false;
    double shared_face_area_m2 = 0.0;
    Eigen::Vector3d shared_face_centroid = Eigen::Vector3d::Zero();
    Eigen::Vector3d kinematic_next = Eigen::Vector3d::Zero();
    bool planned = false;
    planner::LocalPlanStatus plan_status = planner::LocalPlanStatus::kFailed;
    planner::Trajectory trajectory;
    double front_end_ms = 0.0;
    double back_end_ms = 0.0;
    double compute_ms = 0.0;
    ReplayPlan replay;  ///< filled while recording (SetReplay)
  };
  class BackgroundPlanner;

  void Replan(std::int64_t tick, std::int64_t epoch_ns);
  void TakeReplanInput(std::int64_t tick, std::int64_t epoch_ns, ReplanInput* in);
  /// Decide and plan: touches only logic_, planner_ and the const config and map, so that it
  /// may run on the planner thread.
  void ComputeReplan(const ReplanInput& in, ReplanOutput* out);
  /// While recording: the replan's regions, goal and path into out->replay (planner thread).
  void RecordReplan(const ReplanInput& in, ReplanOutput* out) const;
  /// before_ms: the time the input took, for the replan's timing.
  void AdoptReplan(const ReplanInput& in, const ReplanOutput& out, double before_ms);
  void PublishState(std::int64_t tick, std::int64_t epoch_ns);
  dynamics::Reference ReferenceAt(double t_s) const;
  void UpdatePeers(double t_s, std::int64_t now_ns);
  bool kinematic() const { return config_.fidelity == dynamics::Fidelity::kKinematic; }

  AgentConfig config_;
  const PlanningMap* map_;
  Exchange* exchange_;
  DroneLogic logic_;
  planner::LocalPlanner planner_;
  std::unique_ptr<dynamics::Vehicle> vehicle_;
  // Kinematic fidelity (paper eq. 1): the point the next step reaches, decided each tick.
  Eigen::Vector3d kinematic_next_ = Eigen::Vector3d::Zero();

  planner::Trajectory flying_;
  double flying_since_s_ = 0.0;
  Eigen::Vector3d hold_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_ = Eigen::Vector3d::Zero();
  Health health_ = Health::kReady;

  std::vector<StateMsg> peer_states_;
  PeerTable peers_;

  StateMsg state_msg_;
  RegionMsg region_msg_;
  TrajectoryMsg trajectory_msg_;
  bool published_state_ = false;
  double region_volume_m3_ = 0.0;
  // The last clearance measurement and where it was made: exact, or a lower bound of the
  // clearance there (Advance); clearance_exact_ while it is exact and the model has not moved.
  // Within within_m of p (KdTree::NearestDistance): exact when it finds a point.
  double MeasureClearance(const Eigen::Vector3d& p,
                          double within_m = std::numeric_limits<double>::infinity()) const;
  mutable Eigen::Vector3d clearance_anchor_p_ = Eigen::Vector3d::Zero();
  mutable double clearance_anchor_m_ = 0.0;
  mutable bool clearance_exact_ = false;
  AgentStats stats_;
  std::vector<ReplanTiming> timing_;
  Decision decision_;
  std::uint64_t generation_ = 0;
  ReplanInput input_;  // the control thread's buffers
  /// Bit k: drone k was a live peer of an adopted plan (StateMsg::heard once one was adopted).
  std::uint64_t planned_with_ = 0;
  bool adopted_plan_ = false;
  ReplanOutput output_;
  ReplayWriter* replay_ = nullptr;
  std::atomic<bool> planner_stalled_{false};
  bool held_replan_ = false;  // lockstep: input_/output_ hold a replan until the stall ends
  std::unique_ptr<BackgroundPlanner> background_;  // last: its thread stops first
};

}  // namespace sprr::agents
