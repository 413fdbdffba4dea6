#include "sprr/agents/config/scenario.h"

#include <arpa/inet.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "sprr/dynamics/params.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/perception/free_space.h"
#include "sprr/perception/map_io.h"
#include "sprr/perception/voxel_map.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

constexpr int kMinPursuers = 1;
constexpr double kMaxWorldSideM = 1000.0;
constexpr double kMinResolutionM = 0.01;
constexpr double kMaxResolutionM = 1.0;
constexpr int kMaxObstaclesPerKind = 1000;
constexpr double kMaxLaunchTimeS = 3600.0;
constexpr double kMaxClockOffsetMs = 10000.0;
constexpr std::size_t kMaxNameLength = 64;
constexpr std::size_t kMaxInitialPeers = 256;
constexpr std::size_t kMaxHosts = 32;
constexpr std::size_t kMaxHostNameLength = 12;
// A scenario is a few kilobytes; a larger file is refused before YAML parses it (a 100 MB file
// took 67 s and 3.3 GB to parse before a list bound refused it).
constexpr std::uintmax_t kMaxScenarioBytes = 1024 * 1024;
// Echoed values are cut to this many characters, paths to kMaxEchoPathChars; the message then
// says how long the value was, so that one error stays one readable line.
constexpr std::size_t kMaxEchoChars = 64;
constexpr std::size_t kMaxEchoPathChars = 512;
// A sampled evader starts at least this many capture radii from every pursuer.
constexpr double kStartEvaderGapPerCapture = 2.0;
// Two rates count as integer multiples when their ratio is this close to an integer.
constexpr double kRatioTolerance = 1e-9;

/// A closed or open interval with the unit of its values, for range checks and their messages.
struct Range {
  double lo = 0.0;
  double hi = 0.0;
  const char* unit = "";
  bool lo_open = false;
  bool hi_open = false;

  bool Contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string Text() const {
    std::ostringstream out;
    out << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    if (*unit != '\0') out << " " << unit;
    return out.str();
  }
};

std::string WithUnit(double value, const char* unit) {
  std::ostringstream out;
  out << value;
  if (*unit != '\0') out << " " << unit;
  return out.str();
}

std::string Join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::string Indexed(const std::string& key, std::size_t i) {
  return key + "[" + std::to_string(i) + "]";
}

// Levenshtein distance, for "did you mean" suggestions on short key names.
std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// text cut to max characters (control bytes shown as '?'), with its length when it was cut.
std::string Cut(const std::string& text, std::size_t max = kMaxEchoChars) {
  std::string out = text.substr(0, max);
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  }
  if (text.size() > max) out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

std::string Quoted(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + Cut(node.Scalar()) + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "nothing";
}

bool PlainDecimal(const std::string& text, long long* value) {
  const std::size_t digits_at = !text.empty() && text[0] == '-' ? 1 : 0;
  const std::size_t digits = text.size() - digits_at;
  if (digits == 0 || (digits > 1 && text[digits_at] == '0')) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && end == text.data() + text.size();
}

/// Reads one scenario file; every error names the file and the dotted key.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw ScenarioError(file_ + ": " + key + ": " + what);
  }

  /// node must be a map (or absent) whose keys are all in known, each at most once.
  void CheckKeys(const YAML::Node& node, const std::string& prefix,
                 const std::vector<std::string>& known) const {
    if (!node.IsDefined() || node.IsNull()) return;
    if (!node.IsMap()) Fail(prefix.empty() ? "(top level)" : prefix, "must be a map of keys");
    std::set<std::string> seen;
    for (const auto& entry : node) {
      if (!entry.first.IsScalar()) Fail(prefix, "keys must be plain names");
      const std::string key = entry.first.Scalar();
      if (std::find(known.begin(), known.end(), key) == known.end())
        Fail(Join(prefix, Cut(key)), "unknown key" + Suggestion(key, known));
      if (!seen.insert(key).second) Fail(Join(prefix, Cut(key)), "duplicate key");
    }
  }

  /// The section node, checked to be a map with only known keys (undefined when absent).
  YAML::Node Section(const YAML::Node& parent, const std::string& prefix, const std::string& name,
                     const std::vector<std::string>& known) const {
    YAML::Node node = parent[name];
    const std::string key = Join(prefix, name);
    if (node.IsDefined() && !node.IsNull() && !node.IsMap()) Fail(key, "must be a map of keys");
    CheckKeys(node, key, known);
    return node;
  }

  double Number(const YAML::Node& node, const std::string& key, const Range& range) const {
    double value = 0.0;
    if (!ToFinite(node, &value))
      Fail(key, "must be a number in " + range.Text() + ", got " + Quoted(node));
    if (!range.Contains(value))
      Fail(key, "must be in " + range.Text() + ", got " + WithUnit(value, range.unit));
    return value;
  }

  /// node[name] if present, else fallback; range-checked either way.
  double Number(const YAML::Node& parent, const std::string& prefix, const std::string& name,
                const Range& range, double fallback) const {
    if (!Present(parent, name)) return fallback;
    return Number(parent[name], Join(prefix, name), range);
  }

  /// A plain decimal integer: an optional '-', then digits without a leading zero. YAML 1.1
  /// forms (010 octal, 0x10, 1_000, +5) are refused rather than read by a rule that differs
  /// from one key to the next (yaml-cpp read "pursuers: 010" as 8, a seed 010 as 10).
  long long Integer(const YAML::Node& node, const std::string& key, long long lo,
                    long long hi) const {
    long long value = 0;
    const bool ok = node.IsScalar() && PlainDecimal(node.Scalar(), &value);
    const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!ok) Fail(key, "must be a plain decimal integer in " + range + ", got " + Quoted(node));
    if (value < lo || value > hi)
      Fail(key, "must be in " + range + ", got " + std::to_string(value));
    return value;
  }

  /// auto (auto_value) or an Integer in [lo, hi]; anything else is refused saying both, `what`
  /// naming the number ("a UDP port").
  long long AutoOrInteger(const YAML::Node& node, const std::string& key, long long lo,
                          long long hi, long long auto_value, const std::string& what) const {
    if (node.IsScalar() && node.Scalar() == "auto") return auto_value;
    long long value = 0;
    if (!node.IsScalar() || !PlainDecimal(node.Scalar(), &value))
      Fail(key, "must be auto or " + what + " in [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "], got " + Quoted(node));
    return Integer(node, key, lo, hi);
  }

  int Integer(const YAML::Node& parent, const std::string& prefix, const std::string& name, int lo,
              int hi, int fallback) const {
    if (!Present(parent, name)) return fallback;
    return static_cast<int>(Integer(parent[name], Join(prefix, name), lo, hi));
  }

  std::uint64_t Seed(const YAML::Node& node, const std::string& key) const {
    const std::string text = node.IsScalar() ? node.Scalar() : std::string();
    const bool digits =
        !text.empty() && text.size() <= 20 && (text.size() == 1 || text[0] != '0') &&
        std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
    std::uint64_t value = 0;
    bool ok = digits;
    if (ok) {
      try {
        value = std::stoull(text);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok)
      Fail(key,
           "must be a plain decimal integer in [0, 2^64) (no leading zero), got " + Quoted(node));
    return value;
  }

  std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(key, "must be a text value, got " + Quoted(node));
    return node.Scalar();
  }

  Eigen::Vector3d Point(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence() || node.size() != 3)
      Fail(key, "must be a list of 3 numbers [x, y, z] in m, got " + Quoted(node));
    Eigen::Vector3d p;
    for (std::size_t i = 0; i < 3; ++i) {
      if (!ToFinite(node[i], &p[static_cast<int>(i)]))
        Fail(Indexed(key, i), "must be a number in m, got " + Quoted(node[i]));
    }
    return p;
  }

  /// path resolved against the scenario file's folder unless it is absolute.
  std::string Resolve(const std::string& path) const {
    const fs::path p(path);
    if (p.is_absolute()) return p.lexically_normal().string();
    return (fs::path(file_).parent_path() / p).lexically_normal().string();
  }

  static bool Present(const YAML::Node& parent, const std::string& name) {
    if (!parent.IsDefined() || !parent.IsMap()) return false;
    const YAML::Node node = parent[name];
    return node.IsDefined() && !node.IsNull();
  }

 private:
  static bool ToFinite(const YAML::Node& node, double* value) {
    if (!node.IsScalar()) return false;
    try {
      *value = node.as<double>();
    } catch (const YAML::Exception&) {
      return false;
    }
    return std::isfinite(*value);
  }

  static std::string Suggestion(const std::string& key, const std::vector<std::string>& known) {
    const std::string* best = nullptr;
    std::size_t best_distance = std::numeric_limits<std::size_t>::max();
    for (const std::string& candidate : known) {
      const std::size_t d = EditDistance(key, candidate);
      if (d < best_distance) {
        best_distance = d;
        best = &candidate;
      }
    }
    const std::size_t cheap = std::max<std::size_t>(2, key.size() / 3);
    std::string text;
    if (best != nullptr && best_distance <= cheap) text = " (did you mean " + *best + "?)";
    std::string list;
    for (const std::string& candidate : known) list += (list.empty() ? "" : ", ") + candidate;
    return text + "; known keys: " + list;
  }

  std::string file_;
};

