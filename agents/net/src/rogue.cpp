// sprr_rogue's samples (rogue.h). kMalformed publishes in turn: a NaN position, a position
// outside Q, an absurd speed, a stamp from the future, an unknown role, a role that contradicts
// the scenario, an id outside the team, a sample under a live drone's id (stamped now: an
// impostor), and a region with more halfspaces than any region has.

#include "sprr/agents/net/rogue.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>
#include <optional>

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

/// The id whose partition the attack writes in.
int ClaimedId(const Scenario& scenario, const RogueOptions& opt) {
  using Attack = RogueOptions::Attack;
  switch (opt.attack) {
    case Attack::kImpersonate:
      return opt.target;
    case Attack::kFakeEvader:
      return scenario.evader_id();
    case Attack::kMissionAbort:
      return kRefereeMember;
    case Attack::kMalformed:
    case Attack::kFloodInstances:
      break;
  }
  return scenario.mission.num_pursuers > 1 ? 1 : 0;  // a pursuer's id
}

/// A state of drone id hovering at p, as its owner would write it.
StateMsg Hovering(const Scenario& scenario, int id, const Eigen::Vector3d& p, std::uint32_t seq,
                  std::int64_t now_ns) {
  StateMsg m;
  m.id = id;
  m.role = scenario.RoleOf(id);
  m.seq = seq;
  m.stamp_ns = now_ns;
  m.p = p;
  m.health = Health::kFlying;
  return m;
}

/// One sample of kMalformed's cycle; returns whether it was written.
bool PublishMalformed(const Scenario& scenario, const RogueOptions& opt, Kind kind,
                      std::uint32_t seq, std::int64_t now, DdsNode* node) {
  const Eigen::Vector3d centre = scenario.world.bounds.Center();
  StateMsg m = Hovering(scenario, ClaimedId(scenario, opt), centre, seq, now);
  m.role = Role::kPursuer;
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
      return node->Publish(r);
    }
    case Kind::kCount:
      break;
  }
  return node->Publish(m);
}

}  // namespace

int RunRogue(const Scenario& scenario, int domain, const RogueOptions& opt) {
  using Attack = RogueOptions::Attack;
  if (opt.target < 0 || opt.target >= scenario.num_drones()) {
    std::fprintf(stderr, "sprr_rogue: --target %d is not a drone of the scenario\n", opt.target);
    return kExitBadInput;
  }
  DdsOptions options = DdsOptionsFor(scenario, domain, kToolParticipantId, "rogue");
  const int claimed = ClaimedId(scenario, opt);
  options.partition = opt.partition.empty() ? MemberName(claimed) : opt.partition;
  options.pki_dir = opt.pki_dir;
  options.member = opt.member;
  options.publish_state = opt.attack != Attack::kMissionAbort;
  if (opt.attack == Attack::kFloodInstances) options.state_writer_instances = 4 * kMaxDrones;
  options.publish_region = opt.attack == Attack::kMalformed;
  options.publish_mission = opt.attack == Attack::kMissionAbort;
  options.subscribe_mission = opt.attack == Attack::kMissionAbort || opt.after_s > 0.0;
  std::mutex heard_mutex;
  std::optional<MissionMsg> heard;  // the referee's newest status, under heard_mutex
  // (the rogue's own statuses never come back: a node drops its own samples)
  DdsHandlers handlers;
  handlers.on_mission = [&](const MissionMsg& m, std::int64_t) {
    std::lock_guard<std::mutex> lock(heard_mutex);
    // Said at once: Fast DDS 2.9 can abort a participant as its peers leave (README, Large
    // swarms), and the summary printed at the end would then never be written.
    if (!heard) {
      std::printf("rogue: heard a mission status (phase %d, epoch %s)\n", static_cast<int>(m.phase),
                  m.epoch_ns == 0 ? "not yet" : "set");
      std::fflush(stdout);
    }
    heard = m;
  };
  DdsNode node(options, ValidationLimitsFor(scenario.mission, -1), handlers);

  // Where the evader starts: where a fake capture happens and a ghost evader hovers.
  Eigen::Vector3d evader_start = scenario.world.bounds.Center();
  if (opt.attack == Attack::kImpersonate || opt.attack == Attack::kFakeEvader) {
    const perception::World world = LoadScenarioMap(scenario);
    const perception::KdTree tree(world.points);
    evader_start = ScenarioStart(scenario, world, tree).evader;
  }
  SystemClock clock;
  const std::int64_t period_ns = SecondsToNs(1.0 / opt.rate_hz);
  const std::int64_t start = clock.NowNs();
  const std::int64_t end = start + SecondsToNs(opt.duration_s);
  std::uint32_t seq = 0;
  std::map<std::string, int> sent;
  for (std::int64_t now = start; now < end && !StopRequested(); now = clock.NowNs()) {
    if (opt.after_s > 0.0) {
      std::int64_t epoch_ns = 0;
      {
        std::lock_guard<std::mutex> lock(heard_mutex);
        if (heard) epoch_ns = heard->epoch_ns;
      }
      if (epoch_ns == 0 || now - epoch_ns < SecondsToNs(opt.after_s)) {
        clock.SleepUntilNs(now + period_ns);
        continue;
      }
    }
    ++seq;
    switch (opt.attack) {
      case Attack::kMalformed: {
        const auto kind = static_cast<Kind>(seq % static_cast<std::uint32_t>(Kind::kCount));
        if (PublishMalformed(scenario, opt, kind, seq, now, &node)) ++sent[Name(kind)];
        break;
      }
      case Attack::kImpersonate: {
        const Eigen::Vector3d p = evader_start + Eigen::Vector3d(0.2, 0.0, 0.0);
        if (node.Publish(Hovering(scenario, opt.target, p, seq, now)))
          ++sent["states as drone " + std::to_string(opt.target) + " by the evader"];
        break;
      }
      case Attack::kFakeEvader:
        if (node.Publish(Hovering(scenario, scenario.evader_id(), evader_start, seq, now)))
          ++sent["states as the evader"];
        break;
      case Attack::kMissionAbort: {
        MissionMsg m;
        {
          std::lock_guard<std::mutex> lock(heard_mutex);
          if (heard) m = *heard;
        }
        if (m.epoch_ns == 0) break;  // the hijack of a started mission: wait for its epoch
        m.seq += 1000 + seq;         // newer than anything the referee has sent
        m.stamp_ns = now;
        m.phase = MissionPhase::kAborted;
        if (m.epoch_ns != 0) m.t_s = static_cast<double>(now - m.epoch_ns) * 1e-9;
        m.captured_by = -1;
        m.reason = "aborted by sprr_rogue";
        if (node.Publish(m)) ++sent["mission aborted"];
        break;
      }
      case Attack::kFloodInstances: {
        // Ids beyond the team, each a new instance for a keyed reader that holds them all.
        StateMsg m = Hovering(scenario, 0, scenario.world.bounds.Center(), seq, now);
        m.id = 100 + static_cast<int>(seq % (4u * kMaxDrones));
        if (node.Publish(m))
          ++sent["states under ids 100.." + std::to_string(100 + 4 * kMaxDrones - 1)];
        break;
      }
    }
    clock.SleepUntilNs(now + period_ns);
  }
  for (const auto& [what, n] : sent) std::printf("rogue: sent %5d x %s\n", n, what.c_str());
  if (sent.empty())
    std::printf("rogue: sent nothing%s\n",
                opt.attack == Attack::kMissionAbort ? " (it never heard a started mission)" : "");
  std::fflush(stdout);
  return LeaveQuietly(scenario.network, 0);
}

}  // namespace sprr::agents
