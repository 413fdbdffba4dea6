#pragma once
// What a drone knows of its peers (DESIGN.md section 3): the newest valid state of each, grown
// by v_max * age before it bounds a region (the peer may have flown that far since), and lost
// once its newest sample is older than the lost limit (a lost peer bounds nothing until it is
// heard from again). Joins, losses and regains are kept as events for the drone's log.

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

class PeerTable {
 public:
  /// Throws std::invalid_argument unless v_max_mps and lost_after_s are > 0.
  PeerTable(int self_id, double v_max_mps, double lost_after_s);

  /// Judges the newest state of every peer (as Exchange::PeerStates gives them) at mission
  /// time t_s, stamp now_ns: live peers become positions with uncertainty v_max * age.
  void Update(const std::vector<StateMsg>& states, double t_s, std::int64_t now_ns);
  /// The live peers of the last Update, in id order.
  const std::vector<planner::AgentPosition>& live() const { return live_; }
  /// Events not yet taken; TakeEvents clears them.
  std::vector<PeerEvent> TakeEvents();

 private:
  int self_id_;
  double v_max_mps_;
  double lost_after_s_;
  std::vector<char> known_;
  std::vector<char> lost_;
  std::vector<planner::AgentPosition> live_;
  std::vector<PeerEvent> events_;
};

}  // namespace sprr::agents
