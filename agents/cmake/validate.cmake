# Validation part of agents/: the checks every incoming sample passes before use (DESIGN.md
# section 7), with the reject counters and the rate-limited log. Included from
# agents/CMakeLists.txt.
target_sources(sprr_agent_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/validate.cpp)
