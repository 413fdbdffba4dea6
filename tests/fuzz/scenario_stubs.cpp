// The one function of agents/core/src/start.cpp that scenario.cpp names but LoadScenario, all
// that fuzz_scenario calls, never reaches (ScenarioStart uses it). Defined here to abort, so
// that the fuzz build need not compile the start sampler and the free-space grid behind it.

#include <cstdlib>

#include "sprr/agents/core/start.h"

namespace sprr::agents {

StartConfig SampleStart(const perception::World& /*world*/, const perception::KdTree& /*map*/,
                        int /*num_pursuers*/, std::uint64_t /*seed*/,
                        const StartSampling& /*sampling*/) {
  std::abort();
}

}  // namespace sprr::agents
