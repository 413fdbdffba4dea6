// sprr_rogue's samples (a fault-injection tool): it joins a run's DDS domain and publishes
// malformed samples in turn: a NaN position, a position outside Q, an absurd speed, a stamp
// from the future, an unknown role, a role that contradicts the scenario, an id outside the
// team, a sample under a live drone's id (stamped now: an impostor), and a region with more
// halfspaces than any region has. Every receiver must drop and count each of them and fly on.

#include "sprr/agents/net/rogue.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/net/dds.h"
#include "sprr/agents/net/net_config.h"

namespace sprr::agents {
namespace {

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

}  // namespace

int RunRogue(const Scenario& scenario, int domain, const RogueOptions& opt) {
  if (opt.target < 0 || opt.target >= scenario.num_drones()) {
    std::fprintf(stderr, "sprr_rogue: --target %d is not a drone of the scenario\n", opt.target);
    return kExitBadInput;
  }
  DdsOptions options = DdsOptionsFor(scenario, domain, kToolParticipantId, "rogue");
  options.publish_state = true;
  options.publish_region = true;
  DdsNode node(options, ValidationLimitsFor(scenario.mission, -1));

  const Eigen::Vector3d centre = scenario.world.bounds.Center();
  SystemClock clock;
  const std::int64_t period_ns = SecondsToNs(1.0 / opt.rate_hz);
  const std::int64_t start = clock.NowNs();
  const std::int64_t end = start + SecondsToNs(opt.duration_s);
  std::uint32_t seq = 0;
  int sent[static_cast<int>(Kind::kCount)] = {};
  for (std::int64_t now = start; now < end && !StopRequested(); now = clock.NowNs()) {
    const auto kind = static_cast<Kind>(seq % static_cast<std::uint32_t>(Kind::kCount));
    StateMsg m;
    m.id = scenario.mission.num_pursuers > 1 ? 1 : 0;  // a pursuer's id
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
    clock.SleepUntilNs(now + period_ns);
  }
  for (int k = 0; k < static_cast<int>(Kind::kCount); ++k)
    std::printf("rogue: sent %4d x %s\n", sent[k], Name(static_cast<Kind>(k)));
  return 0;
}

}  // namespace sprr::agents
