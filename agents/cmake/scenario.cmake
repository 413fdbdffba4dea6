# Scenario files (deploy/scenarios/*.yaml): LoadScenario and what it feeds (scenario.h).
target_sources(sprr_agent_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/scenario.cpp)
