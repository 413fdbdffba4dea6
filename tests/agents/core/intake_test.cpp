// The receiver's gate (core/intake.h): who may speak for the mission.

#include "sprr/agents/core/intake.h"

#include <gtest/gtest.h>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {

ValidationLimits Limits(int self_id) {
  ValidationLimits limits;
  limits.self_id = self_id;
  limits.roles = {Role::kPursuer, Role::kPursuer, Role::kPursuer, Role::kEvader};
  return limits;
}

MissionMsg Status(std::uint32_t seq, MissionPhase phase, std::int64_t now_ns) {
  MissionMsg m;
  m.seq = seq;
  m.stamp_ns = now_ns;
  m.phase = phase;
  m.epoch_ns = phase == MissionPhase::kWaiting ? 0 : now_ns - kNsPerS;
  m.t_s = phase == MissionPhase::kWaiting ? 0.0 : 1.0;
  m.captured_by = -1;
  return m;
}

TEST(SampleGateAuthority, OnlyTheWriterThatStartedTheEpochMayEndIt) {
  // GIVEN a gate that took a running status from the referee's writer
  SampleGate gate(Limits(0), "drone 0");
  const WriterId referee = MemoryWriterId(1);
  const WriterId other = MemoryWriterId(2);
  const std::int64_t t0 = 1000 * kNsPerS;
  MissionMsg running = Status(1, MissionPhase::kRunning, t0);
  ASSERT_EQ(gate.Admit(running, referee, t0), Reject::kNone);
  // WHEN another writer sends an abort after the referee was silent for 10 s
  MissionMsg abort = Status(2, MissionPhase::kAborted, t0 + 10 * kNsPerS);
  abort.epoch_ns = running.epoch_ns;
  // THEN it is refused as an impostor, and the referee's own next status is still taken
  EXPECT_EQ(gate.Admit(abort, other, t0 + 10 * kNsPerS), Reject::kSpoofedId);
  MissionMsg next = Status(3, MissionPhase::kCaptured, t0 + 10 * kNsPerS);
  next.epoch_ns = running.epoch_ns;
  EXPECT_EQ(gate.Admit(next, referee, t0 + 10 * kNsPerS), Reject::kNone);
  // AND before any epoch a silent referee may still be replaced (a restarted referee)
  SampleGate waiting(Limits(0), "drone 0");
  ASSERT_EQ(waiting.Admit(Status(1, MissionPhase::kWaiting, t0), referee, t0), Reject::kNone);
  EXPECT_EQ(
      waiting.Admit(Status(1, MissionPhase::kWaiting, t0 + 2 * kNsPerS), other, t0 + 2 * kNsPerS),
      Reject::kNone);
}

}  // namespace
}  // namespace sprr::agents
