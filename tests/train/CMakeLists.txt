include(GoogleTest)
# Trainer tests (built when LibTorch is found).
add_executable(train_tests test_train.cpp test_dagger.cpp)
target_link_libraries(train_tests PRIVATE hetuav_train hetuav_process PkgConfig::HTTPLIB
  GTest::gtest_main hetuav_warnings)
target_compile_definitions(train_tests PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}"
  HETUAV_TRAIN_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
gtest_discover_tests(train_tests DISCOVERY_TIMEOUT 120)
