#include "sprr/agents/net/multicast_watch.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "sprr/agents/config/scenario.h"

namespace sprr::agents {
namespace {

// RTPS 2.x: 9.6.1.1 (ports), 9.4.5 (submessages), 9.6.2.2.2 (parameter ids).
constexpr int kPortBase = 7400;
constexpr int kDomainGain = 250;
constexpr const char* kDiscoveryGroup = "239.255.0.1";
constexpr std::size_t kHeaderSize = 20;  // "RTPS", version, vendor, GUID prefix
constexpr std::size_t kPrefixSize = 12;
constexpr std::uint8_t kSubmessageData = 0x15;
constexpr std::uint8_t kFlagLittleEndian = 0x01;
constexpr std::uint8_t kFlagInlineQos = 0x02;
constexpr std::uint8_t kFlagData = 0x04;
constexpr std::uint16_t kPidSentinel = 0x0001;
constexpr std::uint16_t kPidEntityName = 0x0062;
/// Entity ids of the SPDP participant writer, plain and secure.
constexpr std::array<std::uint8_t, 4> kSpdpWriter = {0x00, 0x01, 0x00, 0xc2};
constexpr std::array<std::uint8_t, 4> kSecureSpdpWriter = {0xff, 0x01, 0x01, 0xc2};
/// Participants that get a line of their own (more are not remembered).
constexpr std::size_t kMaxReported = 256;
constexpr int kPollPeriodMs = 200;
constexpr std::size_t kMaxNameBytes = 128;

std::uint16_t U16(const std::uint8_t* p, bool little) {
  return little ? static_cast<std::uint16_t>(p[0] | p[1] << 8)
                : static_cast<std::uint16_t>(p[1] | p[0] << 8);
}

std::uint32_t U32(const std::uint8_t* p, bool little) {
  return little ? (std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
                   std::uint32_t{p[3]} << 24)
                : (std::uint32_t{p[3]} | std::uint32_t{p[2]} << 8 | std::uint32_t{p[1]} << 16 |
                   std::uint32_t{p[0]} << 24);
}

std::string Hex(const std::uint8_t* p, std::size_t n) {
  static const char* kDigits = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) out += '.';
    out += kDigits[p[i] >> 4];
    out += kDigits[p[i] & 15];
  }
  return out;
}

/// Skips a parameter list at [p, end) (inline QoS); returns where it ends, or null.
const std::uint8_t* SkipParameters(const std::uint8_t* p, const std::uint8_t* end, bool little) {
  while (end - p >= 4) {
    const std::uint16_t pid = U16(p, little);
    const std::uint16_t length = U16(p + 2, little);
    p += 4;
    if (pid == kPidSentinel) return p;
    if (end - p < length) return nullptr;
    p += length;
  }
  return nullptr;
}

/// The PID_ENTITY_NAME of a serialized parameter-list payload at [p, end), or "".
std::string EntityName(const std::uint8_t* p, const std::uint8_t* end) {
  if (end - p < 4) return "";
  const bool little = (p[1] & 1) != 0;  // PL_CDR_BE 0x0002, PL_CDR_LE 0x0003
  p += 4;
  while (end - p >= 4) {
    const std::uint16_t pid = U16(p, little);
    const std::uint16_t length = U16(p + 2, little);
    p += 4;
    if (pid == kPidSentinel || end - p < length) return "";
    if (pid == kPidEntityName && length >= 4) {
      std::uint32_t n = U32(p, little);
      if (n > length - 4u) return "";
      if (n > 0 && p[4 + n - 1] == '\0') --n;
      std::string name(reinterpret_cast<const char*>(p + 4),
                       std::min<std::size_t>(n, kMaxNameBytes));
      for (char& c : name)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
      return name;
    }
    p += length;
  }
  return "";
}

}  // namespace

