#include "sprr/agents/core/csv_log.h"

#include <algorithm>
#include <cstdio>

namespace sprr::agents {

CsvLog::CsvLog(const std::string& path, const std::string& header, double flush_period_s,
               LogFile::Mode mode)
    : file_(path, "log file", mode, flush_period_s) {
  row_ = header;
  row_ += '\n';
  file_.Write(row_);
  file_.Flush();
}

void CsvLog::Row(std::initializer_list<double> values) {
  row_.clear();
  char number[32];
  const char* format = "%.6g";
  for (const double v : values) {
    const int n = std::snprintf(number, sizeof(number), format, v);
    format = ",%.6g";
    row_.append(number, static_cast<std::size_t>(std::clamp(n, 0, int{sizeof(number)} - 1)));
  }
  row_ += '\n';
  file_.Write(row_);
}

void CsvLog::Line(std::string_view line) {
  file_.Write(line);
  file_.Write("\n");
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace sprr::agents
