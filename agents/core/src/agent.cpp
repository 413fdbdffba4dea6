#include "sprr/agents/core/agent.h"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/planner/stopwatch.h"

namespace sprr::agents {
namespace {

using Stopwatch = planner::StageClock;
using planner::MsSince;

// Replans reserved for up to this long a mission before the timing log reallocates.
constexpr double kReservedMissionS = 600.0;
// How far beyond the minimum clearance so far a control tick's measurement looks (Advance).
constexpr double kClearanceReachM = 0.5;

}  // namespace

Agent::Agent(const AgentConfig& config, const PlanningMap* map, Exchange* exchange)
    : config_(config),
      map_(map),
      exchange_(exchange),
      logic_(config.drone, &map->tree, &map->route_voxels),
      planner_(&map->route_voxels, config.local),
      vehicle_(dynamics::MakeVehicle(config.fidelity, config.vehicle)),
      peers_(config.drone.id, config.v_max_mps, config.peer_lost_after_s) {
  if (exchange_ == nullptr) throw std::invalid_argument("Agent: exchange is null");
  if (!(config_.control_dt_s > 0.0) || config_.state_every_ticks < 1 ||
      config_.replan_every_ticks < 1 || config_.replan_phase_ticks < 0 ||
      config_.replan_phase_ticks >= config_.replan_every_ticks)
    throw std::invalid_argument(
        "Agent: control_dt_s must be > 0, the tick periods >= 1 and 0 <= replan phase < replan "
        "period");
  if (!config_.start.allFinite() || !config_.drone.sprr.world.Contains(config_.start))
    throw std::invalid_argument("Agent: start position must be inside Q");
  peer_states_.reserve(kMaxDrones);
  const double replan_period_s = config_.replan_every_ticks * config_.control_dt_s;
  ReserveWritten(&timing_, static_cast<std::size_t>(kReservedMissionS / replan_period_s));
  region_msg_.halfspaces.reserve(kMaxRegionHalfspaces);
  state_msg_.id = config_.drone.id;
  state_msg_.role = config_.drone.role;
  Reset(0);
  if (config_.plan_in_background) background_ = std::make_unique<BackgroundPlanner>(this);
}

void Agent::ExpectTeam(const StartConfig& start) {
  // Pursuers only: they must keep 2 r_s apart; a pursuer that has not heard the evader has
  // nothing to chase, and the evader keeps from nobody.
  const int self = config_.drone.id;
  if (config_.drone.role != Role::kPursuer) return;
  if (self < 0 || static_cast<std::size_t>(self) >= start.pursuers.size())
    throw std::invalid_argument("Agent: pursuer " + std::to_string(self) + " not in the layout");
  std::vector<Teammate> team;
  for (std::size_t id = 0; id < start.pursuers.size(); ++id)
    team.push_back({static_cast<int>(id), Role::kPursuer, start.pursuers[id]});
  peers_.ExpectTeam(start.pursuers[static_cast<std::size_t>(self)], team);
}

void Agent::Reset(std::int64_t tick) { ResetAt(tick, config_.start); }

void Agent::ResetAt(std::int64_t tick, const Eigen::Vector3d& position) {
  dynamics::QuadrotorState s;
  s.p_world = position;
  s.rotor_speed_radps.setConstant(config_.vehicle.airframe.HoverRotorSpeed());
  const double t_s = static_cast<double>(tick) * config_.control_dt_s;
  vehicle_->Reset(s, t_s);
  kinematic_next_ = position;
  flying_.Clear();
  flying_since_s_ = t_s;
  hold_ = position;
  last_v_.setZero();
  accel_.setZero();
  health_ = Health::kReady;
  ++generation_;  // a replan still running started from the old state: it is dropped
  const double clearance_m = MeasureClearance(position);
  if (tick == 0) stats_ = {};
  stats_.min_obstacle_clearance_m =
      std::min(tick == 0 ? clearance_m : stats_.min_obstacle_clearance_m, clearance_m);
  state_msg_.p = position;
  state_msg_.v.setZero();
  state_msg_.a.setZero();
  state_msg_.q.setIdentity();
}

dynamics::Reference ReferenceOf(const planner::TrajectoryState& s) {
  dynamics::Reference r;
  r.p_world = s.p;
  r.v_world = s.v;
  r.a_world = s.a;
  r.j_world = s.j;
  return r;
}

std::unique_ptr<ReplayWriter> MakeReplayWriter(const std::string& dir, const AgentConfig& config,
                                               LogFile::Mode mode) {
  return std::make_unique<ReplayWriter>(
      dir + "/" + DroneReplayFile(config.drone.id),
      ReplayHeader::For(config.drone.id, config.drone.role, config.drone.sprr.world), 1.0, mode);
}

dynamics::Reference Agent::ReferenceAt(double t_s) const {
  if (flying_.empty()) return dynamics::Reference::Hold(hold_, 0.0);
  return ReferenceOf(flying_.Evaluate(t_s - flying_since_s_));
}

void Agent::PublishWaiting(std::int64_t now_ns) {
  state_msg_.seq++;
  state_msg_.stamp_ns = now_ns;
  state_msg_.health = Health::kReady;
  exchange_->PeerStates(&peer_states_);
  peers_.Note(peer_states_);
  state_msg_.heard = peers_.heard();
  exchange_->Publish(state_msg_);
}

const Eigen::Vector3d& Agent::position() const { return vehicle_->state().p_world; }

const Eigen::Vector3d& Agent::velocity() const { return vehicle_->state().v_world; }

void Agent::PublishState(std::int64_t tick, std::int64_t epoch_ns) {
  const double t_s = static_cast<double>(tick) * config_.control_dt_s;
  state_msg_.seq++;
  state_msg_.stamp_ns = StampNs(epoch_ns, t_s);
  state_msg_.p = position();
  state_msg_.v = velocity();
  state_msg_.a = accel_;
  state_msg_.q = vehicle_->state().q_world_body;
  state_msg_.health = health_;
  state_msg_.heard = adopted_plan_ ? planned_with_ : peers_.heard();
  exchange_->Publish(state_msg_);
  published_state_ = true;
  if (replay_ != nullptr) {
    ReplayState r;
    r.t_s = t_s;
    r.p = state_msg_.p;
    r.v = state_msg_.v;
    r.q = state_msg_.q;
    r.health = health_;
    replay_->State(r);
  }
}

void Agent::UpdatePeers(double t_s, std::int64_t now_ns) {
  exchange_->PeerStates(&peer_states_);
  const Eigen::Vector3d self = position();
  peers_.Update(peer_states_, t_s, now_ns, &self, config_.drone.sprr.r_plan_m);
}

void Agent::TakeReplanInput(std::int64_t tick, std::int64_t epoch_ns, ReplanInput* in) {
  in->tick = tick;
  in->t_s = static_cast<double>(tick) * config_.control_dt_s;
  in->now_ns = StampNs(epoch_ns, in->t_s);
  in->generation = generation_;
  UpdatePeers(in->t_s, in->now_ns);
  in->live = peers_.live();
  in->out_of_sight = peers_.out_of_sight();
  const dynamics::QuadrotorState& s = vehicle_->state();
  in->p = s.p_world;
  in->v = s.v_world;
  // Replan from the reference being flown (a smooth reference for the controller), from the
  // measured state when tracking has drifted from it.
  const dynamics::Reference ref = ReferenceAt(in->t_s);
  const bool on_track =
      !flying_.empty() && (ref.p_world - s.p_world).norm() <= config_.replan_from_measured_m;
  in->start_p = on_track ? ref.p_world : s.p_world;
  in->start_v = on_track ? ref.v_world : s.v_world;
  in->start_a = flying_.empty() ? Eigen::Vector3d::Zero() : ref.a_world;
}

void Agent::ComputeReplan(const ReplanInput& in, ReplanOutput* out) {
  const auto t0 = Stopwatch::now();
  const Decision& d = logic_.Decide(in.p, in.live, in.v, &in.out_of_sight);
  const planner::Region& region = logic_.motion_region();
  const planner::Region& sprr = logic_.own_region();
  out->decision = d;
  out->usable = region.usable();
  out->sprr_status = sprr.status;
  out->halfspaces.assign(
      sprr.halfspaces.begin(),
      sprr.halfspaces.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(
                                    sprr.halfspaces.size(), kMaxRegionHalfspaces)));
  out->volume_m3 = sprr.polytope.empty() ? 0.0 : sprr.polytope.Volume();
  out->has_shared_face = false;
  if (config_.drone.role == Role::kPursuer && d.goal.kind == planner::GoalKind::kSharedFace) {
    const planner::Polytope& evader = logic_.evader_region().polytope;
    const int face = evader.FindFace({FaceKind::kPeer, config_.drone.id});
    if (face >= 0) {
      out->has_shared_face = true;
      out->shared_face_area_m2 = evader.FaceArea(face);
      out->shared_face_centroid = evader.FaceCentroid(face);
    }
  }
  out->planned = false;
  out->plan_status = planner::LocalPlanStatus::kFailed;
  out->front_end_ms = out->back_end_ms = 0.0;
  if (!out->usable) {
    out->kinematic_next = in.p;
  } else if (kinematic()) {
    // Paper eq. 1: toward the goal at v_max, projected into the region. A region is convex
    // and holds both ends of the step, so the whole step is safe; the projection never
    // lengthens it.
    const double step_m =
        config_.v_max_mps * config_.control_dt_s * static_cast<double>(config_.replan_every_ticks);
    const Eigen::Vector3d delta = d.goal.point - in.p;
    const double dist = delta.norm();
    const Eigen::Vector3d wanted =
        dist > step_m ? Eigen::Vector3d(in.p + delta * (step_m / dist)) : d.goal.point;
    out->kinematic_next = region.polytope.ClosestPoint(wanted);
  } else {
    const planner::LocalPlan& plan =
        planner_.Plan(in.start_p, in.start_v, in.start_a, d.goal.point, region);
    out->front_end_ms = plan.front_end_ms;
    out->back_end_ms = plan.back_end_ms;
    out->plan_status = plan.status;
    out->planned = true;
    if (plan.status != planner::LocalPlanStatus::kFailed) out->trajectory = plan.trajectory;
  }
  if (replay_ != nullptr) RecordReplan(in, out);
  out->compute_ms = MsSince(t0);
}

