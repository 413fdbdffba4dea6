#include "sprr/perception/map_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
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

  /// A PCD header of the given lines between VERSION and DATA, then rows.
  static std::string Pcd(const std::string& header, const std::string& data,
                         const std::string& rows) {
    return "VERSION 0.7\n" + header + "DATA " + data + "\n" + rows;
  }

  /// points as a binary PCD file with float64 x, y, z and an unused U8 field in between.
  std::string WriteFloat64(const std::string& name, const PointCloud& points) const {
    const std::string path = Path(name);
    std::ofstream out(path, std::ios::binary);
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x label y z\nSIZE 8 1 8 8\nTYPE F U F F\n"
           "COUNT 1 1 1 1\nWIDTH "
        << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size()
        << "\nDATA binary\n";
    for (const Eigen::Vector3f& p : points) {
      const double x = p.x(), y = p.y(), z = p.z();
      const std::uint8_t label = 7;
      out.write(reinterpret_cast<const char*>(&x), sizeof x);
      out.write(reinterpret_cast<const char*>(&label), sizeof label);
      out.write(reinterpret_cast<const char*>(&y), sizeof y);
      out.write(reinterpret_cast<const char*>(&z), sizeof z);
    }
    return path;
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

TEST_F(MapIoTest, Float64CopyOfTheDefaultMapLoadsTheSamePoints) {
  // GIVEN the default map saved as float32 (SavePcd) and as float64 (binary and ASCII)
  const World world = GenerateWorld(WorldConfig{});
  SavePcd(Path("f4.pcd"), world.points);
  const std::string binary = WriteFloat64("f8.pcd", world.points);
  std::ostringstream rows;
  rows.precision(17);
  for (const Eigen::Vector3f& p : world.points)
    rows << double{p.x()} << " " << double{p.y()} << " " << double{p.z()} << "\n";
  const std::string n = std::to_string(world.points.size());
  const std::string ascii =
      Write("f8a.pcd", Pcd("FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + n +
                               "\nHEIGHT 1\nPOINTS " + n + "\n",
                           "ascii", rows.str()));
  // WHEN each is loaded
  const PointCloud f4 = LoadPcd(Path("f4.pcd"), world.bounds);
  // THEN the float64 copies give exactly the float32 points, in the same order
  EXPECT_TRUE(f4 == world.points);
  EXPECT_TRUE(LoadPcd(binary, world.bounds) == world.points);
  EXPECT_TRUE(LoadPcd(ascii, world.bounds) == world.points);
}

TEST_F(MapIoTest, OtherFieldsAreReadPastAndIgnored) {
  // GIVEN an ASCII file with an intensity, a 3-value normal and the coordinates out of order
  const std::string path =
      Write("extra.pcd", Pcd("FIELDS intensity z normal x y\nSIZE 1 4 4 8 4\nTYPE U F F F F\n"
                             "COUNT 1 1 3 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n",
                             "ascii", "255 1.5 0 0 1 2.25 3\n0 4 nan 1e-3 -2 7 8\n"));
  // THEN only x, y, z are taken, each from its own column
  const PointCloud loaded = LoadPcd(path, Box::DefaultWorld());
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0], Eigen::Vector3f(2.25F, 3.0F, 1.5F));
  EXPECT_EQ(loaded[1], Eigen::Vector3f(7.0F, 8.0F, 4.0F));
}

TEST_F(MapIoTest, CoordinatesOfAnotherTypeAreRefused) {
  const std::string rows = "1 2 3\n";
  const std::string tail = "WIDTH 1\nHEIGHT 1\nPOINTS 1\n";
  // PCL left these at 0: every obstacle would have vanished.
  ExpectLoadError(Write("u8.pcd", Pcd("FIELDS x y z\nSIZE 1 4 4\nTYPE U F F\nCOUNT 1 1 1\n" +
                                          tail, "ascii", rows)),
                  "field 'x' is TYPE U SIZE 1 (coordinates must be TYPE F, SIZE 4 or 8)");
  ExpectLoadError(Write("i4.pcd", Pcd("FIELDS x y z\nSIZE 4 4 4\nTYPE F F I\n" + tail,
                                      "ascii", rows)),
                  "field 'z' is TYPE I");
  ExpectLoadError(Write("count.pcd", Pcd("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 3 1 1\n" +
                                             tail, "ascii", "1 2 3 4 5\n")),
                  "field 'x' has COUNT 3 (coordinates need COUNT 1)");
  ExpectLoadError(Write("f2.pcd", Pcd("FIELDS x y z\nSIZE 2 4 4\nTYPE F F F\n" + tail,
                                      "ascii", rows)),
                  "line 4: field 'x' is TYPE F with SIZE 2");
  ExpectLoadError(Write("twice.pcd", Pcd("FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\n" + tail,
                                         "ascii", "1 2 3 4\n")),
                  "line 2: field 'x' appears twice");
}

