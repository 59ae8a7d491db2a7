# Fuzz targets. In every build: replay drivers run the seed corpus and every saved crash
# (regressions/) through the targets as ordinary tests. With HETUAV_BUILD_FUZZ (the `fuzz`
# preset, clang): libFuzzer binaries for scripts/fuzz.
foreach(target requests policy)
  add_executable(replay_${target} fuzz_${target}.cpp replay_main.cpp)
  target_link_libraries(replay_${target} PRIVATE hetuav::api hetuav_warnings)
  add_test(NAME fuzz.replay_${target}
    COMMAND replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target}
            ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
  if(HETUAV_BUILD_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE hetuav::api)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
