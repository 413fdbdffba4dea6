// sprr_rogue: a fault-injection tool; see agents/net/rogue.h.

#include <map>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/net/rogue.h"

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  using Attack = agents::RogueOptions::Attack;
  std::string scenario, mission;
  int domain = -1, impersonate = -1;
  bool fake_evader = false, flood = false;
  agents::RogueOptions opt;
  CLI::App app{
      "sprr_rogue: an impostor on a run's DDS domain, for fault-injection and security tests "
      "only. By default it publishes malformed samples in turn, to check that every process "
      "drops and counts them and flies on; --impersonate, --fake-evader, --mission abort and "
      "--flood-instances are the attacks the README's threat model names. It writes in the "
      "partition of the id it claims unless --partition says otherwise.\nExit codes: 0 done, "
      "2 bad input (also: its credentials were refused), 1 any other error."};
  agents::AddScenarioOptions(app, &scenario, &domain, "the run's scenario YAML file");
  app.add_option("--duration", opt.duration_s, "seconds to keep publishing")
      ->check(agents::FiniteRange(0.1, 3600.0));
  app.add_option("--rate", opt.rate_hz, "samples per second")
      ->check(agents::FiniteRange(0.1, 1000.0));
  app.add_option("--target", opt.target, "the drone whose id the spoofed samples claim");
  auto* attacks = app.add_option_group("attack", "one attack instead of the malformed samples");
  attacks->add_option("--impersonate", impersonate,
                      "claim drone ID's states, 0.2 m from the evader's start (a fake capture)");
  attacks->add_flag("--fake-evader", fake_evader,
                    "claim the evader's states, hovering at its start (a ghost evader)");
  attacks->add_option("--mission", mission, "abort: publish the mission status 'aborted'")
      ->check(CLI::IsMember({"abort"}));
  attacks->add_flag("--flood-instances", flood,
                    "states under 4 x 64 ids beyond the team, to fill the keyed readers");
  attacks->require_option(0, 1);
  app.add_option("--after", opt.after_s,
                 "attack only from this many seconds after the mission's start (as the referee "
                 "says it)")
      ->check(agents::FiniteRange(0.0, 3600.0));
  app.add_option("--partition", opt.partition,
                 "publish in this DDS partition instead of the claimed id's (e.g. drone2 while "
                 "claiming drone 3)");
  agents::AddPkiOption(app, &opt.pki_dir);
  app.add_option("--as", opt.member, "with --pki: whose keys to use (referee, droneK)")
      ->needs(app.get_option("--pki"));
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (!opt.pki_dir.empty() && opt.member.empty()) {
    std::fprintf(stderr, "sprr_rogue: --pki needs --as MEMBER (whose keys to use)\n");
    return agents::kExitBadInput;
  }
  if (impersonate >= 0) {
    opt.attack = Attack::kImpersonate;
    opt.target = impersonate;
  } else if (fake_evader) {
    opt.attack = Attack::kFakeEvader;
  } else if (!mission.empty()) {
    opt.attack = Attack::kMissionAbort;
  } else if (flood) {
    opt.attack = Attack::kFloodInstances;
  }
  agents::InstallStopHandlers();
  return agents::RunTool("sprr_rogue", [&] {
    const agents::Scenario s = agents::LoadScenario(scenario);
    return agents::RunRogue(s, agents::DomainFor(s, domain), opt);
  });
}
