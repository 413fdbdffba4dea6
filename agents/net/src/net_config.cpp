#include "sprr/agents/net/net_config.h"

namespace sprr::agents {

DdsOptions DdsOptionsFor(const Scenario& scenario, int domain_id, int participant_id,
                         const std::string& name) {
  DdsOptions o;
  o.network = scenario.network;
  o.domain_id = domain_id;
  o.participant_id = participant_id;
  o.name = name;
  return o;
}

}  // namespace sprr::agents
