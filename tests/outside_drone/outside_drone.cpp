// sprr_outside_drone: "another team's drone". A kinematic evader that joins an SPRR mission
// over DDS, written from idl/sprr_msgs.idl and the wire contract alone (README.md): it uses
// no header or library of the stack, only Fast DDS and the types fastddsgen generates.
//
// It publishes its AgentState on "sprr/state" at 50 Hz in partition "drone<K>", listens to the
// pursuers' states and the referee's MissionStatus on "sprr/mission", waits at its start for
// the mission epoch, flees (repelled by the pursuers and by the walls of Q) and exits when the
// referee ends the mission.
//
// Exit codes: 0 mission ended (or SIGINT/SIGTERM), 1 DDS failure, 2 bad command line,
// 3 no mission end within --timeout.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include "sprr_msgs.h"
#include "sprr_msgsPubSubTypes.h"

namespace {

// Not "dds": Fast DDS's Topic.hpp declares a global namespace of that name.
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
using SteadyClock = std::chrono::steady_clock;

constexpr double kPeriodS = 0.02;        // state period, 50 Hz
constexpr int kSubsteps = 10;            // integration substeps of 2 ms
constexpr double kVelocityTauS = 0.5;    // velocity tracking time constant
constexpr double kWallRangeM = 1.5;      // walls repel within this distance
constexpr double kWallMarginM = 0.5;     // the evader stays this far inside Q
constexpr double kPursuerLostS = 0.5;    // a pursuer not heard this long is dropped
constexpr double kReportEveryS = 5.0;    // progress line period, mission time
constexpr int kDoneCycles = 10;          // health "done" samples before exiting
constexpr int kPeerParticipantIds = 68;  // initial peers at participant ids 0..67
constexpr std::uint8_t kRolePursuer = 0, kRoleEvader = 1;
constexpr std::uint8_t kHealthReady = 1, kHealthFlying = 2, kHealthDone = 6;
constexpr std::uint8_t kPhaseWaiting = 0, kPhaseRunning = 1, kPhaseLast = 4;

std::atomic<bool> g_stop{false};
void OnSignal(int /*sig*/) { g_stop = true; }

// ---- small vector maths -------------------------------------------------------------------
struct V3 {
  double x = 0, y = 0, z = 0;
  double& operator[](int i) { return i == 0 ? x : i == 1 ? y : z; }
  double operator[](int i) const { return i == 0 ? x : i == 1 ? y : z; }
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
double Norm(V3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
V3 ClampNorm(V3 a, double max) {
  const double n = Norm(a);
  return n > max ? (max / n) * a : a;
}

// ---- command line -------------------------------------------------------------------------
struct Options {
  int domain = -1, id = -1, team = -1, participant_id = -1;
  V3 start, box_lo, box_hi;
  bool have_start = false, have_box = false;
  double v_max = 1.0, a_max = 2.0, timeout_s = 300.0;
  std::string peer = "127.0.0.1";
  struct Server {
    std::string address, guid_prefix;
    int port = 0;
  };
  std::vector<Server> servers;  // --server: a client of these, not initial peers
};

void Usage(std::FILE* out) {
  std::fprintf(out,
               "usage: sprr_outside_drone --domain D --id K --team N --start X Y Z\n"
               "                          --box X0 Y0 Z0 X1 Y1 Z1 [options]\n"
               "An evader that joins an SPRR mission over DDS as drone K (ids 0..N-1).\n"
               "  --v-max V           speed limit, m/s (default 1.0)\n"
               "  --a-max A           acceleration limit, m/s^2 (default 2.0)\n"
               "  --peer ADDR         IPv4 address of the stack's hosts (default 127.0.0.1)\n"
               "  --server ADDR PORT PREFIX\n"
               "                      discover through this discovery server (external.json:\n"
               "                      network.discovery_servers; repeat for each) instead of\n"
               "                      announcing to the team's ports at --peer\n"
               "  --participant-id P  RTPS participant id (default K+1)\n"
               "  --timeout S         give up (exit 3) with no mission end by then (default 300)\n"
               "  --help              this text\n");
}

[[noreturn]] void BadOption(const std::string& option, const std::string& what) {
  std::fprintf(stderr, "sprr_outside_drone: %s: %s (see --help)\n", option.c_str(), what.c_str());
  std::exit(2);
}

double ParseDouble(const std::string& option, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v)) {
    BadOption(option, std::string("'") + text + "' is not a finite number");
  }
  return v;
}

int ParseInt(const std::string& option, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < 0 || v > 100000) {
    BadOption(option, std::string("'") + text + "' is not a non-negative integer");
  }
  return static_cast<int>(v);
}

