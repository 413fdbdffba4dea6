// The PCD reader (map_io.h): our own parser, because PCL 1.13's reader checks field names
// only and leaves any field it cannot convert at zero (a float64 map loaded as N copies of the
// origin, every obstacle gone), and crashes on a WIDTH x HEIGHT that overflows 32 bits. Every
// header field is checked before anything is allocated, and every value before a point is
// stored. Nothing here calls PCL.

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "sprr/perception/map_io.h"

// Binary records are read as the host's floats: the format is little-endian in practice (PCL
// writes the host order, and every host it runs on is little-endian).
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PCD reader assumes little-endian");

namespace sprr::perception {
namespace {

// A point may lie this far outside the bounds (float rounding of a point on a wall of Q).
constexpr double kBoundsToleranceM = 1e-3;
// Echoed file content is cut to this many characters (the message then says how long it was).
constexpr std::size_t kMaxEchoChars = 40;
// Binary data is read in blocks of about this many bytes (whole records).
constexpr std::size_t kReadBlockBytes = 1 << 20;
// VIEWPOINT tx ty tz qw qx qy qz of a cloud already in the world frame.
constexpr std::array<double, 7> kIdentityViewpoint = {0, 0, 0, 1, 0, 0, 0};
constexpr char kAxisNames[] = "xyz";

enum class Key : std::uint8_t {
  kVersion,
  kFields,
  kSize,
  kType,
  kCount,
  kWidth,
  kHeight,
  kViewpoint,
  kPoints,
  kData
};
struct KeyInfo {
  const char* name;
  bool required;
};
// In the order a PCD v0.7 header gives them.
constexpr std::array<KeyInfo, 10> kKeys = {{{"VERSION", false},
                                            {"FIELDS", true},
                                            {"SIZE", true},
                                            {"TYPE", true},
                                            {"COUNT", false},
                                            {"WIDTH", true},
                                            {"HEIGHT", true},
                                            {"VIEWPOINT", false},
                                            {"POINTS", true},
                                            {"DATA", true}}};

struct Field {
  std::string name;
  char type = 'F';           // I, U or F
  std::uint64_t size = 4;    // bytes of one value
  std::uint64_t count = 1;   // values
  std::uint64_t offset = 0;  // bytes into a binary record
};

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0;
  bool binary = false;
  std::uint64_t data_offset = 0;  // bytes from the start of the file
  int data_line = 0;              // the DATA line's number (1-based)
  std::array<int, 3> xyz = {-1, -1, -1};
  std::uint64_t point_bytes = 0;
  std::uint64_t columns = 0;
};

/// text as it may appear in a one-line message: at most kMaxEchoChars characters, control and
/// non-ASCII bytes shown as '?', and the full length when it was cut.
std::string Echo(std::string_view text) {
  std::string out(text.substr(0, kMaxEchoChars));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  if (text.size() > kMaxEchoChars) out += "... (" + std::to_string(text.size()) + " bytes)";
  return "'" + out + "'";
}

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

/// A plain decimal integer: digits only, no sign, no leading zero (so "010" is not silently
/// octal or decimal), within uint64.
bool PlainUnsigned(std::string_view text, std::uint64_t* value) {
  if (text.empty() || (text.size() > 1 && text[0] == '0')) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && end == text.data() + text.size();
}

template <typename T>
bool ParseWhole(std::string_view text, T* value) {
  // from_chars takes no leading '+'; writers that print one mean the same number.
  if (text.size() > 1 && text[0] == '+' && text[1] != '-') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && end == text.data() + text.size();
}

/// Whether text is a value of a field of this type and size (integers within their range).
bool ValidValue(std::string_view text, const Field& f) {
  if (f.type == 'F') {
    double v = 0.0;
    return ParseWhole(text, &v);
  }
  const unsigned bits = static_cast<unsigned>(8 * f.size);
  if (f.type == 'U') {
    std::uint64_t v = 0;
    return ParseWhole(text, &v) && (bits == 64 || v < (std::uint64_t{1} << bits));
  }
  std::int64_t v = 0;
  if (!ParseWhole(text, &v)) return false;
  if (bits == 64) return true;
  const std::int64_t half = std::int64_t{1} << (bits - 1);
  return v >= -half && v < half;
}

std::string Describe(const Box& b) {
  std::ostringstream s;
  s << "[" << b.min.x() << "," << b.max.x() << "]x[" << b.min.y() << "," << b.max.y() << "]x["
    << b.min.z() << "," << b.max.z() << "]";
  return s.str();
}

class Reader {
 public:
  Reader(std::istream& in, std::uint64_t size, const std::string& name, const Box& bounds)
      : in_(in), size_(size), name_(name), bounds_(bounds) {}

