#include "sprr/perception/map_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace sprr::perception {
namespace {

// A point may lie this far outside the bounds (float rounding of a point on a wall of Q).
constexpr double kBoundsToleranceM = 1e-3;
// A PCD header is a few hundred bytes; its DATA line must come within this many.
constexpr std::size_t kHeaderScanBytes = 64 * 1024;
// pcl::PCDReader::readHeader's data_type for "DATA binary".
constexpr int kBinaryData = 1;

/// Silences PCL's own stderr messages for the duration of one call; our MapError says it all.
class QuietPcl {
 public:
  QuietPcl() : saved_(pcl::console::getVerbosityLevel()) {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(saved_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL saved_;
};

[[noreturn]] void Fail(const std::string& path, const std::string& problem) {
  throw MapError(path + ": " + problem);
}

std::string Describe(const Box& b) {
  std::ostringstream s;
  s << "[" << b.min.x() << "," << b.max.x() << "]x[" << b.min.y() << "," << b.max.y() << "]x["
    << b.min.z() << "," << b.max.z() << "]";
  return s.str();
}

std::string DescribePoint(std::size_t index, const pcl::PointXYZ& p) {
  std::ostringstream s;
  s << "point " << index << " (" << p.x << ", " << p.y << ", " << p.z << ")";
  return s.str();
}

/// True if a line of the file's first kHeaderScanBytes starts with "DATA ".
bool HasDataLine(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::size_t scanned = 0;
  while (scanned < kHeaderScanBytes && std::getline(in, line)) {
    scanned += line.size() + 1;
    if (line.rfind("DATA ", 0) == 0) return true;
  }
  return false;
}

bool HasField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const auto& field : cloud.fields) {
    if (field.name == name) return true;
  }
  return false;
}

}  // namespace

PointCloud LoadPcd(const std::string& path, const Box& bounds) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail(path, "file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) Fail(path, "not a regular file");
  if (!std::ifstream(path).good()) Fail(path, "cannot be opened for reading");

  pcl::PointCloud<pcl::PointXYZ> cloud;
  {
    QuietPcl quiet;
    // PCL 1.13's reader accepts any text as a header and then crashes on it, so the header
    // is read and checked on its own first.
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 blob;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_index = 0;
    int rc = -1;
    try {
      rc = reader.readHeader(path, blob, origin, orientation, version, data_type, data_index);
    } catch (const std::exception& e) {
      Fail(path, std::string("not a readable PCD file (") + e.what() + ")");
    }
    if (rc < 0 || blob.fields.empty() || data_index == 0 || !HasDataLine(path)) {
      Fail(path, "not a readable PCD file (no valid PCD header)");
    }
    for (const char* axis : {"x", "y", "z"}) {
      if (!HasField(blob, axis)) Fail(path, std::string("PCD file has no '") + axis + "' field");
    }
    const std::uint64_t num_points = std::uint64_t{blob.width} * blob.height;
    if (num_points == 0) Fail(path, "holds no points");
    if (data_type == kBinaryData) {
      const std::uint64_t need = data_index + num_points * blob.point_step;
      if (std::filesystem::file_size(path, ec) < need || ec) {
        Fail(path, "not a readable PCD file (truncated: the header declares " +
                       std::to_string(num_points) + " points)");
      }
    }
    try {
      rc = reader.read(path, blob);
    } catch (const std::exception& e) {
      Fail(path, std::string("not a readable PCD file (") + e.what() + ")");
    }
    if (rc < 0) Fail(path, "not a readable PCD file (bad header or truncated data)");
    try {
      pcl::fromPCLPointCloud2(blob, cloud);
    } catch (const std::exception& e) {
      Fail(path, std::string("cannot convert the PCD data (") + e.what() + ")");
    }
  }
  if (cloud.empty()) Fail(path, "holds no points");

  PointCloud points;
  points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const pcl::PointXYZ& p = cloud[i];
    const Eigen::Vector3d q(p.x, p.y, p.z);
    if (!q.allFinite()) Fail(path, DescribePoint(i, p) + " is not finite");
    if (!bounds.Contains(q, kBoundsToleranceM)) {
      Fail(path, DescribePoint(i, p) + " lies outside Q " + Describe(bounds));
    }
    points.emplace_back(p.x, p.y, p.z);
  }
  return points;
}

void SavePcd(const std::string& path, const PointCloud& points) {
  if (points.empty()) Fail(path, "no points to write (a PCD map must hold at least one)");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    cloud[i] = pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z());
  }
  cloud.width = static_cast<std::uint32_t>(points.size());
  cloud.height = 1;
  cloud.is_dense = std::all_of(points.begin(), points.end(),
                               [](const Eigen::Vector3f& p) { return p.allFinite(); });
  QuietPcl quiet;
  int rc = -1;
  try {
    rc = pcl::io::savePCDFileBinary(path, cloud);
  } catch (const std::exception& e) {
    Fail(path, std::string("cannot be written (") + e.what() + ")");
  }
  if (rc < 0) Fail(path, "cannot be written");
}

}  // namespace sprr::perception