/// The 1-based line where a second YAML document starts, or 0. A document marker is a '---' or
/// '...' line at column 0 (inside any content it would end the document anyway); the first
/// document may open with '---'. Decided on the text because yaml-cpp 0.7's LoadAll loops for
/// ever on some malformed streams (a fuzz finding: 1.6 GB in 13 s).
int SecondDocumentLine(const std::string& text) {
  bool content = false, ended = false;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const auto marker = [&line](const char* m) {
      return line.compare(0, 3, m) == 0 &&
             (line.size() == 3 || line[3] == ' ' || line[3] == '\t' || line[3] == '\r');
    };
    const std::size_t first = line.find_first_not_of(" \t\r");
    const bool blank = first == std::string::npos || line[first] == '#';
    if (marker("---")) {
      if (content || ended) return line_no;
      content = true;  // the first document's explicit start (content may follow on the line)
      continue;
    }
    if (marker("...")) {
      ended = true;
      continue;
    }
    if (blank || (!content && line[0] == '%')) continue;  // comments and directives
    if (ended) return line_no;
    content = true;
  }
  return 0;
}

YAML::Node ParseFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw ScenarioError(path + ": cannot open scenario file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw ScenarioError(path + ": cannot open scenario file");
  if (size > kMaxScenarioBytes)
    throw ScenarioError(path + ": scenario file is " + std::to_string(size) +
                        " bytes, more than the " + std::to_string(kMaxScenarioBytes) +
                        " a scenario may be");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open scenario file");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  text.resize(static_cast<std::size_t>(in.gcount()));
  // A second document would be ignored by every reader: say so instead.
  if (const int line = SecondDocumentLine(text); line > 0)
    throw ScenarioError(path + ":" + std::to_string(line) +
                        ": a scenario file holds one YAML document, this is a second");
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(path + ":" + std::to_string(e.mark.line + 1) + ":" +
                        std::to_string(e.mark.column + 1) +
                        ": YAML syntax error: " + Cut(e.msg, kMaxEchoPathChars));
  } catch (const YAML::Exception& e) {
    throw ScenarioError(path + ": YAML error: " + Cut(e.what(), kMaxEchoPathChars));
  }
}

bool ValidName(const std::string& name) {
  return !name.empty() && name.size() <= kMaxNameLength &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                  c == '_' || c == '-';
         });
}

bool ValidIpv4(const std::string& text) {
  in_addr address{};
  return inet_pton(AF_INET, text.c_str(), &address) == 1;
}

bool ValidIpv4Multicast(const std::string& text) {
  in_addr address{};
  return inet_pton(AF_INET, text.c_str(), &address) == 1 && IN_MULTICAST(ntohl(address.s_addr));
}

bool IntegerMultiple(double big, double small) {
  const double ratio = big / small;
  return std::abs(ratio - std::round(ratio)) <= kRatioTolerance * ratio;
}

int DroneId(const Reader& r, const YAML::Node& node, const std::string& key, const Scenario& s);

void ReadTeam(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node team =
      r.Section(root, "", "team", {"pursuers", "method", "evader_policy", "external"});
  if (!Reader::Present(team, "pursuers"))
    r.Fail("team.pursuers", "missing required key (number of pursuers, " +
                                std::to_string(kMinPursuers) + ".." + std::to_string(kMaxPursuers) +
                                ")");
  s->mission.num_pursuers = r.Integer(team, "team", "pursuers", kMinPursuers, kMaxPursuers, 0);
  if (Reader::Present(team, "method")) {
    const std::string text = r.String(team["method"], "team.method");
    if (!planner::Parse(text, &s->mission.method))
      r.Fail("team.method", "unknown method '" + Cut(text) + "' (expected sprr, bvc-g or b-ecbvc)");
  }
  if (Reader::Present(team, "evader_policy")) {
    const std::string text = r.String(team["evader_policy"], "team.evader_policy");
    if (!planner::Parse(text, &s->mission.policy))
      r.Fail("team.evader_policy",
             "unknown policy '" + Cut(text) + "' (expected gp, mcp, pfp, lookahead or cover)");
  }
  if (Reader::Present(team, "external")) {
    const YAML::Node ids = team["external"];
    if (!ids.IsSequence())
      r.Fail("team.external", "must be a list of drone ids, e.g. [" +
                                  std::to_string(s->num_drones() - 1) + "], got " + Quoted(ids));
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const std::string key = Indexed("team.external", i);
      const int id = DroneId(r, ids[i], key, *s);
      if (s->IsExternal(id)) r.Fail(key, "duplicate drone id " + std::to_string(id));
      s->external.push_back(id);
    }
    std::sort(s->external.begin(), s->external.end());
  }
}

