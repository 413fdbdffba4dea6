# perception: point-cloud map, KD-tree, obstacle halfspaces. Eigen + PCL (file I/O only).
# Debian's PCL config pulls in VTK, whose MPI target needs MPI found first.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.12 REQUIRED COMPONENTS common io)

add_library(sprr_perception
  src/world.cpp
  src/map_io.cpp
  src/pcd_reader.cpp
  src/kdtree.cpp
  src/obstacle_halfspaces.cpp
  src/voxel_map.cpp
  src/free_space.cpp
)
add_library(sprr::perception ALIAS sprr_perception)
target_include_directories(sprr_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sprr_perception PUBLIC Eigen3::Eigen PRIVATE sprr_warnings)
# PCL stays an implementation detail of map_io.cpp.
target_include_directories(sprr_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(sprr_perception PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