Options ParseOptions(int argc, char** argv) {
  Options o;
  const std::map<std::string, int*> ints = {{"--domain", &o.domain},
                                            {"--id", &o.id},
                                            {"--team", &o.team},
                                            {"--participant-id", &o.participant_id}};
  const std::map<std::string, double*> doubles = {
      {"--v-max", &o.v_max}, {"--a-max", &o.a_max}, {"--timeout", &o.timeout_s}};
  for (int i = 1; i < argc; ++i) {
    const std::string opt = argv[i];
    // The option's values: `need` checks there are n of them, `next` takes the next one.
    const auto need = [&](int n) {
      if (i + n >= argc) BadOption(opt, "expects " + std::to_string(n) + " value(s)");
    };
    const auto next = [&]() { return argv[++i]; };
    const auto number = [&]() { return ParseDouble(opt, next()); };
    const auto vec = [&]() { return V3{number(), number(), number()}; };  // left to right
    if (opt == "--help" || opt == "-h") {
      Usage(stdout);
      std::exit(0);
    } else if (const auto int_opt = ints.find(opt); int_opt != ints.end()) {
      need(1);
      *int_opt->second = ParseInt(opt, next());
    } else if (const auto double_opt = doubles.find(opt); double_opt != doubles.end()) {
      need(1);
      *double_opt->second = number();
    } else if (opt == "--start") {
      need(3);
      o.start = vec();
      o.have_start = true;
    } else if (opt == "--box") {
      need(6);
      o.box_lo = vec();
      o.box_hi = vec();
      o.have_box = true;
    } else if (opt == "--peer") {
      need(1);
      o.peer = next();
    } else if (opt == "--server") {
      need(3);
      Options::Server server;
      server.address = next();
      server.port = ParseInt(opt, next());
      server.guid_prefix = next();
      if (!rtps::IPLocator::isIPv4(server.address)) BadOption(opt, "not an IPv4 address");
      if (server.port < 1 || server.port > 65535) BadOption(opt, "port must be 1..65535");
      // 12 octets in hex, dot-separated: "44.53.00.5f.45.50.52.4f.53.49.4d.41"
      eprosima::fastdds::rtps::RemoteServerAttributes parsed;
      if (server.guid_prefix.size() != 35 || !parsed.ReadguidPrefix(server.guid_prefix.c_str())) {
        BadOption(opt, "'" + server.guid_prefix + "' is not a GUID prefix of 12 hex octets");
      }
      o.servers.push_back(server);
    } else {
      BadOption(opt, "unknown option");
    }
  }
  if (o.domain < 0) BadOption("--domain", "required");
  if (o.id < 0) BadOption("--id", "required");
  if (o.team < 0) BadOption("--team", "required");
  if (!o.have_start) BadOption("--start", "required");
  if (!o.have_box) BadOption("--box", "required");
  if (o.id > 63) BadOption("--id", "drone ids are 0..63");
  if (o.team < 1 || o.team > 64) BadOption("--team", "must be 1..64");
  if (o.id >= o.team) BadOption("--id", "must be below --team");
  if (o.participant_id < 0) o.participant_id = o.id + 1;
  // RTPS well-known ports must fit in 16 bits for every initial peer and for ourselves.
  const int max_pid = std::max(o.participant_id, kPeerParticipantIds - 1);
  if (7400 + 250 * o.domain + 10 + 2 * max_pid + 1 > 65535) {
    BadOption("--domain", "too large for the RTPS port mapping");
  }
  if (!(o.v_max > 0)) BadOption("--v-max", "must be > 0");
  if (!(o.a_max > 0)) BadOption("--a-max", "must be > 0");
  if (!(o.timeout_s > 0)) BadOption("--timeout", "must be > 0");
  if (!rtps::IPLocator::isIPv4(o.peer)) BadOption("--peer", "not an IPv4 address");
  for (int k = 0; k < 3; ++k) {
    if (!(o.box_hi[k] - o.box_lo[k] > 2 * kWallMarginM)) {
      BadOption("--box", "each side must be longer than twice the 0.5 m wall margin");
    }
    if (o.start[k] < o.box_lo[k] || o.start[k] > o.box_hi[k]) BadOption("--start", "outside --box");
  }
  return o;
}