void ReadWorld(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node world = r.Section(root, "", "world", {"min_m", "max_m", "map"});
  Box& q = s->world.bounds;
  if (Reader::Present(world, "min_m")) q.min = r.Point(world["min_m"], "world.min_m");
  if (Reader::Present(world, "max_m")) q.max = r.Point(world["max_m"], "world.max_m");
  for (const auto& [key, corner] :
       {std::pair{"world.min_m", q.min}, std::pair{"world.max_m", q.max}}) {
    if ((corner.array().abs() > perception::kMaxExactCoordinateM).any()) {
      std::ostringstream out;
      out << "every coordinate must be within +-" << perception::kMaxExactCoordinateM
          << " m (map points are float32, which rounds by more than 1 mm beyond; shift the map "
             "near the origin), got ["
          << corner.transpose() << "] m";
      r.Fail(key, out.str());
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    const double side_m = q.max[axis] - q.min[axis];
    if (!(side_m > 0.0 && side_m <= kMaxWorldSideM)) {
      std::ostringstream out;
      out << "each side of Q (max_m - min_m) must be in (0, " << kMaxWorldSideM << "] m, got "
          << side_m << " m along axis "
          << "xyz"[axis];
      r.Fail("world.max_m", out.str());
    }
  }
  // Every process grids Q at 0.1 m (the route and free-space grid); Q must fit in one grid.
  double voxels = 1.0;
  for (int axis = 0; axis < 3; ++axis)
    voxels *= std::ceil((q.max[axis] - q.min[axis]) / perception::VoxelMap::kDefaultResolutionM);
  if (voxels > static_cast<double>(perception::VoxelMap::kMaxVoxels)) {
    std::ostringstream out;
    out << "Q of " << q.Size().transpose() << " m needs " << voxels << " voxels of "
        << perception::VoxelMap::kDefaultResolutionM << " m, more than the "
        << perception::VoxelMap::kMaxVoxels << " an occupancy grid may hold";
    r.Fail("world.max_m", out.str());
  }
  if (!Reader::Present(world, "map"))
    r.Fail("world.map",
           "missing required key (the map source: map: {seed: N} or map: {pcd: file})");
  const YAML::Node map = r.Section(world, "world", "map",
                                   {"seed", "pcd", "pillars", "boxes", "walls", "resolution_m"});
  const bool has_seed = Reader::Present(map, "seed");
  const bool has_pcd = Reader::Present(map, "pcd");
  if (has_seed == has_pcd)
    r.Fail("world.map", "give exactly one of seed (generated map) or pcd (map file)");
  if (has_pcd) {
    for (const char* key : {"pillars", "boxes", "walls", "resolution_m"}) {
      if (Reader::Present(map, key))
        r.Fail(std::string("world.map.") + key, "only applies to a generated map (with seed)");
    }
    const std::string given = r.String(map["pcd"], "world.map.pcd");
    if (given.empty()) r.Fail("world.map.pcd", "must name a PCD file");
    s->map_pcd = r.Resolve(given);
    std::error_code ec;
    if (!fs::is_regular_file(s->map_pcd, ec))
      r.Fail("world.map.pcd",
             "map file '" + Cut(s->map_pcd, kMaxEchoPathChars) + "' does not exist");
    return;
  }
  perception::WorldConfig& w = s->world;
  w.seed = r.Seed(map["seed"], "world.map.seed");
  w.num_pillars = r.Integer(map, "world.map", "pillars", 0, kMaxObstaclesPerKind, w.num_pillars);
  w.num_boxes = r.Integer(map, "world.map", "boxes", 0, kMaxObstaclesPerKind, w.num_boxes);
  w.num_walls = r.Integer(map, "world.map", "walls", 0, kMaxObstaclesPerKind, w.num_walls);
  w.resolution_m = r.Number(map, "world.map", "resolution_m",
                            Range{kMinResolutionM, kMaxResolutionM, "m"}, w.resolution_m);
}

void ReadStart(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node start = r.Section(root, "", "start", {"seed", "positions"});
  const bool has_seed = Reader::Present(start, "seed");
  const bool has_positions = Reader::Present(start, "positions");
  if (has_seed && has_positions)
    r.Fail("start", "give either seed (sampled start) or positions (explicit start), not both");
  if (has_seed) s->start_seed = r.Seed(start["seed"], "start.seed");
  if (!has_positions) return;
  const YAML::Node positions = start["positions"];
  const std::size_t wanted = static_cast<std::size_t>(s->num_drones());
  if (!positions.IsSequence() || positions.size() != wanted)
    r.Fail("start.positions",
           "must list exactly team.pursuers + 1 = " + std::to_string(wanted) +
               " points [x, y, z] in m (pursuers by id, then the evader), got " +
               (positions.IsSequence() ? std::to_string(positions.size()) +
                                             (positions.size() == 1 ? " point" : " points")
                                       : Quoted(positions)));
  for (std::size_t i = 0; i < wanted; ++i)
    s->start_positions.push_back(r.Point(positions[i], Indexed("start.positions", i)));
}

/// The table's keys of one section, read into s (absent keys keep their defaults).
void ReadTableKeys(const Reader& r, const YAML::Node& section, const std::string& prefix,
                   Scenario* s) {
  for (const ScenarioKey& k : ScenarioKeyTable()) {
    const std::string key = k.key;
    if (key.compare(0, prefix.size() + 1, prefix + ".") != 0) continue;
    const std::string name = key.substr(prefix.size() + 1);
    double& field = k.field(*s);
    field = r.Number(section, prefix, name, Range{k.lo, k.hi, k.unit, k.lo_open, k.hi_open}, field);
  }
}

/// The names the table holds for a section, then the structured keys it also has.
std::vector<std::string> SectionKeys(const std::string& prefix, std::vector<std::string> more) {
  std::vector<std::string> names;
  for (const ScenarioKey& k : ScenarioKeyTable()) {
    const std::string key = k.key;
    if (key.compare(0, prefix.size() + 1, prefix + ".") == 0)
      names.push_back(key.substr(prefix.size() + 1));
  }
  names.insert(names.end(), more.begin(), more.end());
  return names;
}

void ReadLimits(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node n = r.Section(root, "", "limits", SectionKeys("limits", {}));
  ReadTableKeys(r, n, "limits", s);
  const MissionConfig& m = s->mission;
  if (!(m.sensing_range_m > m.r_plan_m()))
    r.Fail("limits.sensing_range_m",
           "must exceed r_safe_m + planning_margin_m = " + WithUnit(m.r_plan_m(), "m") + ", got " +
               WithUnit(m.sensing_range_m, "m"));
}

void ReadRates(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node n = r.Section(root, "", "rates", SectionKeys("rates", {}));
  ReadTableKeys(r, n, "rates", s);
  const MissionConfig& m = s->mission;
  if (m.state_rate_hz > m.control_rate_hz)
    r.Fail("rates.state_hz",
           "must be at most rates.control_hz = " + WithUnit(m.control_rate_hz, "Hz") + ", got " +
               WithUnit(m.state_rate_hz, "Hz"));
  const auto not_multiple = [&](const char* key, double rate_hz) {
    std::ostringstream out;
    out << "rates.control_hz = " << m.control_rate_hz << " Hz must be an integer multiple of rates."
        << key << " = " << rate_hz << " Hz";
    r.Fail(std::string("rates.") + key, out.str());
  };
  if (!IntegerMultiple(m.control_rate_hz, m.state_rate_hz))
    not_multiple("state_hz", m.state_rate_hz);
  if (!IntegerMultiple(m.control_rate_hz, m.replan_rate_hz))
    not_multiple("replan_hz", m.replan_rate_hz);
}

void ReadPeers(const Reader& r, const YAML::Node& root, Scenario* s) {
  const YAML::Node n = r.Section(root, "", "peers", SectionKeys("peers", {}));
  ReadTableKeys(r, n, "peers", s);
}

void ReadAirframe(const Reader& r, const YAML::Node& root, Scenario* s) {
  if (!Reader::Present(root, "airframe")) return;
  const std::string given = r.String(root["airframe"], "airframe");
  if (given.empty()) r.Fail("airframe", "must name an airframe file");
  s->airframe_path = r.Resolve(given);
  std::error_code ec;
  if (!fs::is_regular_file(s->airframe_path, ec))
    r.Fail("airframe",
           "airframe file '" + Cut(s->airframe_path, kMaxEchoPathChars) + "' does not exist");
  try {
    s->mission.vehicle.airframe = dynamics::LoadQuadrotorParams(s->airframe_path);
  } catch (const std::exception& e) {
    // The airframe loader echoes keys of its file: cut like every echoed value.
    r.Fail("airframe", Cut(e.what(), 2 * kMaxEchoPathChars));
  }
}

void ReadNetwork(const Reader& r, const YAML::Node& root, Scenario* s) {
  const std::string p = "network";
  const YAML::Node n =
      r.Section(root, "", p,
                SectionKeys(p, {"transport", "interface", "initial_peers", "domain_id", "discovery",
                                "discovery_servers", "discovery_server", "discovery_port",
                                "state_multicast"}));
  NetworkConfig& net = s->network;
  if (Reader::Present(n, "transport")) {
    const std::string text = r.String(n["transport"], "network.transport");
    if (text == "udp")
      net.transport = NetworkConfig::Transport::kUdp;
    else if (text == "shm")
      net.transport = NetworkConfig::Transport::kShm;
    else if (text == "builtin")
      net.transport = NetworkConfig::Transport::kBuiltin;
    else
      r.Fail("network.transport",
             "unknown transport '" + Cut(text) + "' (expected udp, shm or builtin)");
  }
  // A string key that may be null or "" (both: empty), or absent (the default stays).
  const auto emptiable = [&](const char* key, std::string* value) {
    if (!n.IsDefined() || !n.IsMap() || !n[key].IsDefined()) return false;
    *value = n[key].IsNull() ? std::string() : r.String(n[key], p + "." + key);
    return true;
  };
  if (emptiable("interface", &net.interface)) {
    if (!net.interface.empty() && !ValidIpv4(net.interface))
      r.Fail("network.interface", "must be an IPv4 address (or empty for every interface), got '" +
                                      Cut(net.interface) + "'");
  }
  const bool peers_given = n.IsDefined() && n.IsMap() && n["initial_peers"].IsDefined();
  if (peers_given) {
    const YAML::Node peers = n["initial_peers"];
    net.initial_peers.clear();
    if (!peers.IsNull()) {
      if (!peers.IsSequence() || peers.size() > kMaxInitialPeers)
        r.Fail("network.initial_peers", "must be a list of at most " +
                                            std::to_string(kMaxInitialPeers) +
                                            " IPv4 addresses, got " + Quoted(peers));
      for (std::size_t i = 0; i < peers.size(); ++i) {
        const std::string key = Indexed("network.initial_peers", i);
        const std::string address = r.String(peers[i], key);
        if (!ValidIpv4(address)) r.Fail(key, "must be an IPv4 address, got '" + Cut(address) + "'");
        net.initial_peers.push_back(address);
      }
    }
  }
  if (Reader::Present(n, "domain_id"))
    net.domain_id = static_cast<int>(
        r.AutoOrInteger(n["domain_id"], "network.domain_id", 0, kMaxDomainId, -1, "a domain id"));
  if (Reader::Present(n, "discovery")) {
    const std::string text = r.String(n["discovery"], "network.discovery");
    if (text == "peers")
      net.discovery = NetworkConfig::Discovery::kPeers;
    else if (text == "server")
      net.discovery = NetworkConfig::Discovery::kServer;
    else
      r.Fail("network.discovery",
             "unknown discovery '" + Cut(text) + "' (expected peers or server)");
  }
  if (Reader::Present(n, "discovery_server")) {
    net.discovery_server = r.String(n["discovery_server"], "network.discovery_server");
    if (!ValidIpv4(net.discovery_server))
      r.Fail("network.discovery_server",
             "must be an IPv4 address, got '" + Cut(net.discovery_server) + "'");
  }
  net.discovery_servers =
      r.Integer(n, p, "discovery_servers", 1, kMaxDiscoveryServers, net.discovery_servers);
  if (Reader::Present(n, "discovery_port")) {
    net.discovery_port =
        static_cast<int>(r.AutoOrInteger(n["discovery_port"], "network.discovery_port", 1024, 65535,
                                         NetworkConfig::kAutoDiscoveryPort, "a UDP port"));
    // The last server's port (the first's + discovery_servers - 1) must be a port too.
    const int last = net.discovery_servers - 1;
    if (net.discovery_port + last > 65535)
      r.Fail("network.discovery_port",
             "must be at most " + std::to_string(65535 - last) +
                 " with discovery_servers: " + std::to_string(net.discovery_servers) +
                 " (the second server takes the next port), got " +
                 std::to_string(net.discovery_port));
  }
  if (emptiable("state_multicast", &net.state_multicast)) {
    if (!net.state_multicast.empty() && !ValidIpv4Multicast(net.state_multicast))
      r.Fail("network.state_multicast",
             "must be an IPv4 multicast address (224.0.0.0 to 239.255.255.255) or empty, got '" +
                 Cut(net.state_multicast) + "'");
    if (!net.state_multicast.empty() && net.transport == NetworkConfig::Transport::kShm)
      r.Fail("network.state_multicast", "needs UDP: network.transport udp or builtin, not shm");
  }
  if (net.transport == NetworkConfig::Transport::kShm) {
    // Shared memory alone cannot reach a UDP address: a participant given one as its only
    // peer would never discover anybody. It discovers over shared memory instead.
    if (peers_given && !net.initial_peers.empty())
      r.Fail("network.initial_peers",
             "are UDP addresses, which network.transport shm cannot reach: give [] (discovery "
             "over shared memory) or transport udp or builtin");
    net.initial_peers.clear();
  }
  if (net.discovery == NetworkConfig::Discovery::kServer &&
      net.transport != NetworkConfig::Transport::kUdp)
    r.Fail("network.discovery", "server discovery needs network.transport: udp");
  if (net.discovery_servers > 1 && net.discovery != NetworkConfig::Discovery::kServer)
    r.Fail("network.discovery_servers", "more than one needs network.discovery: server");
  ReadTableKeys(r, n, p, s);
  if (!(net.announcement_period_s < net.participant_lease_s))
    r.Fail("network.announcement_period_s", "must be less than network.participant_lease_s = " +
                                                WithUnit(net.participant_lease_s, "s") + ", got " +
                                                WithUnit(net.announcement_period_s, "s"));
}

int DroneId(const Reader& r, const YAML::Node& node, const std::string& key, const Scenario& s) {
  return static_cast<int>(r.Integer(node, key, 0, s.num_drones() - 1));
}

bool ValidHostName(const std::string& name) {
  return !name.empty() && name.size() <= kMaxHostNameLength &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
         });
}

