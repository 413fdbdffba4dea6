#pragma once
// The referee's life cycle (DESIGN.md section 7), whatever carries its messages: every state
// period it lets the Referee (referee.h) judge the newest states, publishes the mission status
// on every change and once a second, records the run (referee.csv, events.csv, map_points.csv,
// referee.json) and prints a progress line a second; after the end it keeps the final status up
// until every drone has gone (through peers.rejoin_s more for a drone lost at the end: it may
// be cut off, not dead), bounded. sprr_referee runs it over DDS on the system clock; its
// tests run it over a fake link on a ManualClock.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/csv_log.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/referee.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/agents/core/validate.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"

namespace sprr::agents {

/// What the referee node sends and asks of the network.
class RefereeLink {
 public:
  virtual ~RefereeLink() = default;
  virtual void Publish(const MissionMsg& m) = 0;
  /// Samples the referee's receiver dropped so far.
  virtual RejectCounters Rejected() = 0;
  /// Drones still connected (DDS: matched state writers); the node lingers until this is 0
  /// or every drone has said goodbye.
  virtual int ConnectedDrones() = 0;
};

struct RefereeOptions {
  std::string out_dir;      ///< run folder for the referee's files; empty for none
  std::string network;      ///< where it listens, for the first line (e.g. "domain 7")
  std::FILE* out = stdout;  ///< progress lines; null for none
  /// Polled every period; a true aborts the mission ("interrupted (Ctrl-C)").
  std::function<bool()> stop = StopRequested;
};

class RefereeNode {
 public:
  /// The judging period: the drones' state period.
  static constexpr double kUpdatePeriodS = 0.02;
  static constexpr double kStatusPeriodS = 1.0;
  /// Between the start and its epoch (kStartLeadS): a drone that first hears the referee with
  /// the start status judges its clock on a second one, which must come before the epoch.
  static constexpr double kStartStatusPeriodS = 0.2;
  /// After the end, how long the node keeps its status up for drones still flying.
  static constexpr double kLingerS = 5.0;

  /// world and tree (the mission's map) and every pointer must outlive the node.
  RefereeNode(const MissionConfig& mission, const perception::World& world,
              const perception::KdTree* tree, RefereeLink* link, Clock* clock,
              RefereeOptions options);
  ~RefereeNode();

  /// A validated state sample; thread-safe (DDS listener threads call it).
  void OnState(const StateMsg& m);
  /// Runs the mission to its end and the linger after it; returns the verdict (also written
  /// to out_dir/referee.json).
  RefereeReport Run();

 private:
  struct Logs;
  void Say(const char* fmt, ...) const;
  MissionConfig mission_;
  const perception::World& world_;
  RefereeLink* link_;
  Clock* clock_;
  RefereeOptions options_;
  std::mutex mutex_;
  Referee referee_;  // under mutex_
  std::unique_ptr<Logs> logs_;
};

}  // namespace sprr::agents
