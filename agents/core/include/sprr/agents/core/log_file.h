#pragma once
// A log file's bytes on their way to the disk, for the writers of a run's records (CsvLog,
// ReplayWriter).
//
// Direct: written into the file as they come and flushed every flush period (the simulator,
// the referee: one thread that may wait). Drained: copied into a ring that one background
// thread of the process ("sprr_logs") empties into the file and flushes every kDrainPeriodS.
// The writing thread then makes no system call and never waits for the disk: a drone's 500 Hz
// real-time control loop writes its state log and its replay this way, and a disk that stalls
// for a second (an SD card, a journal commit) costs it nothing. A ring that fills (its drain
// held off for many seconds) makes the writer empty it into the file itself, as a direct file
// would, counted in waits(): nothing written is lost. Closing drains what is left; a killed
// process loses at most a drain period.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

namespace sprr::agents {

class LogFile {
 public:
  enum class Mode { kDirect, kDrained };
  /// How often the drain thread empties every drained file into its file and flushes it.
  static constexpr double kDrainPeriodS = 0.5;
  /// A drained file's ring: at a drone's ~10 kB/s of records, half a minute without a drain.
  static constexpr std::size_t kDefaultRingBytes = 256 * 1024;

  /// Creates path ("w": truncated); throws std::runtime_error naming it and `what` ("log
  /// file", "replay file") if it cannot. One thread writes (Write, Flush); any thread may
  /// destroy the object once that thread is done.
  LogFile(const std::string& path, const char* what, Mode mode, double flush_period_s = 1.0,
          std::size_t ring_bytes = kDefaultRingBytes);
  ~LogFile();
  LogFile(const LogFile&) = delete;
  LogFile& operator=(const LogFile&) = delete;

  void Write(std::string_view bytes);
  /// Everything written so far is in the file now (drained: emptied by the calling thread).
  void Flush();
  /// Drained: how many writes found the ring full and emptied it themselves.
  std::uint64_t waits() const { return waits_; }

 private:
  friend class LogDrain;
  /// Empties the ring into the file and flushes it: the drain thread or Flush, under
  /// drain_mutex_.
  void DrainLocked();

  std::FILE* file_ = nullptr;
  Mode mode_;
  std::int64_t flush_period_ns_;
  std::int64_t last_flush_ns_ = 0;
  // The ring (drained): bytes [tail_, head_) of the stream are waiting, at index % size_.
  std::unique_ptr<char[]> ring_;
  std::size_t size_ = 0;
  std::atomic<std::uint64_t> head_{0};  // written by the writer only
  std::atomic<std::uint64_t> tail_{0};  // written by the drainer only
  std::mutex drain_mutex_;
  std::uint64_t waits_ = 0;
};

}  // namespace sprr::agents
