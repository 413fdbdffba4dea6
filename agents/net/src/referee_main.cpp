// sprr_referee: watches a run of the distributed stack (DESIGN.md section 7): the RefereeNode
// (core/referee_node.h) on the system clock, fed with every drone's validated state from DDS,
// publishing the mission status (reliable, transient-local) and recording into --out.

#include <cstdio>
#include <string>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/referee_node.h"
#include "sprr/agents/net/dds.h"
#include "sprr/agents/net/net_config.h"

namespace sprr::agents {
namespace {

/// The referee's side of DDS: the status writer and the state reader's matches. Attached once
/// the node exists (the node's state handler needs the referee, the referee its link).
class DdsRefereeLink final : public RefereeLink {
 public:
  void Attach(DdsNode* node) { node_ = node; }
  void Publish(const MissionMsg& m) override { node_->Publish(m); }
  RejectCounters Rejected() override { return node_->Rejected(); }
  int ConnectedDrones() override { return node_->MatchedPeers(); }

 private:
  DdsNode* node_ = nullptr;
};

int Run(const std::string& scenario_path, int domain_arg, const std::string& out, bool quiet,
        const std::string& pki) {
  if (!out.empty()) CheckOutputFolder("--out", out);
  const Scenario scenario = LoadScenario(scenario_path);
  const int domain = DomainFor(scenario, domain_arg);
  const std::string pki_dir = PkiFor(scenario, pki);
  const perception::World world = LoadScenarioMap(scenario);
  const perception::KdTree tree(world.points);
  SystemClock clock;
  RefereeOptions options;
  options.out_dir = out;
  options.network = "domain " + std::to_string(domain);
  if (quiet) options.out = nullptr;
  DdsRefereeLink link;
  RefereeNode referee(scenario.mission, world, &tree, &link, &clock, options);
  DdsOptions dds = DdsOptionsFor(scenario, domain, kRefereeParticipantId, "referee");
  dds.pki_dir = pki_dir;
  dds.publish_mission = true;
  dds.subscribe_state = true;
  // Regions are checked and counted like every sample on the wire, but their content is not
  // used: the referee builds the evader's region itself (referee.h).
  dds.subscribe_region = true;
  // A participant left at multicast discovery never reaches the team; the referee says so.
  dds.watch_multicast = true;
  DdsHandlers handlers;
  handlers.on_state = [&referee](const StateMsg& m, std::int64_t) { referee.OnState(m); };
  DdsNode node(dds, ValidationLimitsFor(scenario.mission, -1), handlers);
  link.Attach(&node);
  referee.Run();
  return 0;
}

}  // namespace
}  // namespace sprr::agents

int main(int argc, char** argv) {
  namespace agents = sprr::agents;
  std::string scenario, out, pki;
  int domain = -1;
  bool quiet = false;
  CLI::App app{
      "sprr_referee: judges a run of the SPRR capture stack: starts the mission, detects capture "
      "and safety breaches, publishes the mission status, records the run.\nExit codes: 0 the "
      "run was judged (whatever its outcome), 2 bad input, 1 any other error."};
  agents::AddScenarioOptions(app, &scenario, &domain);
  app.add_option("--out", out, "run folder for referee.csv, events.csv, referee.json");
  app.add_flag("--quiet", quiet, "no progress lines");
  agents::AddPkiOption(app, &pki);
  if (const int code = agents::ParseCommandLine(app, argc, argv); code >= 0) return code;
  agents::InstallStopHandlers();
  return agents::RunTool("sprr_referee",
                         [&] { return agents::Run(scenario, domain, out, quiet, pki); });
}
