include(GoogleTest)
add_executable(unit_tests
  test_energy.cpp
  test_channel.cpp
  test_association.cpp
  test_rates.cpp
  test_environment.cpp
  test_scenario.cpp
  test_s2dc.cpp
  test_nlp.cpp
  test_baselines.cpp
  test_precode_json.cpp
)
target_link_libraries(unit_tests PRIVATE hetuav_cli hetuav::api hetuav::core GTest::gtest_main
  hetuav_warnings)
# White-box tests of core internals (the NLP layer) see core/src.
target_include_directories(unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_compile_definitions(unit_tests PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)
