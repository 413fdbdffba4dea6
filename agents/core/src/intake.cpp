#include "sprr/agents/core/intake.h"

#include <type_traits>
#include <utility>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {

/// Serial-number comparison (RFC 1982): a is newer than b, across wrap-around.
bool SeqNewer(std::uint32_t a, std::uint32_t b) {
  return a != b && static_cast<std::uint32_t>(a - b) < 0x80000000u;
}

}  // namespace

WriterId MemoryWriterId(int endpoint) {
  WriterId id{};
  id[0] = 0xff;  // no DDS GUID prefix starts with this vendor byte pair
  id[1] = 0xff;
  for (int b = 0; b < 4; ++b)
    id[static_cast<std::size_t>(12 + b)] =
        static_cast<std::uint8_t>((static_cast<unsigned>(endpoint) >> (8 * b)) & 0xffu);
  return id;
}

SampleGate::SampleGate(const ValidationLimits& limits, std::string log_prefix)
    : validator_(limits), log_(std::move(log_prefix)) {}

Reject SampleGate::Order(const LastTaken& last, const WriterId& writer, std::uint32_t seq,
                         std::int64_t stamp_ns, std::int64_t now_ns, bool by_seq_only) const {
  if (!last.valid) return Reject::kNone;
  if (last.writer == writer) return SeqNewer(seq, last.seq) ? Reject::kNone : Reject::kStaleStamp;
  if (last.owned) return Reject::kSpoofedId;
  if (now_ns - last.taken_ns < SecondsToNs(kTakeoverSilenceS)) return Reject::kSpoofedId;
  if (by_seq_only) return Reject::kNone;
  return stamp_ns > last.stamp_ns ? Reject::kNone : Reject::kStaleStamp;
}

template <typename Msg>
Reject SampleGate::AdmitLocked(const Msg& m, int slot, Slots* slots, const WriterId& writer,
                               std::int64_t now_ns, const char* what, bool by_seq_only) {
  Reject reason = validator_.Check(m, now_ns);
  LastTaken* last = nullptr;
  if (reason == Reject::kNone) {
    last = &(*slots)[static_cast<std::size_t>(slot)];
    reason = Order(*last, writer, m.seq, m.stamp_ns, now_ns, by_seq_only);
    if constexpr (std::is_same_v<Msg, StateMsg>) {
      if (reason == Reject::kNone && last->valid && last->writer == writer)
        reason = validator_.CheckMotion(last->position, last->stamp_ns, m);
    }
  }
  if (reason != Reject::kNone) {
    int sender = -1;
    if constexpr (!std::is_same_v<Msg, MissionMsg>) sender = m.id;
    rejected_.Count(reason);
    log_.Dropped(reason, what, sender, now_ns);
    return reason;
  }
  last->valid = true;
  last->writer = writer;
  last->seq = m.seq;
  last->stamp_ns = m.stamp_ns;
  last->taken_ns = now_ns;
  if constexpr (std::is_same_v<Msg, StateMsg>) last->position = m.p;
  if constexpr (std::is_same_v<Msg, MissionMsg>) {
    if (m.phase != MissionPhase::kWaiting) last->owned = true;
  }
  return Reject::kNone;
}

Reject SampleGate::Admit(const StateMsg& m, const WriterId& writer, std::int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  return AdmitLocked(m, m.id, &state_, writer, now_ns, "state", false);
}

Reject SampleGate::Admit(const RegionMsg& m, const WriterId& writer, std::int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  return AdmitLocked(m, m.id, &region_, writer, now_ns, "region", false);
}

Reject SampleGate::Admit(const TrajectoryMsg& m, const WriterId& writer, std::int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  return AdmitLocked(m, m.id, &trajectory_, writer, now_ns, "trajectory", false);
}

Reject SampleGate::Admit(const MissionMsg& m, const WriterId& writer, std::int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  return AdmitLocked(m, 0, &mission_, writer, now_ns, "mission", true);
}

void SampleGate::Refuse(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
                        const char* detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  rejected_.Count(reason);
  log_.Dropped(reason, what, sender_id, now_ns, detail);
}

RejectCounters SampleGate::rejected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rejected_;
}

}  // namespace sprr::agents
