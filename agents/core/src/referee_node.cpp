#include "sprr/agents/core/referee_node.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <fstream>

namespace sprr::agents {
namespace {

std::optional<double> Finite(double v) {
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

}  // namespace

struct RefereeNode::Logs {
  explicit Logs(const std::string& dir)
      : series(dir + "/" + kRefereeSeriesFile, kRefereeSeriesHeader),
        events(dir + "/" + kRefereeEventsFile, "t_s,kind,drone,detail") {}
  CsvLog series;
  CsvLog events;
};

RefereeNode::RefereeNode(const MissionConfig& mission, const perception::World& world,
                         const perception::KdTree* tree, RefereeLink* link, Clock* clock,
                         RefereeOptions options)
    : mission_(mission),
      world_(world),
      link_(link),
      clock_(clock),
      options_(std::move(options)),
      referee_(mission, tree, clock->NowNs()) {
  if (!options_.out_dir.empty()) {
    logs_ = std::make_unique<Logs>(options_.out_dir);
    WriteMapPoints(options_.out_dir + "/" + kMapPointsFile, world_.points);
  }
}

RefereeNode::~RefereeNode() = default;

void RefereeNode::OnState(const StateMsg& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  referee_.OnState(m);
}

void RefereeNode::Say(const char* fmt, ...) const {
  if (options_.out == nullptr) return;
  va_list args;
  va_start(args, fmt);
  std::vfprintf(options_.out, fmt, args);
  va_end(args);
  std::fflush(options_.out);
}

RefereeReport RefereeNode::Run() {
  Say("referee: %s%swaiting up to %.0f s for %d drones\n", options_.network.c_str(),
      options_.network.empty() ? "" : ", ", mission_.peer_wait_s, mission_.num_drones());
  std::uint32_t seq = 0;
  std::int64_t last_status_ns = 0, last_progress_ns = 0, ended_ns = 0;
  double last_sample_t = -1e300;
  bool interrupted = false;
  std::vector<int> out_of_reach;  // drones lost when the mission ended and not heard since
  bool lost_at_end = false;
  const std::int64_t period_ns = SecondsToNs(kUpdatePeriodS);
  std::int64_t next_ns = clock_->NowNs();
  while (true) {
    clock_->SleepUntilNs(next_ns);
    next_ns += period_ns;
    const std::int64_t now = clock_->NowNs();
    const bool stop = options_.stop && options_.stop();
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop && !interrupted) {
      interrupted = true;
      referee_.Abort(now, "interrupted (Ctrl-C)");
    }
    const bool was_ended = referee_.ended();
    const bool changed = referee_.Update(now);
    if (referee_.ended() && !was_ended) {
      ended_ns = now;
      out_of_reach = referee_.LostDrones();
      lost_at_end = !out_of_reach.empty();
    }
    const std::uint64_t rejected = link_->Rejected().total();
    const bool starting =
        referee_.Status().phase == MissionPhase::kRunning && now < referee_.Status().epoch_ns;
    if (changed ||
        now - last_status_ns >= SecondsToNs(starting ? kStartStatusPeriodS : kStatusPeriodS)) {
      MissionMsg status = referee_.Status();
      status.seq = ++seq;
      status.stamp_ns = now;
      status.rejected_messages = static_cast<std::uint32_t>(rejected);
      link_->Publish(status);
      last_status_ns = now;
    }
    for (const RefereeEvent& e : referee_.TakeEvents()) {
      if (logs_)
        logs_->events.Line(std::to_string(e.t_s) + "," + e.kind + "," + std::to_string(e.drone) +
                           "," + CsvField(e.detail));
      if (e.kind != "drone_heard")
        Say("referee: t = %6.2f s  %s%s%s\n", e.t_s, e.kind.c_str(),
            e.drone >= 0 ? (" " + std::to_string(e.drone)).c_str() : "",
            e.detail.empty() ? "" : ("  (" + e.detail + ")").c_str());
    }
    if (referee_.has_sample() && referee_.sample().t_s > last_sample_t) {
      const RefereeSample& s = referee_.sample();
      last_sample_t = s.t_s;
      if (logs_)
        logs_->series.Row({s.t_s, s.capture_distance_m, s.min_pursuer_separation_m,
                           s.min_obstacle_clearance_m, s.evader_volume_m3,
                           static_cast<double>(rejected)});
      if (now - last_progress_ns >= kNsPerS) {
        Say("t = %6.1f s  capture distance %6.2f m  evader region %8.1f m^3  rejected %llu\n",
            s.t_s, s.capture_distance_m, s.evader_volume_m3,
            static_cast<unsigned long long>(rejected));
        last_progress_ns = now;
      }
    }
    if (referee_.ended()) {
      // Keep the final status up until every drone has gone, bounded. A drone lost when the
      // mission ended may be cut off rather than dead: the status stays up for it through the
      // rejoin grace, until it is heard again (it then hears the end and goes).
      out_of_reach.erase(
          std::remove_if(out_of_reach.begin(), out_of_reach.end(),
                         [&](int id) { return referee_.NewestStampNs(id) > ended_ns; }),
          out_of_reach.end());
      const double linger_s = kLingerS + (lost_at_end ? mission_.peer_rejoin_s : 0.0);
      // A drone leaves its participant to the peers' leases (LeaveQuietly, net/dds.h): its
      // goodbye says it has gone long before its writer is unmatched.
      const bool drones_gone =
          (link_->ConnectedDrones() == 0 || referee_.EveryDroneLeft()) && out_of_reach.empty();
      if (drones_gone || now - ended_ns > SecondsToNs(linger_s)) break;
      if (stop && interrupted && now - ended_ns > kNsPerS) break;
    }
  }

  std::lock_guard<std::mutex> lock(mutex_);
  const RefereeResult& r = referee_.result();
  RefereeReport report;
  report.phase = ToString(r.phase);
  report.captured = r.captured;
  report.capture_time_s = r.capture_time_s;
  report.captured_by = r.captured_by;
  report.min_pursuer_separation_m = Finite(r.min_pursuer_separation_m);
  report.min_obstacle_clearance_m = Finite(r.min_obstacle_clearance_m);
  report.final_capture_distance_m = Finite(r.final_capture_distance_m);
  report.separation_breaches = r.separation_breaches;
  report.clearance_breaches = r.clearance_breaches;
  report.lost_drones = r.lost_drones;
  report.missing_at_start = r.missing_at_start;
  report.reason = r.reason;
  report.rejected = RejectReport::Of(link_->Rejected());
  SetMission(mission_, &report);
  report.epoch_ns = referee_.Status().epoch_ns;
  if (logs_) {
    logs_->series.Flush();
    logs_->events.Flush();
    WriteReport(options_.out_dir + "/" + kRefereeReportFile, nlohmann::json(report));
  }
  Say("referee: %s: %s\n", report.phase.c_str(), report.reason.c_str());
  return report;
}

}  // namespace sprr::agents
