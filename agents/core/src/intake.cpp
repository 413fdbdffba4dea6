#include "sprr/agents/core/intake.h"

#include <cstdio>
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

SampleGate::SampleGate(const ValidationLimits& limits, std::string log_prefix, std::FILE* out)
    : validator_(limits),
      log_prefix_(log_prefix),
      log_out_(out),
      log_(std::move(log_prefix), 1.0, out) {}

Reject SampleGate::Order(const LastTaken& last, const WriterId& writer, std::uint32_t seq,
                         std::int64_t stamp_ns, std::int64_t now_ns, bool by_seq_only,
                         std::string* why) const {
  if (!last.valid) return Reject::kNone;
  if (last.writer == writer) {
    if (SeqNewer(seq, last.seq)) return Reject::kNone;
    *why = "seq: " + std::to_string(seq) + " is not newer than this writer's last, " +
           std::to_string(last.seq);
    return Reject::kStaleStamp;
  }
  if (last.owned) {
    *why = "another writer started the mission and owns it";
    return Reject::kSpoofedId;
  }
  if (now_ns - last.taken_ns < SecondsToNs(kTakeoverSilenceS)) {
    char text[128];
    std::snprintf(text, sizeof(text),
                  "id: another writer holds it, heard %.2f s ago (it passes on after %.1f s of "
                  "silence)",
                  NsToSeconds(now_ns - last.taken_ns), kTakeoverSilenceS);
    *why = text;
    return Reject::kSpoofedId;
  }
  if (by_seq_only || stamp_ns > last.stamp_ns) return Reject::kNone;
  *why = "stamp_ns: not newer than the id's last sample from another writer";
  return Reject::kStaleStamp;
}

template <typename Msg>
Reject SampleGate::AdmitLocked(const Msg& m, int slot, Slots* slots, const WriterId& writer,
                               std::int64_t now_ns, const char* what, bool by_seq_only) {
  std::string& why = why_;
  why.clear();
  Reject reason = validator_.Check(m, now_ns, &why);
  LastTaken* last = nullptr;
  if (reason == Reject::kNone) {
    last = &(*slots)[static_cast<std::size_t>(slot)];
    reason = Order(*last, writer, m.seq, m.stamp_ns, now_ns, by_seq_only, &why);
    if constexpr (std::is_same_v<Msg, StateMsg>) {
      if (reason == Reject::kNone && last->valid && last->writer == writer)
        reason = validator_.CheckMotion(last->position, last->stamp_ns, m, &why);
    }
  }
  int sender = -1;
  if constexpr (!std::is_same_v<Msg, MissionMsg>) sender = m.id;
  if (reason != Reject::kNone) {
    RefuseLocked(reason, what, sender, now_ns, why.c_str(), &writer);
    return reason;
  }
  Tally(writer, what, sender, Reject::kNone, nullptr);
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

void SampleGate::RefuseLocked(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
                              const char* detail, const WriterId* writer) {
  rejected_.Count(reason);
  log_.Dropped(reason, what, sender_id, now_ns, detail);
  if (writer != nullptr) Tally(*writer, what, sender_id, reason, detail);
}

void SampleGate::Tally(const WriterId& writer, const char* what, int sender_id, Reject reason,
                       const char* detail) {
  auto it = writers_.find(writer);
  if (it == writers_.end()) {
    if (writers_.size() >= kMaxTrackedWriters) return;
    it = writers_.emplace(writer, WriterTally{}).first;
  }
  WriterTally& t = it->second;
  if (reason == Reject::kNone) {
    ++t.taken;
    return;
  }
  if (++t.refused != kSilencedAfterSamples || t.taken > 0 || log_out_ == nullptr) return;
  const std::string who = describe_writer_ ? describe_writer_(writer) : WriterText(writer);
  std::fprintf(log_out_,
               "%s: every sample of %s on sprr/%s (claiming drone %d) has been dropped, %d of "
               "%d: it is not heard. The last: %s%s%s%s\n",
               log_prefix_.c_str(), who.c_str(), what, sender_id, kSilencedAfterSamples,
               kSilencedAfterSamples, ToString(reason), detail != nullptr && *detail ? " (" : "",
               detail != nullptr ? detail : "", detail != nullptr && *detail ? ")" : "");
  std::fflush(log_out_);
}

std::string WriterText(const WriterId& writer) {
  static const char* kHex = "0123456789abcdef";
  std::string out = "writer ";
  for (std::size_t i = 0; i < writer.size(); ++i) {
    if (i > 0) out += i == 12 ? '|' : '.';
    out += kHex[writer[i] >> 4];
    out += kHex[writer[i] & 15];
  }
  return out;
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
                        const char* detail, const WriterId* writer) {
  std::lock_guard<std::mutex> lock(mutex_);
  RefuseLocked(reason, what, sender_id, now_ns, detail, writer);
}

void SampleGate::DescribeWritersWith(std::function<std::string(const WriterId&)> describe) {
  std::lock_guard<std::mutex> lock(mutex_);
  describe_writer_ = std::move(describe);
}

RejectCounters SampleGate::rejected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rejected_;
}

}  // namespace sprr::agents
