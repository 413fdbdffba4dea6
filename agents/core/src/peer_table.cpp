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
      self_bit_(self_id >= 0 && self_id < kMaxDrones ? std::uint64_t{1} << self_id : 0),
      v_max_mps_(v_max_mps),
      lost_after_s_(lost_after_s),
      known_(kMaxDrones, 0),
      lost_(kMaxDrones, 0),
      hears_me_(kMaxDrones, 0),
      own_(kOwnHistory),
      anchor_stamp_ns_(kMaxDrones, 0),
      anchor_(kMaxDrones, Eigen::Vector3d::Zero()) {
  if (!(v_max_mps > 0.0) || !(lost_after_s > 0.0))
    throw std::invalid_argument("PeerTable: v_max_mps and lost_after_s must be > 0");
  live_.reserve(kMaxDrones);
  out_of_sight_.reserve(kMaxDrones);
  team_.reserve(kMaxDrones);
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
    heard_ |= std::uint64_t{1} << id;
    hears_me_[id] = static_cast<char>((m.heard & self_bit_) != 0);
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
        // The bisector of the two positions at the peer's newest stamp: where this drone was
        // at that stamp, found once per stamp (the history moves on).
        if (anchor_stamp_ns_[id] != m.stamp_ns) {
          anchor_stamp_ns_[id] = m.stamp_ns;
          anchor_[id] = OwnPositionAt(m.stamp_ns);
        }
        KeepPlane(m.id, m.role, m.p, anchor_[id], *self, r_plan_m);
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
  if (self == nullptr) return;
  for (const Teammate& t : team_) {
    // Lost or not (a peer lost before it named this drone keeps only the plane of the starts
    // from its side, not the lost peer's plane above).
    const auto id = static_cast<std::size_t>(t.id);
    if (!known_[id] || !hears_me_[id])
      KeepPlane(t.id, t.role, t.start, own_start_, *self, r_plan_m);
  }
}

void PeerTable::Note(const std::vector<StateMsg>& states) {
  for (const StateMsg& m : states) {
    if (m.id != self_id_ && m.id >= 0 && m.id < kMaxDrones) heard_ |= std::uint64_t{1} << m.id;
  }
}

void PeerTable::ExpectTeam(const Eigen::Vector3d& own_start, const std::vector<Teammate>& team) {
  team_.clear();
  own_start_ = own_start;
  if (!own_start.allFinite()) return;
  for (const Teammate& t : team) {
    if (t.id < 0 || t.id >= kMaxDrones || t.id == self_id_ || !t.start.allFinite()) continue;
    team_.push_back(t);
  }
}

void PeerTable::KeepPlane(int id, Role role, const Eigen::Vector3d& peer_p,
                          const Eigen::Vector3d& mine, const Eigen::Vector3d& self,
                          double r_plan_m) {
  // The plane as a mirror image of this drone across it (its bisector with this drone is that
  // plane).
  const Eigen::Vector3d gap = peer_p - mine;
  const double d = gap.norm();
  if (!(d > 0.0) || !std::isfinite(d)) return;
  const Eigen::Vector3d n = gap / d;
  const Eigen::Vector3d mid = 0.5 * (peer_p + mine);
  // This drone's distance to the plane; at least r_plan so that it stays inside.
  const double h = std::max(n.dot(mid - self), r_plan_m);
  planner::AgentPosition ghost;
  ghost.id = id;
  ghost.role = role;
  ghost.position = self + 2.0 * h * n;
  out_of_sight_.push_back(ghost);
}

std::vector<PeerEvent> PeerTable::TakeEvents() {
  std::vector<PeerEvent> out;
  out.swap(events_);
  return out;
}

}  // namespace sprr::agents
