#pragma once
// sprr_rogue's work: a process on a run's DDS domain that is not one of the run's, for fault
// injection and for the tests of the walls against impostors (README "Security"). One attack
// per process:
//   kMalformed     malformed and impostor samples in turn (see rogue.cpp for the kinds), as
//                  pursuer 1 would write them; every receiver must drop and count each
//   kImpersonate   drone --impersonate K's states, hovering 0.2 m from the evader's start (a
//                  fake capture if the referee believed them)
//   kFakeEvader    the evader's states, hovering at its start while the real one flees
//   kMissionAbort  the mission status "aborted", with the epoch it heard from the referee
//                  (silent until the mission has started; --after: that long after it)
//   kFloodInstances states under 4 kMaxDrones different ids, to exhaust the keyed readers
// It publishes in the partition of the id it claims (so that only the receivers' checks and
// DDS Security stop it), or in --partition; with --pki it authenticates as --as MEMBER (an
// insider's stolen keys, or a foreign PKI's).

#include <string>

#include "sprr/agents/config/scenario.h"

namespace sprr::agents {

struct RogueOptions {
  enum class Attack { kMalformed, kImpersonate, kFakeEvader, kMissionAbort, kFloodInstances };
  Attack attack = Attack::kMalformed;
  double duration_s = 10.0;  ///< how long to keep publishing
  double rate_hz = 20.0;     ///< samples per second
  int target = 0;            ///< kMalformed: the drone whose id the spoofed samples claim;
                             ///< kImpersonate: the drone it claims to be
  std::string partition;     ///< empty: the claimed id's partition
  std::string pki_dir;       ///< DDS Security credentials (a PKI folder), empty = none
  std::string member;        ///< with pki_dir: whose keys ("drone2", "referee")
  /// > 0: attack only from this long after the mission's start (heard from the referee)
  double after_s = 0.0;
};

/// Publishes for opt.duration_s (or until a stop signal), then prints how many samples it sent
/// of each kind. Returns kExitBadInput for a target outside the team; otherwise ends the
/// process with 0 through LeaveQuietly (dds.h), or returns 0 with shared memory. Throws
/// std::runtime_error when it cannot join the domain, InputError when its credentials are
/// refused (DdsNode).
int RunRogue(const Scenario& scenario, int domain, const RogueOptions& opt);

}  // namespace sprr::agents
