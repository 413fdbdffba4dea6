#include "sprr/agents/core/replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

class ReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sprr_replay_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const char* name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// A box cut by one bisector against drone 3: the kind of region a replay shows.
planner::Polytope Region() {
  planner::Polytope p;
  p.SetBox({Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(4, 6, 3)});
  Halfspace h;
  h.normal = Eigen::Vector3d(1, 1, 0).normalized();
  h.offset = h.normal.dot(Eigen::Vector3d(3, 4, 1));
  h.label = {FaceKind::kPeer, 3};
  p.Clip(h);
  return p;
}

ReplayHeader Header() {
  ReplayHeader h;
  h.id = 2;
  h.role = Role::kPursuer;
  h.origin_m = Eigen::Vector3d(0, 0, 0);
  return h;
}

TEST_F(ReplayTest, StatesAndPlansReadBackWithinTheirQuanta) {
  const std::string path = Path("drone_2_replay.bin");
  const planner::Polytope region = Region();
  ReplayState s;
  s.t_s = 1.25;
  s.p = Eigen::Vector3d(12.3456, 7.0004, 1.5);
  s.v = Eigen::Vector3d(0.5, -0.25, 0.0101);
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  s.health = Health::kFlying;
  ReplayPlan plan;
  plan.goal_kind = planner::GoalKind::kSharedFace;
  plan.goal = Eigen::Vector3d(3.0, 4.0, 1.0);
  plan.own.Assign(region);
  plan.evader.Assign(region);
  plan.shared_face = region.FindFace({FaceKind::kPeer, 3});
  plan.path = {Eigen::Vector3d(1.5, 2.5, 0.5), Eigen::Vector3d(1.6, 2.6, 0.5)};
  plan.trajectory_s = 2.5;
  {
    ReplayWriter w(path, Header());
    w.State(s);
    w.Plan(plan, 1.3, Health::kBraking);
  }
  ReplayFile f;
  std::string error;
  ASSERT_TRUE(ReadReplay(path, &f, &error)) << error;
  EXPECT_FALSE(f.cut_off);
  EXPECT_EQ(f.header.id, 2);
  ASSERT_EQ(f.states.size(), 1u);
  ASSERT_EQ(f.plans.size(), 1u);
  const ReplayState& rs = f.states[0];
  EXPECT_DOUBLE_EQ(rs.t_s, 1.25);
  EXPECT_LE((rs.p - s.p).cwiseAbs().maxCoeff(), 0.5 * kReplayQuantumM + 1e-12);
  EXPECT_LE((rs.v - s.v).cwiseAbs().maxCoeff(), 0.0005 + 1e-12);
  EXPECT_LT(rs.q.angularDistance(s.q), 1e-3);
  EXPECT_EQ(rs.health, Health::kFlying);
  const ReplayPlan& rp = f.plans[0];
  EXPECT_DOUBLE_EQ(rp.t_s, 1.3);  // the adopting tick's time and health, not the plan's own
  EXPECT_EQ(rp.health, Health::kBraking);
  EXPECT_EQ(rp.goal_kind, planner::GoalKind::kSharedFace);
  ASSERT_GE(rp.shared_face, 0);
  EXPECT_EQ(rp.evader.faces[static_cast<std::size_t>(rp.shared_face)].kind, FaceKind::kPeer);
  EXPECT_EQ(rp.evader.faces[static_cast<std::size_t>(rp.shared_face)].id, 3);
  ASSERT_EQ(rp.own.vertices.size(), region.vertices().size());
  ASSERT_EQ(rp.own.faces.size(), static_cast<std::size_t>(region.num_faces()));
  for (std::size_t i = 0; i < rp.own.vertices.size(); ++i)
    EXPECT_LE((rp.own.vertices[i] - region.vertices()[i]).cwiseAbs().maxCoeff(), 0.0005 + 1e-12);
  for (int k = 0; k < region.num_faces(); ++k) {
    const auto view = region.face(k);
    const auto& face = rp.own.faces[static_cast<std::size_t>(k)];
    EXPECT_EQ(face.kind, view.plane->label.kind);
    EXPECT_EQ(face.id, view.plane->label.id);
    EXPECT_EQ(face.loop, std::vector<int>(view.loop, view.loop + view.size));
  }
  ASSERT_EQ(rp.path.size(), 2u);
  EXPECT_NEAR(rp.trajectory_s, 2.5, 1e-6);
}

TEST_F(ReplayTest, AFrameCutOffByAKilledWriterIsDroppedAndTheRestKept) {
  const std::string path = Path("cut.bin");
  {
    ReplayWriter w(path, Header());
    for (int i = 0; i < 10; ++i) {
      ReplayState s;
      s.t_s = 0.02 * i;
      w.State(s);
    }
  }
  fs::resize_file(path, fs::file_size(path) - 3);
  ReplayFile f;
  std::string error;
  ASSERT_TRUE(ReadReplay(path, &f, &error)) << error;
  EXPECT_TRUE(f.cut_off);
  EXPECT_EQ(f.states.size(), 9u);
  EXPECT_DOUBLE_EQ(f.states.back().t_s, 0.02 * 8);
}

TEST_F(ReplayTest, AFileThatIsNotAReplayIsRefusedByName) {
  const std::string path = Path("drone_0.csv");
  std::ofstream(path) << "t_s,x,y,z\n0,1,2,3\n";
  ReplayFile f;
  std::string error;
  EXPECT_FALSE(ReadReplay(path, &f, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_FALSE(ReadReplay(Path("absent.bin"), &f, &error));
  EXPECT_NE(error.find("absent.bin"), std::string::npos) << error;
}

TEST_F(ReplayTest, AMalformedFrameIsAnErrorNamingItsOffset) {
  const std::string path = Path("bad.bin");
  {
    ReplayWriter w(path, Header());
    ReplayPlan plan;
    plan.own.Assign(Region());
    w.Plan(plan, 0.0, Health::kFlying);
  }
  // Point the first face's loop at a vertex that does not exist.
  std::fstream io(path, std::ios::in | std::ios::out | std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(io)), std::istreambuf_iterator<char>());
  const std::size_t header_end = bytes.find('}') + 1;
  // frame head (5) + t (8) + health, kind (2) + goal (6) + shared face (2)
  const std::size_t vertices_at = header_end + 5 + 8 + 2 + 6 + 2;
  std::uint16_t nv = 0;
  std::memcpy(&nv, bytes.data() + vertices_at, 2);
  ASSERT_LE(nv, 255);  // narrow loop indices
  // vertex count, vertices, face count, then the first face's kind, id and loop size
  const std::size_t first_index = vertices_at + 2 + 6 * nv + 2 + 1 + 2 + 1;
  const char bad = static_cast<char>(nv);  // one past the last vertex
  io.seekp(static_cast<std::streamoff>(first_index));
  io.write(&bad, 1);
  io.close();
  ReplayFile f;
  std::string error;
  EXPECT_FALSE(ReadReplay(path, &f, &error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
}

}  // namespace
}  // namespace sprr::agents