std::optional<RtpsAnnouncement> ParseRtps(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < kHeaderSize || std::memcmp(data, "RTPS", 4) != 0)
    return std::nullopt;
  RtpsAnnouncement out;
  out.guid_prefix = Hex(data + 8, kPrefixSize);
  const std::uint8_t* p = data + kHeaderSize;
  const std::uint8_t* const end = data + size;
  while (end - p >= 4) {
    const std::uint8_t id = p[0];
    const std::uint8_t flags = p[1];
    const bool little = (flags & kFlagLittleEndian) != 0;
    const std::uint16_t length = U16(p + 2, little);
    const std::uint8_t* body = p + 4;
    // Length 0 on the last submessage means "to the end of the message".
    const std::uint8_t* body_end = length == 0 ? end : body + length;
    if (body_end > end) break;
    if (id == kSubmessageData && body_end - body >= 20 && (flags & kFlagData) != 0) {
      const std::uint16_t to_inline_qos = U16(body + 2, little);
      const std::uint8_t* writer = body + 8;
      const bool spdp = std::memcmp(writer, kSpdpWriter.data(), 4) == 0 ||
                        std::memcmp(writer, kSecureSpdpWriter.data(), 4) == 0;
      if (spdp && body_end - (body + 4) >= to_inline_qos) {
        out.participant_announcement = true;
        const std::uint8_t* payload = body + 4 + to_inline_qos;
        if ((flags & kFlagInlineQos) != 0) payload = SkipParameters(payload, body_end, little);
        if (payload != nullptr) out.name = EntityName(payload, body_end);
      }
    }
    if (length == 0) break;
    p = body_end;
  }
  return out;
}

int MulticastWatch::Port(int domain_id) { return kPortBase + kDomainGain * domain_id; }

MulticastWatch::MulticastWatch(int domain_id, const std::string& interface, std::string name,
                               std::FILE* out)
    : domain_id_(domain_id), name_(std::move(name)), out_(out) {
  const auto fail = [this](const std::string& what) {
    const std::string reason = std::strerror(errno);
    if (socket_ >= 0) close(socket_);
    socket_ = -1;
    throw std::runtime_error("multicast watch on domain " + std::to_string(domain_id_) + ": " +
                             what + ": " + reason);
  };
  socket_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (socket_ < 0) fail("socket");
  // Fast DDS binds this port with SO_REUSEADDR too (a participant in multicast mode).
  const int one = 1;
  if (setsockopt(socket_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0) fail("SO_REUSEADDR");
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(Port(domain_id)));
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(socket_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0)
    fail("bind to port " + std::to_string(Port(domain_id)));
  ip_mreq group{};
  inet_pton(AF_INET, kDiscoveryGroup, &group.imr_multiaddr);
  group.imr_interface.s_addr = htonl(INADDR_ANY);
  if (!interface.empty() && inet_pton(AF_INET, interface.c_str(), &group.imr_interface) != 1)
    fail("interface '" + interface + "' is not an IPv4 address");
  if (setsockopt(socket_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &group, sizeof(group)) != 0)
    fail(std::string("join ") + kDiscoveryGroup);
  thread_ = std::thread([this] { Listen(); });
}

MulticastWatch::~MulticastWatch() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (socket_ >= 0) close(socket_);
}

void MulticastWatch::Listen() {
  std::array<std::uint8_t, 65536> buffer{};
  while (!stop_) {
    pollfd fd{socket_, POLLIN, 0};
    if (poll(&fd, 1, kPollPeriodMs) <= 0) continue;
    const ssize_t n = recv(socket_, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n <= 0) continue;
    const std::optional<RtpsAnnouncement> a = ParseRtps(buffer.data(), static_cast<std::size_t>(n));
    if (!a || !a->participant_announcement || seen_.size() >= kMaxReported ||
        !seen_.insert(a->guid_prefix).second)
      continue;
    ++reported_;
    if (out_ == nullptr) continue;
    std::fprintf(out_,
                 "%s: participant %s%s%s%s announces itself by multicast on domain %d and is never "
                 "heard: this team discovers by unicast only (UDPv4, initial peers at the "
                 "well-known ports of participant ids 0..%d; idl/CONTRACT.md, \"Discovery\")\n",
                 name_.c_str(), a->guid_prefix.c_str(), a->name.empty() ? "" : " ('",
                 a->name.c_str(), a->name.empty() ? "" : "')", domain_id_, kPeerParticipantIds - 1);
    std::fflush(out_);
  }
}

}  // namespace sprr::agents
