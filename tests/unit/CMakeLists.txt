include(GoogleTest)
add_executable(unit_tests
  test_energy.cpp
  test_channel.cpp
  test_association.cpp
  test_rates.cpp
  test_environment.cpp
  test_scenario.cpp
)
target_link_libraries(unit_tests PRIVATE hetuav_cli hetuav::api hetuav::core GTest::gtest_main
  hetuav_warnings)
target_compile_definitions(unit_tests PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)