void Agent::RecordReplan(const ReplanInput& in, ReplanOutput* out) const {
  ReplayPlan& r = out->replay;
  r.goal_kind = out->decision.goal.kind;
  r.goal = out->decision.goal.point;
  r.own.Assign(logic_.own_region().polytope);
  r.evader.faces.clear();
  r.evader.vertices.clear();
  r.shared_face = -1;
  if (config_.drone.role == Role::kPursuer) {
    const planner::Polytope& evader = logic_.evader_region().polytope;
    r.evader.Assign(evader);
    r.shared_face = evader.FindFace({FaceKind::kPeer, config_.drone.id});
  }
  r.path.clear();
  r.trajectory_s = 0.0;
  if (kinematic()) {
    r.path = {in.p, out->kinematic_next};
  } else if (out->planned && out->plan_status != planner::LocalPlanStatus::kFailed) {
    r.SamplePath(out->trajectory);
  }
}

void Agent::AdoptReplan(const ReplanInput& in, const ReplanOutput& out, double before_ms) {
  const auto t0 = Stopwatch::now();
  const Decision& d = out.decision;
  decision_ = d;
  ++stats_.replans;

  ReplanTiming timing;
  timing.t_s = in.t_s;
  timing.own_region_ms = d.timing.own_region_ms;
  timing.evader_region_ms = d.timing.evader_region_ms;
  timing.strategy_ms = d.timing.strategy_ms;
  timing.route_ms = d.timing.route_ms;
  timing.front_end_ms = out.front_end_ms;
  timing.back_end_ms = out.back_end_ms;

  region_volume_m3_ = out.volume_m3;
  bool new_trajectory = false;
  if (!out.usable) {
    ++stats_.unusable_regions;
    health_ = Health::kHolding;  // the last checked trajectory ends at rest in its region
    kinematic_next_ = out.kinematic_next;
  } else if (kinematic()) {
    kinematic_next_ = out.kinematic_next;
    health_ = Health::kFlying;
  } else if (out.plan_status == planner::LocalPlanStatus::kFailed) {
    ++stats_.failed_plans;
    health_ = Health::kHolding;
  } else {
    if (out.plan_status == planner::LocalPlanStatus::kBraking) ++stats_.braking_plans;
    health_ =
        out.plan_status == planner::LocalPlanStatus::kBraking ? Health::kBraking : Health::kFlying;
    // The trajectory starts at the replan's own instant, whenever it was adopted: the model
    // flew the previous one meanwhile from the same start.
    flying_ = out.trajectory;
    flying_since_s_ = in.t_s;
    new_trajectory = true;
  }
  // What the drone flies now was planned knowing these peers (a failed or unusable replan keeps
  // the last trajectory, planned without the newcomers).
  if (new_trajectory || (out.usable && kinematic())) {
    adopted_plan_ = true;
    for (const planner::AgentPosition& p : in.live)
      if (p.id >= 0 && p.id < kMaxDrones) planned_with_ |= std::uint64_t{1} << p.id;
  }

  region_msg_.id = config_.drone.id;
  region_msg_.role = config_.drone.role;
  region_msg_.seq++;
  region_msg_.stamp_ns = in.now_ns;
  region_msg_.status = out.sprr_status;
  region_msg_.halfspaces = out.halfspaces;
  region_msg_.volume_m3 = region_volume_m3_;
  region_msg_.evader_volume_m3 = d.evader_volume_m3;
  // Eq. 13's lookahead may point beyond Q; the planner clamps it into the region anyway.
  const Box& q = config_.drone.sprr.world;
  region_msg_.goal = d.goal.point.cwiseMax(q.min).cwiseMin(q.max);
  region_msg_.has_shared_face = out.has_shared_face;
  region_msg_.shared_face_area_m2 = out.has_shared_face ? out.shared_face_area_m2 : 0.0;
  region_msg_.shared_face_centroid =
      out.has_shared_face ? out.shared_face_centroid : Eigen::Vector3d::Zero();
  exchange_->Publish(region_msg_);
  if (new_trajectory) {
    trajectory_msg_.id = config_.drone.id;
    trajectory_msg_.seq++;
    trajectory_msg_.stamp_ns = in.now_ns;
    trajectory_msg_.trajectory = flying_;
    exchange_->Publish(trajectory_msg_);
  }
  if (replay_ != nullptr) replay_->Plan(out.replay, in.t_s, health_);
  timing.replan_cycle_ms = before_ms + out.compute_ms + MsSince(t0);
  timing_.push_back(timing);
}

