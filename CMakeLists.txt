cmake_minimum_required(VERSION 3.22)
project(sprr_capture VERSION 0.1.0 LANGUAGES C CXX)

# Binaries users run are Release with debug info unless the caller asks otherwise.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SPRR_WERROR "Treat warnings in the project's own targets as errors" ON)
option(SPRR_BUILD_TESTS "Build the unit and closed-loop tests" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Warnings for the project's own targets only; third-party headers come in as SYSTEM
# through their imported targets.
add_library(sprr_warnings INTERFACE)
target_compile_options(sprr_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                               -Wnon-virtual-dtor -Wconversion-null)
if(SPRR_WERROR)
  target_compile_options(sprr_warnings INTERFACE -Werror)
endif()

add_subdirectory(perception)
add_subdirectory(planner)
add_subdirectory(dynamics)
add_subdirectory(agents)

# `cmake --install build --prefix P`: the processes and tools in P/bin, and what a program of
# another team needs to join a run (the IDL and the wire contract) with the scenarios and
# airframes in P/share/sprr (tests/outside_drone builds against this tree).
install(TARGETS sprr_launch sprr_agent sprr_referee sprr_rogue sprr_sim RUNTIME DESTINATION bin)
install(PROGRAMS deploy/security/make-pki.sh DESTINATION bin RENAME sprr-make-pki.sh)
install(FILES idl/sprr_msgs.idl idl/CONTRACT.md idl/README.md DESTINATION share/sprr/idl)
install(DIRECTORY deploy/scenarios deploy/airframes DESTINATION share/sprr)

if(SPRR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
