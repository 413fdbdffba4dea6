// The two functions of agents/src/closed_loop.cpp that scenario.cpp names but LoadScenario,
// all that fuzz_scenario calls, never reaches (ToTrialConfig and ScenarioStart use them).
// Defined here to abort, so that the fuzz build need not compile the closed loop, the agent,
// the trajectory layer and the dynamics behind them.

#include <cstdlib>

#include "sprr/agents/sim/closed_loop.h"

namespace sprr::agents {

TrialConfig TrialConfig::ForFidelity(dynamics::Fidelity /*fidelity*/) { std::abort(); }

StartConfig SampleStart(const perception::World& /*world*/, const perception::KdTree& /*map*/,
                        int /*num_pursuers*/, std::uint64_t /*seed*/,
                        const StartSampling& /*sampling*/) {
  std::abort();
}

}  // namespace sprr::agents
