add_executable(hetuav-bench precode_bench.cpp)
target_link_libraries(hetuav-bench PRIVATE hetuav::core CLI11::CLI11 hetuav_warnings)
