// sprr_rogue: a fault-injection tool. It joins a run's DDS domain and publishes malformed
// samples in turn: a NaN position, a position outside Q, an absurd speed, a stamp from the
// future, an unknown role, a role that contradicts the scenario, an id outside the team, a
// sample under a live drone's id (stamped now: an impostor), and a region with more halfspaces
// than any region has. Every receiver must
// drop and count each of them and fly on.

#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <string>

#include "sprr/agents/app.h"
#include "sprr/agents/cli.h"
#include "sprr/agents/convert.h"
#include "sprr/agents/dds.h"
#include "sprr/agents/scenario.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

struct Options {
  std::string scenario;
  int domain = -1;
  double duration_s = 10.0;
  double rate_hz = 20.0;
  int target = 0;
};

enum class Kind : int {
  kNan,
  kOutside,
  kSpeed,
  kFuture,
  kUnknownRole,
  kRoleMismatch,
  kBadId,
  kSpoofed,
  kOversizedRegion,
  kCount
};

const char* Name(Kind k) {
  switch (k) {
    case Kind::kNan:
      return "nan position";
    case Kind::kOutside:
      return "outside Q";
    case Kind::kSpeed:
      return "speed 50 m/s";
    case Kind::kFuture:
      return "stamp 10 s ahead";
    case Kind::kUnknownRole:
      return "role 7";
    case Kind::kRoleMismatch:
      return "pursuer id as evader";
    case Kind::kBadId:
      return "id 99";
    case Kind::kSpoofed:
      return "a real drone's id";
    case Kind::kOversizedRegion:
      return "region of 1000 halfspaces";
    case Kind::kCount:
      break;
  }
  return "?";
}

int Run(const Options& opt) {
  const Scenario scenario = LoadScenario(opt.scenario);
  const int domain = DomainFor(scenario, opt.domain);
  if (opt.target < 0 || opt.target >= scenario.num_drones()) {
    std::fprintf(stderr, "sprr_rogue: --target %d is not a drone of the scenario\n", opt.target);
    return kExitBadInput;
  }
  DdsOptions options = DdsOptionsFor(scenario, domain, kToolParticipantId, "rogue");
  options.publish_state = true;
  options.publish_region = true;
  DdsNode node(options, ValidationLimitsFor(scenario, -1));

  const Eigen::Vector3d centre = scenario.world.bounds.Center();
  const auto period_ns = static_cast<std::int64_t>(1e9 / opt.rate_hz);
  const std::int64_t start = SystemNowNs();
  const auto end = start + static_cast<std::int64_t>(opt.duration_s * 1e9);
  std::uint32_t seq = 0;
  int sent[static_cast<int>(Kind::kCount)] = {};
  for (std::int64_t now = start; now < end && !StopRequested(); now = SystemNowNs()) {
    const auto kind = static_cast<Kind>(seq % static_cast<std::uint32_t>(Kind::kCount));
    StateMsg m;
    m.id = scenario.num_pursuers > 1 ? 1 : 0;  // a pursuer's id
    m.role = Role::kPursuer;
    m.seq = ++seq;
    m.stamp_ns = now;
    m.p = centre;
    m.health = Health::kFlying;
    bool ok = true;
    switch (kind) {
      case Kind::kNan:
        m.p.x() = std::numeric_limits<double>::quiet_NaN();
        break;
      case Kind::kOutside:
        m.p = scenario.world.bounds.max + Eigen::Vector3d::Constant(10.0);
        break;
      case Kind::kSpeed:
        m.v = Eigen::Vector3d(50.0, 0.0, 0.0);
        break;
      case Kind::kFuture:
        m.stamp_ns = now + 10 * kNsPerS;
        break;
      case Kind::kUnknownRole:
        m.role = static_cast<Role>(7);
        break;
      case Kind::kRoleMismatch:
        m.role = Role::kEvader;
        break;
      case Kind::kBadId:
        m.id = 99;
        break;
      case Kind::kSpoofed:
        m.id = opt.target;
        m.role = scenario.RoleOf(opt.target);
        break;
      case Kind::kOversizedRegion: {
        RegionMsg r;
        r.id = m.id;
        r.seq = m.seq;
        r.stamp_ns = now;
        r.status = planner::SprrStatus::kOk;
        r.halfspaces.resize(1000);
        r.goal = centre;
        ok = node.Publish(r);
        break;
      }
      case Kind::kCount:
        break;
    }
    if (kind != Kind::kOversizedRegion) ok = node.Publish(m);
    if (ok) ++sent[static_cast<int>(kind)];
    SleepUntilNs(now + period_ns);
  }
  for (int k = 0; k < static_cast<int>(Kind::kCount); ++k)
    std::printf("rogue: sent %4d x %s\n", sent[k], Name(static_cast<Kind>(k)));
  return 0;
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  sprr::agents::Options opt;
  CLI::App app{
      "sprr_rogue: publishes malformed samples into a run's DDS domain, in turn, to check that "
      "every process drops and counts them and flies on. For fault-injection tests only.\nExit "
      "codes: 0 done, 2 bad input, 1 any other error."};
  sprr::agents::AddScenarioOptions(app, &opt.scenario, &opt.domain, "the run's scenario YAML file");
  app.add_option("--duration", opt.duration_s, "seconds to keep publishing")
      ->check(sprr::agents::FiniteRange(0.1, 3600.0));
  app.add_option("--rate", opt.rate_hz, "samples per second")
      ->check(sprr::agents::FiniteRange(0.1, 1000.0));
  app.add_option("--target", opt.target, "the drone whose id the spoofed samples claim");
  if (const int code = sprr::agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  sprr::agents::InstallStopHandlers();
  return sprr::agents::RunTool("sprr_rogue", [&] { return sprr::agents::Run(opt); });
}
