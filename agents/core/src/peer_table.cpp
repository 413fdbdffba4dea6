#include "sprr/agents/core/peer_table.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {
/// Own positions kept: Update runs at the state rate (and at each replan), so 256 cover more
/// than the lost limit (at most 1 s) at up to 128 Hz, the stamps of a peer that was just lost
/// (its plane is then kept in anchor_ for as long as it stays lost).
constexpr std::size_t kOwnHistory = 256;
}  // namespace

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
      lost_(kMaxDrones, 0),
      own_(kOwnHistory),
      anchor_stamp_ns_(kMaxDrones, 0),
      anchor_(kMaxDrones, Eigen::Vector3d::Zero()) {
  if (!(v_max_mps > 0.0) || !(lost_after_s > 0.0))
    throw std::invalid_argument("PeerTable: v_max_mps and lost_after_s must be > 0");
  live_.reserve(kMaxDrones);
}

Eigen::Vector3d PeerTable::OwnPositionAt(std::int64_t stamp_ns) const {
  const OwnSample* best = nullptr;
  for (std::size_t i = 0; i < own_count_; ++i) {
    const OwnSample& s = own_[i];
    if (best == nullptr ||
        std::llabs(s.stamp_ns - stamp_ns) < std::llabs(best->stamp_ns - stamp_ns))
      best = &s;
  }
  return best != nullptr ? best->p : Eigen::Vector3d::Zero();
}

void PeerTable::Update(const std::vector<StateMsg>& states, double t_s, std::int64_t now_ns,
                       const Eigen::Vector3d* self, double r_plan_m) {
  live_.clear();
  out_of_sight_.clear();
  if (self != nullptr) {
    own_[own_next_] = {now_ns, *self};
    own_next_ = (own_next_ + 1) % own_.size();
    own_count_ = std::min(own_count_ + 1, own_.size());
  }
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
    if (lost) {
      if (self != nullptr) {
        // The bisector of the two positions at the peer's newest stamp, as a mirror image of
        // this drone across it (its bisector with this drone is that plane).
        // Where this drone was at that stamp, found once per stamp: the history moves on.
        if (anchor_stamp_ns_[id] != m.stamp_ns) {
          anchor_stamp_ns_[id] = m.stamp_ns;
          anchor_[id] = OwnPositionAt(m.stamp_ns);
        }
        const Eigen::Vector3d& mine = anchor_[id];
        const Eigen::Vector3d gap = m.p - mine;
        const double d = gap.norm();
        if (d > 0.0 && std::isfinite(d)) {
          const Eigen::Vector3d n = gap / d;
          const Eigen::Vector3d mid = 0.5 * (m.p + mine);
          // This drone's distance to the plane; at least r_plan so that it stays inside.
          const double h = std::max(n.dot(mid - *self), r_plan_m);
          planner::AgentPosition ghost;
          ghost.id = m.id;
          ghost.role = m.role;
          ghost.position = *self + 2.0 * h * n;
          out_of_sight_.push_back(ghost);
        }
      }
      continue;
    }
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
