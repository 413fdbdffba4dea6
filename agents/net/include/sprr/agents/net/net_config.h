#pragma once
// How a scenario becomes a process's place on the network: its DDS participant id and options.

#include <string>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/net/dds.h"

namespace sprr::agents {

/// DDS options for a process of this scenario; the publish/subscribe flags are left unset.
/// The partition is the participant's member (the referee's, drone k's; none for a tool);
/// security is left off (see PkiFor).
DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name);

/// The PKI folder of a drone or referee process: pki_arg (its --pki). Throws InputError when
/// the scenario's security is on and there is none, or there is one and security is off.
std::string PkiFor(const Scenario& scenario, const std::string& pki_arg);

}  // namespace sprr::agents