  PointCloud Read() {
    CheckBounds();
    if (size_ == 0) Fail("is empty (not a PCD file)");
    ReadHeader();
    CheckHeader();
    PointCloud points;
    // Reserved from what the data can hold, not from POINTS alone: a 100-byte file may claim
    // 50 M points. A binary file's size is checked exactly first; an ASCII point needs at least
    // two bytes (a digit and a separator) per value.
    const std::uint64_t data_bytes = size_ - std::min(size_, header_.data_offset);
    const std::uint64_t room = header_.binary ? data_bytes / header_.point_bytes
                                              : data_bytes / (2 * header_.columns);
    points.reserve(static_cast<std::size_t>(std::min(header_.points, room + 1)));
    if (header_.binary)
      ReadBinary(&points);
    else
      ReadAscii(&points);
    return points;
  }

 private:
  [[noreturn]] void Fail(const std::string& problem) const {
    throw MapError(name_ + ": " + problem);
  }
  [[noreturn]] void FailLine(int line, const std::string& problem) const {
    Fail("line " + std::to_string(line) + ": " + problem);
  }

  void CheckBounds() const {
    if (!bounds_.Valid()) Fail("Q " + Describe(bounds_) + " is not a valid box");
    if ((bounds_.min.array().abs() > kMaxExactCoordinateM).any() ||
        (bounds_.max.array().abs() > kMaxExactCoordinateM).any()) {
      std::ostringstream out;
      out << "Q " << Describe(bounds_) << " reaches beyond +-" << kMaxExactCoordinateM
          << " m of the origin, where float32 map points round by more than 1 mm; shift the map "
             "and Q near the origin";
      Fail(out.str());
    }
  }

  // --- header ---

  void ReadHeader() {
    const std::size_t scan =
        static_cast<std::size_t>(std::min<std::uint64_t>(size_, PcdLimits::kMaxHeaderBytes));
    std::string text(scan, '\0');
    in_.read(text.data(), static_cast<std::streamsize>(scan));
    if (static_cast<std::size_t>(in_.gcount()) != scan) Fail("cannot be read");
    std::size_t next_key = 0;
    std::size_t pos = 0;
    int line_no = 0;
    bool any_key = false;
    while (pos < text.size()) {
      std::size_t end = text.find('\n', pos);
      const bool complete = end != std::string::npos;
      if (!complete) end = text.size();
      std::string_view line(text.data() + pos, end - pos);
      ++line_no;
      pos = complete ? end + 1 : end;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      const std::vector<std::string_view> tokens = Tokens(line);
      if (tokens.empty() || tokens[0][0] == '#') continue;
      std::size_t k = 0;
      while (k < kKeys.size() && tokens[0] != kKeys[k].name) ++k;
      if (k == kKeys.size()) {
        FailLine(line_no, (any_key ? "unknown header line " : "not a PCD file (header line ") +
                              Echo(line) + (any_key ? "" : ")"));
      }
      any_key = true;
      if (k < next_key)
        FailLine(line_no, std::string(kKeys[k].name) + " given twice or out of order");
      for (std::size_t j = next_key; j < k; ++j) {
        if (kKeys[j].required)
          FailLine(line_no, std::string("expected ") + kKeys[j].name + " before " + kKeys[k].name);
      }
      next_key = k + 1;
      const std::vector<std::string_view> values(tokens.begin() + 1, tokens.end());
      HeaderLine(static_cast<Key>(k), values, line_no);
      if (static_cast<Key>(k) == Key::kData) {
        if (!complete && pos == text.size() && scan < size_) {
          // The DATA line itself runs past the scanned bytes.
          FailLine(line_no, "DATA line longer than the header limit");
        }
        header_.data_offset = pos;
        header_.data_line = line_no;
        return;
      }
    }
    if (!any_key) Fail("not a PCD file (no header)");
    if (scan < size_) {
      Fail("no DATA line within the first " + std::to_string(PcdLimits::kMaxHeaderBytes) +
           " bytes (the header is too long, or this is not a PCD file)");
    }
    Fail("the header ends without a DATA line (truncated, or not a PCD file)");
  }

