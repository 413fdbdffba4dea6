#include "sprr/agents/core/log_file.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <vector>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {

/// The process's one drain thread: started with the first drained file, it empties every
/// drained file each kDrainPeriodS, normally scheduled whoever started it, until the process
/// ends.
class LogDrain {
 public:
  static LogDrain& Get() {
    static LogDrain drain;
    return drain;
  }
  void Add(LogFile* file) {
    std::lock_guard<std::mutex> lock(mutex_);
    files_.push_back(file);
    if (!thread_.joinable()) {
      thread_ = std::thread([this] { Run(); });
      pthread_setname_np(thread_.native_handle(), kLogThreadName);
    }
  }
  /// Waits for a drain pass under way: the file is never touched again from here.
  void Remove(LogFile* file) {
    std::lock_guard<std::mutex> lock(mutex_);
    files_.erase(std::remove(files_.begin(), files_.end(), file), files_.end());
  }

 private:
  LogDrain() = default;
  ~LogDrain() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  void Run() {
    const sched_param normal{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
    const auto period = std::chrono::duration<double>(LogFile::kDrainPeriodS);
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
      wake_.wait_for(lock, period);
      for (LogFile* file : files_) {
        std::lock_guard<std::mutex> drain(file->drain_mutex_);
        file->DrainLocked();
      }
    }
  }

  std::mutex mutex_;  // files_ and stop_; held through a drain pass
  std::condition_variable wake_;
  std::vector<LogFile*> files_;
  bool stop_ = false;
  std::thread thread_;
};

LogFile::LogFile(const std::string& path, const char* what, Mode mode, double flush_period_s,
                 std::size_t ring_bytes)
    : mode_(mode), flush_period_ns_(SecondsToNs(flush_period_s)) {
  if (mode_ == Mode::kDrained && ring_bytes == 0)
    throw std::invalid_argument("LogFile: ring_bytes must be > 0");
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw std::runtime_error(path + ": cannot create " + what);
  last_flush_ns_ = SystemNowNs();
  if (mode_ == Mode::kDrained) {
    size_ = ring_bytes;
    ring_.reset(new char[size_]());  // written now, not by the first real-time write
    LogDrain::Get().Add(this);
  }
}

LogFile::~LogFile() {
  if (mode_ == Mode::kDrained) {
    LogDrain::Get().Remove(this);
    std::lock_guard<std::mutex> lock(drain_mutex_);
    DrainLocked();
  }
  std::fclose(file_);
}

void LogFile::Write(std::string_view bytes) {
  if (mode_ == Mode::kDirect) {
    std::fwrite(bytes.data(), 1, bytes.size(), file_);
    const std::int64_t now = SystemNowNs();
    if (now - last_flush_ns_ >= flush_period_ns_) {
      std::fflush(file_);
      last_flush_ns_ = now;
    }
    return;
  }
  bool waited = false;
  while (!bytes.empty()) {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    const std::uint64_t room = size_ - (head - tail_.load(std::memory_order_acquire));
    if (room == 0) {
      // The drain thread has not come (starved, or the disk holds it): write it out here,
      // as a direct file would, rather than wait for it or drop anything.
      if (!waited) ++waits_;
      waited = true;
      std::lock_guard<std::mutex> lock(drain_mutex_);
      DrainLocked();
      continue;
    }
    const std::size_t at = static_cast<std::size_t>(head % size_);
    const std::size_t n = static_cast<std::size_t>(
        std::min<std::uint64_t>({room, bytes.size(), static_cast<std::uint64_t>(size_ - at)}));
    std::memcpy(ring_.get() + at, bytes.data(), n);
    head_.store(head + n, std::memory_order_release);
    bytes.remove_prefix(n);
  }
}

void LogFile::Flush() {
  if (mode_ == Mode::kDirect) {
    std::fflush(file_);
    return;
  }
  std::lock_guard<std::mutex> lock(drain_mutex_);
  DrainLocked();
}

void LogFile::DrainLocked() {
  const std::uint64_t head = head_.load(std::memory_order_acquire);
  std::uint64_t tail = tail_.load(std::memory_order_relaxed);
  if (head == tail) return;
  while (tail < head) {
    const std::size_t at = static_cast<std::size_t>(tail % size_);
    const std::size_t n =
        static_cast<std::size_t>(std::min<std::uint64_t>(head - tail, size_ - at));
    std::fwrite(ring_.get() + at, 1, n, file_);
    tail += n;
  }
  tail_.store(tail, std::memory_order_release);
  std::fflush(file_);
}

}  // namespace sprr::agents
