#include "sprr/agents/sim/memory_exchange.h"

#include <string>

namespace sprr::agents {
namespace {

/// The board's mission status comes from one referee, endpoint -1.
constexpr int kRefereeEndpoint = -1;

}  // namespace

MemoryBoard::MemoryBoard(int num_drones)
    : states(static_cast<std::size_t>(num_drones)),
      has_state(static_cast<std::size_t>(num_drones), 0),
      regions(static_cast<std::size_t>(num_drones)),
      trajectories(static_cast<std::size_t>(num_drones)) {}

MemoryExchange::MemoryExchange(MemoryBoard* board, int self_id, const ValidationLimits& limits)
    : board_(board),
      self_id_(self_id),
      gate_(limits, "drone " + std::to_string(self_id)),
      taken_(board->states.size()),
      seen_seq_(board->states.size(), 0),
      seen_(board->states.size(), 0) {}

void MemoryExchange::Publish(const StateMsg& m) {
  const auto id = static_cast<std::size_t>(m.id);
  if (id >= board_->states.size()) return;
  board_->states[id] = m;
  board_->has_state[id] = 1;
}

void MemoryExchange::Publish(const RegionMsg& m) {
  const auto id = static_cast<std::size_t>(m.id);
  if (id < board_->regions.size()) board_->regions[id] = m;
}

void MemoryExchange::Publish(const TrajectoryMsg& m) {
  const auto id = static_cast<std::size_t>(m.id);
  if (id < board_->trajectories.size()) board_->trajectories[id] = m;
}

void MemoryExchange::PeerStates(std::vector<StateMsg>* out) {
  out->clear();
  for (std::size_t id = 0; id < board_->states.size(); ++id) {
    if (static_cast<int>(id) == self_id_) continue;
    if (board_->has_state[id]) {
      const StateMsg& m = board_->states[id];
      // Each board sample is judged once, as a DDS reader takes each sample once.
      if (!seen_[id] || m.seq != seen_seq_[id]) {
        seen_[id] = 1;
        seen_seq_[id] = m.seq;
        if (gate_.Admit(m, MemoryWriterId(static_cast<int>(id)), board_->now_ns) == Reject::kNone)
          taken_[id] = m;
      }
    }
    if (taken_[id]) out->push_back(*taken_[id]);
  }
}

std::optional<MissionMsg> MemoryExchange::Mission() {
  if (board_->mission && (!mission_seen_ || board_->mission->seq != mission_seen_seq_)) {
    mission_seen_ = true;
    mission_seen_seq_ = board_->mission->seq;
    if (gate_.Admit(*board_->mission, MemoryWriterId(kRefereeEndpoint), board_->now_ns) ==
        Reject::kNone)
      mission_ = board_->mission;
  }
  return mission_;
}

}  // namespace sprr::agents
