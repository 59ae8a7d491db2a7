# hetuav::client: the C++ client library (installable: find_package(hetuavClient)), and the
# simulation harness hetuav-sim over it.
add_library(hetuav_client src/client.cpp)
add_library(hetuav::client ALIAS hetuav_client)
target_include_directories(hetuav_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(hetuav_client PUBLIC hetuav::api PRIVATE PkgConfig::HTTPLIB hetuav_warnings)
set_target_properties(hetuav_client PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The harness: a library (tests link it) and a thin main.
add_library(hetuav_sim src/sim.cpp)
target_include_directories(hetuav_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hetuav_sim PUBLIC hetuav_client PRIVATE hetuav_warnings)
target_compile_definitions(hetuav_sim PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")
add_executable(hetuav-sim src/sim_main.cpp)
target_link_libraries(hetuav-sim PRIVATE hetuav_sim hetuav_process CLI11::CLI11 hetuav_warnings
  hetuav_allocator)

# Install: headers + static libraries of core, api and client, exported as hetuavClient.
include(GNUInstallDirs)
set_target_properties(hetuav_core PROPERTIES EXPORT_NAME core)
set_target_properties(hetuav_api PROPERTIES EXPORT_NAME api)
set_target_properties(hetuav_client PROPERTIES EXPORT_NAME client)
set_target_properties(hetuav_warnings PROPERTIES EXPORT_NAME warnings)
include(CMakePackageConfigHelpers)
install(TARGETS hetuav_core hetuav_api hetuav_client hetuav_warnings
  EXPORT hetuavClientTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/include/ ${PROJECT_SOURCE_DIR}/api/include/
  ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/hetuavClient)
install(EXPORT hetuavClientTargets NAMESPACE hetuav:: DESTINATION ${_cmake_dir})
configure_package_config_file(${CMAKE_CURRENT_SOURCE_DIR}/hetuavClientConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/hetuavClientConfig.cmake INSTALL_DESTINATION ${_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hetuavClientConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hetuavClientConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/hetuavClientConfigVersion.cmake DESTINATION ${_cmake_dir})
