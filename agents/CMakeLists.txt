# agents: the drone's logic behind an exchange interface, the closed-loop simulation, and
# (later) the DDS processes. Only the DDS targets ever link Fast DDS.
add_library(sprr_agent_core
  src/drone_logic.cpp
  src/closed_loop.cpp
)
add_library(sprr::agent_core ALIAS sprr_agent_core)
target_include_directories(sprr_agent_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agent_core PUBLIC sprr::planner sprr::perception sprr::dynamics
                                       PRIVATE sprr_warnings)
