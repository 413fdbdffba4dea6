# sprr_bench: the project's performance figures, one JSON object per stage (see README).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(sprr_bench sprr_bench.cpp)
target_link_libraries(sprr_bench PRIVATE sprr::agents_net sprr::agents_sim CLI11::CLI11 nlohmann_json::nlohmann_json
                                         sprr_warnings)
