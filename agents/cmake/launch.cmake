# Launcher part of agents/ (DESIGN.md sections 7 and 8): sprr_launch starts the referee and one
# process per drone, applies the scenario's fault schedule, reaps them and writes the run summary
# (run_summary.h, in sprr_agent_core). Included from agents/CMakeLists.txt.
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

target_sources(sprr_agent_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/run_summary.cpp)
target_link_libraries(sprr_agent_core PRIVATE nlohmann_json::nlohmann_json)
# The agents' tests parse summary.json back.
target_link_libraries(sprr_agents_all INTERFACE nlohmann_json::nlohmann_json)

add_executable(sprr_launch src/launch_main.cpp)
target_link_libraries(sprr_launch PRIVATE sprr_agent_core CLI11::CLI11 nlohmann_json::nlohmann_json
                                  sprr_warnings)
set_target_properties(sprr_launch PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
