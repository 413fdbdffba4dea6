// Writes the wire fuzzer's seed corpus (tests/fuzz/corpus/wire): one valid sample of each topic, as
// the stack's own ToIdl and the generated serializer put it on the wire, with the fuzz input's
// header (topic byte, receiver clock offset 0). Run by hand after an IDL change:
//   build-fuzz/wire_seeds tests/fuzz/corpus/wire

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <sprr_msgs.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "sprr/agents/net/convert.h"

namespace {

using namespace sprr::agents;
constexpr std::int64_t kNow_ns = 1'700'000'000'000'000'000;

template <typename Idl>
std::string Bytes(const Idl& idl, std::uint8_t topic) {
  std::vector<char> buf(1 << 16);
  eprosima::fastcdr::FastBuffer fb(buf.data(), buf.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  idl.serialize(cdr);
  std::string out(1, static_cast<char>(topic));
  out.append(4, '\0');
  out.append(buf.data(), cdr.getSerializedDataLength());
  return out;
}

void Write(const std::string& dir, const std::string& name, const std::string& bytes) {
  std::ofstream(dir + "/" + name, std::ios::binary) << bytes;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: wire_seeds DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  StateMsg s;
  s.id = 2;
  s.seq = 7;
  s.stamp_ns = kNow_ns - 10'000'000;
  s.p = {5, 5, 2};
  s.v = {1, 0, 0};
  s.health = Health::kFlying;
  sprr::msgs::AgentState state;
  ToIdl(s, &state);
  Write(dir, "state", Bytes(state, 0));
  StateMsg s2 = s;
  s2.seq++;
  s2.stamp_ns += 20'000'000;
  s2.p.x() += 0.02;
  sprr::msgs::AgentState state2;
  ToIdl(s2, &state2);
  // Both states serialise to the same length, so the second starts at half the payload.
  Write(dir, "state_pair", Bytes(state, 4) + Bytes(state2, 4).substr(5));
  RegionMsg r;
  r.id = 2;
  r.stamp_ns = kNow_ns - 30'000'000;
  r.status = sprr::planner::SprrStatus::kOk;
  for (const sprr::Halfspace& h :
       sprr::Box{Eigen::Vector3d(2, 2, 1), Eigen::Vector3d(8, 8, 4)}.Halfspaces(
           sprr::FaceKind::kSensing))
    r.halfspaces.push_back(h);
  r.volume_m3 = 108;
  r.goal = {5, 5, 2};
  sprr::msgs::Region region;
  ToIdl(r, &region);
  Write(dir, "region", Bytes(region, 1));
  TrajectoryMsg t;
  t.id = 2;
  t.stamp_ns = kNow_ns - 50'000'000;
  sprr::planner::Trajectory::Coeffs c = sprr::planner::Trajectory::Coeffs::Zero();
  c.col(0) = Eigen::Vector3d(5, 5, 2);
  c.col(1) = Eigen::Vector3d(0.5, 0, 0);
  t.trajectory.AddPiece(1.0, c);
  sprr::msgs::Trajectory trajectory;
  ToIdl(t, &trajectory);
  Write(dir, "trajectory", Bytes(trajectory, 2));
  MissionMsg m;
  m.stamp_ns = kNow_ns;
  m.phase = MissionPhase::kRunning;
  m.epoch_ns = kNow_ns - 5'000'000'000;
  m.t_s = 5;
  m.reason = "";
  sprr::msgs::MissionStatus mission;
  ToIdl(m, &mission);
  Write(dir, "mission", Bytes(mission, 3));
  return 0;
}
