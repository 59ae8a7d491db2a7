add_subdirectory(unit)
add_subdirectory(fuzz)
if(TARGET hetuav_train)
  add_subdirectory(train)
endif()

# The offline CLI end to end: a short episode must run and print its summary.
add_test(NAME cli.episode_smoke
  COMMAND hetuav episode --scenario paper-4uav --seed 30 --slots 3)
set_tests_properties(cli.episode_smoke PROPERTIES PASS_REGULAR_EXPRESSION "summary: cumulative secrecy")
# The harness's expert method (the heuristic expert of core) plays an episode.
add_test(NAME sim.expert_method
  COMMAND hetuav-sim --local --scenario paper-4uav --seeds 30 --methods expert,hover
    --precoder mrt --slots 5 --out ${CMAKE_CURRENT_BINARY_DIR}/sim-expert)
set_tests_properties(sim.expert_method PROPERTIES
  PASS_REGULAR_EXPRESSION "expert seed 30: secrecy [0-9.]+ b/s/Hz")
# SCA-S2DC: the SCA trajectory planner with the S2DC precoder (short: 3 slots, 5 DC iterations).
add_test(NAME sim.sca_s2dc_method
  COMMAND hetuav-sim --local --scenario paper-4uav --seeds 30 --methods sca
    --precoder s2dc --max-iterations 5 --slots 3 --out ${CMAKE_CURRENT_BINARY_DIR}/sim-sca)
set_tests_properties(sim.sca_s2dc_method PROPERTIES
  PASS_REGULAR_EXPRESSION "sca seed 30: secrecy [0-9.]+ b/s/Hz")
# Masked shipped policies never leave the area or collide: hetuav-sim exits 3 on any such event
# (a whole matched-filter episode each).
add_test(NAME sim.masked_policies_are_safe
  COMMAND hetuav-sim --local --policies ${HETUAV_POLICIES_DIR} --scenario paper-4uav --seeds 41,42
    --methods policy:paper-4uav,policy:paper-4uav-scratch --precoder mrt
    --out ${CMAKE_CURRENT_BINARY_DIR}/sim-masked)
set_tests_properties(sim.masked_policies_are_safe PROPERTIES FAIL_REGULAR_EXPRESSION "SAFETY FAILURE")
add_test(NAME cli.unknown_scenario_fails COMMAND hetuav episode --scenario no-such-scenario)
set_tests_properties(cli.unknown_scenario_fails PROPERTIES WILL_FAIL TRUE)
if(TARGET hetuav-bench)
  # The precoding bench's modes: the scenario table, S2DC's per-start trace, the population.
  add_test(NAME bench.trace_smoke COMMAND hetuav-bench --slots 1 --scenarios scale-2
    --methods s2dc,mrt --trace --s2dc max_iterations=3,polish_max_iterations=20)
  set_tests_properties(bench.trace_smoke PROPERTIES
    PASS_REGULAR_EXPRESSION "start slnr +[0-9]+ DC steps.*\\| scale-2 \\|")
  add_test(NAME bench.population_smoke COMMAND hetuav-bench --population 2
    --s2dc max_iterations=3,polish=0)
  set_tests_properties(bench.population_smoke PROPERTIES
    PASS_REGULAR_EXPRESSION "population of 2: S2DC >= MRT on [0-9]+, >= direct on [0-9]+")
  add_test(NAME bench.bad_s2dc_option_fails COMMAND hetuav-bench --s2dc no_such_option=1)
  set_tests_properties(bench.bad_s2dc_option_fails PROPERTIES
    PASS_REGULAR_EXPRESSION "--s2dc: unknown option 'no_such_option'")
  add_test(NAME bench.bad_s2dc_b_option_fails COMMAND hetuav-bench --s2dc-b no_such_option=1)
  set_tests_properties(bench.bad_s2dc_b_option_fails PROPERTIES
    PASS_REGULAR_EXPRESSION "--s2dc-b: unknown option 'no_such_option'")
  add_test(NAME bench.bad_s2dc_value_fails COMMAND hetuav-bench --s2dc max_iterations=ten)
  set_tests_properties(bench.bad_s2dc_value_fails PROPERTIES
    PASS_REGULAR_EXPRESSION "--s2dc: 'max_iterations' needs a number, got 'ten'")
endif()

# Black-box service tests: the real hetuav-server on ephemeral ports (Python stdlib +
# Debian's python3-jsonschema/python3-yaml; every response checked against openapi.yaml).
set(HETUAV_SERVICE_ENV
  HETUAV_SERVER_BIN=$<TARGET_FILE:hetuav-server>
  HETUAV_OPENAPI=${PROJECT_SOURCE_DIR}/openapi.yaml
  HETUAV_TEST_POLICY_DIR=${PROJECT_BINARY_DIR}/test-policies
  HETUAV_SCENARIOS_DIR=${HETUAV_SCENARIOS_DIR}
  HETUAV_README=${PROJECT_SOURCE_DIR}/README.md)
