add_executable(bench_dem bench_dem.cpp)
target_link_libraries(bench_dem PRIVATE magalign_core)
add_executable(two_body two_body.cpp)
target_link_libraries(two_body PRIVATE magalign_core)
