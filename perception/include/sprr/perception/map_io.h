#pragma once
// Point-cloud maps as PCD files, read and written through PCL, so that a map from a real
// mapping system can replace a generated one.

#include <stdexcept>
#include <string>

#include "sprr/perception/geometry.h"
#include "sprr/perception/world.h"

namespace sprr::perception {

/// A map file that cannot be used. what() names the file and what is wrong with it.
class MapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads the x, y, z fields of a PCD file (ASCII or binary). Throws MapError when the file
/// is missing, unreadable, malformed, empty, holds a non-finite point, or holds a point
/// outside `bounds` (more than 1 mm out).
PointCloud LoadPcd(const std::string& path, const Box& bounds);

/// Writes points as a binary PCD file. Throws MapError when the file cannot be written.
void SavePcd(const std::string& path, const PointCloud& points);

}  // namespace sprr::perception
