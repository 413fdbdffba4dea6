#include "sprr/agents/app.h"

#include <time.h>

#include <cerrno>
#include <csignal>
#include <stdexcept>

#include "sprr/agents/convert.h"

namespace sprr::agents {
namespace {

volatile std::sig_atomic_t g_stop = 0;

extern "C" void OnStopSignal(int) { g_stop = 1; }

}  // namespace

ValidationLimits ValidationLimitsFor(const Scenario& scenario, int self_id) {
  ValidationLimits limits;
  limits.world = scenario.world.bounds;
  // Plausible, not the limits: a drone tracking at v_max may overshoot them a little; a
  // rogue or corrupt sample is far beyond.
  limits.max_speed_mps = 3.0 * scenario.v_max_mps;
  limits.max_accel_mps2 = 10.0 * scenario.a_max_mps2;
  limits.self_id = self_id;
  limits.roles.clear();
  for (int id = 0; id < scenario.num_drones(); ++id) limits.roles.push_back(scenario.RoleOf(id));
  return limits;
}

DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name) {
  DdsOptions o;
  o.network = scenario.network;
  o.domain_id = domain_id;
  o.participant_id = participant_id;
  o.name = name;
  return o;
}

void InstallStopHandlers() {
  struct sigaction sa = {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool StopRequested() { return g_stop != 0; }

void SleepUntilNs(std::int64_t wall_ns) {
  constexpr std::int64_t kNsPerS = 1'000'000'000;
  timespec ts;
  ts.tv_sec = static_cast<time_t>(wall_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(wall_ns % kNsPerS);
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (g_stop) return;
  }
}

double ProcessCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

CsvLog::CsvLog(const std::string& path, const std::string& header, double flush_period_s)
    : flush_period_ns_(static_cast<std::int64_t>(flush_period_s * 1e9)) {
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

void CsvLog::Line(const std::string& line) {
  std::fprintf(file_, "%s\n", line.c_str());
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
