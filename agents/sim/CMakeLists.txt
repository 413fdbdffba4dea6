# agents/sim: many seeded trials in one process, lockstep and deterministic, with the drones'
# own code over an in-memory exchange (sprr_sim). No middleware.
add_library(sprr_agents_sim
  src/batch.cpp
  src/closed_loop.cpp
  src/memory_exchange.cpp
)
add_library(sprr::agents_sim ALIAS sprr_agents_sim)
target_include_directories(sprr_agents_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agents_sim PUBLIC sprr::agents_core sprr::agents_config
                                      PRIVATE sprr_warnings)
add_executable(sprr_sim src/sim_main.cpp)
target_link_libraries(sprr_sim PRIVATE sprr_agents_sim sprr_warnings)