TEST_F(MapIoTest, DataLinesMustMatchTheHeader) {
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  ExpectLoadError(Write("cols.pcd", Pcd(head + "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "ascii",
                                        "1 2 3\n4 5\n")),
                  "line 11: point 1 has 2 values, the header declares 3");
  ExpectLoadError(Write("more.pcd", Pcd(head + "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "ascii",
                                        "1 2 3\n4 5 1\n1 1 1 1\n")),
                  "line 12: more data lines than POINTS = 2");
  ExpectLoadError(Write("text.pcd", Pcd(head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "ascii",
                                        "1 two 3\n")),
                  "line 10: point 0: value 'two' of field 'y' is not a number");
  ExpectLoadError(Write("hex.pcd", Pcd(head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "ascii",
                                       "1 0x10 3\n")),
                  "value '0x10' of field 'y' is not a number");
  const std::string u8 = "FIELDS x y z i\nSIZE 4 4 4 1\nTYPE F F F U\n";
  ExpectLoadError(Write("u8range.pcd", Pcd(u8 + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "ascii",
                                           "1 2 3 256\n")),
                  "value '256' of field 'i' is not a U8 integer");
  // Blank lines and CRLF line ends hold no point and change nothing.
  EXPECT_EQ(LoadPcd(Write("blank.pcd", Pcd(head + "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "ascii",
                                           "1 2 3\r\n\n  \n4 5 1\r\n\n")),
                    Box::DefaultWorld())
                .size(),
            2u);
}

