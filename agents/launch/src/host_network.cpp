#include "sprr/agents/launch/host_network.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace sprr::agents {
namespace {

constexpr const char* kSwitchSuffix = ".switch";
constexpr const char* kBridge = "br0";
constexpr const char* kHostLink = "eth0";
constexpr const char* kPrefixLength = "/24";
constexpr int kLossModulus = 10000;  ///< loss percent in hundredths

std::string Join(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

std::string Trimmed(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

/// The launcher pid in a namespace name made by a HostNetwork ("sprr<pid>-<host>" or
/// "sprr<pid>.switch"), or -1 for any other name.
long PidInName(const std::string& name) {
  if (name.rfind("sprr", 0) != 0) return -1;
  std::size_t i = 4;
  while (i < name.size() && name[i] >= '0' && name[i] <= '9') ++i;
  if (i == 4 || i >= name.size() || (name[i] != '-' && name[i] != '.')) return -1;
  return std::strtol(name.substr(4, i - 4).c_str(), nullptr, 10);
}

}  // namespace

int SystemCommands::Run(const std::vector<std::string>& argv, std::string* output) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return -1;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return -1;
  }
  if (pid == 0) {
    dup2(fds[1], STDOUT_FILENO);
    dup2(fds[1], STDERR_FILENO);
    execvp(args[0], args.data());
    const std::string message = std::string(args[0]) + ": " + std::strerror(errno) + "\n";
    const ssize_t ignored = write(STDERR_FILENO, message.data(), message.size());
    static_cast<void>(ignored);
    _exit(127);
  }
  close(fds[1]);
  std::string text;
  char buffer[4096];
  ssize_t n = 0;
  while ((n = read(fds[0], buffer, sizeof(buffer))) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) text.append(buffer, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (output != nullptr) *output = std::move(text);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

HostNetwork::HostNetwork(const Scenario& scenario, CommandRunner* commands, std::string tag)
    : scenario_(scenario), commands_(commands), tag_(std::move(tag)) {}

HostNetwork::~HostNetwork() { Down(); }

std::string HostNetwork::NamespaceOf(const std::string& host) const { return tag_ + "-" + host; }
std::string HostNetwork::SwitchNamespace() const { return tag_ + kSwitchSuffix; }

int HostNetwork::PortOf(const std::string& host) const {
  for (std::size_t i = 0; i < scenario_.hosts.size(); ++i)
    if (scenario_.hosts[i].name == host) return static_cast<int>(i);
  throw std::runtime_error("no host '" + host + "'");
}

void HostNetwork::Must(const std::vector<std::string>& argv) {
  std::string output;
  const int code = commands_->Run(argv, &output);
  if (code != 0) {
    throw std::runtime_error("'" + Join(argv) + "' failed (exit " + std::to_string(code) +
                             "): " + Trimmed(output));
  }
}

void HostNetwork::Nft(const std::string& ns, const std::vector<std::string>& words) {
  Must({"ip", "netns", "exec", ns, "nft", Join(words)});
}

void HostNetwork::Up() {
  RemoveStale(commands_);
  const std::string sw = SwitchNamespace();
  try {
    Must({"ip", "netns", "add", sw});
    made_.push_back(sw);
    Must({"ip", "-n", sw, "link", "set", "lo", "up"});
    Must({"ip", "-n", sw, "link", "add", kBridge, "type", "bridge"});
    Must({"ip", "-n", sw, "link", "set", kBridge, "up"});
    for (std::size_t i = 0; i < scenario_.hosts.size(); ++i) {
      const HostConfig& h = scenario_.hosts[i];
      const std::string ns = NamespaceOf(h.name);
      const std::string port = "p" + std::to_string(i);
      Must({"ip", "netns", "add", ns});
      made_.push_back(ns);
      Must({"ip", "-n", ns, "link", "set", "lo", "up"});
      Must({"ip", "-n", sw, "link", "add", port, "type", "veth", "peer", "name", kHostLink, "netns",
            ns});
      Must({"ip", "-n", sw, "link", "set", port, "master", kBridge});
      Must({"ip", "-n", sw, "link", "set", port, "up"});
      Must({"ip", "-n", ns, "addr", "add", h.address + kPrefixLength, "dev", kHostLink});
      Must({"ip", "-n", ns, "link", "set", kHostLink, "up"});
    }
  } catch (...) {
    Down();
    throw;
  }
}

std::vector<std::string> HostNetwork::Down() {
  std::vector<std::string> failed;
  while (!made_.empty()) {
    const std::vector<std::string> argv = {"ip", "netns", "del", made_.back()};
    std::string output;
    if (commands_->Run(argv, &output) != 0) failed.push_back(Join(argv) + ": " + Trimmed(output));
    made_.pop_back();
  }
  return failed;
}

std::vector<std::string> HostNetwork::ExecPrefix(int member) const {
  const HostConfig* host = HostOf(scenario_, member);
  if (host == nullptr) return {};
  return {"ip", "netns", "exec", NamespaceOf(host->name)};
}

std::string HostNetwork::Apply(const FaultEvent& fault, int index) {
  const std::string table = "sprr_fault" + std::to_string(index);
  switch (fault.action) {
    case FaultEvent::Action::kCut:
      for (const std::string& h : fault.hosts)
        Must({"ip", "-n", SwitchNamespace(), "link", "set", "p" + std::to_string(PortOf(h)),
              "down"});
      return "link down: " + Join(fault.hosts);
    case FaultEvent::Action::kPartition: {
      const auto inside = [&](const HostConfig& h) {
        return std::find(fault.hosts.begin(), fault.hosts.end(), h.name) != fault.hosts.end();
      };
      std::vector<std::string> far_side;
      for (const HostConfig& h : scenario_.hosts) {
        std::string others;
        for (const HostConfig& o : scenario_.hosts)
          if (inside(o) != inside(h)) others += (others.empty() ? "" : ", ") + o.address;
        const std::string ns = NamespaceOf(h.name);
        Nft(ns, {"add table inet", table});
        Nft(ns, {"add chain inet", table, "input { type filter hook input priority 0 ; }"});
        Nft(ns, {"add rule inet", table, "input ip saddr {", others, "} drop"});
        if (!inside(h)) far_side.push_back(h.name);
      }
      return "partition: " + Join(fault.hosts) + " | " + Join(far_side);
    }
    case FaultEvent::Action::kLoss: {
      const int threshold = static_cast<int>(fault.percent * kLossModulus / 100.0 + 0.5);
      for (const std::string& h : fault.hosts) {
        const std::string ns = NamespaceOf(h);
        Nft(ns, {"add table inet", table});
        Nft(ns, {"add chain inet", table, "input { type filter hook input priority 0 ; }"});
        Nft(ns, {"add rule inet", table, "input iifname", kHostLink,
                 "meta l4proto udp numgen random mod", std::to_string(kLossModulus), "<",
                 std::to_string(threshold), "drop"});
      }
      std::ostringstream out;
      out << fault.percent << " % loss on input: " << Join(fault.hosts);
      return out.str();
    }
    default:
      break;
  }
  throw std::runtime_error(std::string("not a network fault: ") + ToString(fault.action));
}

std::string HostNetwork::Undo(const FaultEvent& fault, int index) {
  const std::string table = "sprr_fault" + std::to_string(index);
  switch (fault.action) {
    case FaultEvent::Action::kCut:
      for (const std::string& h : fault.hosts)
        Must({"ip", "-n", SwitchNamespace(), "link", "set", "p" + std::to_string(PortOf(h)), "up"});
      return "link up: " + Join(fault.hosts);
    case FaultEvent::Action::kPartition:
      for (const HostConfig& h : scenario_.hosts)
        Nft(NamespaceOf(h.name), {"delete table inet", table});
      return "partition healed";
    case FaultEvent::Action::kLoss:
      for (const std::string& h : fault.hosts) Nft(NamespaceOf(h), {"delete table inet", table});
      return "loss ended: " + Join(fault.hosts);
    default:
      break;
  }
  throw std::runtime_error(std::string("not a network fault: ") + ToString(fault.action));
}

std::vector<std::string> HostNetwork::RemoveStale(CommandRunner* commands) {
  std::string listing;
  std::vector<std::string> removed;
  if (commands->Run({"ip", "netns", "list"}, &listing) != 0) return removed;
  std::istringstream lines(listing);
  std::string line;
  while (std::getline(lines, line)) {
    const std::string name = line.substr(0, line.find(' '));
    const long pid = PidInName(name);
    if (pid <= 0) continue;
    if (kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM) continue;  // still running
    std::string output;
    if (commands->Run({"ip", "netns", "del", name}, &output) == 0) removed.push_back(name);
  }
  return removed;
}

}  // namespace sprr::agents
