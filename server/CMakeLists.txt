# hetuav::server: the HTTP service as a library (tests link it), and a thin hetuav-server main.
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)

add_library(hetuav_server
  src/config.cpp
  src/metrics.cpp
  src/admission.cpp
  src/auth.cpp
  src/connections.cpp
  src/tcp_bytes.cpp
  src/http.cpp
  src/lifecycle.cpp
  src/transport.cpp
  src/handlers.cpp
)
add_library(hetuav::server ALIAS hetuav_server)
target_include_directories(hetuav_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(hetuav_server PUBLIC hetuav::api CLI11::CLI11
  PRIVATE PkgConfig::HTTPLIB spdlog::spdlog OpenSSL::Crypto ${CMAKE_DL_LIBS} hetuav_warnings)
target_compile_definitions(hetuav_server PRIVATE
  HETUAV_POLICIES_DIR="${HETUAV_POLICIES_DIR}" HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")

add_executable(hetuav-server src/main.cpp)
target_link_libraries(hetuav-server PRIVATE hetuav_server hetuav_process hetuav_warnings hetuav_allocator)
install(TARGETS hetuav-server RUNTIME DESTINATION bin)
