#pragma once
// What the stack's processes (sprr_agent, sprr_referee, the benchmark's DDS stage) share: how a
// scenario becomes validation limits and DDS options, Ctrl-C handling, wall-clock helpers and a
// CSV writer that loses at most a second of rows when the process is killed.

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "sprr/agents/dds.h"
#include "sprr/agents/scenario.h"
#include "sprr/agents/validate.h"

namespace sprr::agents {

/// DDS participant ids: the referee 0, drone k takes k + 1 (so that processes sharing an
/// address find each other through initial peers), tools above every drone.
inline constexpr int kRefereeParticipantId = 0;
inline int DroneParticipantId(int drone_id) { return drone_id + 1; }
inline constexpr int kToolParticipantId = kMaxDrones + 1;

/// The checks a receiver applies to samples in this scenario (self_id -1 for the referee).
ValidationLimits ValidationLimitsFor(const Scenario& scenario, int self_id);

/// DDS options for a process of this scenario; the publish/subscribe flags are left unset.
DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name);

/// Installs SIGINT/SIGTERM handlers that only set a flag.
void InstallStopHandlers();
/// Whether SIGINT or SIGTERM has arrived.
bool StopRequested();

/// Sleeps until the system clock reaches wall_ns (returns at once if it has).
void SleepUntilNs(std::int64_t wall_ns);
/// CPU time of the whole process (every thread), seconds.
double ProcessCpuSeconds();

/// A CSV file with a header row; rows are flushed at most every flush_period_s, so a killed
/// process loses at most that much. Throws std::runtime_error naming the file if it cannot
/// be created.
class CsvLog {
 public:
  CsvLog(const std::string& path, const std::string& header, double flush_period_s = 1.0);
  ~CsvLog();
  CsvLog(const CsvLog&) = delete;
  CsvLog& operator=(const CsvLog&) = delete;
  /// Writes one row of doubles (printed with %.6g) and strings.
  void Row(const std::vector<double>& values);
  /// Writes a row already formatted (without the newline).
  void Line(const std::string& line);
  void Flush();

 private:
  void MaybeFlush();
  std::FILE* file_ = nullptr;
  std::int64_t flush_period_ns_;
  std::int64_t last_flush_ns_ = 0;
};

/// Quotes a CSV field if it holds a comma, a quote or a newline.
std::string CsvField(const std::string& text);

}  // namespace sprr::agents
