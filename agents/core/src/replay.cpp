#include "sprr/agents/core/replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace sprr::agents {
namespace {

constexpr double kVelocityQuantumMps = 0.001;
constexpr double kQuaternionScale = 32767.0;
constexpr std::size_t kMagicSize = sizeof(kReplayMagic) - 1;
constexpr std::size_t kFrameHeadSize = 5;  // u8 kind, u32 size

template <typename T>
void Put(std::string* b, T v) {
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  b->append(raw, sizeof(T));
}

template <typename T>
T Clamped(double v) {
  if (!std::isfinite(v)) return 0;
  const double lo = static_cast<double>(std::numeric_limits<T>::min());
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  return static_cast<T>(std::lround(std::clamp(v, lo, hi)));
}

class Encoder {
 public:
  Encoder(std::string* b, const ReplayHeader& h) : b_(b), h_(h) {}
  void Point(const Eigen::Vector3d& p) {
    for (int i = 0; i < 3; ++i)
      Put<std::uint16_t>(b_, Clamped<std::uint16_t>((p[i] - h_.origin_m[i]) / h_.quantum_m));
  }
  void Polytope(const ReplayPolytope& p) {
    const std::size_t vertices = std::min<std::size_t>(p.vertices.size(), 0xffff);
    const bool narrow = vertices <= kReplayNarrowLoopVertices;
    Put<std::uint16_t>(b_, static_cast<std::uint16_t>(vertices));
    for (std::size_t i = 0; i < vertices; ++i) Point(p.vertices[i]);
    const std::size_t faces = std::min<std::size_t>(p.faces.size(), 0xffff);
    Put<std::uint16_t>(b_, static_cast<std::uint16_t>(faces));
    for (std::size_t f = 0; f < faces; ++f) {
      const auto& face = p.faces[f];
      Put<std::uint8_t>(b_, static_cast<std::uint8_t>(face.kind));
      Put<std::int16_t>(b_, Clamped<std::int16_t>(face.id));
      const std::size_t n = std::min<std::size_t>(face.loop.size(), 0xff);
      Put<std::uint8_t>(b_, static_cast<std::uint8_t>(n));
      for (std::size_t i = 0; i < n; ++i) {
        if (narrow)
          Put<std::uint8_t>(b_, static_cast<std::uint8_t>(face.loop[i]));
        else
          Put<std::uint16_t>(b_, static_cast<std::uint16_t>(face.loop[i]));
      }
    }
  }

 private:
  std::string* b_;
  const ReplayHeader& h_;
};

class Decoder {
 public:
  Decoder(const char* data, std::size_t size, const ReplayHeader& h)
      : p_(data), end_(data + size), h_(h) {}
  template <typename T>
  T Get() {
    T v{};
    if (static_cast<std::size_t>(end_ - p_) < sizeof(T)) {
      ok_ = false;
      return v;
    }
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  Eigen::Vector3d Point() {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i)
      p[i] = h_.origin_m[i] + h_.quantum_m * static_cast<double>(Get<std::uint16_t>());
    return p;
  }
  void Polytope(ReplayPolytope* out) {
    out->vertices.resize(Get<std::uint16_t>());
    const bool narrow = out->vertices.size() <= kReplayNarrowLoopVertices;
    for (auto& v : out->vertices) v = Point();
    out->faces.resize(ok_ ? Get<std::uint16_t>() : 0);
    for (auto& face : out->faces) {
      const auto kind = Get<std::uint8_t>();
      if (kind > static_cast<std::uint8_t>(FaceKind::kPeer)) ok_ = false;
      face.kind = static_cast<FaceKind>(kind);
      face.id = Get<std::int16_t>();
      face.loop.resize(Get<std::uint8_t>());
      for (int& i : face.loop) {
        i = narrow ? Get<std::uint8_t>() : Get<std::uint16_t>();
        if (i >= static_cast<int>(out->vertices.size())) ok_ = false;
      }
      if (!ok_) return;
    }
  }
  bool ok() const { return ok_ && p_ == end_; }

