#include "sprr/agents/net/convert.h"

#include <chrono>

namespace sprr::agents {
namespace {

constexpr int kNumRoles = 2;
constexpr int kNumSprrStatus = static_cast<int>(planner::SprrStatus::kObstacleBudget) + 1;
constexpr int kNumFaceKinds = static_cast<int>(FaceKind::kPeer) + 1;
/// Coefficients per trajectory piece on the wire: 3 axes x 6 powers of s.
constexpr int kCoeffsPerPiece = 3 * planner::Trajectory::kNumCoeffs;

msgs::Vec3 ToVec3(const Eigen::Vector3d& v) {
  msgs::Vec3 out;
  out.x(v.x());
  out.y(v.y());
  out.z(v.z());
  return out;
}

Eigen::Vector3d FromVec3(const msgs::Vec3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

bool ValidId(std::int32_t id) { return id >= 0 && id < kMaxDrones; }

const std::string kIdRange = "0.." + std::to_string(kMaxDrones - 1);

/// Returns r; when why is given, names the field, its value and what it must be.
Reject Say(std::string* why, Reject r, const char* field, long long value,
           const std::string& valid) {
  if (why != nullptr) *why = std::string(field) + ": " + std::to_string(value) + " (" + valid + ")";
  return r;
}

template <typename Enum>
std::uint8_t ToOctet(Enum e) {
  return static_cast<std::uint8_t>(e);
}

}  // namespace

void ToIdl(const StateMsg& in, msgs::AgentState* out) {
  out->id(in.id);
  out->role(ToOctet(in.role));
  out->seq(in.seq);
  out->stamp_ns(in.stamp_ns);
  out->p(ToVec3(in.p));
  out->v(ToVec3(in.v));
  out->a(ToVec3(in.a));
  msgs::Quat q;
  q.w(in.q.w());
  q.x(in.q.x());
  q.y(in.q.y());
  q.z(in.q.z());
  out->q(q);
  out->health(ToOctet(in.health));
  out->heard(in.heard);
}

void ToIdl(const RegionMsg& in, msgs::Region* out) {
  out->id(in.id);
  out->role(ToOctet(in.role));
  out->seq(in.seq);
  out->stamp_ns(in.stamp_ns);
  out->status(ToOctet(in.status));
  std::vector<msgs::Halfspace>& hs = out->halfspaces();
  hs.resize(in.halfspaces.size());
  for (std::size_t i = 0; i < in.halfspaces.size(); ++i) {
    const Halfspace& h = in.halfspaces[i];
    hs[i].normal(ToVec3(h.normal));
    hs[i].offset(h.offset);
    hs[i].face_kind(ToOctet(h.label.kind));
    hs[i].label_id(h.label.id);
  }
  out->volume_m3(in.volume_m3);
  out->has_shared_face(in.has_shared_face);
  out->shared_face_area_m2(in.shared_face_area_m2);
  out->shared_face_centroid(ToVec3(in.shared_face_centroid));
  out->evader_volume_m3(in.evader_volume_m3);
  out->goal(ToVec3(in.goal));
}

void ToIdl(const TrajectoryMsg& in, msgs::Trajectory* out) {
  out->id(in.id);
  out->seq(in.seq);
  out->stamp_ns(in.stamp_ns);
  const planner::Trajectory& traj = in.trajectory;
  const int pieces = traj.num_pieces();
  std::vector<double>& durations = out->durations_s();
  std::vector<double>& coeffs = out->coeffs();
  durations.resize(static_cast<std::size_t>(pieces));
  coeffs.resize(static_cast<std::size_t>(kCoeffsPerPiece * pieces));
  for (int i = 0; i < pieces; ++i) {
    durations[static_cast<std::size_t>(i)] = traj.PieceDuration(i);
    const planner::Trajectory::Coeffs& c = traj.PieceCoeffs(i);
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < planner::Trajectory::kNumCoeffs; ++k) {
        coeffs[static_cast<std::size_t>(kCoeffsPerPiece * i + planner::Trajectory::kNumCoeffs * r +
                                        k)] = c(r, k);
      }
    }
  }
}

void ToIdl(const MissionMsg& in, msgs::MissionStatus* out) {
  out->seq(in.seq);
  out->stamp_ns(in.stamp_ns);
  out->phase(ToOctet(in.phase));
  out->epoch_ns(in.epoch_ns);
  out->t_s(in.t_s);
  out->capture_distance_m(in.capture_distance_m);
  out->evader_volume_m3(in.evader_volume_m3);
  out->captured_by(in.captured_by);
  out->rejected_messages(in.rejected_messages);
  out->reason(in.reason);
}

Reject FromIdl(const msgs::AgentState& in, StateMsg* out, std::string* why) {
  if (!ValidId(in.id())) return Say(why, Reject::kBadId, "id", in.id(), kIdRange);
  if (in.role() >= kNumRoles) return Say(why, Reject::kUnknownRole, "role", in.role(), "0..1");
  if (in.health() >= kNumHealth)
    return Say(why, Reject::kUnknownRole, "health", in.health(), "0..6");
  out->id = in.id();
  out->role = static_cast<Role>(in.role());
  out->seq = in.seq();
  out->stamp_ns = in.stamp_ns();
  out->p = FromVec3(in.p());
  out->v = FromVec3(in.v());
  out->a = FromVec3(in.a());
  out->q = Eigen::Quaterniond(in.q().w(), in.q().x(), in.q().y(), in.q().z());
  out->health = static_cast<Health>(in.health());
  out->heard = in.heard();
  return Reject::kNone;
}

