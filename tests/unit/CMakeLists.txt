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
  test_sparse_ldlt.cpp
  test_baselines.cpp
  test_precode_json.cpp
  test_policy.cpp
  test_expert.cpp
  test_sca.cpp
  test_worker_pool.cpp
  test_safe_actions.cpp
)
target_link_libraries(unit_tests PRIVATE hetuav_cli hetuav::api hetuav::core hetuav_testing
  hetuav_process GTest::gtest_main hetuav_warnings)
# White-box tests of core internals (the NLP layer) see core/src.
target_include_directories(unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
set(HETUAV_TEST_POLICY_DIR ${PROJECT_BINARY_DIR}/test-policies)
target_compile_definitions(unit_tests PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}"
  HETUAV_TEST_POLICY_DIR="${HETUAV_TEST_POLICY_DIR}"
  HETUAV_SHIPPED_POLICY_DIR="${PROJECT_SOURCE_DIR}/policies")
# A policy with random weights and test vectors from the independent NumPy reference
# (Debian's python3-numpy, so the system interpreter).
add_test(NAME policy.generate_test_policy
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/py/make_policy.py
          ${HETUAV_TEST_POLICY_DIR} testpol --seed 5 --agents 4 --uavs 4)
add_test(NAME policy.generate_coupled_test_policy
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/py/make_policy.py
          ${HETUAV_TEST_POLICY_DIR}-coupled cbpol --seed 6 --agents 2 --uavs 4 --codebook)
add_test(NAME policy.generate_v2_test_policy
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/py/make_policy.py
          ${HETUAV_TEST_POLICY_DIR}-v2 v2pol --seed 7 --agents 1 --uavs 4 --layout v2)
set_tests_properties(policy.generate_test_policy policy.generate_coupled_test_policy
  policy.generate_v2_test_policy PROPERTIES FIXTURES_SETUP test_policy)
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED test_policy)
