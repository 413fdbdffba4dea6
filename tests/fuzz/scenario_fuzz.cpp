// libFuzzer target: scenario YAML bytes -> agents::LoadScenario (what every process and the
// launcher read first). A finding is a crash, a hang, an exception other than ScenarioError, an
// error longer than one bounded line, or a scenario accepted with a value outside its range.

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "sprr/agents/config/scenario.h"

namespace {

constexpr std::size_t kMaxMessage = 4096;  // one line: path, key, reason, cut value, key list

std::string ScenarioPath() {
  // One private folder per fuzzing process; relative map or airframe paths resolve into it.
  static const std::string path = [] {
    char dir[] = "/tmp/sprr_fuzz_scenario_XXXXXX";
    if (mkdtemp(dir) == nullptr) std::abort();
    return std::string(dir) + "/scenario.yaml";
  }();
  return path;
}

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sprr::agents;
  const std::string path = ScenarioPath();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const Scenario s = LoadScenario(path);
    const MissionConfig& m = s.mission;
    const bool ok =
        m.num_pursuers >= 1 && m.num_pursuers <= kMaxPursuers && s.world.bounds.Valid() &&
        m.world.min == s.world.bounds.min && m.world.max == s.world.bounds.max &&
        Positive(m.r_safe_m) && Positive(m.r_capture_m) && Positive(m.v_max_mps) &&
        Positive(m.t_limit_s) && m.sensing_range_m > m.r_plan_m() &&
        std::isfinite(m.planning_margin_m) && m.planning_margin_m >= 0.0 &&
        Positive(m.control_rate_hz) && m.state_rate_hz <= m.control_rate_hz &&
        s.name.size() <= 64 && s.network.initial_peers.size() <= 256 &&
        (s.start_positions.empty() || static_cast<int>(s.start_positions.size()) == s.num_drones());
    if (!ok) std::abort();
  } catch (const ScenarioError& e) {
    const std::size_t n = std::strlen(e.what());
    if (n > kMaxMessage || std::strchr(e.what(), '\n') != nullptr) std::abort();
  }
  return 0;
}
