# The offline `hetuav` tool: a thin main over hetuav_cli, a library the tests link.
add_library(hetuav_cli src/commands.cpp)
target_include_directories(hetuav_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hetuav_cli PUBLIC hetuav::api CLI11::CLI11 PRIVATE hetuav_warnings)
target_compile_definitions(hetuav_cli PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")

add_executable(hetuav main.cpp)
target_link_libraries(hetuav PRIVATE hetuav_cli hetuav_process hetuav_warnings hetuav_allocator)
