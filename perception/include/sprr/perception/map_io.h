#pragma once
// Point-cloud maps as PCD files, so that a map from a real mapping system can replace a
// generated one. A map is the safety input of the whole stack: it loads exactly or it is
// refused. Reading is our own parser (pcd_reader.cpp), which checks every header field and every
// value before it stores a point; PCL only writes (map_io.cpp).

#include <cstdint>
#include <istream>
#include <stdexcept>
#include <string>

#include "sprr/perception/geometry.h"
#include "sprr/perception/world.h"

namespace sprr::perception {

/// A map file that cannot be used. what() names the file, then the line (header and ASCII data)
/// or the point, then what is wrong, e.g. "m.pcd: line 4: TYPE of field 'x' is U (...)".
/// Echoed file content is cut to a few dozen characters.
class MapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What the reader accepts; anything beyond is refused before it allocates.
struct PcdLimits {
  /// Points per file. 50 M points are 600 MB as float triples, far more than a map of Q at
  /// 0.1 m voxels needs (the default map has 66 k).
  static constexpr std::uint64_t kMaxPoints = 50'000'000;
  /// Header bytes before the DATA line (a real header is a few hundred).
  static constexpr std::size_t kMaxHeaderBytes = 64 * 1024;
  /// Values per point (the sum of the fields' COUNTs), and bytes per binary point.
  static constexpr std::uint64_t kMaxColumns = 4096;
  static constexpr std::uint64_t kMaxPointBytes = 32 * 1024;
  /// Bytes of one ASCII data line.
  static constexpr std::size_t kMaxLineBytes = 1024 * 1024;
};

/// Reads the x, y, z fields of a PCD v0.7 file and returns the points in file order.
///
/// Accepted, and nothing else (each refusal says why, with the file and the line or point):
/// - header: `#` comment lines, then VERSION (optional; 0.7 or .7), FIELDS, SIZE, TYPE, COUNT
///   (optional, all 1 when absent), WIDTH, HEIGHT, VIEWPOINT (optional; must be the identity
///   0 0 0 1 0 0 0, as the points are taken in Q's frame), POINTS, DATA, each once and in this
///   order; numbers are plain decimal integers; WIDTH x HEIGHT (in 64 bits) must equal POINTS,
///   which must be in 1..PcdLimits::kMaxPoints;
/// - fields: one each of x, y, z with TYPE F and SIZE 4 (float32) or 8 (float64) and COUNT 1;
///   any other field (TYPE I/U with SIZE 1/2/4/8, TYPE F with SIZE 4/8, COUNT >= 1) is read
///   past and ignored;
/// - DATA ascii: one point per non-blank line with exactly the declared number of columns,
///   every column a number of its field's type (integers within their size); a float32
///   coordinate is parsed as float32, a float64 one as float64 and then rounded once to the
///   stored float32;
/// - DATA binary: little-endian records of the declared size, and the file exactly as long as
///   the header says. DATA binary_compressed is refused (convert it to binary first).
/// Then every point must be finite and inside `bounds` (within 1 mm), and `bounds` must lie
/// within +-kMaxExactCoordinateM of the origin (world.h), where float32 storage is exact to
/// better than 1 mm.
/// Throws MapError when the file is missing, unreadable, larger than its header says, or breaks
/// any rule above.
PointCloud LoadPcd(const std::string& path, const Box& bounds);

/// LoadPcd on a stream of size_bytes bytes; `name` stands for the file in messages. For the
/// fuzz target and tests; LoadPcd opens the file and calls it.
PointCloud ReadPcd(std::istream& in, std::uint64_t size_bytes, const std::string& name,
                   const Box& bounds);

/// Writes points as a binary PCD file (float32 x, y, z). Throws MapError when the file cannot
/// be written.
void SavePcd(const std::string& path, const PointCloud& points);

}  // namespace sprr::perception