foreach(suite test_service.ServiceTest test_service.OverloadTest test_service.LifecycleTest
    test_service.ContractTest test_service.DocsTest test_service.ExamplesTest
    test_service.NginxTest test_service.ContractProxyTest test_service.SolverFaultTest
    test_service.RunScriptTest test_service.DeployTest test_connections.SlowClientTest test_connections.AdminPortTest
    test_connections.ConnectionStormTest test_security.AuthTest test_security.MetricsAuthTest
    test_security.TlsTest)
  string(REGEX REPLACE "^[a-z_]+\\." "" name ${suite})
  add_test(NAME service.${name}
    COMMAND /usr/bin/python3 -m unittest -v ${suite}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/service)
  set_tests_properties(service.${name} PROPERTIES ENVIRONMENT "${HETUAV_SERVICE_ENV}"
    FIXTURES_REQUIRED test_policy TIMEOUT 300)
endforeach()
# Latency assertions (503 at once, probes within 100 ms) need the cores to themselves.
set_tests_properties(service.OverloadTest service.SlowClientTest service.AdminPortTest
  service.ConnectionStormTest PROPERTIES RUN_SERIAL TRUE)

# Client library and harness against the in-process service.
include(GoogleTest)
add_executable(client_tests client/test_client.cpp)
target_link_libraries(client_tests PRIVATE hetuav_sim hetuav_server hetuav_client hetuav_testing
  hetuav_process GTest::gtest_main hetuav_warnings)
target_compile_definitions(client_tests PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}"
  HETUAV_TEST_TLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tls"
  HETUAV_TEST_POLICY_DIR="${PROJECT_BINARY_DIR}/test-policies")
gtest_discover_tests(client_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_policy)

# The Python package against the live server and a stand-in (PYTHONPATH: the built package).
add_test(NAME python.client COMMAND /usr/bin/python3 -m unittest -v test_client
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
set_tests_properties(python.client PROPERTIES
  ENVIRONMENT "${HETUAV_SERVICE_ENV};PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  FIXTURES_REQUIRED test_policy TIMEOUT 300)
# The bindings (hetuav._core) and parallel_env against the CLI and the harness.
if(TARGET hetuav_core_py)
  add_test(NAME python.bindings COMMAND /usr/bin/python3 -m unittest -v test_bindings
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.bindings PROPERTIES
    ENVIRONMENT "${HETUAV_SERVICE_ENV};PYTHONPATH=${PROJECT_BINARY_DIR}/python;HETUAV_CLI_BIN=$<TARGET_FILE:hetuav>;HETUAV_SIM_BIN=$<TARGET_FILE:hetuav-sim>"
    FIXTURES_REQUIRED test_policy TIMEOUT 300)
endif()

# The server's parts on their own (metrics, admission, media types, routes; server/src).
add_executable(server_tests server/test_server_parts.cpp)
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
target_link_libraries(server_tests PRIVATE hetuav_server PkgConfig::HTTPLIB GTest::gtest_main
  hetuav_warnings)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60)

# The installed package: a separate project find_package()s it and drives an episode.
add_test(NAME consumer.find_package_and_run
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(consumer.find_package_and_run PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "episode: cumulative secrecy [0-9.]+ b/s/Hz over 4 requests")

# The container image (opt-in: HETUAV_CONTAINER_TEST=1; skipped where podman cannot run).
add_test(NAME container.build_and_run
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/container/run.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(container.build_and_run PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800)

# Inference allocates nothing after warm-up (EIGEN_RUNTIME_NO_MALLOC on its own build of the
# actor and the observation encoder with what it calls, assertions on).
add_executable(nomalloc_tests nomalloc/test_no_malloc.cpp
  ${PROJECT_SOURCE_DIR}/core/src/policy/actor.cpp ${PROJECT_SOURCE_DIR}/core/src/policy/observation.cpp
  ${PROJECT_SOURCE_DIR}/core/src/policy/actions.cpp ${PROJECT_SOURCE_DIR}/core/src/model/association.cpp
  ${PROJECT_SOURCE_DIR}/core/src/runtime/worker_pool.cpp ${PROJECT_SOURCE_DIR}/core/src/model/random.cpp)
target_include_directories(nomalloc_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_compile_definitions(nomalloc_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC
  EIGEN_MAX_ALIGN_BYTES=32 EIGEN_MAX_STATIC_ALIGN_BYTES=32)
target_compile_options(nomalloc_tests PRIVATE -UNDEBUG)
target_link_libraries(nomalloc_tests PRIVATE Eigen3::Eigen Threads::Threads GTest::gtest_main
  hetuav_warnings)
gtest_discover_tests(nomalloc_tests DISCOVERY_TIMEOUT 60)

# No function of the sources over 120 lines (tests/style/function_size.py; Universal Ctags).
add_test(NAME style.function_size
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/style/function_size.py ${PROJECT_SOURCE_DIR})