  std::uint64_t Unsigned(std::string_view text, int line, const char* key) const {
    std::uint64_t v = 0;
    if (!PlainUnsigned(text, &v))
      FailLine(line, std::string(key) + " " + Echo(text) + " is not a plain decimal integer");
    return v;
  }

  void CountIs(const std::vector<std::string_view>& values, std::size_t want, int line,
               const char* key) const {
    if (values.size() != want) {
      FailLine(line, std::string(key) + " has " + std::to_string(values.size()) +
                         " entries, FIELDS has " + std::to_string(want));
    }
  }

  void HeaderLine(Key key, const std::vector<std::string_view>& values, int line) {
    const char* name = kKeys[static_cast<std::size_t>(key)].name;
    auto& fields = header_.fields;
    switch (key) {
      case Key::kVersion:
        if (values.size() != 1 || (values[0] != "0.7" && values[0] != ".7"))
          FailLine(line, "VERSION must be 0.7 (PCD v0.7), got " +
                             Echo(values.empty() ? std::string_view() : values[0]));
        return;
      case Key::kFields:
        if (values.empty()) FailLine(line, "FIELDS names no field");
        if (values.size() > PcdLimits::kMaxColumns)
          FailLine(line, "FIELDS names " + std::to_string(values.size()) + " fields, more than " +
                             std::to_string(PcdLimits::kMaxColumns));
        for (const std::string_view v : values) {
          Field f;
          f.name = std::string(v.substr(0, kMaxEchoChars));
          for (int axis = 0; axis < 3; ++axis) {
            if (v != std::string_view(&kAxisNames[axis], 1)) continue;
            if (header_.xyz[axis] >= 0)
              FailLine(line, "field " + Echo(v) + " appears twice in FIELDS");
            header_.xyz[axis] = static_cast<int>(fields.size());
          }
          fields.push_back(f);
        }
        return;
      case Key::kSize:
        CountIs(values, fields.size(), line, name);
        for (std::size_t i = 0; i < values.size(); ++i) {
          const std::uint64_t s = Unsigned(values[i], line, name);
          if (s != 1 && s != 2 && s != 4 && s != 8)
            FailLine(line, "SIZE of field " + Echo(fields[i].name) + " is " + std::to_string(s) +
                               " (must be 1, 2, 4 or 8 bytes)");
          fields[i].size = s;
        }
        return;
      case Key::kType:
        CountIs(values, fields.size(), line, name);
        for (std::size_t i = 0; i < values.size(); ++i) {
          const std::string_view t = values[i];
          if (t != "I" && t != "U" && t != "F")
            FailLine(line, "TYPE of field " + Echo(fields[i].name) + " is " + Echo(t) +
                               " (must be I, U or F)");
          fields[i].type = t[0];
          if (t == "F" && fields[i].size != 4 && fields[i].size != 8)
            FailLine(line, "field " + Echo(fields[i].name) + " is TYPE F with SIZE " +
                               std::to_string(fields[i].size) + " (floats are SIZE 4 or 8)");
        }
        return;
      case Key::kCount:
        CountIs(values, fields.size(), line, name);
        for (std::size_t i = 0; i < values.size(); ++i) {
          const std::uint64_t c = Unsigned(values[i], line, name);
          if (c < 1 || c > PcdLimits::kMaxColumns)
            FailLine(line, "COUNT of field " + Echo(fields[i].name) + " is " + std::to_string(c) +
                               " (must be 1.." + std::to_string(PcdLimits::kMaxColumns) + ")");
          fields[i].count = c;
        }
        return;
      case Key::kWidth:
      case Key::kHeight:
      case Key::kPoints: {
        if (values.size() != 1) FailLine(line, std::string(name) + " must be one integer");
        const std::uint64_t v = Unsigned(values[0], line, name);
        (key == Key::kWidth    ? header_.width
         : key == Key::kHeight ? header_.height
                               : header_.points) = v;
        if (key == Key::kPoints) CheckPointCount(line);
        return;
      }
      case Key::kViewpoint: {
        if (values.size() != kIdentityViewpoint.size())
          FailLine(line, "VIEWPOINT must have 7 numbers (tx ty tz qw qx qy qz)");
        for (std::size_t i = 0; i < values.size(); ++i) {
          double v = 0.0;
          if (!ParseWhole(values[i], &v) || v != kIdentityViewpoint[i])
            FailLine(line,
                     "VIEWPOINT is not the identity 0 0 0 1 0 0 0: the points would be in a "
                     "sensor frame, and the map must be given in Q's frame");
        }
        return;
      }
      case Key::kData:
        if (values.size() == 1 && values[0] == "ascii") return;
        if (values.size() == 1 && values[0] == "binary") {
          header_.binary = true;
          return;
        }
        if (values.size() == 1 && values[0] == "binary_compressed")
          FailLine(line,
                   "DATA binary_compressed is not supported (convert the file to binary, e.g. "
                   "pcl_convert_pcd_ascii_binary IN OUT 1)");
        FailLine(line, "DATA " + Echo(values.empty() ? std::string_view() : values[0]) +
                           " is not ascii or binary");
    }
  }

