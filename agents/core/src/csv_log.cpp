#include "sprr/agents/core/csv_log.h"

#include <stdexcept>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {

CsvLog::CsvLog(const std::string& path, const std::string& header, double flush_period_s)
    : flush_period_ns_(SecondsToNs(flush_period_s)) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) throw std::runtime_error(path + ": cannot create log file");
  std::fprintf(file_, "%s\n", header.c_str());
  std::fflush(file_);
  last_flush_ns_ = SystemNowNs();
}

CsvLog::~CsvLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void CsvLog::MaybeFlush() {
  const std::int64_t now = SystemNowNs();
  if (now - last_flush_ns_ >= flush_period_ns_) {
    std::fflush(file_);
    last_flush_ns_ = now;
  }
}

void CsvLog::Row(const std::vector<double>& values) {
  for (std::size_t i = 0; i < values.size(); ++i)
    std::fprintf(file_, i == 0 ? "%.6g" : ",%.6g", values[i]);
  std::fputc('\n', file_);
  MaybeFlush();
}

void CsvLog::Line(std::string_view line) {
  std::fwrite(line.data(), 1, line.size(), file_);
  std::fputc('\n', file_);
  MaybeFlush();
}

void CsvLog::Flush() { std::fflush(file_); }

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
