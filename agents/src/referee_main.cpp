// sprr_referee: watches a run of the distributed stack (DESIGN.md section 7). It subscribes to
// every drone's state and region, starts the mission when the drones are ready (or the bounded
// wait is over), detects capture, safety breaches, lost drones and the time limit, publishes
// the mission status (reliable, transient-local), prints a progress line each second and
// records the run into --out. It ends the run on capture, on the time limit or on Ctrl-C.

#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "sprr/agents/app.h"
#include "sprr/agents/cli.h"
#include "sprr/agents/convert.h"
#include "sprr/agents/dds.h"
#include "sprr/agents/referee.h"
#include "sprr/agents/scenario.h"

namespace sprr::agents {
namespace {

constexpr double kUpdatePeriodS = 0.02;  // the drones' state period
constexpr double kStatusPeriodS = 1.0;
/// After the end, how long the referee keeps its status up for drones still flying.
constexpr double kLingerS = 5.0;
constexpr std::size_t kMaxMapPointsLogged = 20000;

struct Options {
  std::string scenario;
  int domain = -1;
  std::string out;
  bool quiet = false;
};

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

void WriteMapPoints(const std::string& path, const perception::PointCloud& points) {
  std::ofstream f(path);
  f << "x,y,z\n";
  const std::size_t stride = std::max<std::size_t>(1, points.size() / kMaxMapPointsLogged);
  for (std::size_t i = 0; i < points.size(); i += stride)
    f << points[i].x() << "," << points[i].y() << "," << points[i].z() << "\n";
}

int Run(const Options& opt) {
  if (!opt.out.empty()) CheckOutputFolder("--out", opt.out);
  const Scenario scenario = LoadScenario(opt.scenario);
  const int domain = DomainFor(scenario, opt.domain);
  const perception::World world = LoadScenarioMap(scenario);
  const perception::KdTree tree(world.points);

  std::mutex mutex;
  Referee referee(scenario, &tree, SystemNowNs());
  DdsOptions options = DdsOptionsFor(scenario, domain, kRefereeParticipantId, "referee");
  options.publish_mission = true;
  options.subscribe_state = true;
  // Regions are checked and counted like every sample on the wire, but their content is not
  // used: the referee builds the evader's region itself (referee.h).
  options.subscribe_region = true;
  DdsHandlers handlers;
  handlers.on_state = [&](const StateMsg& m, std::int64_t) {
    std::lock_guard<std::mutex> lock(mutex);
    referee.OnState(m);
  };
  DdsNode node(options, ValidationLimitsFor(scenario, -1), handlers);

  std::unique_ptr<CsvLog> series, events;
  if (!opt.out.empty()) {
    series =
        std::make_unique<CsvLog>(opt.out + "/referee.csv",
                                 "t_s,capture_distance_m,min_pursuer_separation_m,"
                                 "min_obstacle_clearance_m,evader_volume_m3,rejected_messages");
    events = std::make_unique<CsvLog>(opt.out + "/events.csv", "t_s,kind,drone,detail");
    WriteMapPoints(opt.out + "/map_points.csv", world.points);
  }
  if (!opt.quiet)
    std::printf("referee: domain %d, waiting up to %.0f s for %d drones\n", domain,
                scenario.launch.peer_wait_s, scenario.num_drones());
  std::fflush(stdout);

  std::uint32_t seq = 0;
  std::int64_t last_status_ns = 0, last_progress_ns = 0, ended_ns = 0;
  double last_sample_t = -1e300;
  bool interrupted = false;
  const auto period_ns = static_cast<std::int64_t>(kUpdatePeriodS * 1e9);
  std::int64_t next_ns = SystemNowNs();
  while (true) {
    SleepUntilNs(next_ns);
    next_ns += period_ns;
    const std::int64_t now = SystemNowNs();
    std::lock_guard<std::mutex> lock(mutex);
    if (StopRequested() && !interrupted) {
      interrupted = true;
      referee.Abort(now, "interrupted (Ctrl-C)");
    }
    const bool was_ended = referee.ended();
    const bool changed = referee.Update(now);
    if (referee.ended() && !was_ended) ended_ns = now;
    const std::uint64_t rejected = node.Rejected().total();
    if (changed || now - last_status_ns >= static_cast<std::int64_t>(kStatusPeriodS * 1e9)) {
      MissionMsg status = referee.Status();
      status.seq = ++seq;
      status.stamp_ns = now;
      status.rejected_messages = static_cast<std::uint32_t>(rejected);
      node.Publish(status);
      last_status_ns = now;
    }
    for (const RefereeEvent& e : referee.TakeEvents()) {
      if (events)
        events->Line(std::to_string(e.t_s) + "," + e.kind + "," + std::to_string(e.drone) + "," +
                     CsvField(e.detail));
      if (!opt.quiet && e.kind != "drone_heard")
        std::printf("referee: t = %6.2f s  %s%s%s\n", e.t_s, e.kind.c_str(),
                    e.drone >= 0 ? (" " + std::to_string(e.drone)).c_str() : "",
                    e.detail.empty() ? "" : ("  (" + e.detail + ")").c_str());
    }
    if (referee.has_sample() && referee.sample().t_s > last_sample_t) {
      const RefereeSample& s = referee.sample();
      last_sample_t = s.t_s;
      if (series)
        series->Row({s.t_s, s.capture_distance_m, s.min_pursuer_separation_m,
                     s.min_obstacle_clearance_m, s.evader_volume_m3,
                     static_cast<double>(rejected)});
      if (!opt.quiet && now - last_progress_ns >= static_cast<std::int64_t>(1e9)) {
        std::printf(
            "t = %6.1f s  capture distance %6.2f m  evader region %8.1f m^3  rejected %llu\n",
            s.t_s, s.capture_distance_m, s.evader_volume_m3,
            static_cast<unsigned long long>(rejected));
        last_progress_ns = now;
      }
    }
    std::fflush(stdout);
    if (referee.ended()) {
      // Keep the final status up until every drone has gone, bounded.
      const bool drones_gone = node.MatchedPeers() == 0;
      if (drones_gone || now - ended_ns > static_cast<std::int64_t>(kLingerS * 1e9)) break;
      if (StopRequested() && interrupted && now - ended_ns > static_cast<std::int64_t>(1e9)) break;
    }
  }

  const RefereeResult& r = referee.result();
  const RejectCounters rejected = node.Rejected();
  nlohmann::json by_reason = nlohmann::json::object();
  for (int k = 1; k < kNumRejects; ++k)
    by_reason[ToString(static_cast<Reject>(k))] = rejected.count(static_cast<Reject>(k));
  nlohmann::json j;
  j["phase"] = ToString(r.phase);
  j["captured"] = r.captured;
  j["capture_time_s"] = r.capture_time_s;
  j["captured_by"] = r.captured_by;
  const auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  j["min_pursuer_separation_m"] = finite_or_null(r.min_pursuer_separation_m);
  j["min_obstacle_clearance_m"] = finite_or_null(r.min_obstacle_clearance_m);
  j["final_capture_distance_m"] = finite_or_null(r.final_capture_distance_m);
  j["separation_breaches"] = r.separation_breaches;
  j["clearance_breaches"] = r.clearance_breaches;
  j["lost_drones"] = r.lost_drones;
  j["missing_at_start"] = r.missing_at_start;
  j["reason"] = r.reason;
  j["rejected_messages"] = rejected.total();
  j["rejected_by_reason"] = by_reason;
  j["r_capture_m"] = scenario.r_capture_m;
  j["r_safe_m"] = scenario.r_safe_m;
  j["t_limit_s"] = scenario.t_limit_s;
  j["num_pursuers"] = scenario.num_pursuers;
  j["world"] = {{"min_m", Vec(scenario.world.bounds.min)},
                {"max_m", Vec(scenario.world.bounds.max)}};
  j["epoch_ns"] = referee.Status().epoch_ns;
  if (!opt.out.empty()) {
    std::ofstream f(opt.out + "/referee.json");
    f << j.dump(2) << "\n";
  }
  if (!opt.quiet) std::printf("referee: %s: %s\n", ToString(r.phase), r.reason.c_str());
  return 0;
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  sprr::agents::Options opt;
  CLI::App app{
      "sprr_referee: judges a run of the SPRR capture stack: starts the mission, detects capture "
      "and safety breaches, publishes the mission status, records the run.\nExit codes: 0 the "
      "run was judged (whatever its outcome), 2 bad input, 1 any other error."};
  sprr::agents::AddScenarioOptions(app, &opt.scenario, &opt.domain);
  app.add_option("--out", opt.out, "run folder for referee.csv, events.csv, referee.json");
  app.add_flag("--quiet", opt.quiet, "no progress lines");
  if (const int code = sprr::agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  sprr::agents::InstallStopHandlers();
  return sprr::agents::RunTool("sprr_referee", [&] { return sprr::agents::Run(opt); });
}
