# agents/config: a scenario file becomes a MissionConfig and the rest of a run's settings
# (yaml-cpp), and the command-line pieces every tool shares (CLI11).
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
add_library(sprr_agents_config src/scenario.cpp)
add_library(sprr::agents_config ALIAS sprr_agents_config)
target_include_directories(sprr_agents_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agents_config PUBLIC sprr::agents_core CLI11::CLI11
                                         PRIVATE sprr_warnings yaml-cpp)