  void CheckPointCount(int line) const {
    const std::uint64_t w = header_.width, h = header_.height;
    if (h != 0 && w > std::numeric_limits<std::uint64_t>::max() / h)
      FailLine(line, "WIDTH x HEIGHT = " + std::to_string(w) + " x " + std::to_string(h) +
                         " overflows 64 bits");
    if (w * h != header_.points)
      FailLine(line, "WIDTH x HEIGHT = " + std::to_string(w) + " x " + std::to_string(h) + " = " +
                         std::to_string(w * h) +
                         ", but POINTS = " + std::to_string(header_.points));
    if (header_.points == 0) FailLine(line, "holds no points (POINTS 0)");
    if (header_.points > PcdLimits::kMaxPoints)
      FailLine(line, "POINTS " + std::to_string(header_.points) + " is more than the " +
                         std::to_string(PcdLimits::kMaxPoints) + " a map may hold");
  }

  void CheckHeader() {
    Header& h = header_;
    for (int axis = 0; axis < 3; ++axis) {
      const char name[2] = {kAxisNames[axis], '\0'};
      if (h.xyz[axis] < 0) Fail(std::string("PCD file has no '") + name + "' field");
      const Field& f = h.fields[static_cast<std::size_t>(h.xyz[axis])];
      if (f.type != 'F') {
        Fail(std::string("field '") + name + "' is TYPE " + f.type + " SIZE " +
             std::to_string(f.size) + " (coordinates must be TYPE F, SIZE 4 or 8)");
      }
      if (f.count != 1)
        Fail(std::string("field '") + name + "' has COUNT " + std::to_string(f.count) +
             " (coordinates need COUNT 1)");
    }
    for (Field& f : h.fields) {
      f.offset = h.point_bytes;
      h.point_bytes += f.size * f.count;
      h.columns += f.count;
    }
    if (h.columns > PcdLimits::kMaxColumns || h.point_bytes > PcdLimits::kMaxPointBytes) {
      Fail("a point has " + std::to_string(h.columns) + " values in " +
           std::to_string(h.point_bytes) + " bytes, more than " +
           std::to_string(PcdLimits::kMaxColumns) + " values or " +
           std::to_string(PcdLimits::kMaxPointBytes) + " bytes");
    }
  }