 private:
  const char* p_;
  const char* end_;
  const ReplayHeader& h_;
  bool ok_ = true;
};

}  // namespace

ReplayHeader ReplayHeader::For(int id, Role role, const Box& q) {
  ReplayHeader h;
  h.id = id;
  h.role = role;
  h.origin_m = q.min;
  h.quantum_m = std::max(kReplayQuantumM, (q.max - q.min).maxCoeff() / 65535.0);
  return h;
}

void ReplayPolytope::Assign(const planner::Polytope& p) {
  vertices = p.vertices();
  faces.resize(static_cast<std::size_t>(p.num_faces()));
  for (int f = 0; f < p.num_faces(); ++f) {
    const planner::FaceView view = p.face(f);
    Face& face = faces[static_cast<std::size_t>(f)];
    face.kind = view.plane->label.kind;
    face.id = view.plane->label.id;
    face.loop.assign(view.loop, view.loop + view.size);
  }
}

void ReplayPlan::SamplePath(const planner::Trajectory& trajectory) {
  path.clear();
  trajectory_s = trajectory.Duration();
  if (trajectory.empty()) return;
  for (int i = 0; i < kReplayMaxPathPoints; ++i) {
    const double t = std::min(trajectory_s, i * kReplayPathDtS);
    path.push_back(trajectory.Position(t));
    if (t >= trajectory_s) break;
  }
}

ReplayWriter::ReplayWriter(const std::string& path, const ReplayHeader& header,
                           double flush_period_s, LogFile::Mode mode)
    : file_(path, "replay file", mode, flush_period_s), header_(header) {
  nlohmann::json j;
  j["id"] = header.id;
  j["role"] = header.role == Role::kPursuer ? "pursuer" : "evader";
  j["quantum_m"] = header.quantum_m;
  j["origin_m"] = {header.origin_m.x(), header.origin_m.y(), header.origin_m.z()};
  j["path_dt_s"] = kReplayPathDtS;
  const std::string text = j.dump();
  buffer_.assign(kReplayMagic, kMagicSize);
  Put<std::uint32_t>(&buffer_, static_cast<std::uint32_t>(text.size()));
  buffer_ += text;
  file_.Write(buffer_);
  bytes_ += buffer_.size();
  file_.Flush();
}

void ReplayWriter::Emit(ReplayFrameKind kind) {
  const std::uint32_t size = static_cast<std::uint32_t>(buffer_.size());
  char head[kFrameHeadSize];
  head[0] = static_cast<char>(kind);
  std::memcpy(head + 1, &size, sizeof(size));
  file_.Write(std::string_view(head, sizeof(head)));
  file_.Write(buffer_);
  bytes_ += sizeof(head) + buffer_.size();
}

void ReplayWriter::State(const ReplayState& s) {
  buffer_.clear();
  Encoder e(&buffer_, header_);
  Put<double>(&buffer_, s.t_s);
  e.Point(s.p);
  for (int i = 0; i < 3; ++i)
    Put<std::int16_t>(&buffer_, Clamped<std::int16_t>(s.v[i] / kVelocityQuantumMps));
  const Eigen::Vector4d q(s.q.w(), s.q.x(), s.q.y(), s.q.z());
  for (int i = 0; i < 4; ++i)
    Put<std::int16_t>(&buffer_, Clamped<std::int16_t>(q[i] * kQuaternionScale));
  Put<std::uint8_t>(&buffer_, static_cast<std::uint8_t>(s.health));
  Emit(ReplayFrameKind::kState);
}

void ReplayWriter::Plan(const ReplayPlan& p, double t_s, Health health) {
  buffer_.clear();
  Encoder e(&buffer_, header_);
  Put<double>(&buffer_, t_s);
  Put<std::uint8_t>(&buffer_, static_cast<std::uint8_t>(health));
  Put<std::uint8_t>(&buffer_, static_cast<std::uint8_t>(p.goal_kind));
  e.Point(p.goal);
  Put<std::int16_t>(&buffer_, Clamped<std::int16_t>(p.shared_face));
  e.Polytope(p.own);
  e.Polytope(p.evader);
  const std::size_t n = std::min<std::size_t>(p.path.size(), kReplayMaxPathPoints);
  Put<std::uint16_t>(&buffer_, static_cast<std::uint16_t>(n));
  for (std::size_t i = 0; i < n; ++i) e.Point(p.path[i]);
  Put<float>(&buffer_, static_cast<float>(p.trajectory_s));
  Emit(ReplayFrameKind::kPlan);
}