void Agent::Replan(std::int64_t tick, std::int64_t epoch_ns) {
  const auto t0 = Stopwatch::now();
  TakeReplanInput(tick, epoch_ns, &input_);
  const double take_ms = MsSince(t0);
  ComputeReplan(input_, &output_);
  AdoptReplan(input_, output_, take_ms);
}

/// The planner thread of a drone (AgentConfig::plan_in_background): one replan at a time,
/// handed over whole in each direction under one mutex.
class Agent::BackgroundPlanner {
 public:
  explicit BackgroundPlanner(Agent* agent) : agent_(agent), thread_([this] { Loop(); }) {
    // Named, so that top -H, perf and /proc tell it from the middleware's threads.
    pthread_setname_np(thread_.native_handle(), kPlannerThreadName);
  }
  ~BackgroundPlanner() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  BackgroundPlanner(const BackgroundPlanner&) = delete;
  BackgroundPlanner& operator=(const BackgroundPlanner&) = delete;

  pthread_t native_handle() { return thread_.native_handle(); }
  /// Whether a replan is queued or running (its result not yet taken).
  bool busy() {
    std::lock_guard<std::mutex> lock(mutex_);
    return pending_ || done_;
  }
  /// Starts a replan from *in (swapped out: the caller gets a spare buffer back).
  void Submit(ReplanInput* in, double take_ms) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::swap(input_, *in);
      take_ms_ = take_ms;
      pending_ = true;
    }
    wake_.notify_one();
  }
  /// The finished replan, if one is: its input and output swapped into *in and *out.
  bool Take(ReplanInput* in, ReplanOutput* out, double* take_ms) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!done_) return false;
    std::swap(input_, *in);
    std::swap(output_, *out);
    *take_ms = take_ms_;
    done_ = false;
    return true;
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      wake_.wait(lock, [this] { return stop_ || pending_; });
      if (stop_) return;
      lock.unlock();
      // A hung planner (fault injection): the replan waits, the control loop flies on.
      while (agent_->planner_stalled() && !stopping())
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      // Only this thread touches the agent's logic and planner while a replan is pending.
      agent_->ComputeReplan(input_, &output_);
      lock.lock();
      pending_ = false;
      done_ = true;
    }
  }

  bool stopping() {
    std::lock_guard<std::mutex> lock(mutex_);
    return stop_;
  }

  Agent* agent_;
  std::mutex mutex_;
  std::condition_variable wake_;
  ReplanInput input_;    // the replan in progress (the worker's while pending_)
  ReplanOutput output_;  // its result (the worker's while pending_)
  double take_ms_ = 0.0;
  bool pending_ = false;
  bool done_ = false;
  bool stop_ = false;
  std::thread thread_;  // last: started once everything above exists
};

