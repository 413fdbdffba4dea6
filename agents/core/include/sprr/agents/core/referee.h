#pragma once
// The referee's judgement, free of middleware (DESIGN.md section 7): it takes the drones' state
// samples, decides when the mission starts (every drone ready and every pursuer's states naming
// every other pursuer as heard, or the bounded wait over),
// detects capture (min_i ||x_i - x_e|| < r_c), safety breaches (pursuers closer than 2 r_s, a
// drone closer than r_s to a map point), lost drones and the time limit, and says what the
// mission status is. A lost drone (silent for peers.lost_after_s) is not judged until it is heard
// again; it does not end the mission. The one rule that ends it without capture or time limit:
// the evader silent for more than peers.rejoin_s (a frozen or cut-off evader that comes back
// within that grace is judged again and the mission goes on). The sprr_referee process feeds it
// from DDS and records what it says.
//
// What it judges or shows it computes itself from the drones' states and the map, never from a
// drone's word about itself: the evader region volume is the SPRR the referee builds for the
// evader (plain bisectors against the live pursuers, obstacle halfspaces, its sensing box, with
// r_s + planning margin, as the drones build it), at most every kEvaderRegionPeriodS.
//
// Every status it publishes passes the project's own Validator: a mission that ends before it
// started (the wait for drones ran out, Ctrl-C) gets its epoch at the end, as a mission of
// length zero, so that every drone hears the end instead of dropping it as malformed.
//
// Positions are compared at one instant: every drone publishes on the same 20 ms grid of the
// mission clock, and a sample is moved to the evaluation instant along its velocity
// (p + v (t - stamp)) when stamps differ.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/core/judge.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/perception/kdtree.h"
#include "sprr/planner/sprr.h"

namespace sprr::agents {

struct RefereeEvent {
  double t_s = 0.0;  ///< mission time (negative before the start: seconds until it)
  std::string kind;  ///< e.g. "drone_ready", "mission_start", "capture", "separation_breach"
  int drone = -1;    ///< the drone concerned, -1 if none
  std::string detail;
};

/// One evaluation of the positions, for the run's time series.
struct RefereeSample {
  double t_s = 0.0;
  double capture_distance_m = 0.0;
  double min_pursuer_separation_m = 0.0;
  double min_obstacle_clearance_m = 0.0;
  double evader_volume_m3 = 0.0;
};

/// What the referee concluded when the mission ended.
struct RefereeResult {
  MissionPhase phase = MissionPhase::kWaiting;
  bool captured = false;
  double capture_time_s = 0.0;  ///< mission time of capture (or of the end)
  int captured_by = -1;
  double min_pursuer_separation_m = 0.0;  ///< over the whole flight
  double min_obstacle_clearance_m = 0.0;
  double final_capture_distance_m = 0.0;
  int separation_breaches = 0;  ///< times the separation went below 2 r_s
  int clearance_breaches = 0;   ///< times a drone went below r_s from the map
  std::vector<int> lost_drones;
  std::vector<int> missing_at_start;  ///< drones not ready when the mission started
  std::string reason;
};

class Referee {
 public:
  /// map must outlive the referee; it is the mission's map, for clearance.
  Referee(const MissionConfig& mission, const perception::KdTree* map, std::int64_t started_ns);

  /// How often the referee rebuilds the evader's region for its volume (a display figure).
  static constexpr double kEvaderRegionPeriodS = 0.1;

  /// A validated state sample. Not thread-safe: the caller serialises.
  void OnState(const StateMsg& m);

  /// Evaluates at now_ns; returns true when the phase changed: publish the status then, and
  /// periodically anyway (RefereeNode; the publisher numbers the samples). Appends to the events.
  bool Update(std::int64_t now_ns);
  /// Ends the mission now (Ctrl-C, a fatal error) unless it has ended.
  void Abort(std::int64_t now_ns, const std::string& reason);

  const MissionMsg& Status() const { return status_; }
  bool ended() const { return Ended(status_.phase); }
  const RefereeResult& result() const { return result_; }
  /// Events not yet taken; TakeEvents clears them.
  std::vector<RefereeEvent> TakeEvents();
  /// The evaluation of the last Update while running (valid when has_sample()).
  const RefereeSample& sample() const { return sample_; }
  bool has_sample() const { return has_sample_; }
  /// The drones lost now (silent for peers.lost_after_s), by id.
  std::vector<int> LostDrones() const;
  /// The stamp of drone id's newest state (0 if never heard).
  std::int64_t NewestStampNs(int id) const;
  /// Whether every drone is known to have gone: heard, and since then its newest state is its
  /// goodbye (health done), or it is lost. A drone never heard may still be flying unheard.
  bool EveryDroneLeft() const;

 private:
  struct Drone {
    bool heard = false;
    bool ready = false;
    bool lost = false;
    StateMsg last;
  };
  double MissionTime(std::int64_t now_ns) const;
  /// How long the evader's newest state is old at now_ns.
  double EvaderSilentS(std::int64_t now_ns) const;
  void Event(double t_s, const std::string& kind, int drone, const std::string& detail);
  void Start(std::int64_t now_ns);
  /// Whether pursuers i and j each name the other in their newest states' heard.
  bool HearEachOther(int i, int j) const;
  bool AllPursuersHearEachOther() const;
  /// The pairs of ready pursuers that do not hear each other, as "0-3 1-3" (empty if none).
  std::string UnheardPairs() const;
  void End(MissionPhase phase, double t_s, const std::string& reason, std::int64_t now_ns);
  void Evaluate(std::int64_t now_ns);
  /// The volume of the evader's SPRR among the live pursuers (0 if it has none).
  double EvaderVolume(const std::vector<Eigen::Vector3d>& p, const std::vector<char>& live);

  MissionConfig mission_;
  Judge judge_;
  const perception::KdTree* map_;
  planner::SprrBuilder evader_region_builder_;
  planner::Region evader_region_;
  std::int64_t evader_region_ns_ = 0;  ///< when it was last built
  std::int64_t started_ns_;
  std::optional<std::int64_t> all_ready_ns_;  ///< when every drone was first ready
  std::vector<Drone> drones_;
  MissionMsg status_;
  RefereeResult result_;
  RefereeSample sample_;
  bool has_sample_ = false;
  bool in_separation_breach_ = false;
  std::vector<char> in_clearance_breach_;
  std::vector<RefereeEvent> events_;
};

}  // namespace sprr::agents
