// sprr_agent: one quadrotor of the distributed stack (DESIGN.md sections 3 and 7): the
// scenario's drone --id as agents::Agent over a DDS exchange, flown by the MissionRunner on the
// system clock (core/mission_runner.h), its logs and report in --out.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/mission_runner.h"
#include "sprr/agents/net/dds.h"
#include "sprr/agents/net/net_config.h"

namespace sprr::agents {
namespace {

int Run(int id, const std::string& role, const std::string& scenario_path, int domain_arg,
        const std::string& out, double clock_offset_ms, const std::string& pki,
        int control_priority, int planner_priority, int cpu, double tick_phase,
        int cpu_latency_us) {
  SetClockOffsetNs(SecondsToNs(clock_offset_ms * 1e-3));
  // First, before the middleware starts its threads: they inherit the CPU.
  if (cpu >= 0) {
    std::string error;
    if (!PinToCpu(cpu, &error)) throw InputError("--cpu " + std::to_string(cpu) + ": " + error);
  }
  if (!out.empty()) CheckOutputFolder("--out", out);
  const Scenario scenario = LoadScenario(scenario_path);
  if (id < 0 || id >= scenario.num_drones())
    throw InputError("--id " + std::to_string(id) + ": the scenario has drones 0.." +
                     std::to_string(scenario.num_drones() - 1));
  const char* scenario_role = scenario.RoleOf(id) == Role::kEvader ? "evader" : "pursuer";
  if (role != scenario_role)
    throw InputError("--role " + role + ": drone " + std::to_string(id) + " is the scenario's " +
                     scenario_role);
  const int domain = DomainFor(scenario, domain_arg);
  DdsOptions dds =
      DdsOptionsFor(scenario, domain, DroneParticipantId(id), "drone " + std::to_string(id));
  dds.pki_dir = PkiFor(scenario, pki);
  const std::string& name = dds.name;
  const perception::World world = LoadScenarioMap(scenario);
  const PlanningMap map(world.points, world.bounds);
  const StartConfig start = ScenarioStart(scenario, world, map.tree);
  const Eigen::Vector3d p0 =
      id == scenario.evader_id() ? start.evader : start.pursuers[static_cast<std::size_t>(id)];
  DdsExchange exchange(dds, ValidationLimitsFor(scenario.mission, id));
  AgentConfig agent_config = AgentConfigFor(scenario.mission, id, p0);
  // The control loop keeps its 500 Hz whatever a replan costs (README, "Deadlines").
  agent_config.plan_in_background = true;
  // Declared before the agent, which writes to it until it is destroyed.
  std::unique_ptr<ReplayWriter> replay;
  if (!out.empty()) replay = MakeReplayWriter(out, agent_config, LogFile::Mode::kDrained);
  auto agent = std::make_unique<Agent>(agent_config, &map, &exchange);
  agent->ExpectTeam(start);
  agent->SetReplay(replay.get());
  std::unique_ptr<DroneLogs> logs;
  if (!out.empty()) logs = std::make_unique<DroneLogs>(out, id);
  std::printf("%s (%s): ready at (%.2f, %.2f, %.2f), domain %d\n", name.c_str(), scenario_role,
              p0.x(), p0.y(), p0.z(), domain);
  std::fflush(stdout);
  RunnerOptions options = RunnerOptionsFor(scenario.mission, name);
  options.control_priority = control_priority;
  options.planner_priority = planner_priority;
  options.cpu_latency_us = cpu_latency_us;
  // Given (sprr_launch gives the drones it pins evenly spaced phases), or else spread over the
  // period by id (the golden ratio's fraction: even for any team size).
  options.tick_phase = tick_phase >= 0.0 ? tick_phase : std::fmod(0.6180339887 * id, 1.0);
  // Half the lease: the peers may drop it a little before a full lease (announcements come
  // every announcement_period_s), and a rejoin it did not need costs only a new handshake.
  options.rejoin_network_after_s = 0.5 * scenario.network.participant_lease_s;
  // Ready states keep the state writer's liveliness (MANUAL_BY_TOPIC) asserted while waiting.
  options.wait_publish_period_s =
      std::min({kWaitPublishPeriodS, 0.5 * scenario.network.liveliness_lease_s,
                1.0 / scenario.mission.state_rate_hz});
  SystemClock clock;
  FlightResult flight = MissionRunner(agent.get(), &exchange, &clock, options, logs.get()).Run();
  flight.report.cpu = cpu;
  flight.report.tick_phase = options.tick_phase;
  if (replay) flight.report.log_waits += replay->waits();
  if (!out.empty()) WriteReport(out + "/" + DroneReportFile(id), nlohmann::json(flight.report));
  std::printf("%s: %s; %d replans, CPU %.1f %% of one core, %llu samples rejected\n", name.c_str(),
              flight.report.exit_reason.c_str(), flight.report.replans, flight.report.cpu_percent,
              static_cast<unsigned long long>(flight.report.rejected.total));
  // Everything closed in turn (the logs, the agent and its planner thread, the replay), the
  // last samples sent, the process leaves its participant to the peers' leases.
  logs.reset();
  agent.reset();
  replay.reset();
  exchange.Finish();
  return LeaveQuietly(scenario.network, flight.exit_code);
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  int id = -1, domain = -1, control_priority = agents::kDefaultControlPriority;
  int planner_priority = agents::kDefaultPlannerPriority;
  int cpu = -1;
  double tick_phase = -1.0;
  int cpu_latency_us = agents::kNoCpuLatency;
  double clock_offset_ms = 0.0;
  std::string role, scenario, out, pki;
  CLI::App app{
      "sprr_agent: one quadrotor of the SPRR capture stack. It joins the scenario's DDS domain, "
      "waits for the referee to start the mission, flies its own rigid-body model and exits 0 "
      "when the mission ends.\nExit codes: 0 mission over (or Ctrl-C), 2 bad input, 3 no "
      "referee, 4 refused to fly (its clock is off the referee's), 1 any other error."};
  app.add_option("--id", id, "drone id: 0..N-1 pursuers, N the evader")->required();
  app.add_option("--role", role, "pursuer or evader (must match the scenario's role for --id)")
      ->required()
      ->check(CLI::IsMember({"pursuer", "evader"}));
  agents::AddScenarioOptions(app, &scenario, &domain);
  app.add_option("--out", out, "run folder for this drone's logs (none if absent)");
  app.add_option("--clock-offset-ms", clock_offset_ms,
                 "fault campaigns only: run this process's clock this far off the host's")
      ->check(agents::FiniteRange(-10000.0, 10000.0));
  agents::AddPkiOption(app, &pki);
  app.add_option("--control-priority", control_priority,
                 "SCHED_FIFO priority of the control loop, 1..99, 0 for the normal scheduler "
                 "(default 20; without CAP_SYS_NICE the drone says so and flies normally)")
      ->check(CLI::Range(0, 99));
  app.add_option("--planner-priority", planner_priority,
                 "SCHED_FIFO priority of the planner thread while the control loop is real time, "
                 "below --control-priority; 0 for the normal scheduler (default 1)")
      ->check(CLI::Range(0, 98));
  app.add_option("--cpu", cpu,
                 "run the whole process (control loop, planner, middleware) on this one CPU, "
                 "one of those it may run on; default any (sprr_launch gives each drone one "
                 "while their control loops run real time)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--tick-phase", tick_phase,
                 "where in the control period this drone's ticks fall, a fraction in [0, 1); "
                 "default spread by id (sprr_launch gives the drones it pins phases evenly apart, "
                 "--tick-group N of a core on each)")
      ->check(agents::FiniteRange(0.0, 0.999999));
  app.add_option("--cpu-latency-us", cpu_latency_us,
                 "while flying, hold the kernel's CPU latency QoS (/dev/cpu_dma_latency) at this "
                 "many microseconds: no core takes longer to wake from idle; 0 = idle cores poll "
                 "instead of halting (README \"Deadlines\"). Default: the kernel's own idle "
                 "states; without access the drone says so and flies on")
      ->check(CLI::Range(0, 1000000));
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  agents::InstallStopHandlers();
  agents::InstallPlannerFaultHandlers();
  return agents::RunTool("sprr_agent (drone " + std::to_string(id) + ")", [&] {
    if (control_priority > 0 && planner_priority >= control_priority)
      throw agents::InputError("--planner-priority " + std::to_string(planner_priority) +
                               ": must be below --control-priority " +
                               std::to_string(control_priority) +
                               " (a planner must never delay a control tick)");
    return agents::Run(id, role, scenario, domain, out, clock_offset_ms, pki, control_priority,
                       planner_priority, cpu, tick_phase, cpu_latency_us);
  });
}
