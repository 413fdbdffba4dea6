// sprr_agent: one quadrotor of the distributed stack (DESIGN.md sections 3 and 7). It loads the
// scenario's map, joins the DDS domain, waits (bounded) for the referee to start the mission,
// then runs agents::Agent at the control rate against the wall clock: its own SUNDIALS model
// at 500 Hz, its state published at 50 Hz, SPRR + strategy + Hybrid-A* + MINCO at 10 Hz. It
// exits 0 when the mission ends (or on Ctrl-C), writing its logs into --out.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "sprr/agents/agent.h"
#include "sprr/agents/app.h"
#include "sprr/agents/cli.h"
#include "sprr/agents/convert.h"
#include "sprr/agents/dds.h"
#include "sprr/agents/scenario.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr double kWaitPublishPeriodS = 0.02;
/// Without any word from the referee for this long (after the peer wait), the drone gives up.
constexpr double kRefereeSilenceS = 5.0;
constexpr int kExitOk = 0;
constexpr int kExitNoReferee = 3;

struct Options {
  int id = -1;
  std::string role;
  std::string scenario;
  int domain = -1;
  std::string out;
};

std::string RoleName(Role r) { return r == Role::kEvader ? "evader" : "pursuer"; }

class DroneLogs {
 public:
  DroneLogs(const std::string& dir, int id)
      : dir_(dir),
        id_(id),
        state_(dir + "/drone_" + std::to_string(id) + ".csv",
               "t_s,id,role,x,y,z,vx,vy,vz,ax,ay,az,qw,qx,qy,qz,health,goal_x,goal_y,goal_z,"
               "region_volume_m3,clearance_m"),
        timing_(dir + "/drone_" + std::to_string(id) + "_timing.csv",
                "t_s,own_region_ms,evader_region_ms,strategy_ms,route_ms,front_end_ms,"
                "back_end_ms,replan_cycle_ms") {}

  void State(const Agent& agent, double t_s) {
    const StateMsg& s = agent.state();
    const Eigen::Vector3d& g = agent.decision().goal.point;
    char line[512];
    std::snprintf(line, sizeof(line),
                  "%.3f,%d,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,%.5f,%.5f,%.5f,%.5f,%s,"
                  "%.3f,%.3f,%.3f,%.3f,%.4f",
                  t_s, s.id, RoleName(s.role).c_str(), s.p.x(), s.p.y(), s.p.z(), s.v.x(), s.v.y(),
                  s.v.z(), s.a.x(), s.a.y(), s.a.z(), s.q.w(), s.q.x(), s.q.y(), s.q.z(),
                  ToString(s.health), g.x(), g.y(), g.z(), agent.region_volume_m3(),
                  agent.clearance_m());
    state_.Line(line);
  }

  void Timing(const ReplanTiming& t) {
    timing_.Row({t.t_s, t.own_region_ms, t.evader_region_ms, t.strategy_ms, t.route_ms,
                 t.front_end_ms, t.back_end_ms, t.replan_cycle_ms});
  }

  void Finish(nlohmann::json stats) {
    state_.Flush();
    timing_.Flush();
    std::ofstream f(dir_ + "/drone_" + std::to_string(id_) + ".json");
    f << stats.dump(2) << "\n";
  }

 private:
  std::string dir_;
  int id_;
  CsvLog state_;
  CsvLog timing_;
};

