#pragma once
// Runs one of the stack's binaries to completion for a test, its output to a log file.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

namespace sprr::test {

/// The folder of the running test binary, where the tools it starts are built too.
inline std::filesystem::path BinDir() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path();
}

/// A waitpid status as an exit code: the process's own, or 128 + the signal that ended it.
inline int ExitCode(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Starts the command (args[0] a path) with stdout and stderr into log; returns its pid (-1 if
/// it could not fork). The caller ends and reaps it.
inline pid_t StartProcess(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::FILE* f = std::fopen(log.c_str(), "w");
    if (f != nullptr) {
      dup2(fileno(f), STDOUT_FILENO);
      dup2(fileno(f), STDERR_FILENO);
    }
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// Reaps pid: its exit code, 128 + signal if it was killed by one, -2 if it ran longer than
/// timeout (it is then SIGKILLed: the test never waits for ever).
inline int WaitProcess(pid_t pid, std::chrono::seconds timeout) {
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return ExitCode(status);
}

/// Exit code of the command as WaitProcess gives it (-1 if it could not start).
inline int RunProcess(const std::vector<std::string>& args, const std::filesystem::path& log,
                      std::chrono::seconds timeout) {
  const pid_t pid = StartProcess(args, log);
  if (pid < 0) return -1;
  return WaitProcess(pid, timeout);
}

}  // namespace sprr::test
