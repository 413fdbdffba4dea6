#pragma once
// How a scenario becomes a process's place on the network: its DDS participant id and options.

#include <string>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/net/dds.h"

namespace sprr::agents {

/// DDS participant ids: the referee 0, drone k takes k + 1 (so that processes sharing an
/// address find each other through initial peers), tools above every drone.
inline constexpr int kRefereeParticipantId = 0;
inline int DroneParticipantId(int drone_id) { return drone_id + 1; }
inline constexpr int kToolParticipantId = kMaxDrones + 1;

/// DDS options for a process of this scenario; the publish/subscribe flags are left unset.
DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name);

}  // namespace sprr::agents
