# planner: polytope geometry, SPRR, capture law, evader policies, baseline pursuers, and the
# trajectory layer (Hybrid-A* front end, MINCO back end solved with Ceres).
find_package(Ceres 2.0 REQUIRED)

add_library(sprr_planner
  src/polytope.cpp
  src/sprr.cpp
  src/strategy.cpp
  src/hybrid_astar.cpp
  src/minco.cpp
  src/trajectory.cpp
  src/route.cpp
  src/local_planner.cpp
)
add_library(sprr::planner ALIAS sprr_planner)
target_include_directories(sprr_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_planner PUBLIC sprr::perception Eigen3::Eigen
                                   PRIVATE Ceres::ceres sprr_warnings)