/// The first three octets of an IPv4 address ("10.77.0"): the hosts of a run share one /24.
std::string Prefix24(const std::string& address) { return address.substr(0, address.rfind('.')); }

/// k of the discovery server named `name` ("discovery", "discovery2"), -1 for any other name.
int DiscoveryServerNamed(const std::string& name) {
  for (int k = 0; k < kMaxDiscoveryServers; ++k) {
    if (name == MemberName(DiscoveryMember(k))) return k;
  }
  return -1;
}

// hosts: a list of {name, runs: [referee | discovery | discovery2 | drone id, ...], address
// (optional)}.
void ReadHosts(const Reader& r, const YAML::Node& root, Scenario* s) {
  if (!Reader::Present(root, "hosts")) return;
  const YAML::Node list = root["hosts"];
  if (!list.IsSequence() || list.size() == 0 || list.size() > kMaxHosts)
    r.Fail("hosts", "must be a list of 1.." + std::to_string(kMaxHosts) +
                        " hosts {name, runs, address}, got " + Quoted(list));
  if (s->network.transport != NetworkConfig::Transport::kUdp)
    r.Fail("hosts", "hosts need network.transport: udp (shared memory does not cross hosts)");
  const bool server = s->network.discovery == NetworkConfig::Discovery::kServer;
  std::set<std::string> names;
  std::set<std::string> addresses;
  std::vector<int> host_of(static_cast<std::size_t>(s->num_drones()), -1);
  int referee_host = -1;
  std::vector<int> discovery_host(kMaxDiscoveryServers, -1);
  const int servers = server ? s->network.discovery_servers : 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string prefix = Indexed("hosts", i);
    const YAML::Node h = list[i];
    if (!h.IsMap()) r.Fail(prefix, "must be a map {name, runs, address}");
    r.CheckKeys(h, prefix, {"name", "runs", "address"});
    for (const char* key : {"name", "runs"}) {
      if (!Reader::Present(h, key)) r.Fail(Join(prefix, key), "missing required key");
    }
    HostConfig host;
    host.name = r.String(h["name"], Join(prefix, "name"));
    if (!ValidHostName(host.name))
      r.Fail(Join(prefix, "name"), "must be 1.." + std::to_string(kMaxHostNameLength) +
                                       " characters of a-z 0-9 _ -, got '" + Cut(host.name) + "'");
    if (!names.insert(host.name).second)
      r.Fail(Join(prefix, "name"), "duplicate host '" + host.name + "'");
    host.address = "10.77.0." + std::to_string(i + 1);
    if (Reader::Present(h, "address")) {
      host.address = r.String(h["address"], Join(prefix, "address"));
      if (!ValidIpv4(host.address))
        r.Fail(Join(prefix, "address"), "must be an IPv4 address, got '" + Cut(host.address) + "'");
    }
    if (!addresses.insert(host.address).second)
      r.Fail(Join(prefix, "address"), "duplicate address " + host.address);
    const YAML::Node runs = h["runs"];
    if (!runs.IsSequence())
      r.Fail(Join(prefix, "runs"), "must be a list of referee, discovery, discovery2 or drone ids");
    for (std::size_t j = 0; j < runs.size(); ++j) {
      const std::string key = Indexed(Join(prefix, "runs"), j);
      const YAML::Node m = runs[j];
      int* owner = nullptr;
      if (m.IsScalar() && m.Scalar() == "referee") {
        host.referee = true;
        owner = &referee_host;
      } else if (const int k = m.IsScalar() ? DiscoveryServerNamed(m.Scalar()) : -1; k >= 0) {
        if (!server) r.Fail(key, "a discovery server needs network.discovery: server");
        if (k >= servers)
          r.Fail(key, "'" + m.Scalar() + "' needs network.discovery_servers: " +
                          std::to_string(k + 1) + " (it is " + std::to_string(servers) + ")");
        host.discovery.push_back(k);
        owner = &discovery_host[static_cast<std::size_t>(k)];
      } else {
        const int id = DroneId(r, m, key, *s);
        host.drones.push_back(id);
        owner = &host_of[static_cast<std::size_t>(id)];
      }
      if (*owner >= 0)
        r.Fail(key, "'" + Cut(m.IsScalar() ? m.Scalar() : "?") + "' already runs on host '" +
                        s->hosts[static_cast<std::size_t>(*owner)].name + "'");
      *owner = static_cast<int>(i);
    }
    s->hosts.push_back(host);
  }
  if (referee_host < 0) r.Fail("hosts", "no host runs the referee");
  for (int k = 0; k < servers; ++k) {
    if (discovery_host[static_cast<std::size_t>(k)] < 0)
      r.Fail("hosts", k == 0 ? std::string("network.discovery is server but no host runs discovery")
                             : "network.discovery_servers is " + std::to_string(servers) +
                                   " but no host runs " + MemberName(DiscoveryMember(k)));
  }
  for (int id = 0; id < s->num_drones(); ++id) {
    if (host_of[static_cast<std::size_t>(id)] < 0)
      r.Fail("hosts", "no host runs drone " + std::to_string(id));
  }
  for (const HostConfig& h : s->hosts) {
    if (Prefix24(h.address) != Prefix24(s->hosts.front().address))
      r.Fail("hosts", "host '" + h.name + "' address " + h.address + " is not in " +
                          Prefix24(s->hosts.front().address) +
                          ".0/24 (the hosts share one subnet)");
  }
}

