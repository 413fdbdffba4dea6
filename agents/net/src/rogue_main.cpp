// sprr_rogue: a fault-injection tool; see agents/net/rogue.h.

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/net/rogue.h"

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  std::string scenario;
  int domain = -1;
  agents::RogueOptions opt;
  CLI::App app{
      "sprr_rogue: publishes malformed samples into a run's DDS domain, in turn, to check that "
      "every process drops and counts them and flies on. For fault-injection tests only.\nExit "
      "codes: 0 done, 2 bad input, 1 any other error."};
  agents::AddScenarioOptions(app, &scenario, &domain, "the run's scenario YAML file");
  app.add_option("--duration", opt.duration_s, "seconds to keep publishing")
      ->check(agents::FiniteRange(0.1, 3600.0));
  app.add_option("--rate", opt.rate_hz, "samples per second")
      ->check(agents::FiniteRange(0.1, 1000.0));
  app.add_option("--target", opt.target, "the drone whose id the spoofed samples claim");
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  agents::InstallStopHandlers();
  return agents::RunTool("sprr_rogue", [&] {
    const agents::Scenario s = agents::LoadScenario(scenario);
    return agents::RunRogue(s, agents::DomainFor(s, domain), opt);
  });
}
