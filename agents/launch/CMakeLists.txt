# agents/launch: sprr_launch starts the referee and one process per drone on this host, applies
# the scenario's fault schedule, reaps them and writes the run summary from the run files.
add_library(sprr_agents_launch
  src/host_network.cpp
  src/launcher.cpp
  src/run_summary.cpp
)
add_library(sprr::agents_launch ALIAS sprr_agents_launch)
target_include_directories(sprr_agents_launch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_agents_launch PUBLIC sprr::agents_core sprr::agents_config
                                         PRIVATE sprr_warnings)
add_executable(sprr_launch src/launch_main.cpp)
target_link_libraries(sprr_launch PRIVATE sprr_agents_launch sprr_warnings)
# The launcher makes a fresh PKI for a secured run with make-pki.sh, found next to itself.
configure_file(${PROJECT_SOURCE_DIR}/deploy/security/make-pki.sh
               ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/sprr-make-pki.sh COPYONLY)