/// A network fault's hosts: a list of names of the hosts: section.
std::vector<std::string> FaultHosts(const Reader& r, const YAML::Node& node, const std::string& key,
                                    const Scenario& s) {
  if (!node.IsSequence() || node.size() == 0)
    r.Fail(key, "must be a list of host names, got " + Quoted(node));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string name = r.String(node[i], Indexed(key, i));
    const bool known = std::any_of(s.hosts.begin(), s.hosts.end(),
                                   [&](const HostConfig& h) { return h.name == name; });
    if (!known) r.Fail(Indexed(key, i), "no host '" + Cut(name) + "' in hosts:");
    if (std::find(out.begin(), out.end(), name) != out.end())
      r.Fail(Indexed(key, i), "duplicate host '" + name + "'");
    out.push_back(name);
  }
  return out;
}

// A restart starts a killed server again: in the launcher's order (by at_s, then as listed),
// the server's kill or restart before it must be a kill, at least a participant lease
// earlier. Sooner, its clients still hold the dead server (Fast DDS 2.9), and with the server
// killed at 5 s and started again 0.3 s later, a drone started at 12 s heard nobody in 2 runs
// of 4 (README, Multi-host runs).
void CheckServerRestarts(const Reader& r, const std::vector<FaultEvent>& faults, double lease_s) {
  std::vector<std::size_t> order(faults.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return faults[a].at_s < faults[b].at_s; });
  std::map<int, double> killed_at;  // servers whose last kill or restart so far was a kill
  for (const std::size_t i : order) {
    const FaultEvent& f = faults[i];
    if (!IsDiscoveryMember(f.drone) || f.IsNetwork()) continue;
    if (f.action == FaultEvent::Action::kKill) killed_at[f.drone] = f.at_s;
    if (f.action != FaultEvent::Action::kRestart) continue;
    const std::string key = Indexed("launch.faults", i);
    const std::string what = "restart of " + MemberName(f.drone) + " at " + WithUnit(f.at_s, "s");
    const auto kill = killed_at.find(f.drone);
    if (kill == killed_at.end())
      r.Fail(key, what + " has no kill of it before (a running server is not started twice)");
    if (f.at_s - kill->second < lease_s)
      r.Fail(key, what + " is " + WithUnit(f.at_s - kill->second, "s") +
                      " after its kill; it must wait network.participant_lease_s = " +
                      WithUnit(lease_s, "s") +
                      " (until then its clients still hold the dead server, and a drone "
                      "started later may hear nobody)");
    killed_at.erase(kill);
  }
}