Agent::~Agent() = default;

void Agent::Tick(std::int64_t tick, std::int64_t epoch_ns) {
  Publish(tick, epoch_ns);
  Advance(tick, epoch_ns);
}

bool Agent::SetPlannerPriority(int priority, std::string* error) {
  if (background_ == nullptr) {
    *error = "no planner thread (replans run on the control thread)";
    return false;
  }
  return SetThreadRealtimePriority(background_->native_handle(), priority, error);
}

void Agent::Publish(std::int64_t tick, std::int64_t epoch_ns) {
  published_state_ = false;
  if (tick % config_.state_every_ticks != 0) return;
  PublishState(tick, epoch_ns);
  // Peers are judged at the state rate too, so that a lost one is noticed within a state
  // period of the lost limit, not only at the next replan.
  const double t_s = static_cast<double>(tick) * config_.control_dt_s;
  UpdatePeers(t_s, StampNs(epoch_ns, t_s));
}

void Agent::Advance(std::int64_t tick, std::int64_t epoch_ns) {
  const bool due = tick % config_.replan_every_ticks == config_.replan_phase_ticks;
  if (background_ == nullptr) {
    // A hung planner (StallPlanner) is modelled as the planner thread meets it: the replan
    // due first is held and handed back when the stall ends, later ones are skipped.
    if (held_replan_ && !planner_stalled()) {
      held_replan_ = false;
      if (input_.generation == generation_) AdoptReplan(input_, output_, 0.0);
    }
    if (due && planner_stalled()) {
      if (held_replan_) {
        ++stats_.skipped_replans;
      } else {
        TakeReplanInput(tick, epoch_ns, &input_);
        ComputeReplan(input_, &output_);
        held_replan_ = true;
      }
    } else if (due) {
      Replan(tick, epoch_ns);
    }
  } else {
    // The control tick never waits for the planner: a finished replan is adopted, a due one
    // is handed over if the last is done, or else skipped (counted).
    double take_ms = 0.0;
    if (background_->Take(&input_, &output_, &take_ms) && input_.generation == generation_)
      AdoptReplan(input_, output_, take_ms);
    if (due && background_->busy()) {
      ++stats_.skipped_replans;
    } else if (due) {
      const auto t0 = Stopwatch::now();
      TakeReplanInput(tick, epoch_ns, &input_);
      background_->Submit(&input_, MsSince(t0));
    }
  }
  const double t_s = static_cast<double>(tick) * config_.control_dt_s;
  // The kinematic vehicle steps onto the point decided (within its reach by construction).
  const dynamics::Reference reference =
      kinematic() ? dynamics::Reference::Hold(kinematic_next_, 0.0) : ReferenceAt(t_s);
  const auto model_t0 = Stopwatch::now();
  const dynamics::Status stepped = vehicle_->Step(reference, config_.control_dt_s);
  stats_.vehicle_model_s += 1e-3 * MsSince(model_t0);
  if (stepped != dynamics::Status::kOk) {
    ++stats_.vehicle_faults;
    health_ = Health::kFault;
  }
  accel_ = (velocity() - last_v_) / config_.control_dt_s;
  last_v_ = velocity();
  // The minimum clearance needs an exact measurement only where it could fall: elsewhere the
  // last measurement minus the distance flown since bounds it from below. Nor does the
  // measurement look farther than kClearanceReachM beyond the minimum: where no point lies
  // that close, that distance is the bound it leaves (every tick of a drone holding at its
  // minimum clearance measures, and it searches a small ball instead of the map).
  const double bound = clearance_anchor_m_ - (position() - clearance_anchor_p_).norm();
  if (bound > stats_.min_obstacle_clearance_m) {
    clearance_exact_ = false;
  } else {
    stats_.min_obstacle_clearance_m =
        std::min(stats_.min_obstacle_clearance_m,
                 MeasureClearance(position(), stats_.min_obstacle_clearance_m + kClearanceReachM));
  }
}

double Agent::MeasureClearance(const Eigen::Vector3d& p, double within_m) const {
  clearance_anchor_p_ = p;
  clearance_anchor_m_ = map_->tree.NearestDistance(p, within_m);
  clearance_exact_ = clearance_anchor_m_ < within_m;
  return clearance_anchor_m_;
}

double Agent::clearance_m() const {
  return clearance_exact_ ? clearance_anchor_m_ : MeasureClearance(position());
}

std::vector<PeerEvent> Agent::TakeEvents() { return peers_.TakeEvents(); }

}  // namespace sprr::agents
