// libFuzzer target: PCD bytes -> perception::ReadPcd (the loader every process runs on a map
// file). A finding is a crash, a hang, an exception other than MapError, an error message
// longer than a line, or a point returned that the loader's rules forbid (not finite, or
// outside Q by more than its 1 mm tolerance).

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>

#include "sprr/perception/map_io.h"

namespace {

constexpr double kToleranceM = 1e-3;       // the loader's own bound on a point outside Q
constexpr std::size_t kMaxMessage = 1024;  // one line, cut values

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sprr::perception;
  const sprr::Box q = sprr::Box::DefaultWorld();
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const PointCloud points = ReadPcd(in, size, "fuzz.pcd", q);
    if (points.empty()) std::abort();
    for (const Eigen::Vector3f& p : points) {
      if (!p.allFinite() || !q.Contains(p.cast<double>(), kToleranceM)) std::abort();
    }
  } catch (const MapError& e) {
    const std::size_t n = std::strlen(e.what());
    if (n > kMaxMessage || std::strchr(e.what(), '\n') != nullptr) std::abort();
  }
  return 0;
}