void ReadLaunch(const Reader& r, const YAML::Node& root, Scenario* s) {
  const std::string p = "launch";
  const YAML::Node n = r.Section(root, "", p, SectionKeys(p, {"start_delay_s", "faults"}));
  LaunchConfig& launch = s->launch;
  launch.start_delay_s.assign(static_cast<std::size_t>(s->num_drones()), 0.0);
  if (Reader::Present(n, "start_delay_s")) {
    const YAML::Node delays = n["start_delay_s"];
    if (!delays.IsMap())
      r.Fail("launch.start_delay_s", "must map drone ids to seconds, e.g. {2: 5.0}");
    std::set<int> seen;
    for (const auto& entry : delays) {
      const std::string key =
          "launch.start_delay_s." + (entry.first.IsScalar() ? Cut(entry.first.Scalar()) : "?");
      const int id = DroneId(r, entry.first, key, *s);
      if (!seen.insert(id).second) r.Fail(key, "duplicate drone id");
      launch.start_delay_s[static_cast<std::size_t>(id)] =
          r.Number(entry.second, key, Range{0.0, kMaxLaunchTimeS, "s"});
    }
  }
  ReadTableKeys(r, n, p, s);
  if (!Reader::Present(n, "faults")) return;
  const YAML::Node faults = n["faults"];
  if (!faults.IsSequence())
    r.Fail("launch.faults", "must be a list of {at_s, drone, action}, got " + Quoted(faults));
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const std::string prefix = Indexed("launch.faults", i);
    const YAML::Node f = faults[i];
    if (!f.IsMap())
      r.Fail(prefix,
             "must be a map {at_s, drone | process, action} or {at_s, until_s, hosts, action}");
    r.CheckKeys(f, prefix,
                {"at_s", "drone", "process", "action", "offset_ms", "until_s", "hosts", "percent"});
    for (const char* key : {"at_s", "action"}) {
      if (!Reader::Present(f, key)) r.Fail(Join(prefix, key), "missing required key");
    }
    FaultEvent event;
    event.at_s = r.Number(f["at_s"], Join(prefix, "at_s"), Range{0.0, kMaxLaunchTimeS, "s"});
    const std::string action = r.String(f["action"], Join(prefix, "action"));
    const std::vector<std::pair<const char*, FaultEvent::Action>> actions = {
        {"kill", FaultEvent::Action::kKill},
        {"stop", FaultEvent::Action::kStop},
        {"resume", FaultEvent::Action::kResume},
        {"clock_offset", FaultEvent::Action::kClockOffset},
        {"cut", FaultEvent::Action::kCut},
        {"partition", FaultEvent::Action::kPartition},
        {"loss", FaultEvent::Action::kLoss},
        {"hang_planner", FaultEvent::Action::kHangPlanner},
        {"release_planner", FaultEvent::Action::kReleasePlanner},
        {"restart", FaultEvent::Action::kRestart}};
    const auto found = std::find_if(actions.begin(), actions.end(),
                                    [&](const auto& a) { return action == a.first; });
    if (found == actions.end())
      r.Fail(Join(prefix, "action"), "unknown action '" + Cut(action) +
                                         "' (expected kill, stop, resume, restart, "
                                         "hang_planner, release_planner, clock_offset, cut, "
                                         "partition or loss)");
    event.action = found->second;
    // Which keys each kind takes: the process faults a drone, the network faults hosts.
    const bool network = event.IsNetwork();
    const bool offset = event.action == FaultEvent::Action::kClockOffset;
    const bool loss = event.action == FaultEvent::Action::kLoss;
    // A process fault names a drone, or (kill, stop, resume, restart) a discovery server
    // instead. Restart is a server's alone: a drone started over in flight knows nobody, and
    // the pursuers' planes (README, Not covered) do not hold for it.
    const bool server_fault = Reader::Present(f, "process");
    if (event.action == FaultEvent::Action::kRestart && !server_fault)
      r.Fail(Join(prefix, "action"),
             "restart takes process: discovery or discovery2 (a discovery server killed "
             "earlier), not a drone");
    if (server_fault) {
      const std::string key = Join(prefix, "process");
      if (Reader::Present(f, "drone")) r.Fail(key, "a fault names a drone or a process, not both");
      const std::string process = r.String(f["process"], key);
      const int k = DiscoveryServerNamed(process);
      if (k < 0)
        r.Fail(key, "unknown process '" + Cut(process) +
                        "' (expected discovery or discovery2, a discovery server; a drone is "
                        "drone: ID)");
      if (event.action != FaultEvent::Action::kKill && event.action != FaultEvent::Action::kStop &&
          event.action != FaultEvent::Action::kResume &&
          event.action != FaultEvent::Action::kRestart)
        r.Fail(key, "the discovery server takes kill, stop, resume or restart, not " + action);
      if (s->network.discovery != NetworkConfig::Discovery::kServer)
        r.Fail(key, "this run has no discovery server (network.discovery: peers)");
      if (k >= s->network.discovery_servers)
        r.Fail(key, "this run has no " + process + " (network.discovery_servers: " +
                        std::to_string(s->network.discovery_servers) + ")");
      event.drone = DiscoveryMember(k);
    }
    const std::vector<std::pair<const char*, bool>> takes = {{"drone", !network && !server_fault},
                                                             {"offset_ms", offset},
                                                             {"until_s", network},
                                                             {"hosts", network},
                                                             {"percent", loss}};
    for (const auto& [key, needed] : takes) {
      if (needed == Reader::Present(f, key)) continue;
      r.Fail(Join(prefix, key),
             needed ? std::string("missing required key for action ") + action +
                          (std::string(key) == "drone" ? " (or process: discovery)" : "")
                    : std::string("does not apply to action ") + action);
    }
    if (!network && !server_fault) event.drone = DroneId(r, f["drone"], Join(prefix, "drone"), *s);
    if (offset) {
      event.offset_ms = r.Number(f["offset_ms"], Join(prefix, "offset_ms"),
                                 Range{-kMaxClockOffsetMs, kMaxClockOffsetMs, "ms"});
      if (event.at_s != 0.0)
        r.Fail(Join(prefix, "at_s"), "must be 0 for clock_offset (it applies from the start)");
    }
    if (network) {
      if (s->hosts.empty())
        r.Fail(Join(prefix, "action"), action + " needs a hosts: section (the run's hosts)");
      event.until_s = r.Number(f["until_s"], Join(prefix, "until_s"),
                               Range{event.at_s, kMaxLaunchTimeS, "s", true});
      event.hosts = FaultHosts(r, f["hosts"], Join(prefix, "hosts"), *s);
      if (event.action == FaultEvent::Action::kPartition && event.hosts.size() == s->hosts.size())
        r.Fail(Join(prefix, "hosts"), "a partition needs hosts on both sides (name some, not all)");
    }
    if (loss)
      event.percent = r.Number(f["percent"], Join(prefix, "percent"), Range{0.0, 100.0, "%", true});
    launch.faults.push_back(event);
  }
  CheckServerRestarts(r, launch.faults, s->network.participant_lease_s);
}

// Checks what an explicit start needs regardless of the map: every point inside Q, the pursuers
// at least 2 r_plan apart (paper eq. 3 with the planning margin), the evader not yet captured.
void CheckStartGeometry(const Reader& r, const Scenario& s) {
  const double r_plan_m = s.mission.r_plan_m();
  const auto& pos = s.start_positions;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const std::string key = Indexed("start.positions", i);
    if (!s.world.bounds.Contains(pos[i])) {
      std::ostringstream out;
      out << "point (" << pos[i].transpose() << ") m lies outside Q = ["
          << s.world.bounds.min.transpose() << "] .. [" << s.world.bounds.max.transpose() << "] m";
      r.Fail(key, out.str());
    }
    if (static_cast<int>(i) == s.mission.num_pursuers) {
      for (std::size_t j = 0; j < i; ++j) {
        const double distance_m = (pos[i] - pos[j]).norm();
        if (distance_m < s.mission.r_capture_m) {
          std::ostringstream out;
          out << "the evader starts " << distance_m << " m from pursuer " << j
              << ", inside limits.r_capture_m = " << s.mission.r_capture_m
              << " m (already captured)";
          r.Fail(key, out.str());
        }
      }
      continue;
    }
    for (std::size_t j = 0; j < i; ++j) {
      const double gap_m = (pos[i] - pos[j]).norm();
      if (gap_m < 2.0 * r_plan_m) {
        std::ostringstream out;
        out << "pursuers " << j << " and " << i << " are " << gap_m
            << " m apart, need at least 2 (r_safe_m + planning_margin_m) = " << 2.0 * r_plan_m
            << " m";
        r.Fail(key, out.str());
      }
    }
  }
}

