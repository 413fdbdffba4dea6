#include "sprr/agents/core/peer_table.h"

#include <algorithm>
#include <stdexcept>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {

const char* ToString(PeerEvent::Kind kind) {
  switch (kind) {
    case PeerEvent::Kind::kJoined:
      return "peer_joined";
    case PeerEvent::Kind::kLost:
      return "peer_lost";
    case PeerEvent::Kind::kRegained:
      return "peer_regained";
  }
  return "?";
}

PeerTable::PeerTable(int self_id, double v_max_mps, double lost_after_s)
    : self_id_(self_id),
      v_max_mps_(v_max_mps),
      lost_after_s_(lost_after_s),
      known_(kMaxDrones, 0),
      lost_(kMaxDrones, 0) {
  if (!(v_max_mps > 0.0) || !(lost_after_s > 0.0))
    throw std::invalid_argument("PeerTable: v_max_mps and lost_after_s must be > 0");
  live_.reserve(kMaxDrones);
}

void PeerTable::Update(const std::vector<StateMsg>& states, double t_s, std::int64_t now_ns) {
  live_.clear();
  for (const StateMsg& m : states) {
    if (m.id == self_id_ || m.id < 0 || m.id >= kMaxDrones) continue;
    const auto id = static_cast<std::size_t>(m.id);
    const double age_s = std::max(0.0, NsToSeconds(now_ns - m.stamp_ns));
    const bool lost = age_s > lost_after_s_;
    if (!known_[id]) {
      known_[id] = 1;
      events_.push_back({PeerEvent::Kind::kJoined, m.id, t_s, age_s});
    }
    if (lost && !lost_[id]) {
      lost_[id] = 1;
      events_.push_back({PeerEvent::Kind::kLost, m.id, t_s, age_s});
    } else if (!lost && lost_[id]) {
      lost_[id] = 0;
      events_.push_back({PeerEvent::Kind::kRegained, m.id, t_s, age_s});
    }
    if (lost) continue;
    planner::AgentPosition p;
    p.id = m.id;
    p.role = m.role;
    p.position = m.p;
    p.uncertainty_m = v_max_mps_ * age_s;
    p.velocity = m.v;
    live_.push_back(p);
  }
}

std::vector<PeerEvent> PeerTable::TakeEvents() {
  std::vector<PeerEvent> out;
  out.swap(events_);
  return out;
}

}  // namespace sprr::agents
