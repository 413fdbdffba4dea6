# dynamics: rigid-body quadrotor (SUNDIALS CVODE), tracking controller, kinematic stand-in.
find_package(SUNDIALS 6 REQUIRED)
find_package(yaml-cpp REQUIRED)

add_library(sprr_dynamics
  src/status.cpp
  src/params.cpp
  src/quadrotor.cpp
  src/controller.cpp
  src/vehicle.cpp
  src/figure_eight.cpp
)
add_library(sprr::dynamics ALIAS sprr_dynamics)
target_include_directories(sprr_dynamics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_dynamics
  PUBLIC Eigen3::Eigen
  # SUNDIALS and yaml-cpp stay implementation details: no public header includes them.
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunnonlinsolfixedpoint_shared yaml-cpp sprr_warnings)
