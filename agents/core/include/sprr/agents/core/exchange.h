#pragma once
// How a drone talks to its peers (DESIGN.md section 2): publish its own messages, read the
// newest valid sample of every peer. DdsExchange (dds.h) is the implementation that
// flies; the batch simulator's in-memory lockstep exchange is the other. The drone logic
// (agent.h) sees only this interface, so both run the same code.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/validate.h"

namespace sprr::agents {

class Exchange {
 public:
  virtual ~Exchange() = default;

  virtual void Publish(const StateMsg& m) = 0;
  virtual void Publish(const RegionMsg& m) = 0;
  virtual void Publish(const TrajectoryMsg& m) = 0;

  /// The newest valid state of every peer heard from (never the caller's own), in id order.
  /// Samples were validated on arrival; the caller judges their age.
  virtual void PeerStates(std::vector<StateMsg>* out) = 0;
  /// The newest mission status, if one has arrived.
  virtual std::optional<MissionMsg> Mission() = 0;
  /// The same, and when it arrived by this host's clock into *received_ns where the exchange
  /// knows (by default it does not, and leaves *received_ns as it was).
  virtual std::optional<MissionMsg> MissionReceived(std::int64_t* /*received_ns*/) {
    return Mission();
  }
  /// Samples dropped so far, by reason.
  virtual RejectCounters Rejected() = 0;
  /// After the drone was frozen or starved for longer than its peers wait for a participant:
  /// join the network afresh if the exchange needs to (a secured DDS participant the others
  /// have dropped is never taken back by them; a new one is). Nothing by default.
  virtual void Rejoin() {}
  /// An exchange that sends what Publish is handed from a thread of its own: runs that thread
  /// under SCHED_FIFO at `priority` (0: normally scheduled). False with *error saying why
  /// when it cannot, false with *error empty when it has no such thread (by default).
  virtual bool SetSendPriority(int /*priority*/, std::string* error) {
    error->clear();
    return false;
  }
  /// Called on the send thread after each own state it sends, with when it went out.
  using StateSent = std::function<void(const StateMsg& m, std::int64_t sent_ns)>;
  /// An exchange with a send thread calls `sent` (empty: nothing) from then on, and says true;
  /// one that sends inside Publish says false (its states go out when Publish returns).
  virtual bool OnStateSent(StateSent /*sent*/) { return false; }
  /// Samples handed to Publish that were never sent: a newer one of the same topic took
  /// their place before the send thread got to them, or the middleware would not take them.
  /// 0 by default.
  virtual std::uint64_t SupersededSends() { return 0; }
  /// The states among them.
  virtual std::uint64_t SupersededStates() { return 0; }
};

}  // namespace sprr::agents
