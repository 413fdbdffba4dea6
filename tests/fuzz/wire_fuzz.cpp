// libFuzzer target: the wire, as a receiver meets it. Input: one byte choosing the topic
// (state, region, trajectory, mission), eight bytes of receiver clock offset, then the CDR
// payload as Fast DDS hands it to the generated type (encapsulation + body). The payload goes
// through the generated deserializer, agents::FromIdl and agents::Validator::Check, as in the
// DDS node. A finding is a crash, a hang, an exception other than fastcdr's, or a sample
// accepted that the validator's rules (validate.h) forbid, re-checked here independently.
// Two state samples in a row also exercise CheckMotion.

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>
#include <sprr_msgs.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "sprr/agents/core/validate.h"
#include "sprr/agents/net/convert.h"

namespace {

using namespace sprr::agents;

/// The receiver's clock: a sane instant (2023) plus up to +-2^31 ns from the input, so that
/// stamps near it can be found; a receiver's own clock never overflows arithmetic.
constexpr std::int64_t kNow_ns = 1'700'000'000'000'000'000;

ValidationLimits Limits() {
  ValidationLimits limits;  // Q, tolerances and speeds as the defaults say
  limits.roles = {Role::kPursuer, Role::kPursuer, Role::kPursuer, Role::kPursuer, Role::kEvader};
  limits.self_id = 1;
  return limits;
}

const ValidationLimits& L() {
  static const ValidationLimits limits = Limits();
  return limits;
}

[[noreturn]] void Finding() { std::abort(); }

void Expect(bool rule) {
  if (!rule) Finding();
}

bool InQ(const Eigen::Vector3d& p) { return L().world.Contains(p, L().outside_tolerance_m); }

/// future_tolerance_s: the topic's (the mission status has its own, wider one).
void ExpectStamp(std::int64_t stamp_ns, std::int64_t now_ns,
                 double future_tolerance_s = L().future_tolerance_s) {
  Expect(stamp_ns > 0);
  Expect(static_cast<double>(stamp_ns - now_ns) <= future_tolerance_s * 1e9 + 1.0);
  Expect(static_cast<double>(now_ns - stamp_ns) <= L().stale_after_s * 1e9 + 1.0);
}

void ExpectSender(int id, Role role) {
  Expect(id >= 0 && id < static_cast<int>(L().roles.size()) && id != L().self_id);
  Expect(L().roles[static_cast<std::size_t>(id)] == role);
}

template <typename Idl>
bool Deserialize(const char* data, std::size_t size, Idl* out) {
  eprosima::fastcdr::FastBuffer buffer(const_cast<char*>(data), size);
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  try {
    cdr.read_encapsulation();
    out->deserialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;  // the generated type refuses it: Fast DDS drops the sample
  }
  return true;
}

void CheckState(const StateMsg& m, std::int64_t now) {
  ExpectSender(m.id, m.role);
  Expect(m.p.allFinite() && m.v.allFinite() && m.a.allFinite() && m.q.coeffs().allFinite());
  Expect(std::abs(m.q.norm() - 1.0) <= 1e-3);
  Expect(InQ(m.p));
  Expect(m.v.norm() <= L().max_speed_mps && m.a.norm() <= L().max_accel_mps2);
  ExpectStamp(m.stamp_ns, now);
}

void CheckRegion(const RegionMsg& m, std::int64_t now) {
  ExpectSender(m.id, m.role);
  Expect(m.halfspaces.size() <= static_cast<std::size_t>(kMaxRegionHalfspaces));
  for (const sprr::Halfspace& h : m.halfspaces) {
    Expect(h.normal.allFinite() && std::isfinite(h.offset));
    Expect(std::abs(h.normal.norm() - 1.0) <= 1e-6);
  }
  Expect(std::isfinite(m.volume_m3) && std::isfinite(m.evader_volume_m3) && InQ(m.goal));
  if (m.has_shared_face) Expect(InQ(m.shared_face_centroid));
  ExpectStamp(m.stamp_ns, now);
}

void CheckTrajectory(const TrajectoryMsg& m, std::int64_t now) {
  Expect(m.id >= 0 && m.id < static_cast<int>(L().roles.size()) && m.id != L().self_id);
  const int pieces = m.trajectory.num_pieces();
  Expect(pieces >= 1 && pieces <= kMaxTrajectoryPieces);
  for (int i = 0; i < pieces; ++i) Expect(m.trajectory.PieceDuration(i) > 0.0);
  const double t = m.trajectory.Duration();
  Expect(std::isfinite(t) && InQ(m.trajectory.Position(0.0)) && InQ(m.trajectory.Position(t)));
  ExpectStamp(m.stamp_ns, now);
}

void CheckMission(const MissionMsg& m, std::int64_t now) {
  Expect(std::isfinite(m.t_s) && std::isfinite(m.capture_distance_m));
  Expect(m.reason.size() <= static_cast<std::size_t>(kMaxReasonLength));
  Expect(m.phase == MissionPhase::kWaiting || m.epoch_ns > 0);
  Expect(m.captured_by >= -1 && m.captured_by < kMaxDrones);
  ExpectStamp(m.stamp_ns, now, L().mission_future_tolerance_s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kHeader = 1 + sizeof(std::int32_t);
  if (size < kHeader) return 0;
  std::int32_t offset = 0;
  std::memcpy(&offset, data + 1, sizeof offset);
  const std::int64_t now = kNow_ns + offset;
  const char* payload = reinterpret_cast<const char*>(data) + kHeader;
  const std::size_t n = size - kHeader;
  static const Validator validator(L());
  switch (data[0] % 5) {
    case 0:
    case 4: {  // 4: two states back to back (the second from the rest of the payload)
      sprr::msgs::AgentState idl;
      StateMsg m;
      if (!Deserialize(payload, n, &idl) || FromIdl(idl, &m) != Reject::kNone) return 0;
      if (validator.Check(m, now) != Reject::kNone) return 0;
      CheckState(m, now);
      if (data[0] % 5 != 4 || n < 8) return 0;
      sprr::msgs::AgentState idl2;
      StateMsg next;
      if (!Deserialize(payload + n / 2, n - n / 2, &idl2) || FromIdl(idl2, &next) != Reject::kNone)
        return 0;
      if (validator.Check(next, now) != Reject::kNone) return 0;
      if (validator.CheckMotion(m.p, m.stamp_ns, next) == Reject::kNone) {
        const double dt_s = std::max(0.0, 1e-9 * static_cast<double>(next.stamp_ns - m.stamp_ns));
        Expect((next.p - m.p).norm() <= L().max_speed_mps * dt_s + L().motion_tolerance_m + 1e-9);
      }
      return 0;
    }
    case 1: {
      sprr::msgs::Region idl;
      RegionMsg m;
      if (!Deserialize(payload, n, &idl) || FromIdl(idl, &m) != Reject::kNone) return 0;
      if (validator.Check(m, now) == Reject::kNone) CheckRegion(m, now);
      return 0;
    }
    case 2: {
      sprr::msgs::Trajectory idl;
      TrajectoryMsg m;
      if (!Deserialize(payload, n, &idl) || FromIdl(idl, &m) != Reject::kNone) return 0;
      if (validator.Check(m, now) == Reject::kNone) CheckTrajectory(m, now);
      return 0;
    }
    default: {
      sprr::msgs::MissionStatus idl;
      MissionMsg m;
      if (!Deserialize(payload, n, &idl) || FromIdl(idl, &m) != Reject::kNone) return 0;
      if (validator.Check(m, now) == Reject::kNone) CheckMission(m, now);
      return 0;
    }
  }
}
