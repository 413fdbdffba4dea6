#pragma once
// The simulator's exchange: every endpoint publishes into one shared board and reads its peers'
// newest samples from it through the same SampleGate (core/intake.h) a DDS node uses, so that a
// simulated trial refuses what a process would, and counts it. Not thread-safe: the drones of
// one board are stepped by one thread, which sets the board's clock before each tick.

#include <cstdint>
#include <optional>
#include <vector>

#include "sprr/agents/core/exchange.h"
#include "sprr/agents/core/intake.h"
#include "sprr/agents/core/messages.h"

namespace sprr::agents {

class MemoryBoard {
 public:
  explicit MemoryBoard(int num_drones);
  /// The receivers' clock: every sample read is judged at this instant.
  std::int64_t now_ns = 0;
  std::vector<StateMsg> states;
  std::vector<char> has_state;
  std::vector<RegionMsg> regions;
  std::vector<TrajectoryMsg> trajectories;
  std::optional<MissionMsg> mission;
};

class MemoryExchange : public Exchange {
 public:
  /// Endpoint self_id of board, checking what it reads against limits.
  MemoryExchange(MemoryBoard* board, int self_id, const ValidationLimits& limits);
  void Publish(const StateMsg& m) override;
  void Publish(const RegionMsg& m) override;
  void Publish(const TrajectoryMsg& m) override;
  void PeerStates(std::vector<StateMsg>* out) override;
  std::optional<MissionMsg> Mission() override;
  RejectCounters Rejected() override { return gate_.rejected(); }

 private:
  MemoryBoard* board_;
  int self_id_;
  SampleGate gate_;
  std::vector<std::optional<StateMsg>> taken_;  ///< the newest state admitted per peer
  std::vector<std::uint32_t> seen_seq_;         ///< the board sample last judged per peer
  std::vector<char> seen_;
  std::optional<MissionMsg> mission_;
  std::uint32_t mission_seen_seq_ = 0;
  bool mission_seen_ = false;
};

}  // namespace sprr::agents