  // --- points ---

  /// Checks and stores one point, read as doubles (float32 values widened exactly).
  void Store(const std::array<double, 3>& xyz, std::uint64_t index, const std::string& where,
             PointCloud* points) const {
    const Eigen::Vector3f p(static_cast<float>(xyz[0]), static_cast<float>(xyz[1]),
                            static_cast<float>(xyz[2]));
    const Eigen::Vector3d q = p.cast<double>();
    if (!q.allFinite() || !Eigen::Vector3d(xyz[0], xyz[1], xyz[2]).allFinite()) {
      Fail(where + "point " + std::to_string(index) + " (" + Coords(xyz) + ") is not finite");
    }
    if (!bounds_.Contains(q, kBoundsToleranceM)) {
      Fail(where + "point " + std::to_string(index) + " (" + Coords(xyz) + ") lies outside Q " +
           Describe(bounds_));
    }
    points->push_back(p);
  }

  static std::string Coords(const std::array<double, 3>& xyz) {
    std::ostringstream s;
    s << xyz[0] << ", " << xyz[1] << ", " << xyz[2];
    return s.str();
  }

  void ReadBinary(PointCloud* points) {
    const Header& h = header_;
    const std::uint64_t data_bytes = h.points * h.point_bytes;
    const std::uint64_t need = h.data_offset + data_bytes;
    if (size_ < need) {
      Fail("truncated: the header declares " + std::to_string(h.points) + " points of " +
           std::to_string(h.point_bytes) + " bytes (" + std::to_string(need) +
           " bytes with the header), the file has " + std::to_string(size_));
    }
    if (size_ > need) {
      Fail("has " + std::to_string(size_ - need) + " bytes after the " + std::to_string(h.points) +
           " points its header declares (the header does not describe the file)");
    }
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(h.data_offset));
    const std::uint64_t per_block = std::max<std::uint64_t>(1, kReadBlockBytes / h.point_bytes);
    std::vector<char> block(static_cast<std::size_t>(per_block * h.point_bytes));
    std::uint64_t index = 0;
    while (index < h.points) {
      const std::uint64_t n = std::min(per_block, h.points - index);
      const auto bytes = static_cast<std::streamsize>(n * h.point_bytes);
      in_.read(block.data(), bytes);
      if (in_.gcount() != bytes) Fail("cannot be read (at point " + std::to_string(index) + ")");
      for (std::uint64_t k = 0; k < n; ++k, ++index) {
        const char* record = block.data() + k * h.point_bytes;
        std::array<double, 3> xyz{};
        for (int axis = 0; axis < 3; ++axis) {
          const Field& f = h.fields[static_cast<std::size_t>(h.xyz[axis])];
          if (f.size == 4) {
            float v = 0.0F;
            std::memcpy(&v, record + f.offset, sizeof v);
            xyz[axis] = v;
          } else {
            std::memcpy(&xyz[axis], record + f.offset, sizeof(double));
          }
        }
        Store(xyz, index, "", points);
      }
    }
  }

