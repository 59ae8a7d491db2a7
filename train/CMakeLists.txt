# hetuav::train: the LLM-HeMARL trainer (LibTorch). Built only when Torch is found
# (Debian's libtorch-dev; scripts/setup installs it).
add_library(hetuav_train
  src/nets.cpp
  src/sac.cpp
  src/replay.cpp
  src/llm_expert.cpp
  src/config.cpp
  src/collect.cpp
  src/distill.cpp
  src/dagger.cpp
  src/dagger_stage.cpp
  src/teachers.cpp
  src/agreement_study.cpp
  src/adapt.cpp
  src/export_eval.cpp)
target_include_directories(hetuav_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hetuav_train PUBLIC hetuav::api hetuav_sim ${TORCH_LIBRARIES}
  PRIVATE PkgConfig::HTTPLIB hetuav_warnings)
target_compile_definitions(hetuav_train PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")
find_package(OpenSSL QUIET)
if(OpenSSL_FOUND)
  # https:// LLM endpoints (cpp-httplib's TLS client).
  target_compile_definitions(hetuav_train PRIVATE CPPHTTPLIB_OPENSSL_SUPPORT)
  target_link_libraries(hetuav_train PRIVATE OpenSSL::SSL OpenSSL::Crypto)
endif()
add_executable(hetuav-train src/main.cpp)
target_link_libraries(hetuav-train PRIVATE hetuav_train hetuav_process CLI11::CLI11 hetuav_warnings)