TEST_F(MapIoTest, PointCountsAreCheckedIn64Bits) {
  // Each of these crashed every process inside PCL (an out-of-bounds copy or bad_alloc).
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  ExpectLoadError(Write("big.pcd", Pcd(head + "WIDTH 2147483648\nHEIGHT 2\nPOINTS 0\n", "ascii",
                                       "1 2 3\n")),
                  "line 8: WIDTH x HEIGHT = 2147483648 x 2 = 4294967296, but POINTS = 0");
  ExpectLoadError(Write("sq.pcd", Pcd(head + "WIDTH 65536\nHEIGHT 65536\nPOINTS 0\n", "ascii",
                                      "1 2 3\n")),
                  "but POINTS = 0");
  ExpectLoadError(Write("ovf.pcd", Pcd(head + "WIDTH 18446744073709551615\nHEIGHT 2\nPOINTS 1\n",
                                       "ascii", "1 2 3\n")),
                  "overflows 64 bits");
  ExpectLoadError(Write("neg.pcd", Pcd(head + "WIDTH -1\nHEIGHT 1\nPOINTS 1\n", "ascii",
                                       "1 2 3\n")),
                  "line 6: WIDTH '-1' is not a plain decimal integer");
  ExpectLoadError(Write("oct.pcd", Pcd(head + "WIDTH 010\nHEIGHT 1\nPOINTS 10\n", "ascii",
                                       "1 2 3\n")),
                  "WIDTH '010' is not a plain decimal integer");
  ExpectLoadError(Write("huge.pcd", Pcd(head + "WIDTH 100000000\nHEIGHT 1\nPOINTS 100000000\n",
                                        "ascii", "1 2 3\n")),
                  "POINTS 100000000 is more than the 50000000 a map may hold");
  ExpectLoadError(Write("size.pcd", Pcd("FIELDS x y z\nSIZE 4294967295 4 4\nTYPE F F F\n"
                                        "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "ascii", "1 2 3\n")),
                  "line 3: SIZE of field 'x' is 4294967295 (must be 1, 2, 4 or 8 bytes)");
}

TEST_F(MapIoTest, HeaderRulesAreEnforced) {
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\n";
  const std::string tail = "POINTS 1\n";
  ExpectLoadError(Write("xml.pcd", Pcd(head + tail, "xml", "1 2 3\n")),
                  "DATA 'xml' is not ascii or binary");
  ExpectLoadError(Write("lzf.pcd", Pcd(head + tail, "binary_compressed", "")),
                  "DATA binary_compressed is not supported");
  ExpectLoadError(Write("view.pcd", Pcd(head + "VIEWPOINT 1 0 0 1 0 0 0\n" + tail, "ascii",
                                        "1 2 3\n")),
                  "VIEWPOINT is not the identity");
  ExpectLoadError(Write("order.pcd", Pcd("SIZE 4 4 4\nFIELDS x y z\nTYPE F F F\n" + tail,
                                         "ascii", "1 2 3\n")),
                  "line 2: expected FIELDS before SIZE");
  ExpectLoadError(Write("unknown.pcd", Pcd(head + "COLOR red\n" + tail, "ascii", "1 2 3\n")),
                  "line 7: unknown header line 'COLOR red'");
  ExpectLoadError(Write("version.pcd", "VERSION 0.5\n" + head + tail + "DATA ascii\n1 2 3\n"),
                  "line 1: VERSION must be 0.7");
  ExpectLoadError(Write("nodata.pcd", "VERSION 0.7\n" + head + tail), "without a DATA line");
  // A long value is cut in the message, which says how long it was.
  const std::string long_token(100000, 'q');
  try {
    LoadPcd(Write("long.pcd", Pcd(head + tail, "ascii", "1 " + long_token + " 3\n")),
            Box::DefaultWorld());
    ADD_FAILURE() << "no error";
  } catch (const MapError& e) {
    EXPECT_LT(std::strlen(e.what()), 300u) << e.what();
    EXPECT_NE(std::string(e.what()).find("(100000 bytes)"), std::string::npos) << e.what();
  }
}

TEST_F(MapIoTest, BinaryFileLongerThanItsHeaderIsRefused) {
  SavePcd(Path("map.pcd"), PointCloud{{1.0F, 2.0F, 3.0F}});
  std::ofstream(Path("map.pcd"), std::ios::binary | std::ios::app) << "junk";
  ExpectLoadError(Path("map.pcd"), "has 4 bytes after the 1 points its header declares");
}

TEST_F(MapIoTest, QFarFromTheOriginIsRefused) {
  // GIVEN Q at UTM-like coordinates, where float32 rounds by up to 0.25 m
  const Box utm{Eigen::Vector3d(5e5, 4e6, 0.0), Eigen::Vector3d(5e5 + 25, 4e6 + 25, 5.0)};
  const std::string path = Write("utm.pcd", AsciiPcd("x y z", 1, "500001 4000001 1\n"));
  try {
    LoadPcd(path, utm);
    ADD_FAILURE() << "no error";
  } catch (const MapError& e) {
    EXPECT_NE(std::string(e.what()).find("reaches beyond +-16384 m"), std::string::npos)
        << e.what();
  }
  // AND a Q just inside the exact range loads
  const Box near{Eigen::Vector3d(16000, 16000, 0), Eigen::Vector3d(16025, 16025, 5)};
  EXPECT_EQ(LoadPcd(Write("near.pcd", AsciiPcd("x y z", 1, "16001.5 16002.25 1\n")), near)[0],
            Eigen::Vector3f(16001.5F, 16002.25F, 1.0F));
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
                  "line 1: not a PCD file (header line 'this is not a point cloud')");
}

TEST_F(MapIoTest, EmptyFileIsRejected) {
  ExpectLoadError(Write("empty.pcd", ""), "is empty (not a PCD file)");
}

TEST_F(MapIoTest, TruncatedBinaryFileIsRejected) {
  // GIVEN a binary file cut in the middle of its data
  const World world = GenerateWorld(WorldConfig{});
  const std::string path = Path("cut.pcd");
  SavePcd(path, world.points);
  fs::resize_file(path, fs::file_size(path) / 2);
  // THEN loading it fails and names the file
  ExpectLoadError(path, "truncated: the header declares");
}

TEST_F(MapIoTest, TruncatedAsciiFileIsRejected) {
  ExpectLoadError(Write("short.pcd", AsciiPcd("x y z", 5, "1 2 3\n4 5 1\n")),
                  "truncated: 2 of the 5 points the header declares");
}

TEST_F(MapIoTest, FileWithoutPointsIsRejected) {
  ExpectLoadError(Write("none.pcd", AsciiPcd("x y z", 0, "")), "holds no points");
}

TEST_F(MapIoTest, FileWithoutCoordinatesIsRejected) {
  ExpectLoadError(Write("fields.pcd", AsciiPcd("a b c", 1, "1 2 3\n")), "no 'x' field");
}

TEST_F(MapIoTest, NonFinitePointsAreRejected) {
  ExpectLoadError(Write("nan.pcd", AsciiPcd("x y z", 3, "1 2 3\n4 nan 1\n1 1 1\n")),
                  "line 13: point 1 (4, nan, 1) is not finite");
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
