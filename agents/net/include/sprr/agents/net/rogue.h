#pragma once
// sprr_rogue's work: malformed and impostor samples published into a run's domain in turn (see
// rogue.cpp for the kinds), to check that every receiver drops and counts them and flies on.

#include "sprr/agents/config/scenario.h"

namespace sprr::agents {

struct RogueOptions {
  double duration_s = 10.0;  ///< how long to keep publishing
  double rate_hz = 20.0;     ///< samples per second
  int target = 0;            ///< the drone whose id the spoofed samples claim
};

/// Publishes for opt.duration_s (or until a stop signal), then prints how many of each kind it
/// sent. Returns kExitBadInput for a target outside the team, 0 otherwise; throws
/// std::runtime_error when it cannot join the domain.
int RunRogue(const Scenario& scenario, int domain, const RogueOptions& opt);

}  // namespace sprr::agents
