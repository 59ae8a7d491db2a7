add_executable(hetuav-bench precode_bench.cpp)
target_link_libraries(hetuav-bench PRIVATE hetuav::core CLI11::CLI11 hetuav_warnings)
add_executable(hetuav-bench-plan plan_bench.cpp)
target_link_libraries(hetuav-bench-plan PRIVATE hetuav::core CLI11::CLI11 hetuav_warnings)
