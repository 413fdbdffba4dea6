#pragma once
// A CSV run file that loses at most a second of rows when its process is killed: the logs the
// drones and the referee write into a run folder.

#include <initializer_list>
#include <string>
#include <string_view>

#include "sprr/agents/core/log_file.h"

namespace sprr::agents {

/// A CSV file with a header row; rows are flushed at most every flush_period_s (drained: every
/// LogFile::kDrainPeriodS, by the drain thread), so a killed process loses at most that much.
/// Throws std::runtime_error naming the file if it cannot be created.
class CsvLog {
 public:
  CsvLog(const std::string& path, const std::string& header, double flush_period_s = 1.0,
         LogFile::Mode mode = LogFile::Mode::kDirect);
  /// Writes one row of doubles (printed with %.6g); a braced list, no allocation.
  void Row(std::initializer_list<double> values);
  /// Writes a row already formatted (without the newline); no allocation.
  void Line(std::string_view line);
  void Flush() { file_.Flush(); }
  /// Drained: how many writes found the ring full and wrote to the file themselves.
  std::uint64_t waits() const { return file_.waits(); }

 private:
  LogFile file_;
  std::string row_;  // Row's text, its capacity kept
};

/// Quotes a CSV field if it holds a comma, a quote or a newline.
std::string CsvField(const std::string& text);

}  // namespace sprr::agents
