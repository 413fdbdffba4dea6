# sprr_outside_drone: "another team's drone", an evader built from the published IDL only
# (README.md). Standalone: it uses no project header or library, only Fast DDS and the types
# fastddsgen generates from sprr_msgs.idl.
cmake_minimum_required(VERSION 3.16)
project(sprr_outside_drone CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# Where the stack is installed (cmake --install <build> --prefix <P>); the IDL is found under it.
set(SPRR_PREFIX "" CACHE PATH "Install prefix of the SPRR stack")
set(SPRR_IDL "${SPRR_PREFIX}/share/sprr/idl/sprr_msgs.idl" CACHE FILEPATH
    "The stack's sprr_msgs.idl (default: SPRR_PREFIX/share/sprr/idl/sprr_msgs.idl)")
if(NOT EXISTS "${SPRR_IDL}")
  message(FATAL_ERROR "sprr_outside_drone: IDL file '${SPRR_IDL}' does not exist. Pass "
                      "-DSPRR_PREFIX=<install prefix of the stack> or -DSPRR_IDL=<path>/sprr_msgs.idl")
endif()

# fastddsgen 2.x writes <name>.h/.cxx and <name>PubSubTypes.h/.cxx into the -d directory.
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(GEN_SOURCES ${GEN_DIR}/sprr_msgs.cxx ${GEN_DIR}/sprr_msgsPubSubTypes.cxx)
set(GEN_HEADERS ${GEN_DIR}/sprr_msgs.h ${GEN_DIR}/sprr_msgsPubSubTypes.h)
file(MAKE_DIRECTORY ${GEN_DIR})
add_custom_command(
  OUTPUT ${GEN_SOURCES} ${GEN_HEADERS}
  COMMAND ${FASTDDSGEN} -replace -d ${GEN_DIR} ${SPRR_IDL}
  DEPENDS ${SPRR_IDL}
  WORKING_DIRECTORY ${GEN_DIR}
  COMMENT "fastddsgen: generating DDS types from ${SPRR_IDL}"
  VERBATIM
)

add_executable(sprr_outside_drone outside_drone.cpp ${GEN_SOURCES} ${GEN_HEADERS})
target_include_directories(sprr_outside_drone SYSTEM PRIVATE ${GEN_DIR})
target_link_libraries(sprr_outside_drone PRIVATE fastrtps fastcdr)
target_compile_options(sprr_outside_drone PRIVATE -Wall -Wextra)
# The generated code is not ours to fix: -w (which wins over -Wall) on it alone.
set_source_files_properties(${GEN_SOURCES} PROPERTIES COMPILE_OPTIONS "-w")