// ---- clocks ---------------------------------------------------------------------------------
std::int64_t SystemNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}
double SecondsSince(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

void Log(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void Log(const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  std::fputs("outside_drone: ", stdout);
  std::vfprintf(stdout, fmt, args);
  std::fputc('\n', stdout);
  std::fflush(stdout);
  va_end(args);
}

// ---- DDS ------------------------------------------------------------------------------------
struct Dds {
  fdds::DomainParticipant* participant = nullptr;
  fdds::DataWriter* state_writer = nullptr;
  fdds::DataReader* state_reader = nullptr;
  fdds::DataReader* mission_reader = nullptr;
  rtps::GuidPrefix_t own_prefix;
};

std::uint32_t MetaUnicastPort(int domain, int participant_id) {
  return static_cast<std::uint32_t>(7400 + 250 * domain + 10 + 2 * participant_id);
}

fdds::DomainParticipantQos ParticipantQos(const Options& o) {
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name("outside-drone");
  const bool loopback = o.peer == "127.0.0.1";
  // One UDPv4 transport, no shared memory, no multicast (the explicit unicast locator below).
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->non_blocking_send = true;  // as the stack's own participants do
  if (loopback) udp->interfaceWhiteList.push_back("127.0.0.1");
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.push_back(udp);
  auto& builtin = qos.wire_protocol().builtin;
  qos.wire_protocol().participant_id = o.participant_id;
  builtin.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(2.0);
  builtin.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(0.25);
  if (o.servers.empty()) {
    for (int pid = 0; pid < kPeerParticipantIds; ++pid) {
      rtps::Locator_t peer;
      rtps::IPLocator::setIPv4(peer, o.peer);
      peer.port = MetaUnicastPort(o.domain, pid);
      builtin.initialPeersList.push_back(peer);
    }
  } else {
    // A client of the run's discovery servers: it announces itself to them and learns the team
    // from them (CONTRACT.md, section 2).
    builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::CLIENT;
    for (const Options::Server& server : o.servers) {
      eprosima::fastdds::rtps::RemoteServerAttributes remote;
      remote.ReadguidPrefix(server.guid_prefix.c_str());
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, server.address);
      locator.port = static_cast<std::uint32_t>(server.port);
      remote.metatrafficUnicastLocatorList.push_back(locator);
      builtin.discovery_config.m_DiscoveryServers.push_back(remote);
    }
  }
  rtps::Locator_t own;
  rtps::IPLocator::setIPv4(own, loopback ? "127.0.0.1" : "0.0.0.0");
  own.port = MetaUnicastPort(o.domain, o.participant_id);
  builtin.metatrafficUnicastLocatorList.push_back(own);
  return qos;
}

// Creates every entity; false (with a message) on the first failure.
bool CreateDds(const Options& o, Dds* d) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  d->participant = factory->create_participant(o.domain, ParticipantQos(o));
  if (d->participant == nullptr) {
    std::fprintf(stderr, "sprr_outside_drone: cannot create the participant (domain %d, "
                         "participant id %d: is the id taken?)\n", o.domain, o.participant_id);
    return false;
  }
  d->own_prefix = d->participant->guid().guidPrefix;
  fdds::TypeSupport state_type(new sprr::msgs::AgentStatePubSubType());
  fdds::TypeSupport mission_type(new sprr::msgs::MissionStatusPubSubType());
  if (state_type.register_type(d->participant) != ReturnCode_t::RETCODE_OK ||
      mission_type.register_type(d->participant) != ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "sprr_outside_drone: cannot register the types\n");
    return false;
  }
  fdds::Topic* state_topic = d->participant->create_topic("sprr/state", state_type.get_type_name(),
                                                         fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* mission_topic = d->participant->create_topic(
      "sprr/mission", mission_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);

  // We speak for drone K only; we hear every drone and the referee.
  fdds::PublisherQos pub_qos = fdds::PUBLISHER_QOS_DEFAULT;
  pub_qos.partition().push_back(("drone" + std::to_string(o.id)).c_str());
  fdds::SubscriberQos sub_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  sub_qos.partition().push_back("drone*");
  sub_qos.partition().push_back("referee");
  fdds::Publisher* pub = d->participant->create_publisher(pub_qos);
  fdds::Subscriber* sub = d->participant->create_subscriber(sub_qos);
  if (state_topic == nullptr || mission_topic == nullptr || pub == nullptr || sub == nullptr) {
    std::fprintf(stderr, "sprr_outside_drone: cannot create the topics or partitions\n");
    return false;
  }

  // State: best effort, newest only, volatile, liveliness asserted by every write.
  const eprosima::fastrtps::Duration_t liveliness_lease(0.5);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 1;
  wq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  wq.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  wq.liveliness().lease_duration = liveliness_lease;
  d->state_writer = pub->create_datawriter(state_topic, wq);

  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 1;
  rq.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  rq.resource_limits().max_instances = 128;  // one sample per drone id
  rq.resource_limits().max_samples_per_instance = 1;
  rq.resource_limits().max_samples = 128;
  rq.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  rq.liveliness().lease_duration = liveliness_lease;
  d->state_reader = sub->create_datareader(state_topic, rq);

  // Mission: reliable and transient local, so a late joiner learns the phase and epoch.
  fdds::DataReaderQos mq = fdds::DATAREADER_QOS_DEFAULT;
  mq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  mq.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  mq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  mq.history().depth = 1;
  d->mission_reader = sub->create_datareader(mission_topic, mq);
  if (d->state_writer == nullptr || d->state_reader == nullptr || d->mission_reader == nullptr) {
    std::fprintf(stderr, "sprr_outside_drone: cannot create the readers or the writer\n");
    return false;
  }
  return true;
}