/// What the launcher cannot do to a drone it does not start (team.external).
void CheckExternal(const Reader& r, const Scenario& s) {
  if (s.external.empty()) return;
  if (!s.hosts.empty())
    r.Fail("team.external", "not with hosts: (an external drone joins on this host's loopback)");
  if (static_cast<int>(s.external.size()) == s.num_drones())
    r.Fail("team.external", "lists every drone; the launcher must start at least one");
  for (const int id : s.external) {
    if (s.launch.start_delay_s[static_cast<std::size_t>(id)] > 0.0)
      r.Fail("launch.start_delay_s." + std::to_string(id),
             "drone " + std::to_string(id) + " is external (team.external): its start is its own");
  }
  for (std::size_t i = 0; i < s.launch.faults.size(); ++i) {
    const FaultEvent& f = s.launch.faults[i];
    if (!f.IsNetwork() && s.IsExternal(f.drone))
      r.Fail(Join(Indexed("launch.faults", i), "drone"),
             "drone " + std::to_string(f.drone) +
                 " is external (team.external): the launcher has no process to fault");
  }
}

Scenario ReadScenario(const std::string& path) {
  const YAML::Node root = ParseFile(path);
  const Reader r(path);
  Scenario s;
  s.source_path = path;
  if (!root.IsNull() && !root.IsMap()) r.Fail("(top level)", "must be a map of sections");
  r.CheckKeys(root, "",
              {"name", "team", "world", "start", "limits", "rates", "peers", "airframe", "network",
               "hosts", "launch", "security"});
  if (Reader::Present(root, "name")) {
    s.name = r.String(root["name"], "name");
    if (!ValidName(s.name))
      r.Fail("name", "must be 1.." + std::to_string(kMaxNameLength) +
                         " characters of A-Z a-z 0-9 _ -, got '" + Cut(s.name) + "'");
  }
  ReadTeam(r, root, &s);
  ReadWorld(r, root, &s);
  ReadLimits(r, root, &s);
  ReadStart(r, root, &s);
  CheckStartGeometry(r, s);
  ReadRates(r, root, &s);
  ReadPeers(r, root, &s);
  ReadAirframe(r, root, &s);
  ReadNetwork(r, root, &s);
  ReadHosts(r, root, &s);
  ReadLaunch(r, root, &s);
  if (Reader::Present(root, "security")) {
    const std::string text = r.String(root["security"], "security");
    if (text == "on" || text == "true")
      s.security = true;
    else if (text == "off" || text == "false")
      s.security = false;
    else
      r.Fail("security", "must be on or off, got '" + Cut(text) + "'");
  }
  // Fast DDS 2.9 has no secure discovery server (2.10 "enabled secure communications on Discovery
  // Server", versions.md): secured clients never discovered each other through it (no drone
  // ready within peers.wait_s), so the pair is refused here.
  if (s.security && s.network.discovery == NetworkConfig::Discovery::kServer)
    r.Fail("network.discovery",
           "server discovery does not work with security: on (Fast DDS 2.9's discovery server "
           "cannot be secured; 2.10 can); set security: off, or network.discovery: peers");
  CheckExternal(r, s);
  s.mission.world = s.world.bounds;
  return s;
}

}  // namespace

std::string MemberName(int member) {
  if (member == kRefereeMember) return "referee";
  if (member == kDiscoveryMember) return "discovery";
  if (IsDiscoveryMember(member)) return "discovery" + std::to_string(DiscoveryIndex(member) + 1);
  return "drone" + std::to_string(member);
}

std::string DiscoveryServerGuidPrefix(int k) {
  char prefix[40];
  std::snprintf(prefix, sizeof prefix, "44.53.%02x.5f.45.50.52.4f.53.49.4d.41", k & 0xff);
  return prefix;
}

const char* ToString(FaultEvent::Action action) {
  switch (action) {
    case FaultEvent::Action::kKill:
      return "kill";
    case FaultEvent::Action::kStop:
      return "stop";
    case FaultEvent::Action::kResume:
      return "resume";
    case FaultEvent::Action::kHangPlanner:
      return "hang_planner";
    case FaultEvent::Action::kReleasePlanner:
      return "release_planner";
    case FaultEvent::Action::kRestart:
      return "restart";
    case FaultEvent::Action::kClockOffset:
      return "clock_offset";
    case FaultEvent::Action::kCut:
      return "cut";
    case FaultEvent::Action::kPartition:
      return "partition";
    case FaultEvent::Action::kLoss:
      return "loss";
  }
  return "?";
}

const HostConfig* HostOf(const Scenario& scenario, int member) {
  for (const HostConfig& h : scenario.hosts) {
    const auto has = [](const std::vector<int>& list, int x) {
      return std::find(list.begin(), list.end(), x) != list.end();
    };
    const bool runs = member == kRefereeMember    ? h.referee
                      : IsDiscoveryMember(member) ? has(h.discovery, DiscoveryIndex(member))
                                                  : has(h.drones, member);
    if (runs) return &h;
  }
  return nullptr;
}

NetworkConfig NetworkFor(const Scenario& scenario, int member) {
  NetworkConfig net = scenario.network;
  const HostConfig* own = HostOf(scenario, member);
  if (own == nullptr) return net;
  net.interface = own->address;
  net.initial_peers.clear();
  for (const HostConfig& h : scenario.hosts) net.initial_peers.push_back(h.address);
  net.discovery_addresses.clear();
  for (int k = 0; k < net.discovery_servers; ++k) {
    if (const HostConfig* server = HostOf(scenario, DiscoveryMember(k)))
      net.discovery_addresses.push_back(server->address);
  }
  return net;
}

