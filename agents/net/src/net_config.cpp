#include "sprr/agents/net/net_config.h"

#include "sprr/agents/config/cli.h"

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
  o.team_size = scenario.num_drones();
  o.name = name;
  // A tool shares the referee's host but not its partition: it chooses its own.
  if (participant_id == kRefereeParticipantId || member != kRefereeMember)
    o.partition = MemberName(member);
  return o;
}

std::string PkiFor(const Scenario& scenario, const std::string& pki_arg) {
  if (scenario.security && pki_arg.empty())
    throw InputError("security is on in " + scenario.source_path +
                     ": --pki DIR is needed (make one with deploy/security/make-pki.sh)");
  if (!scenario.security && !pki_arg.empty())
    throw InputError("--pki " + pki_arg + ": security is off in " + scenario.source_path +
                     " (set security: on to use it)");
  return pki_arg;
}

}  // namespace sprr::agents
