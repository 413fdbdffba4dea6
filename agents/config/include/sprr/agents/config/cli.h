#pragma once
// Command-line pieces the stack's tools share, so that every tool spells its common options
// the same way and answers a bad command line the same way: a message and exit code 2.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>

#include "sprr/agents/config/scenario.h"

namespace sprr::agents {

/// Exit code of every tool for a bad command line, scenario or input file.
inline constexpr int kExitBadInput = 2;
/// sprr_sim's --threads: more worker threads than this only add contention.
inline constexpr int kMaxSimThreads = 256;

/// Bad input that is not in the scenario (an unusable --out folder): RunTool exits
/// kExitBadInput for it as for a ScenarioError.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A number in [lo, hi]. CLI::Range lets NaN through (every comparison with NaN is false, so
/// neither bound fails): `--t-limit nan` ran, `--rate nan` published unthrottled.
inline CLI::Validator FiniteRange(double lo, double hi) {
  std::ostringstream range;
  range << "[" << lo << " - " << hi << "]";
  const std::string text = range.str();
  return CLI::Validator(
      [lo, hi, text](std::string& input) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(input, value) || !(value >= lo && value <= hi))
          return "Value " + input + " not in range " + text;
        return std::string();
      },
      "FLOAT in " + text);
}

/// Digits only: a seed or count given as "-1" would otherwise wrap to 2^64 - 1.
inline CLI::Validator PlainUnsigned() {
  return CLI::Validator(
      [](std::string& input) -> std::string {
        const bool digits = !input.empty() && std::all_of(input.begin(), input.end(), [](char c) {
          return c >= '0' && c <= '9';
        });
        return digits ? std::string() : "Value " + input + " is not a plain decimal integer >= 0";
      },
      "UINT");
}

/// Throws InputError unless path (given as --option) names a folder this process can create
/// files in; checked before a process joins the network, so a bad --out costs nothing.
inline void CheckOutputFolder(const std::string& option, const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec))
    throw InputError(option + " " + path + ": not a folder");
  if (access(path.c_str(), W_OK | X_OK) != 0)
    throw InputError(option + " " + path + ": cannot create files in this folder");
}

/// --scenario FILE (required) and --domain ID (0..kMaxDomainId; default the scenario's).
inline void AddScenarioOptions(CLI::App& app, std::string* scenario, int* domain,
                               const std::string& scenario_help = "scenario YAML file") {
  app.add_option("--scenario", *scenario, scenario_help)->required();
  app.add_option("--domain", *domain, "DDS domain id (default: the scenario's network.domain_id)")
      ->check(CLI::Range(0, kMaxDomainId));
}

/// --pki DIR: the run's keys (deploy/security/make-pki.sh), needed when the scenario's security
/// is on; the process uses members/<its member>/ and the public files of DIR.
inline void AddPkiOption(CLI::App& app, std::string* pki) {
  app.add_option("--pki", *pki,
                 "PKI folder of a secured run (security: on), made by "
                 "deploy/security/make-pki.sh; this process uses its own member's keys")
      ->check(CLI::ExistingDirectory);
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
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return 1;
  }
}

}  // namespace sprr::agents
