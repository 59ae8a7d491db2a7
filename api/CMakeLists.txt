# hetuav::api: JSON <-> core types, validation and the error catalogue. The only place JSON lives.
add_library(hetuav_api
  src/errors.cpp
  src/json_reader.cpp
  src/scenario_json.cpp
  src/precode_json.cpp
  src/sha256.cpp
  src/policy_file.cpp
  src/plan_json.cpp
  src/client_json.cpp
)
add_library(hetuav::api ALIAS hetuav_api)
target_include_directories(hetuav_api PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# SHA-256 of policy files: OpenSSL's libcrypto (Debian's libssl-dev, a dependency of
# libcpp-httplib-dev).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(hetuav_api PUBLIC hetuav::core nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto hetuav_warnings)
set_target_properties(hetuav_api PROPERTIES POSITION_INDEPENDENT_CODE ON)
