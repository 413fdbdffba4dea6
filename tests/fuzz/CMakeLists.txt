# libFuzzer targets (Debian's clang) for the inputs a run takes from outside: the PCD loader,
# the scenario loader and the wire (IDL bytes -> conversion -> validation). A separate project,
# configured by deploy/fuzz.sh into build-fuzz/, because the main build uses gcc; it compiles
# only the sources the targets reach. Unreached functions of those sources are dropped at link
# time where the linker can tell (-ffunction-sections, --gc-sections); no planner, dynamics or
# DDS library is linked beyond fastcdr.
cmake_minimum_required(VERSION 3.22)
project(sprr_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "tests/fuzz/: configure with clang (CMAKE_CXX_COMPILER=clang++); deploy/fuzz.sh does")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fastcdr REQUIRED)
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

# Every target: libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer (any UB aborts).
set(sanitize -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -ffunction-sections -fdata-sections -fno-omit-frame-pointer)
add_link_options(-Wl,--gc-sections)

set(SPRR_IDL_OUT_DIR ${CMAKE_BINARY_DIR}/generated/idl)
file(MAKE_DIRECTORY ${SPRR_IDL_OUT_DIR})
add_custom_command(
  OUTPUT ${SPRR_IDL_OUT_DIR}/sprr_msgs.h ${SPRR_IDL_OUT_DIR}/sprr_msgs.cxx
  COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -d ${SPRR_IDL_OUT_DIR} ${root}/idl/sprr_msgs.idl
  DEPENDS ${root}/idl/sprr_msgs.idl
  WORKING_DIRECTORY ${SPRR_IDL_OUT_DIR}
  VERBATIM)

set(includes ${root}/perception/include ${root}/planner/include ${root}/dynamics/include
             ${root}/agents/core/include ${root}/agents/config/include ${root}/agents/net/include)

add_executable(fuzz_pcd pcd_fuzz.cpp ${root}/perception/src/pcd_reader.cpp)
target_include_directories(fuzz_pcd PRIVATE ${includes})
target_link_libraries(fuzz_pcd PRIVATE Eigen3::Eigen)
target_link_options(fuzz_pcd PRIVATE ${sanitize})

# scenario.cpp also holds the map and start helpers; what they reach is compiled (small
# perception and planner sources) or stubbed (scenario_stubs.cpp: the closed loop).
add_executable(fuzz_scenario scenario_fuzz.cpp scenario_stubs.cpp ${root}/agents/config/src/scenario.cpp
               ${root}/agents/core/src/mission_config.cpp
               ${root}/dynamics/src/params.cpp ${root}/planner/src/strategy.cpp
               ${root}/planner/src/polytope.cpp ${root}/perception/src/world.cpp
               ${root}/perception/src/kdtree.cpp ${root}/perception/src/voxel_map.cpp
               ${root}/perception/src/free_space.cpp ${root}/perception/src/pcd_reader.cpp)
target_include_directories(fuzz_scenario PRIVATE ${includes})
target_link_libraries(fuzz_scenario PRIVATE Eigen3::Eigen yaml-cpp)
target_link_options(fuzz_scenario PRIVATE ${sanitize})

set(wire_sources ${SPRR_IDL_OUT_DIR}/sprr_msgs.cxx ${root}/agents/net/src/convert.cpp
                 ${root}/agents/core/src/validate.cpp ${root}/agents/core/src/messages.cpp
                 ${root}/agents/core/src/clock.cpp
                 ${root}/planner/src/trajectory.cpp)
add_executable(fuzz_wire wire_fuzz.cpp ${wire_sources})
target_include_directories(fuzz_wire PRIVATE ${includes})
target_include_directories(fuzz_wire SYSTEM PRIVATE ${SPRR_IDL_OUT_DIR})
target_link_libraries(fuzz_wire PRIVATE Eigen3::Eigen fastcdr)
target_link_options(fuzz_wire PRIVATE ${sanitize})

# The wire seed corpus generator (not a fuzz target): build-fuzz/wire_seeds tests/fuzz/corpus/wire
add_executable(wire_seeds wire_seeds.cpp ${wire_sources})
target_include_directories(wire_seeds PRIVATE ${includes})
target_include_directories(wire_seeds SYSTEM PRIVATE ${SPRR_IDL_OUT_DIR})
target_link_libraries(wire_seeds PRIVATE Eigen3::Eigen fastcdr)
target_link_options(wire_seeds PRIVATE -fsanitize=address,undefined)
