#pragma once
// What a drone knows of its peers (DESIGN.md section 3): the newest valid state of each, grown
// by v_max * age before it bounds a region (the peer may have flown that far since), and lost
// once its newest sample is older than the lost limit. Joins, losses and regains are kept as
// events for the drone's log.
//
// A lost peer is out of sight, not out of the sky: it keeps bounding this drone's own region
// (never the evader's region or the strategy) by the bisector of the two drones' positions at
// the same instant, the stamp of its newest sample, taken from this drone's own recent
// positions. The peer, losing this drone at the same time (a cut or a partition cuts both
// ways), bounds itself by the same plane from its side, so two sides that cannot hear each
// other keep 2 r_plan apart without growing apart: the plane does not move while they are
// lost. Up to the difference of the two newest stamps (a state period; with clocks off by up
// to the 50 ms the drones accept, v_max x 50 ms more) both planes are one. The plane is handed
// to the region builder as a mirror image of this drone across it (out_of_sight()), whose
// bisector with this drone is that plane; if this drone is already past it (it flew toward the
// peer while the sample aged), the plane is moved back to r_plan ahead of it: it may then move
// away from the peer, not toward it.
//
// A teammate never heard (discovery between two hosts can take many seconds on a lossy link, and
// the referee starts the mission once it hears every drone, not once every drone hears every
// other) is out of sight the same way, with the plane it can be known by: the bisector of the
// two drones' starts, which every drone computes alike from the scenario (ExpectTeam). The
// teammate, not hearing this drone either, keeps to the same plane from its side. Discovery is
// not always mutual at once (one side can hear the other for seconds before it is heard), so a
// drone says in each state whom it accounts for (StateMsg::heard), and a teammate whose newest
// state does not name this drone bounds it by that plane too, whether it is live or lost: both
// keep to the plane until each flies plans made knowing the other. Not covered: a teammate's
// process restarted in flight (it starts again at its start, knowing nobody, while this drone
// may be deep in that start's half; the plane is then moved to r_plan ahead of this drone, so it
// can only move away), and hosts that compute different starts (the same build and scenario).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/agents/core/messages.h"
#include "sprr/planner/sprr.h"

namespace sprr::agents {

struct PeerEvent {
  enum class Kind : std::uint8_t { kJoined, kLost, kRegained };
  Kind kind = Kind::kJoined;
  int id = 0;
  double t_s = 0.0;    ///< mission time at which this drone noticed
  double age_s = 0.0;  ///< age of the peer's newest sample then
};
const char* ToString(PeerEvent::Kind kind);

/// A teammate and where it starts, for PeerTable::ExpectTeam.
struct Teammate {
  int id = 0;
  Role role = Role::kPursuer;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
};

class PeerTable {
 public:
  /// Throws std::invalid_argument unless v_max_mps and lost_after_s are > 0.
  PeerTable(int self_id, double v_max_mps, double lost_after_s);

  /// The team this drone flies with, where each starts and where it starts itself, in the same
  /// layout: until a state of a teammate arrives, and while its states do not name this drone as
  /// heard, it bounds this drone's own region by the bisector of the two starts (out_of_sight()).
  /// Without it, a peer never heard bounds nothing.
  /// Ids outside 0..kMaxDrones-1, this drone's own and non-finite starts are ignored.
  void ExpectTeam(const Eigen::Vector3d& own_start, const std::vector<Teammate>& team);
  /// Marks the senders of states as heard (heard()) without judging them: for the states a drone
  /// publishes before its flight, while Update does not run yet.
  void Note(const std::vector<StateMsg>& states);
  /// Bit k: a state of drone k was handed to Update or Note (what a drone names before its
  /// first plan; Agent).
  std::uint64_t heard() const { return heard_; }
  /// Judges the newest state of every peer (as Exchange::PeerStates gives them) at mission
  /// time t_s, stamp now_ns: live peers become positions with uncertainty v_max * age.
  /// self: this drone's position now, for the lost peers' planes (null: lost peers bound
  /// nothing); r_plan_m: the builder's offset of every bisector from its midpoint.
  void Update(const std::vector<StateMsg>& states, double t_s, std::int64_t now_ns,
              const Eigen::Vector3d* self = nullptr, double r_plan_m = 0.0);
  /// The live peers of the last Update, in id order.
  const std::vector<planner::AgentPosition>& live() const { return live_; }
  /// The lost peers and the teammates not heard yet of the last Update as bounds of this drone's
  /// own region: mirror images of this drone across the plane each keeps (see above). Empty
  /// without self.
  const std::vector<planner::AgentPosition>& out_of_sight() const { return out_of_sight_; }
  /// Events not yet taken; TakeEvents clears them.
  std::vector<PeerEvent> TakeEvents();

 private:
  int self_id_;
  std::uint64_t self_bit_;  ///< this drone's bit in a StateMsg::heard
  double v_max_mps_;
  double lost_after_s_;
  std::vector<char> known_;
  std::vector<char> lost_;
  /// Per peer: whether its newest state names this drone as heard.
  std::vector<char> hears_me_;
  /// This drone's position at a past stamp (nearest kept; the oldest if older).
  Eigen::Vector3d OwnPositionAt(std::int64_t stamp_ns) const;
  /// Adds to out_of_sight_ the mirror image of self across the bisector of peer_p and mine
  /// (moved back to r_plan ahead of self if self is past it).
  void KeepPlane(int id, Role role, const Eigen::Vector3d& peer_p, const Eigen::Vector3d& mine,
                 const Eigen::Vector3d& self, double r_plan_m);

  std::vector<planner::AgentPosition> live_;
  std::vector<planner::AgentPosition> out_of_sight_;
  std::vector<PeerEvent> events_;
  /// This drone's recent positions (a ring, one per Update with self).
  struct OwnSample {
    std::int64_t stamp_ns = 0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
  };
  std::vector<OwnSample> own_;
  std::size_t own_next_ = 0;
  std::size_t own_count_ = 0;
  /// Per lost peer: the stamp of its newest sample and this drone's position then.
  std::vector<std::int64_t> anchor_stamp_ns_;
  std::vector<Eigen::Vector3d> anchor_;
  std::uint64_t heard_ = 0;
  /// ExpectTeam's teammates, and this drone's start.
  std::vector<Teammate> team_;
  Eigen::Vector3d own_start_ = Eigen::Vector3d::Zero();
};

}  // namespace sprr::agents