void ReplayWriter::Flush() { file_.Flush(); }

bool ReadReplay(const std::string& path, ReplayFile* out, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  *out = ReplayFile{};
  if (bytes.size() < kMagicSize + 4 || bytes.compare(0, kMagicSize, kReplayMagic) != 0) {
    *error = path + ": not a replay file (no " + std::string(kReplayMagic) + " magic)";
    return false;
  }
  std::uint32_t header_size = 0;
  std::memcpy(&header_size, bytes.data() + kMagicSize, sizeof(header_size));
  std::size_t at = kMagicSize + 4;
  if (bytes.size() - at < header_size) {
    *error = path + ": header cut off";
    return false;
  }
  const auto j = nlohmann::json::parse(bytes.substr(at, header_size), nullptr, false);
  if (!j.is_object() || !j.contains("id") || !j.contains("quantum_m") || !j.contains("origin_m") ||
      !j["origin_m"].is_array() || j["origin_m"].size() != 3) {
    *error = path + ": header is not a replay header (id, quantum_m, origin_m)";
    return false;
  }
  out->header.id = j["id"].get<int>();
  out->header.role = j.value("role", "pursuer") == "evader" ? Role::kEvader : Role::kPursuer;
  out->header.quantum_m = j["quantum_m"].get<double>();
  for (int i = 0; i < 3; ++i) out->header.origin_m[i] = j["origin_m"][i].get<double>();
  at += header_size;
  while (at < bytes.size()) {
    if (bytes.size() - at < kFrameHeadSize) {
      out->cut_off = true;
      break;
    }
    const auto kind = static_cast<std::uint8_t>(bytes[at]);
    std::uint32_t size = 0;
    std::memcpy(&size, bytes.data() + at + 1, sizeof(size));
    at += kFrameHeadSize;
    if (bytes.size() - at < size) {
      out->cut_off = true;
      break;
    }
    Decoder d(bytes.data() + at, size, out->header);
    if (kind == static_cast<std::uint8_t>(ReplayFrameKind::kState)) {
      ReplayState s;
      s.t_s = d.Get<double>();
      s.p = d.Point();
      for (int i = 0; i < 3; ++i) s.v[i] = kVelocityQuantumMps * d.Get<std::int16_t>();
      Eigen::Vector4d q;
      for (int i = 0; i < 4; ++i) q[i] = d.Get<std::int16_t>() / kQuaternionScale;
      s.q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
      s.health = static_cast<Health>(d.Get<std::uint8_t>());
      if (d.ok()) out->states.push_back(s);
    } else if (kind == static_cast<std::uint8_t>(ReplayFrameKind::kPlan)) {
      ReplayPlan p;
      p.t_s = d.Get<double>();
      p.health = static_cast<Health>(d.Get<std::uint8_t>());
      p.goal_kind = static_cast<planner::GoalKind>(d.Get<std::uint8_t>());
      p.goal = d.Point();
      p.shared_face = d.Get<std::int16_t>();
      d.Polytope(&p.own);
      d.Polytope(&p.evader);
      p.path.resize(d.Get<std::uint16_t>());
      for (auto& x : p.path) x = d.Point();
      p.trajectory_s = d.Get<float>();
      if (d.ok()) out->plans.push_back(std::move(p));
    }
    if (!d.ok() && kind >= 1 && kind <= 2) {
      *error = path + ": frame at byte " + std::to_string(at - kFrameHeadSize) + " is malformed";
      return false;
    }
    at += size;  // a frame of an unknown kind is skipped: a newer writer's
  }
  return true;
}

}  // namespace sprr::agents
