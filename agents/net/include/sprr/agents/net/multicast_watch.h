#pragma once
// A participant this team never hears, named: one that announces itself by multicast.
//
// The team discovers by unicast only (dds.h, idl/CONTRACT.md "Discovery"): no process listens
// on the RTPS multicast group, so a participant left at Fast DDS's defaults (multicast SPDP,
// shared memory) announces itself into the void and is never discovered, and nothing says so.
// MulticastWatch listens on the domain's well-known multicast discovery port (RTPS 2.x 9.6.1.1:
// 7400 + 250 domain, group 239.255.0.1) and logs one line per announcing participant: its GUID
// prefix, its name (PID_ENTITY_NAME of the SPDP sample, if any) and what to set instead. It
// never answers. The referee runs one (DdsOptions::watch_multicast).

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <set>
#include <string>
#include <thread>

namespace sprr::agents {

/// What an RTPS message says about its sender: the GUID prefix ("01.0f.a2...") and, for an
/// SPDP participant announcement, the participant's name (empty if it has none).
struct RtpsAnnouncement {
  std::string guid_prefix;
  std::string name;
  bool participant_announcement = false;  ///< a DATA from the SPDP writer
};

/// Parses an RTPS message (header, then submessages). Nothing if it is not RTPS. Never reads
/// past size, whatever the bytes say.
std::optional<RtpsAnnouncement> ParseRtps(const std::uint8_t* data, std::size_t size);

class MulticastWatch {
 public:
  /// Joins the group on `interface` (an IPv4 address; empty or 0.0.0.0 = any) and starts the
  /// listening thread. Lines go to out, each prefixed "<name>: ". Throws std::runtime_error if
  /// the socket cannot be opened or bound.
  MulticastWatch(int domain_id, const std::string& interface, std::string name,
                 std::FILE* out = stderr);
  ~MulticastWatch();
  MulticastWatch(const MulticastWatch&) = delete;
  MulticastWatch& operator=(const MulticastWatch&) = delete;

  /// Participants reported so far.
  int reported() const { return reported_.load(); }

  /// The RTPS well-known multicast discovery port of a domain.
  static int Port(int domain_id);

 private:
  void Listen();

  int domain_id_;
  std::string name_;
  std::FILE* out_;
  int socket_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<int> reported_{0};
  std::set<std::string> seen_;  ///< listener thread only
  std::thread thread_;
};

}  // namespace sprr::agents
