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

}  // namespace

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