void DestroyDds(Dds* d) {
  if (d->participant == nullptr) return;
  d->participant->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(d->participant);
  d->participant = nullptr;
}

bool FromSelf(const Dds& d, const fdds::SampleInfo& info) {
  return rtps::iHandle2GUID(info.publication_handle).guidPrefix == d.own_prefix;
}

// ---- the evader -----------------------------------------------------------------------------
struct Pursuer {
  V3 p;
  SteadyClock::time_point heard;
};

struct Evader {
  V3 p, v, a;
  std::uint32_t seq = 0;
};

V3 FromIdl(const sprr::msgs::Vec3& v) { return {v.x(), v.y(), v.z()}; }
sprr::msgs::Vec3 ToIdl(V3 v) {
  sprr::msgs::Vec3 out;
  out.x(v.x), out.y(v.y), out.z(v.z);
  return out;
}

// Flee direction: away from every pursuer (weight 1/distance) and from walls within range.
V3 FleeDirection(const Options& o, V3 p, const std::map<int, Pursuer>& pursuers) {
  V3 sum;
  for (const auto& [id, q] : pursuers) {
    const V3 d = p - q.p;
    const double n2 = std::max(d.x * d.x + d.y * d.y + d.z * d.z, 1e-6);
    sum = sum + (1.0 / n2) * d;
  }
  for (int k = 0; k < 3; ++k) {
    const double to_lo = std::max(p[k] - o.box_lo[k], 0.05);
    const double to_hi = std::max(o.box_hi[k] - p[k], 0.05);
    if (to_lo < kWallRangeM) sum[k] += 1.0 / to_lo - 1.0 / kWallRangeM;  // inward normal +e_k
    if (to_hi < kWallRangeM) sum[k] -= 1.0 / to_hi - 1.0 / kWallRangeM;  // inward normal -e_k
  }
  return sum;
}

// One state period of kinematic flight towards v_des, in substeps, kept inside Q.
void Fly(const Options& o, V3 v_des, Evader* e) {
  const double h = kPeriodS / kSubsteps;
  for (int s = 0; s < kSubsteps; ++s) {
    e->a = ClampNorm((1.0 / kVelocityTauS) * (v_des - e->v), o.a_max);
    e->v = ClampNorm(e->v + h * e->a, o.v_max);
    const V3 old = e->p;
    e->p = e->p + h * e->v;
    for (int k = 0; k < 3; ++k) {
      // Never closer than the margin to a wall (and never a jump if we started inside it).
      const double lo = o.box_lo[k] + kWallMarginM, hi = o.box_hi[k] - kWallMarginM;
      if (e->p[k] < lo && e->v[k] < 0) {
        e->p[k] = std::max(e->p[k], std::min(old[k], lo));
        e->v[k] = 0;
      }
      if (e->p[k] > hi && e->v[k] > 0) {
        e->p[k] = std::min(e->p[k], std::max(old[k], hi));
        e->v[k] = 0;
      }
    }
  }
}

void Publish(const Dds& d, const Options& o, Evader* e, std::uint8_t health) {
  sprr::msgs::AgentState s;
  s.id(o.id);
  s.role(kRoleEvader);
  s.seq(++e->seq);
  s.stamp_ns(SystemNowNs());
  s.p(ToIdl(e->p));
  s.v(ToIdl(e->v));
  s.a(ToIdl(e->a));
  sprr::msgs::Quat q;  // identity: the IDL default (0,0,0,0) is not a unit quaternion
  q.w(1.0), q.x(0.0), q.y(0.0), q.z(0.0);
  s.q(q);
  s.health(health);
  d.state_writer->write(&s);
}

