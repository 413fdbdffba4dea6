# agents: the drone's logic behind an exchange interface, the closed-loop simulation, and the
# DDS processes. Only the DDS targets ever link Fast DDS.
find_package(yaml-cpp REQUIRED)
add_library(sprr_agent_core
  src/drone_logic.cpp
  src/closed_loop.cpp
  src/agent.cpp
  src/referee.cpp
)
add_library(sprr::agent_core ALIAS sprr_agent_core)
target_include_directories(sprr_agent_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agent_core PUBLIC sprr::planner sprr::perception sprr::dynamics
                                       PRIVATE sprr_warnings yaml-cpp)

# Everything the agents' tests link against.
add_library(sprr_agents_all INTERFACE)
add_library(sprr::agents_all ALIAS sprr_agents_all)
target_link_libraries(sprr_agents_all INTERFACE sprr_agent_core)

include(cmake/scenario.cmake)
include(cmake/validate.cmake)
include(cmake/dds.cmake)
include(cmake/launch.cmake)

# The processes of the distributed stack: thin mains over the classes above.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
target_sources(sprr_agent_dds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/app.cpp)
foreach(tool agent referee rogue)
  add_executable(sprr_${tool} src/${tool}_main.cpp)
  target_link_libraries(sprr_${tool} PRIVATE sprr_agent_dds CLI11::CLI11
                                             nlohmann_json::nlohmann_json sprr_warnings)
endforeach()
# The batch simulator needs no middleware: its drones talk over an in-memory board.
add_executable(sprr_sim src/sim_main.cpp)
target_link_libraries(sprr_sim PRIVATE sprr_agent_core CLI11::CLI11 nlohmann_json::nlohmann_json
                                       sprr_warnings)
