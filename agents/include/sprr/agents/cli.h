#pragma once
// Command-line pieces the stack's tools share, so that every tool spells its common options
// the same way and answers a bad command line the same way: a message and exit code 2.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "sprr/agents/scenario.h"

namespace sprr::agents {

/// Exit code of every tool for a bad command line, scenario or input file.
inline constexpr int kExitBadInput = 2;

/// --scenario FILE (required) and --domain ID (0..kMaxDomainId; default the scenario's).
inline void AddScenarioOptions(CLI::App& app, std::string* scenario, int* domain,
                               const std::string& scenario_help = "scenario YAML file") {
  app.add_option("--scenario", *scenario, scenario_help)->required();
  app.add_option("--domain", *domain, "DDS domain id (default: the scenario's network.domain_id)")
      ->check(CLI::Range(0, kMaxDomainId));
}

/// Parses the command line. Returns -1 when the tool should go on, else the code to exit
/// with: 0 after --help, kExitBadInput after a parse error (CLI11 has printed why).
inline int ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitBadInput;
  }
  return -1;
}

/// The domain a tool joins: --domain if given, else the scenario's. Throws ScenarioError when
/// neither names one.
inline int DomainFor(const Scenario& scenario, int domain_arg) {
  const int domain = domain_arg >= 0 ? domain_arg : scenario.network.domain_id;
  if (domain < 0) throw ScenarioError("no DDS domain: pass --domain or set network.domain_id");
  return domain;
}

/// Runs a tool's body and turns what escapes it into an exit code and a line on stderr that
/// starts with who: kExitBadInput for a bad scenario or input, 1 for anything else.
template <typename Body>
int RunTool(const std::string& who, Body&& body) {
  try {
    return body();
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return 1;
  }
}

}  // namespace sprr::agents