int Run(const Options& opt) {
  if (!opt.out.empty()) CheckOutputFolder("--out", opt.out);
  const Scenario scenario = LoadScenario(opt.scenario);
  if (opt.id < 0 || opt.id >= scenario.num_drones()) {
    std::fprintf(stderr, "sprr_agent: --id %d: the scenario has drones 0..%d\n", opt.id,
                 scenario.num_drones() - 1);
    return kExitBadInput;
  }
  const Role role = scenario.RoleOf(opt.id);
  if (RoleName(role) != opt.role) {
    std::fprintf(stderr, "sprr_agent: --role %s: drone %d is the scenario's %s\n", opt.role.c_str(),
                 opt.id, RoleName(role).c_str());
    return kExitBadInput;
  }
  const int domain = DomainFor(scenario, opt.domain);
  const std::string name = "drone " + std::to_string(opt.id);

  const perception::World world = LoadScenarioMap(scenario);
  const PlanningMap map(world.points, world.bounds);
  const StartConfig start = ScenarioStart(scenario, world, map.tree);
  const Eigen::Vector3d start_p =
      role == Role::kEvader ? start.evader : start.pursuers[static_cast<std::size_t>(opt.id)];
  const TrialConfig trial = ToTrialConfig(scenario);
  AgentConfig config = AgentConfigFor(trial, opt.id, start_p);
  config.state_every_ticks =
      static_cast<int>(std::lround(scenario.control_rate_hz / scenario.state_rate_hz));
  config.replan_every_ticks =
      static_cast<int>(std::lround(scenario.control_rate_hz / scenario.replan_rate_hz));
  config.replan_phase_ticks = StaggeredReplanPhase(opt.id, config.replan_every_ticks);
  config.peer_lost_after_s = scenario.peer_lost_after_s;

  DdsExchange exchange(DdsOptionsFor(scenario, domain, DroneParticipantId(opt.id), name),
                       ValidationLimitsFor(scenario, opt.id));
  Agent agent(config, &map, &exchange);
  std::unique_ptr<DroneLogs> logs;
  if (!opt.out.empty()) logs = std::make_unique<DroneLogs>(opt.out, opt.id);
  std::printf("%s (%s): ready at (%.2f, %.2f, %.2f), domain %d\n", name.c_str(),
              RoleName(role).c_str(), start_p.x(), start_p.y(), start_p.z(), domain);
  std::fflush(stdout);

  nlohmann::json stats;
  stats["id"] = opt.id;
  stats["role"] = RoleName(role);
  stats["joined_late"] = false;
  nlohmann::json peer_events = nlohmann::json::array();
  std::string exit_reason;
  int exit_code = kExitOk;

  // Wait for the referee's start, bounded.
  const std::int64_t wait_start_ns = SystemNowNs();
  const auto wait_limit_ns = static_cast<std::int64_t>(
      (scenario.launch.peer_wait_s + kRefereeSilenceS + 2 * kStartLeadS) * 1e9);
  std::optional<MissionMsg> mission;
  while (!StopRequested()) {
    const std::int64_t now = SystemNowNs();
    mission = exchange.Mission();
    if (mission && mission->phase != MissionPhase::kWaiting) break;
    if (now - wait_start_ns > wait_limit_ns) break;
    agent.PublishWaiting(now);
    SleepUntilNs(now + static_cast<std::int64_t>(kWaitPublishPeriodS * 1e9));
  }

  double flight_s = 0.0, cpu_s = 0.0;
  if (StopRequested()) {
    exit_reason = "interrupted before the mission started";
  } else if (!mission || mission->phase == MissionPhase::kWaiting) {
    exit_reason = "no mission start from the referee";
    exit_code = kExitNoReferee;
  } else if (Ended(mission->phase)) {
    exit_reason = std::string("the mission had ended (") + ToString(mission->phase) + ")";
  } else {
    const std::int64_t epoch = mission->epoch_ns;
    const auto dt_ns = static_cast<std::int64_t>(std::llround(config.control_dt_s * 1e9));
    std::int64_t tick = 0;
    const std::int64_t now0 = SystemNowNs();
    if (now0 > epoch) {
      tick = (now0 - epoch + dt_ns - 1) / dt_ns;
      agent.Reset(tick);
      stats["joined_late"] = true;
      std::printf("%s: joining the mission in flight at t = %.2f s\n", name.c_str(),
                  static_cast<double>(tick) * config.control_dt_s);
    }
    // Until mission time zero the drone keeps saying it is ready (the validator bounds how far
    // ahead an epoch may lie; the wait limit bounds it again).
    while (!StopRequested() && SystemNowNs() < epoch &&
           SystemNowNs() - wait_start_ns < wait_limit_ns) {
      agent.PublishWaiting(SystemNowNs());
      SleepUntilNs(
          std::min(epoch, SystemNowNs() + static_cast<std::int64_t>(kWaitPublishPeriodS * 1e9)));
    }
    const double cpu0 = ProcessCpuSeconds();
    const std::int64_t wall0 = SystemNowNs();
    std::size_t timing_logged = 0;
    const double t_end_s = scenario.t_limit_s + 2 * kRefereeSilenceS;
    while (true) {
      if (StopRequested()) {
        exit_reason = "interrupted";
        break;
      }
      SleepUntilNs(epoch + tick * dt_ns);
      // A process frozen (SIGSTOP) or starved for longer than the lost limit does not replay
      // the ticks it missed: its peers have dropped it meanwhile. It resumes at the current
      // tick, hovering where it was, and says so.
      const std::int64_t behind_ns = SystemNowNs() - (epoch + tick * dt_ns);
      if (behind_ns > static_cast<std::int64_t>(scenario.peer_lost_after_s * 1e9)) {
        const std::int64_t now_tick = (SystemNowNs() - epoch) / dt_ns;
        std::printf("%s: t = %.2f s: resumed %.2f s behind the mission clock; hovering\n",
                    name.c_str(), static_cast<double>(now_tick) * config.control_dt_s,
                    static_cast<double>(behind_ns) / 1e9);
        peer_events.push_back({{"kind", "resumed"},
                               {"id", opt.id},
                               {"t_s", static_cast<double>(now_tick) * config.control_dt_s},
                               {"wall_ns", SystemNowNs()},
                               {"age_s", static_cast<double>(behind_ns) / 1e9}});
        agent.ResetAt(now_tick, agent.position());
        tick = now_tick;
      }
      agent.Tick(tick, epoch);
      const double t_s = static_cast<double>(tick) * config.control_dt_s;
      if (agent.published_state()) {
        if (logs) logs->State(agent, t_s);
        for (const PeerEvent& e : agent.TakeEvents()) {
          const std::int64_t wall_ns = SystemNowNs();
          peer_events.push_back({{"kind", ToString(e.kind)},
                                 {"id", e.id},
                                 {"t_s", e.t_s},
                                 {"wall_ns", wall_ns},
                                 {"age_s", e.age_s}});
          if (e.kind != PeerEvent::Kind::kJoined)
            std::printf("%s: t = %.2f s: %s %d (newest sample %.2f s old)\n", name.c_str(), e.t_s,
                        ToString(e.kind), e.id, e.age_s);
        }
        mission = exchange.Mission();
        if (mission && Ended(mission->phase)) {
          exit_reason = std::string("mission ") + ToString(mission->phase);
          break;
        }
        const double silent_s = static_cast<double>(SystemNowNs() - mission->stamp_ns) / 1e9;
        if (silent_s > kRefereeSilenceS || t_s > t_end_s) {
          exit_reason = "lost the referee";
          exit_code = kExitNoReferee;
          break;
        }
      }
      if (logs) {
        for (; timing_logged < agent.timing().size(); ++timing_logged)
          logs->Timing(agent.timing()[timing_logged]);
      }
      ++tick;
    }
    flight_s = static_cast<double>(SystemNowNs() - wall0) / 1e9;
    cpu_s = ProcessCpuSeconds() - cpu0;
  }

  // Say goodbye so the referee stops waiting for this drone.
  StateMsg last = agent.state();
  last.seq++;
  last.stamp_ns = std::max(last.stamp_ns + 1, std::min(last.stamp_ns + kNsPerS, SystemNowNs()));
  last.health = Health::kDone;
  exchange.Publish(last);

  const AgentStats& st = agent.stats();
  const RejectCounters rejected = exchange.Rejected();
  nlohmann::json by_reason = nlohmann::json::object();
  for (int r = 1; r < kNumRejects; ++r)
    by_reason[ToString(static_cast<Reject>(r))] = rejected.count(static_cast<Reject>(r));
  stats["exit_reason"] = exit_reason;
  stats["flight_s"] = flight_s;
  stats["cpu_s"] = cpu_s;
  stats["cpu_percent"] = flight_s > 0.0 ? 100.0 * cpu_s / flight_s : 0.0;
  stats["replans"] = st.replans;
  stats["unusable_regions"] = st.unusable_regions;
  stats["failed_plans"] = st.failed_plans;
  stats["braking_plans"] = st.braking_plans;
  stats["vehicle_faults"] = st.vehicle_faults;
  stats["min_obstacle_clearance_m"] = st.min_obstacle_clearance_m;
  stats["rejected_messages"] = rejected.total();
  stats["rejected_by_reason"] = by_reason;
  stats["peer_events"] = peer_events;
  if (logs) logs->Finish(stats);
  std::printf("%s: %s; %d replans, CPU %.1f %% of one core, %llu samples rejected\n", name.c_str(),
              exit_reason.c_str(), st.replans, stats["cpu_percent"].get<double>(),
              static_cast<unsigned long long>(rejected.total()));
  return exit_code;
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  sprr::agents::Options opt;
  CLI::App app{
      "sprr_agent: one quadrotor of the SPRR capture stack. It joins the scenario's DDS domain, "
      "waits for the referee to start the mission, flies its own rigid-body model and exits 0 "
      "when the mission ends.\nExit codes: 0 mission over (or Ctrl-C), 2 bad input, 3 no "
      "referee, 1 any other error."};
  app.add_option("--id", opt.id, "drone id: 0..N-1 pursuers, N the evader")->required();
  app.add_option("--role", opt.role, "pursuer or evader (must match the scenario's role for --id)")
      ->required()
      ->check(CLI::IsMember({"pursuer", "evader"}));
  sprr::agents::AddScenarioOptions(app, &opt.scenario, &opt.domain);
  app.add_option("--out", opt.out, "run folder for this drone's logs (none if absent)");
  if (const int code = sprr::agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  sprr::agents::InstallStopHandlers();
  return sprr::agents::RunTool("sprr_agent (drone " + std::to_string(opt.id) + ")",
                               [&] { return sprr::agents::Run(opt); });
}
