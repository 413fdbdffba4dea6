find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per unit: tests/<module>/<unit>_test.cpp becomes <module>_<unit>_test
# (tests/agents/<room>/ makes agents_<room>_<unit>_test), labelled with its module so that
# `ctest -L planner` (or -L agents_core) runs one module alone. Units listed in
# SPRR_SLOW_UNITS (long closed-loop runs) are labelled <module>_slow instead: `ctest -L slow`
# runs them alone, `ctest -LE slow` skips them.
set(SPRR_SLOW_UNITS capture_test launch_test experiment_test)
# Real-time multi-process runs: one at a time, so that they do not starve each other of CPU.
set(SPRR_SERIAL_UNITS launch_test)
function(sprr_module_tests module)
  string(REPLACE "_" "/" folder ${module})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(source IN LISTS sources)
    get_filename_component(unit ${source} NAME_WE)
    set(target ${module}_${unit})
    add_executable(${target} ${source})
    target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main sprr_warnings)
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE SPRR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    # One label per test (gtest_discover_tests cannot pass a list); ctest -L takes a regular
    # expression, so "agents_slow" answers both -L agents and -L slow.
    set(label ${module})
    if(unit IN_LIST SPRR_SLOW_UNITS)
      set(label ${module}_slow)
    endif()
    set(serial FALSE)
    if(unit IN_LIST SPRR_SERIAL_UNITS)
      set(serial TRUE)
    endif()
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${label} TIMEOUT 1500 RUN_SERIAL ${serial})
  endforeach()
endfunction()

sprr_module_tests(perception sprr::perception)
sprr_module_tests(planner sprr::planner)
sprr_module_tests(dynamics sprr::dynamics)
# agents/: one test module per room, linking that room's library only; only agents_net links
# Fast DDS.
sprr_module_tests(agents_core sprr::agents_core)
sprr_module_tests(agents_config sprr::agents_config)
sprr_module_tests(agents_sim sprr::agents_sim)
sprr_module_tests(agents_net sprr::agents_net)
sprr_module_tests(agents_launch sprr::agents_launch)
# The multi-process tests run the stack's binaries.
add_dependencies(agents_launch_launch_test sprr_launch sprr_agent sprr_referee sprr_rogue sprr_sim)
add_dependencies(agents_sim_experiment_test sprr_sim)
# Bad input through the real binaries: each refuses before it starts anything.
add_dependencies(agents_launch_bad_input_test sprr_launch sprr_agent sprr_referee sprr_rogue
                 sprr_sim sprr_bench)

# The short fault campaign on simulated hosts (deploy/faults.py --short: baseline, a hung
# planner, cut, partition with unicast and with multicast states, loss on three hosts, a
# discovery server beside the referee): separate
# processes in network namespaces, real time, as
# root; a clean skip (77) where namespaces cannot be made. `ctest -L multihost` (or -L faults)
# runs it alone; it is slow, so -LE slow skips it too.
find_program(SPRR_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME faults_short_campaign
         COMMAND ${SPRR_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/deploy/faults.py --short
                 --bin $<TARGET_FILE_DIR:sprr_launch> --out ${CMAKE_CURRENT_BINARY_DIR}/faults_short)
set_tests_properties(faults_short_campaign PROPERTIES LABELS "multihost;faults;slow"
                     SKIP_RETURN_CODE 77 TIMEOUT 900 RUN_SERIAL TRUE)
# Its judge, without running anything: a fault no drone (or one side only) noticed fails.
add_test(NAME faults_judge COMMAND ${SPRR_SYSTEM_PYTHON}
         ${CMAKE_CURRENT_SOURCE_DIR}/deploy/faults_judge_test.py)
set_tests_properties(faults_judge PROPERTIES LABELS deploy TIMEOUT 60)

add_subdirectory(bench)

# Another team's evader (tests/outside_drone, built from the installed IDL and contract only)
# flies a real run through team.external. Real time, several processes: -L slow skips it.
add_test(NAME outside_drone_mission
         COMMAND ${SPRR_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/outside_drone/run_mission.py
                 --build-dir ${CMAKE_BINARY_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/outside_drone)
# The same through a discovery server, the outside evader its client (external.json names it).
add_test(NAME outside_drone_mission_server
         COMMAND ${SPRR_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/outside_drone/run_mission.py
                 --build-dir ${CMAKE_BINARY_DIR} --discovery server
                 --work ${CMAKE_CURRENT_BINARY_DIR}/outside_drone_server)
set_tests_properties(outside_drone_mission outside_drone_mission_server PROPERTIES
                     LABELS outside_drone_slow TIMEOUT 900 RUN_SERIAL TRUE)

# The replay viewer (deploy/view.sh, deploy/export-mcap.sh) on real runs made by the test, in
# Debian's headless Chromium with puppeteer-core and read back with @mcap/core (Node.js; the
# packages of deploy/viewer/package-lock.json, which install-deps.sh installs), and the viewer's
# reader and run model on records written byte by byte. -L viewer runs them; the launched run is
# real time, so -LE slow skips it.
find_program(SPRR_NODE node REQUIRED)
add_test(NAME viewer_run_model COMMAND ${SPRR_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/run_model_test.mjs)
set_tests_properties(viewer_run_model PROPERTIES LABELS viewer TIMEOUT 60)
add_test(NAME viewer_sim_runs
         COMMAND ${SPRR_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.mjs --kind sim
                 --bin $<TARGET_FILE_DIR:sprr_sim> --out ${CMAKE_CURRENT_BINARY_DIR}/viewer_sim)
set_tests_properties(viewer_sim_runs PROPERTIES LABELS viewer TIMEOUT 600)
add_test(NAME viewer_launched_run
         COMMAND ${SPRR_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.mjs --kind launch
                 --bin $<TARGET_FILE_DIR:sprr_launch>
                 --out ${CMAKE_CURRENT_BINARY_DIR}/viewer_launch)
set_tests_properties(viewer_launched_run PROPERTIES LABELS viewer_slow TIMEOUT 900
                     RUN_SERIAL TRUE)