Reject FromIdl(const msgs::Region& in, RegionMsg* out, std::string* why) {
  if (!ValidId(in.id())) return Say(why, Reject::kBadId, "id", in.id(), kIdRange);
  if (in.role() >= kNumRoles) return Say(why, Reject::kUnknownRole, "role", in.role(), "0..1");
  if (in.status() >= kNumSprrStatus)
    return Say(why, Reject::kUnknownRole, "status", in.status(), "0..7");
  const std::vector<msgs::Halfspace>& hs = in.halfspaces();
  if (hs.size() > static_cast<std::size_t>(kMaxRegionHalfspaces))
    return Say(why, Reject::kOversized, "halfspaces (count)", static_cast<long long>(hs.size()),
               "at most " + std::to_string(kMaxRegionHalfspaces));
  for (const msgs::Halfspace& h : hs) {
    if (h.face_kind() >= kNumFaceKinds)
      return Say(why, Reject::kUnknownRole, "halfspaces[].face_kind", h.face_kind(), "0..3");
  }
  out->id = in.id();
  out->role = static_cast<Role>(in.role());
  out->seq = in.seq();
  out->stamp_ns = in.stamp_ns();
  out->status = static_cast<planner::SprrStatus>(in.status());
  out->halfspaces.resize(hs.size());
  for (std::size_t i = 0; i < hs.size(); ++i) {
    Halfspace& h = out->halfspaces[i];
    h.normal = FromVec3(hs[i].normal());
    h.offset = hs[i].offset();
    h.label.kind = static_cast<FaceKind>(hs[i].face_kind());
    h.label.id = hs[i].label_id();
  }
  out->volume_m3 = in.volume_m3();
  out->has_shared_face = in.has_shared_face();
  out->shared_face_area_m2 = in.shared_face_area_m2();
  out->shared_face_centroid = FromVec3(in.shared_face_centroid());
  out->evader_volume_m3 = in.evader_volume_m3();
  out->goal = FromVec3(in.goal());
  return Reject::kNone;
}

Reject FromIdl(const msgs::Trajectory& in, TrajectoryMsg* out, std::string* why) {
  if (!ValidId(in.id())) return Say(why, Reject::kBadId, "id", in.id(), kIdRange);
  const std::vector<double>& durations = in.durations_s();
  const std::vector<double>& coeffs = in.coeffs();
  if (durations.size() > static_cast<std::size_t>(kMaxTrajectoryPieces)) {
    return Say(why, Reject::kOversized, "durations_s (count)",
               static_cast<long long>(durations.size()),
               "at most " + std::to_string(kMaxTrajectoryPieces));
  }
  if (coeffs.size() != static_cast<std::size_t>(kCoeffsPerPiece) * durations.size()) {
    return Say(why, Reject::kMalformed, "coeffs (count)", static_cast<long long>(coeffs.size()),
               std::to_string(kCoeffsPerPiece) + " per piece");
  }
  out->id = in.id();
  out->seq = in.seq();
  out->stamp_ns = in.stamp_ns();
  out->trajectory.Clear();
  planner::Trajectory::Coeffs c;
  for (std::size_t i = 0; i < durations.size(); ++i) {
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < planner::Trajectory::kNumCoeffs; ++k) {
        c(r, k) = coeffs[kCoeffsPerPiece * i +
                         static_cast<std::size_t>(planner::Trajectory::kNumCoeffs * r + k)];
      }
    }
    if (!out->trajectory.AddPiece(durations[i], c))
      return Say(why, Reject::kMalformed, "durations_s[i] or coeffs of piece",
                 static_cast<long long>(i), "finite, duration > 0");
  }
  return Reject::kNone;
}

Reject FromIdl(const msgs::MissionStatus& in, MissionMsg* out, std::string* why) {
  if (in.phase() >= kNumMissionPhases)
    return Say(why, Reject::kUnknownRole, "phase", in.phase(), "0..4");
  if (in.reason().size() > static_cast<std::size_t>(kMaxReasonLength))
    return Say(why, Reject::kOversized, "reason (bytes)",
               static_cast<long long>(in.reason().size()),
               "at most " + std::to_string(kMaxReasonLength));
  out->seq = in.seq();
  out->stamp_ns = in.stamp_ns();
  out->phase = static_cast<MissionPhase>(in.phase());
  out->epoch_ns = in.epoch_ns();
  out->t_s = in.t_s();
  out->capture_distance_m = in.capture_distance_m();
  out->evader_volume_m3 = in.evader_volume_m3();
  out->captured_by = in.captured_by();
  out->rejected_messages = in.rejected_messages();
  out->reason = in.reason();
  return Reject::kNone;
}

}  // namespace sprr::agents