const char* EndName(std::uint8_t phase) {
  return phase == 2 ? "captured" : phase == 3 ? "timeout" : "aborted";
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = ParseOptions(argc, argv);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  Dds d;
  if (!CreateDds(o, &d)) {
    DestroyDds(&d);
    return 1;
  }
  std::string via = "peer " + o.peer;
  if (!o.servers.empty()) via = "discovery server";
  for (const Options::Server& server : o.servers)
    via += " " + server.address + ":" + std::to_string(server.port);
  Log("drone %d (evader) of a team of %d on domain %d, participant id %d, %s", o.id, o.team,
      o.domain, o.participant_id, via.c_str());

  Evader e;
  e.p = o.start;
  std::map<int, Pursuer> pursuers;
  sprr::msgs::MissionStatus mission;
  bool have_mission = false, start_heard = false;
  double next_report_t = 0.0;
  int done_cycles = 0;  // > 0 once the mission has ended
  int exit_code = 0;
  const auto t_start = SteadyClock::now();
  const auto period = std::chrono::duration_cast<SteadyClock::duration>(
      std::chrono::duration<double>(kPeriodS));
  auto next = SteadyClock::now();

  while (!g_stop) {
    const auto now_steady = SteadyClock::now();

    // Mission status: keep the newest sample that makes sense.
    sprr::msgs::MissionStatus m;
    fdds::SampleInfo info;
    while (d.mission_reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || FromSelf(d, info) || m.phase() > kPhaseLast) continue;
      if (m.phase() != kPhaseWaiting && m.epoch_ns() <= 0) continue;
      if (!have_mission) Log("first mission status heard (phase %u)", unsigned{m.phase()});
      mission = m;
      have_mission = true;
    }
    // Pursuers: the newest state per id of the team, pursuers only.
    sprr::msgs::AgentState s;
    while (d.state_reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || FromSelf(d, info) || s.id() == o.id) continue;
      if (s.id() < 0 || s.id() >= o.team || s.role() != kRolePursuer) continue;
      const V3 p = FromIdl(s.p());
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      pursuers[s.id()] = Pursuer{p, now_steady};
    }
    for (auto it = pursuers.begin(); it != pursuers.end();) {
      const double age = std::chrono::duration<double>(now_steady - it->second.heard).count();
      it = age > kPursuerLostS ? pursuers.erase(it) : std::next(it);
    }

    const std::int64_t now_ns = SystemNowNs();
    const bool running = have_mission && mission.phase() == kPhaseRunning;
    const double t = running ? (now_ns - mission.epoch_ns()) * 1e-9 : 0.0;
    if (running && !start_heard) {
      Log("mission start heard, epoch in %.2f s", -t);
      start_heard = true;
    }
    if (done_cycles == 0 && have_mission && mission.phase() > kPhaseRunning) {
      Log("mission %s at t = %.2f s (%s)", EndName(mission.phase()), mission.t_s(),
          mission.reason().c_str());
      e.v = e.a = V3{};
      done_cycles = 1;
    }

    if (done_cycles > 0) {
      Publish(d, o, &e, kHealthDone);
      if (++done_cycles > kDoneCycles) break;
    } else if (!running || t < 0) {
      Publish(d, o, &e, kHealthReady);  // hold at the start
    } else {
      V3 dir = FleeDirection(o, e.p, pursuers);
      if (Norm(dir) < 1e-9) dir = e.v;  // nothing pushes: keep going as we are
      const double n = Norm(dir);
      Fly(o, n > 1e-9 ? (o.v_max / n) * dir : V3{}, &e);
      Publish(d, o, &e, kHealthFlying);
      if (t >= next_report_t) {
        double nearest = INFINITY;
        for (const auto& [id, q] : pursuers) nearest = std::min(nearest, Norm(e.p - q.p));
        Log("t = %.1f s p = (%.2f, %.2f, %.2f) nearest pursuer %.2f m, %zu pursuer(s) heard", t,
            e.p.x, e.p.y, e.p.z, nearest, pursuers.size());
        next_report_t = (std::floor(t / kReportEveryS) + 1) * kReportEveryS;
      }
    }

    if (done_cycles == 0 && SecondsSince(t_start) > o.timeout_s) {
      Log("no mission end within %.1f s, giving up", o.timeout_s);
      exit_code = 3;
      break;
    }
    // Fixed 20 ms period; after an overrun start afresh rather than burst to catch up.
    next += period;
    if (next < SteadyClock::now()) next = SteadyClock::now() + period;
    std::this_thread::sleep_until(next);
  }
  if (g_stop) Log("stopped by a signal");
  DestroyDds(&d);
  return exit_code;
}
