#include "sprr/perception/map_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace sprr::perception {
namespace {

namespace fs = std::filesystem;

/// A fresh directory per test, removed afterwards.
class MapIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sprr_map_io_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& content) const {
    const std::string path = Path(name);
    std::ofstream(path, std::ios::binary) << content;
    return path;
  }
  static std::string AsciiPcd(const std::string& fields, int declared, const std::string& rows) {
    return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields +
           "\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(declared) +
           "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(declared) +
           "\nDATA ascii\n" + rows;
  }

  /// Expects LoadPcd(path) to throw a MapError naming the file and containing what.
  static void ExpectLoadError(const std::string& path, const std::string& what) {
    try {
      LoadPcd(path, Box::DefaultWorld());
      ADD_FAILURE() << "no error for " << path;
    } catch (const MapError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << message;
      EXPECT_NE(message.find(what), std::string::npos) << message;
    }
  }

  fs::path dir_;
};

TEST_F(MapIoTest, BinaryRoundTripKeepsEveryPoint) {
  // GIVEN a generated map saved as a binary PCD file
  const World world = GenerateWorld(WorldConfig{});
  const std::string path = Path("map.pcd");
  SavePcd(path, world.points);
  // WHEN it is read back
  const PointCloud loaded = LoadPcd(path, world.bounds);
  // THEN the points are the same, in the same order, bit for bit
  EXPECT_TRUE(loaded == world.points);
}

TEST_F(MapIoTest, ReadsAsciiFiles) {
  const std::string path = Write("ascii.pcd", AsciiPcd("x y z", 2, "1 2 3\n4.5 5 0\n"));
  const PointCloud loaded = LoadPcd(path, Box::DefaultWorld());
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0], Eigen::Vector3f(1.0F, 2.0F, 3.0F));
  EXPECT_EQ(loaded[1], Eigen::Vector3f(4.5F, 5.0F, 0.0F));
}

TEST_F(MapIoTest, AcceptsPointsWithinAMillimetreOfQ) {
  const std::string path = Write("edge.pcd", AsciiPcd("x y z", 2, "25.0005 0 5\n-0.0005 25 0\n"));
  EXPECT_EQ(LoadPcd(path, Box::DefaultWorld()).size(), 2u);
}

TEST_F(MapIoTest, MissingFileIsNamed) { ExpectLoadError(Path("nowhere.pcd"), "does not exist"); }

TEST_F(MapIoTest, DirectoryIsNotAMap) { ExpectLoadError(dir_.string(), "not a regular file"); }

TEST_F(MapIoTest, GarbageIsRejected) {
  ExpectLoadError(Write("garbage.pcd", "this is not a point cloud\n\x01\x02\x03 at all\n"),
                  "not a readable PCD file");
}

TEST_F(MapIoTest, EmptyFileIsRejected) {
  ExpectLoadError(Write("empty.pcd", ""), "not a readable PCD file");
}

TEST_F(MapIoTest, TruncatedBinaryFileIsRejected) {
  // GIVEN a binary file cut in the middle of its data
  const World world = GenerateWorld(WorldConfig{});
  const std::string path = Path("cut.pcd");
  SavePcd(path, world.points);
  fs::resize_file(path, fs::file_size(path) / 2);
  // THEN loading it fails and names the file
  ExpectLoadError(path, "not a readable PCD file");
}

TEST_F(MapIoTest, TruncatedAsciiFileIsRejected) {
  ExpectLoadError(Write("short.pcd", AsciiPcd("x y z", 5, "1 2 3\n4 5 1\n")),
                  "not a readable PCD file");
}

TEST_F(MapIoTest, FileWithoutPointsIsRejected) {
  ExpectLoadError(Write("none.pcd", AsciiPcd("x y z", 0, "")), "holds no points");
}

TEST_F(MapIoTest, FileWithoutCoordinatesIsRejected) {
  ExpectLoadError(Write("fields.pcd", AsciiPcd("a b c", 1, "1 2 3\n")), "no 'x' field");
}

TEST_F(MapIoTest, NonFinitePointsAreRejected) {
  ExpectLoadError(Write("nan.pcd", AsciiPcd("x y z", 3, "1 2 3\n4 nan 1\n1 1 1\n")),
                  "point 1 (4, nan, 1) is not finite");
  ExpectLoadError(Write("inf.pcd", AsciiPcd("x y z", 2, "1 2 3\n4 5 inf\n")), "is not finite");
}

TEST_F(MapIoTest, PointsOutsideQAreRejected) {
  // GIVEN a file whose third point lies 5 m beyond the +x wall of Q
  const std::string path = Write("out.pcd", AsciiPcd("x y z", 3, "1 2 3\n4 5 1\n30.1 2 1\n"));
  // THEN the error names the file, the point and Q
  ExpectLoadError(path, "point 2 (30.1, 2, 1) lies outside Q [0,25]x[0,25]x[0,5]");
}

TEST_F(MapIoTest, SaveToAMissingDirectoryFails) {
  const std::string path = Path("no/such/dir/map.pcd");
  try {
    SavePcd(path, PointCloud{{1.0F, 2.0F, 3.0F}});
    ADD_FAILURE() << "no error";
  } catch (const MapError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST_F(MapIoTest, SaveOfAnEmptyMapFails) {
  EXPECT_THROW(SavePcd(Path("empty.pcd"), PointCloud{}), MapError);
}

}  // namespace
}  // namespace sprr::perception
