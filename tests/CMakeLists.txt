add_subdirectory(unit)

# The offline CLI end to end: a short episode must run and print its summary.
add_test(NAME cli.episode_smoke
  COMMAND hetuav episode --scenario paper-4uav --seed 30 --slots 3)
set_tests_properties(cli.episode_smoke PROPERTIES PASS_REGULAR_EXPRESSION "summary: cumulative secrecy")
add_test(NAME cli.unknown_scenario_fails COMMAND hetuav episode --scenario no-such-scenario)
set_tests_properties(cli.unknown_scenario_fails PROPERTIES WILL_FAIL TRUE)

# Black-box service tests: the real hetuav-server on ephemeral ports (Python stdlib +
# Debian's python3-jsonschema/python3-yaml; every response checked against openapi.yaml).
set(HETUAV_SERVICE_ENV
  HETUAV_SERVER_BIN=$<TARGET_FILE:hetuav-server>
  HETUAV_OPENAPI=${PROJECT_SOURCE_DIR}/openapi.yaml
  HETUAV_TEST_POLICY_DIR=${PROJECT_BINARY_DIR}/test-policies
  HETUAV_SCENARIOS_DIR=${HETUAV_SCENARIOS_DIR}
  HETUAV_README=${PROJECT_SOURCE_DIR}/README.md)
foreach(suite ServiceTest OverloadTest LifecycleTest ContractTest DocsTest NginxTest)
  add_test(NAME service.${suite}
    COMMAND /usr/bin/python3 -m unittest -v test_service.${suite}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/service)
  set_tests_properties(service.${suite} PROPERTIES ENVIRONMENT "${HETUAV_SERVICE_ENV}"
    FIXTURES_REQUIRED test_policy TIMEOUT 300)
endforeach()
# Latency assertions (503 at once, probes within 100 ms) need the cores to themselves.
set_tests_properties(service.OverloadTest PROPERTIES RUN_SERIAL TRUE)