std::vector<int> DronesOnHosts(const Scenario& scenario, const std::vector<std::string>& hosts) {
  std::vector<int> out;
  for (const HostConfig& h : scenario.hosts) {
    if (std::find(hosts.begin(), hosts.end(), h.name) != hosts.end())
      out.insert(out.end(), h.drones.begin(), h.drones.end());
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<ScenarioKey>& ScenarioKeyTable() {
  constexpr double kMaxRadiusM = 5.0;
  constexpr double kMaxWaitS = 600.0;
  // Field accessors: captureless lambdas decay to the table's function pointers.
  using F = double& (*)(Scenario&);
  static const std::vector<ScenarioKey> table = {
      {"limits.r_capture_m", "m", 0.0, kMaxRadiusM, true, true, "capture radius r_c",
       F([](Scenario& s) -> double& { return s.mission.r_capture_m; })},
      {"limits.r_safe_m", "m", 0.0, kMaxRadiusM, true, true,
       "safety radius r_s (what safety is judged against)",
       F([](Scenario& s) -> double& { return s.mission.r_safe_m; })},
      {"limits.planning_margin_m", "m", 0.0, kMaxRadiusM, false, true,
       "regions are built with r_s + this (tracking error)",
       F([](Scenario& s) -> double& { return s.mission.planning_margin_m; })},
      {"limits.v_max_mps", "m/s", 0.1, 20.0, false, false, "speed limit v_max",
       F([](Scenario& s) -> double& { return s.mission.v_max_mps; })},
      {"limits.a_max_mps2", "m/s^2", 0.1, 50.0, false, false, "acceleration limit a_max",
       F([](Scenario& s) -> double& { return s.mission.a_max_mps2; })},
      {"limits.sensing_range_m", "m", 0.0, 100.0, true, false,
       "half-width of the sensing box (> r_safe_m + planning_margin_m)",
       F([](Scenario& s) -> double& { return s.mission.sensing_range_m; })},
      {"limits.t_limit_s", "s", 1.0, 3600.0, false, false, "mission time limit",
       F([](Scenario& s) -> double& { return s.mission.t_limit_s; })},
      {"limits.goal_lookahead_m", "m", 0.0, 50.0, false, false,
       "pursuers' goals nearer than this are moved out to it",
       F([](Scenario& s) -> double& { return s.mission.goal_lookahead_m; })},
      {"rates.control_hz", "Hz", 100.0, 2000.0, false, false, "the drone's model and controller",
       F([](Scenario& s) -> double& { return s.mission.control_rate_hz; })},
      {"rates.state_hz", "Hz", 1.0, 2000.0, false, false,
       "AgentState publication (<= control_hz, which it divides)",
       F([](Scenario& s) -> double& { return s.mission.state_rate_hz; })},
      {"rates.replan_hz", "Hz", 1.0, 50.0, false, false,
       "SPRR + strategy + Hybrid-A* + MINCO (divides control_hz)",
       F([](Scenario& s) -> double& { return s.mission.replan_rate_hz; })},
      {"peers.lost_after_s", "s", 0.05, 1.0, false, false,
       "a peer whose newest state is older is lost",
       F([](Scenario& s) -> double& { return s.mission.peer_lost_after_s; })},
      {"peers.rejoin_s", "s", 0.0, kMaxWaitS, false, false,
       "the referee aborts only after the evader was lost this long; drones wait as long for it",
       F([](Scenario& s) -> double& { return s.mission.peer_rejoin_s; })},
      {"peers.wait_s", "s", 0.0, kMaxWaitS, false, false,
       "the referee starts without missing drones after this long",
       F([](Scenario& s) -> double& { return s.mission.peer_wait_s; })},
      {"network.participant_lease_s", "s", 0.1, 60.0, false, false, "participant liveliness lease",
       F([](Scenario& s) -> double& { return s.network.participant_lease_s; })},
      {"network.announcement_period_s", "s", 0.01, 60.0, false, true,
       "participant announcements (< participant_lease_s)",
       F([](Scenario& s) -> double& { return s.network.announcement_period_s; })},
      {"network.liveliness_lease_s", "s", 0.05, 1.0, false, false,
       "state writers' MANUAL_BY_TOPIC lease (DESIGN.md s.7: loss seen within 1 s)",
       F([](Scenario& s) -> double& { return s.network.liveliness_lease_s; })},
      {"launch.shutdown_grace_s", "s", 0.0, kMaxWaitS, false, false,
       "after the end, how long processes get to exit before they are killed",
       F([](Scenario& s) -> double& { return s.launch.shutdown_grace_s; })},
  };
  return table;
}

double DefaultOf(const ScenarioKey& key) {
  Scenario defaults;
  return key.field(defaults);
}

Scenario LoadScenario(const std::string& path) {
  try {
    return ReadScenario(path);
  } catch (const YAML::Exception& e) {
    // A node shape none of the checks above anticipated; still name the file.
    throw ScenarioError(path + ": YAML error: " + Cut(e.what(), kMaxEchoPathChars));
  }
}

MissionConfig MissionAtFidelity(const Scenario& scenario, dynamics::Fidelity fidelity) {
  const MissionConfig& m = scenario.mission;
  MissionConfig c = MissionConfig::ForFidelity(fidelity);
  c.num_pursuers = m.num_pursuers;
  c.method = m.method;
  c.policy = m.policy;
  c.world = m.world;
  c.t_limit_s = m.t_limit_s;
  c.r_capture_m = m.r_capture_m;
  c.r_safe_m = m.r_safe_m;
  c.v_max_mps = m.v_max_mps;
  c.a_max_mps2 = m.a_max_mps2;
  c.sensing_range_m = m.sensing_range_m;
  c.goal_lookahead_m = m.goal_lookahead_m;
  c.plan_past_evader = m.plan_past_evader;
  c.peer_lost_after_s = m.peer_lost_after_s;
  c.peer_wait_s = m.peer_wait_s;
  c.peer_rejoin_s = m.peer_rejoin_s;
  c.local = m.local;
  c.vehicle = m.vehicle;
  if (fidelity == dynamics::Fidelity::kFull) {
    // The scenario's own rates and margin are for the rigid-body model it flies.
    c.planning_margin_m = m.planning_margin_m;
    c.control_rate_hz = m.control_rate_hz;
    c.state_rate_hz = m.state_rate_hz;
    c.replan_rate_hz = m.replan_rate_hz;
  }
  return c;
}

perception::World LoadScenarioMap(const Scenario& scenario) {
  if (scenario.map_pcd.empty()) {
    try {
      return perception::GenerateWorld(scenario.world);
    } catch (const std::exception& e) {
      throw ScenarioError(scenario.source_path +
                          ": world.map: cannot generate the map: " + e.what());
    }
  }
  perception::World world;
  world.bounds = scenario.world.bounds;
  try {
    world.points = perception::LoadPcd(scenario.map_pcd, scenario.world.bounds);
  } catch (const std::exception& e) {
    throw ScenarioError(scenario.source_path + ": world.map.pcd: map file '" + scenario.map_pcd +
                        "': " + e.what());
  }
  return world;
}

StartSampling StartSamplingFor(const Scenario& scenario) {
  const double r_plan_m = scenario.mission.r_plan_m();
  StartSampling sampling;
  sampling.min_clearance_m = std::max(sampling.min_clearance_m, r_plan_m);
  sampling.min_pursuer_gap_m = std::max(sampling.min_pursuer_gap_m, 2.0 * r_plan_m);
  sampling.min_evader_gap_m =
      std::max(sampling.min_evader_gap_m, kStartEvaderGapPerCapture * scenario.mission.r_capture_m);
  return sampling;
}

StartConfig ScenarioStart(const Scenario& scenario, const perception::World& world,
                          const perception::KdTree& tree) {
  const Reader r(scenario.source_path);
  perception::VoxelMap occupancy(world.points, world.bounds, 0.0);
  const perception::FreeSpace free_space(occupancy);
  if (scenario.start_positions.empty()) {
    StartSampling sampling = StartSamplingFor(scenario);
    sampling.free_space = &free_space;
    try {
      return SampleStart(world, tree, scenario.mission.num_pursuers, scenario.start_seed, sampling);
    } catch (const std::exception& e) {
      r.Fail("start.seed", e.what());
    }
  }
  if (static_cast<int>(scenario.start_positions.size()) != scenario.num_drones())
    r.Fail("start.positions",
           "must list exactly team.pursuers + 1 = " + std::to_string(scenario.num_drones()) +
               " points, got " + std::to_string(scenario.start_positions.size()));
  CheckStartGeometry(r, scenario);
  const double r_plan_m = scenario.mission.r_plan_m();
  const Box& q = world.bounds;
  for (std::size_t i = 0; i < scenario.start_positions.size(); ++i) {
    const Eigen::Vector3d& p = scenario.start_positions[i];
    const std::string key = Indexed("start.positions", i);
    const double map_m = tree.NearestDistance(p);
    // Q's walls bound a drone like obstacles do.
    const double wall_m = std::min((p - q.min).minCoeff(), (q.max - p).minCoeff());
    if (map_m < r_plan_m || wall_m < r_plan_m || world.InsideObstacle(p)) {
      std::ostringstream out;
      out << "point (" << p.transpose() << ") m is " << map_m
          << " m from the nearest obstacle point and " << wall_m << " m from a wall of Q"
          << (world.InsideObstacle(p) ? " (inside an obstacle)" : "")
          << ", need at least r_safe_m + planning_margin_m = " << r_plan_m << " m from both";
      r.Fail(key, out.str());
    }
    if (!free_space.InMain(p)) {
      std::ostringstream out;
      out << "point (" << p.transpose()
          << ") m lies in free space that the map's surfaces close off from the rest of Q (the "
             "inside of an obstacle, or a sealed pocket): no drone can reach or leave it";
      r.Fail(key, out.str());
    }
  }
  StartConfig start;
  start.pursuers.assign(scenario.start_positions.begin(),
                        scenario.start_positions.begin() + scenario.mission.num_pursuers);
  start.evader = scenario.start_positions.back();
  return start;
}

}  // namespace sprr::agents
