add_executable(hetuav-bench precode_bench.cpp)
target_link_libraries(hetuav-bench PRIVATE hetuav::core hetuav_testing hetuav_process CLI11::CLI11
  hetuav_warnings hetuav_allocator)
add_executable(hetuav-bench-plan plan_bench.cpp)
target_link_libraries(hetuav-bench-plan PRIVATE hetuav::core hetuav_process CLI11::CLI11 hetuav_warnings)
if(TARGET hetuav_train)
  # LibTorch's forward pass of the same weights, measured in the same run (the 2x target of
  # docs/targets.md).
  target_link_libraries(hetuav-bench-plan PRIVATE hetuav_train)
  target_compile_definitions(hetuav-bench-plan PRIVATE HETUAV_BENCH_TORCH)
endif()
# Ipopt's own per-solve and per-iteration cost through the adapter (internal header: core/src).
add_executable(hetuav-bench-ipopt ipopt_floor.cpp)
target_include_directories(hetuav-bench-ipopt PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_link_libraries(hetuav-bench-ipopt PRIVATE hetuav::core hetuav_process CLI11::CLI11
  hetuav_warnings hetuav_allocator)
