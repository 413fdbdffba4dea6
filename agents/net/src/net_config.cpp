#include "sprr/agents/net/net_config.h"

namespace sprr::agents {

DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name) {
  DdsOptions o;
  // The referee is participant 0, drone k is k + 1; a tool shares the referee's host.
  const int member = participant_id == kRefereeParticipantId ? kRefereeMember
                     : participant_id >= DroneParticipantId(0) &&
                             participant_id <= DroneParticipantId(scenario.num_drones() - 1)
                         ? participant_id - DroneParticipantId(0)
                         : kRefereeMember;
  o.network = NetworkFor(scenario, member);
  o.domain_id = domain_id;
  o.participant_id = participant_id;
  o.name = name;
  return o;
}

}  // namespace sprr::agents