  /// The next line of at most kMaxLineBytes (without '\n' and a trailing '\r'); false at the
  /// end of the file.
  bool NextLine(std::string* line) {
    line->clear();
    std::streambuf* buf = in_.rdbuf();
    bool any = false;
    for (int c = buf->sbumpc(); c != std::char_traits<char>::eof(); c = buf->sbumpc()) {
      any = true;
      if (c == '\n') break;
      if (line->size() >= PcdLimits::kMaxLineBytes)
        FailLine(line_no_ + 1,
                 "data line longer than " + std::to_string(PcdLimits::kMaxLineBytes) + " bytes");
      line->push_back(static_cast<char>(c));
    }
    if (!any) return false;
    ++line_no_;
    if (!line->empty() && line->back() == '\r') line->pop_back();
    return true;
  }

  void ReadAscii(PointCloud* points) {
    const Header& h = header_;
    std::vector<std::size_t> field_of_column;
    field_of_column.reserve(static_cast<std::size_t>(h.columns));
    for (std::size_t i = 0; i < h.fields.size(); ++i)
      field_of_column.insert(field_of_column.end(), static_cast<std::size_t>(h.fields[i].count), i);
    std::array<std::size_t, 3> xyz_column{};
    for (int axis = 0; axis < 3; ++axis) {
      const auto i = static_cast<std::size_t>(h.xyz[axis]);
      for (std::size_t j = 0; j < i; ++j)
        xyz_column[static_cast<std::size_t>(axis)] += static_cast<std::size_t>(h.fields[j].count);
    }
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(h.data_offset));
    line_no_ = h.data_line;
    std::string line;
    std::uint64_t index = 0;
    while (NextLine(&line)) {
      const std::vector<std::string_view> tokens = Tokens(line);
      if (tokens.empty()) continue;  // a blank line holds no point
      if (index == h.points)
        FailLine(line_no_, "more data lines than POINTS = " + std::to_string(h.points));
      if (tokens.size() != h.columns) {
        FailLine(line_no_, "point " + std::to_string(index) + " has " +
                               std::to_string(tokens.size()) + " values, the header declares " +
                               std::to_string(h.columns));
      }
      for (std::size_t c = 0; c < tokens.size(); ++c) {
        const Field& f = h.fields[field_of_column[c]];
        if (!ValidValue(tokens[c], f)) {
          FailLine(line_no_, "point " + std::to_string(index) + ": value " + Echo(tokens[c]) +
                                 " of field " + Echo(f.name) + " is not a " +
                                 (f.type == 'F' ? std::string("number")
                                                : std::string(f.type == 'U' ? "U" : "I") +
                                                      std::to_string(8 * f.size) + " integer"));
        }
      }
      std::array<double, 3> xyz{};
      for (int axis = 0; axis < 3; ++axis) {
        const Field& f = h.fields[static_cast<std::size_t>(h.xyz[axis])];
        const std::size_t column = xyz_column[static_cast<std::size_t>(axis)];
        if (f.size == 4) {
          // Parsed as float32 directly: decimal -> double -> float could round twice.
          float v = 0.0F;
          if (!ParseWhole(tokens[column], &v)) v = std::numeric_limits<float>::infinity();
          xyz[axis] = v;
        } else {
          ParseWhole(tokens[column], &xyz[axis]);
        }
      }
      Store(xyz, index, "line " + std::to_string(line_no_) + ": ", points);
      ++index;
    }
    if (index < h.points) {
      Fail("truncated: " + std::to_string(index) + " of the " + std::to_string(h.points) +
           " points the header declares (the data ends at line " + std::to_string(line_no_) + ")");
    }
  }

  std::istream& in_;
  std::uint64_t size_;
  const std::string& name_;
  const Box& bounds_;
  Header header_;
  int line_no_ = 0;
};

}  // namespace

PointCloud ReadPcd(std::istream& in, std::uint64_t size_bytes, const std::string& name,
                   const Box& bounds) {
  return Reader(in, size_bytes, name, bounds).Read();
}

PointCloud LoadPcd(const std::string& path, const Box& bounds) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw MapError(path + ": file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) throw MapError(path + ": not a regular file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (ec || !in.good()) throw MapError(path + ": cannot be opened for reading");
  return ReadPcd(in, size, path, bounds);
}

}  // namespace sprr::perception
