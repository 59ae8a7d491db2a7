add_subdirectory(unit)

# The offline CLI end to end: a short episode must run and print its summary.
add_test(NAME cli.episode_smoke
  COMMAND hetuav episode --scenario paper-4uav --seed 30 --slots 3)
set_tests_properties(cli.episode_smoke PROPERTIES PASS_REGULAR_EXPRESSION "summary: cumulative secrecy")
add_test(NAME cli.unknown_scenario_fails COMMAND hetuav episode --scenario no-such-scenario)
set_tests_properties(cli.unknown_scenario_fails PROPERTIES WILL_FAIL TRUE)
