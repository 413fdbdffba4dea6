#pragma once
// The receiver's gate (DESIGN.md section 7): every sample a node takes from outside passes it
// before anything uses it, on the DDS exchange and on the simulator's memory exchange alike, so
// that a simulated trial rejects what a process would. In order:
//   (1) Validator::Check at the receiver's now (validate.h);
//   (2) ordering per sender and topic: from the same writer as the last sample taken for that
//       id, its seq must be newer (serial-number arithmetic, so wrap-around is fine);
//   (3) a different writer under the same id is an impostor (kSpoofedId) while the writer
//       holding the id has been heard within the last kTakeoverSilenceS; after that silence it
//       is taken as the sender restarted (a drone: if its stamp is newer than the last taken
//       one's). The mission topic has one sender, ordered by seq: before the start the same
//       rule holds against a second referee, but the writer whose status started the epoch
//       (any phase past waiting) owns the mission from then on, and every other writer's
//       status is refused however long the owner is silent (no take-over window);
//   (4) states: Validator::CheckMotion against the previous state from the same writer.
// A refusal is counted by reason and logged through one RateLimitedLog. Thread-safe.

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/validate.h"

namespace sprr::agents {

/// Who wrote a sample: the DDS writer's GUID on the wire, the endpoint's index in memory.
using WriterId = std::array<std::uint8_t, 16>;
/// The WriterId of memory endpoint k (distinct for every k).
WriterId MemoryWriterId(int endpoint);

/// A sender's slot passes to another writer only after this much silence of its holder; longer
/// than any peer-lost limit a scenario allows (<= 1 s).
inline constexpr double kTakeoverSilenceS = 1.0;

/// "writer 01.0f.2a...|00.00.01.03": a WriterId for log lines (prefix | entity id).
std::string WriterText(const WriterId& writer);

/// A writer whose first this many samples were all dropped gets a log line of its own: it is
/// discovered and sending, and nobody hears it (a client that leaves a field at its IDL default).
inline constexpr int kSilencedAfterSamples = 25;

class SampleGate {
 public:
  /// log_prefix starts every log line (the node's name); lines go to out (none if null).
  SampleGate(const ValidationLimits& limits, std::string log_prefix, std::FILE* out = stderr);

  /// kNone if the sample may be used at receiver time now_ns (it is then remembered as the
  /// sender's last); otherwise the reason, counted and logged.
  Reject Admit(const StateMsg& m, const WriterId& writer, std::int64_t now_ns);
  Reject Admit(const RegionMsg& m, const WriterId& writer, std::int64_t now_ns);
  Reject Admit(const TrajectoryMsg& m, const WriterId& writer, std::int64_t now_ns);
  Reject Admit(const MissionMsg& m, const WriterId& writer, std::int64_t now_ns);
  /// Counts and logs a sample refused before the gate (by the IDL conversion, or because its
  /// writer may not speak for the id it claims); detail goes into the log line.
  void Refuse(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
              const char* detail = nullptr, const WriterId* writer = nullptr);
  /// How log lines name a writer (DdsNode: its GUID and its participant's name); WriterText
  /// until set.
  void DescribeWritersWith(std::function<std::string(const WriterId&)> describe);

  RejectCounters rejected() const;
  const ValidationLimits& limits() const { return validator_.limits(); }

 private:
  struct LastTaken {
    bool valid = false;
    WriterId writer{};
    std::uint32_t seq = 0;
    std::int64_t stamp_ns = 0;
    std::int64_t taken_ns = 0;  ///< receiver's clock when it was taken
    bool owned = false;  ///< mission: the writer started the epoch; no other writer takes over
    Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< states: where it was
  };
  using Slots = std::array<LastTaken, kMaxDrones>;
  /// Per writer: samples taken and dropped (for the "every sample dropped" line).
  struct WriterTally {
    std::uint64_t taken = 0;
    int refused = 0;
  };
  /// Writers tallied at most (a process making writers by the thousand does not grow the map).
  static constexpr std::size_t kMaxTrackedWriters = 512;

  Reject Order(const LastTaken& last, const WriterId& writer, std::uint32_t seq,
               std::int64_t stamp_ns, std::int64_t now_ns, bool by_seq_only,
               std::string* why) const;
  template <typename Msg>
  Reject AdmitLocked(const Msg& m, int slot, Slots* slots, const WriterId& writer,
                     std::int64_t now_ns, const char* what, bool by_seq_only);
  void RefuseLocked(Reject reason, const char* what, int sender_id, std::int64_t now_ns,
                    const char* detail, const WriterId* writer);
  void Tally(const WriterId& writer, const char* what, int sender_id, Reject reason,
             const char* detail);

  Validator validator_;
  std::string log_prefix_;
  std::FILE* log_out_;
  mutable std::mutex mutex_;
  Slots state_, region_, trajectory_, mission_;
  RejectCounters rejected_;
  RateLimitedLog log_;
  std::string why_;  ///< the last refusal's detail (reused buffer)
  std::map<WriterId, WriterTally> writers_;
  std::function<std::string(const WriterId&)> describe_writer_;
};

}  // namespace sprr::agents
