# agents/core: one drone's cycle and the mission's judgement, free of middleware and files of
# configuration: messages, the exchange interface, the receiver's gate, the peer table, drone
# logic, agent, judge, referee, the life cycles (mission runner, referee node) and one clock.
find_package(nlohmann_json 3 REQUIRED)
add_library(sprr_agents_core
  src/agent.cpp
  src/clock.cpp
  src/csv_log.cpp
  src/drone_logic.cpp
  src/intake.cpp
  src/judge.cpp
  src/log_file.cpp
  src/messages.cpp
  src/mission_runner.cpp
  src/mission_config.cpp
  src/percentile.cpp
  src/peer_table.cpp
  src/planning_map.cpp
  src/referee.cpp
  src/referee_node.cpp
  src/replay.cpp
  src/run_files.cpp
  src/start.cpp
  src/validate.cpp
)
add_library(sprr::agents_core ALIAS sprr_agents_core)
target_include_directories(sprr_agents_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agents_core PUBLIC sprr::planner sprr::perception sprr::dynamics
                                              nlohmann_json::nlohmann_json
                                       PRIVATE sprr_warnings)
