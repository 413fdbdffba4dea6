// A run's records on their way to the disk: a drained file (a drone's real-time control loop
// writes its logs and replay so) keeps every byte in order, reaches its file within a drain
// period, and costs the writing thread no write system call; a direct one (the simulator)
// writes the same bytes.

#include "sprr/agents/core/log_file.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>

#include "sprr/agents/core/csv_log.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

fs::path TestFile(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) /
                       (std::string("log_file_test_") +
                        testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(dir);
  return dir / name;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The write system calls this thread has made (Linux task I/O accounting), if the kernel
/// counts them.
std::optional<long> ThreadWriteCalls() {
  std::ifstream io("/proc/thread-self/io");
  std::string key;
  long value = 0;
  while (io >> key >> value)
    if (key == "syscw:") return value;
  return std::nullopt;
}

TEST(LogFileTest, ADrainedFileKeepsEveryByteInOrderThoughItsRingFilledAndWrappedManyTimes) {
  // GIVEN a drained file with a 4 KiB ring, written 1 MB in chunks of 1-700 bytes as fast as
  // the writer can (far faster than a drain period empties it)
  const fs::path path = TestFile("wrapped.bin");
  std::string expected;
  std::uint64_t waits = 0;
  {
    LogFile file(path.string(), "test file", LogFile::Mode::kDrained, 1.0, 4096);
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> size(1, 700), byte(0, 255);
    while (expected.size() < 1'000'000) {
      std::string chunk(static_cast<std::size_t>(size(rng)), '\0');
      for (char& c : chunk) c = static_cast<char>(byte(rng));
      file.Write(chunk);
      expected += chunk;
    }
    waits = file.waits();
  }
  // THEN the file, once closed, holds exactly what was written; the full ring was emptied by
  // the writer itself (counted), never dropped
  EXPECT_EQ(ReadAll(path), expected);
  EXPECT_GT(waits, 0u);
}

TEST(LogFileTest, ADrainedFileReachesItsFileWithinADrainPeriodWithoutAFlush) {
  // GIVEN a drained file written 100 lines and then left alone (a drone about to be killed)
  const fs::path path = TestFile("unflushed.csv");
  LogFile file(path.string(), "test file", LogFile::Mode::kDrained);
  std::string expected;
  for (int i = 0; i < 100; ++i) expected += "line " + std::to_string(i) + "\n";
  file.Write(expected);
  // THEN the drain thread has put every line into the file soon after (a killed process loses
  // at most a drain period), though nobody flushed or closed it
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (ReadAll(path) != expected && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(ReadAll(path), expected);
  EXPECT_EQ(file.waits(), 0u);
}

TEST(LogFileTest, TheThreadWritingADrainedFileMakesNoWriteSystemCall) {
  if (!ThreadWriteCalls()) GTEST_SKIP() << "no /proc/thread-self/io (task I/O accounting)";
  // GIVEN 2,000 state-log lines (about 100 kB, a drone's 30 s) written drained, and the same
  // written direct with a flush after every line
  const std::string line(49, 'x');
  const auto write_calls = [&](LogFile::Mode mode, const std::string& name) {
    LogFile file(TestFile(name).string(), "test file", mode, 0.0);
    const long before = *ThreadWriteCalls();
    for (int i = 0; i < 2000; ++i) {
      file.Write(line);
      file.Write("\n");
    }
    return *ThreadWriteCalls() - before;
  };
  // THEN the drained writer made none (the drain thread made them), the direct one did
  EXPECT_EQ(write_calls(LogFile::Mode::kDrained, "drained.csv"), 0);
  EXPECT_GE(write_calls(LogFile::Mode::kDirect, "direct.csv"), 2000);
}

TEST(LogFileTest, ADrainedCsvLogWritesTheBytesOfADirectOne) {
  // GIVEN the same header, rows and lines written by a drained and a direct CSV log
  const fs::path drained = TestFile("drained.csv"), direct = TestFile("direct.csv");
  const auto fill = [](CsvLog* log) {
    for (int i = 0; i < 500; ++i) {
      log->Row({i * 0.02, 1.0 / (i + 1), -3.25e-7 * i, 12345.678});
      log->Line("event," + std::to_string(i) + ",\"a, quoted\"");
    }
  };
  {
    CsvLog a(drained.string(), "t_s,a,b,c", 1.0, LogFile::Mode::kDrained);
    CsvLog b(direct.string(), "t_s,a,b,c", 1.0, LogFile::Mode::kDirect);
    fill(&a);
    fill(&b);
  }
  // THEN the two files are the same, byte for byte
  const std::string text = ReadAll(direct);
  EXPECT_EQ(text.substr(0, 10), "t_s,a,b,c\n");
  EXPECT_EQ(ReadAll(drained), text);
}

TEST(LogFileTest, AFileThatCannotBeCreatedIsNamedInTheError) {
  const std::string path = (TestFile("x").parent_path() / "no_such_dir" / "drone_0.csv").string();
  for (const LogFile::Mode mode : {LogFile::Mode::kDirect, LogFile::Mode::kDrained}) {
    try {
      LogFile file(path, "log file", mode);
      ADD_FAILURE() << "no error for " << path;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), path + ": cannot create log file");
    }
  }
}

}  // namespace
}  // namespace sprr::agents
