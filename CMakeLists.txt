cmake_minimum_required(VERSION 3.25)
project(hetuav VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(HETUAV_BUILD_TESTS "Build the tests" ON)
option(HETUAV_WERROR "Treat warnings as errors" OFF)
option(HETUAV_BUILD_BENCH "Build the benchmarks (bench/)" OFF)
option(HETUAV_BUILD_FUZZ "Build the libFuzzer targets (clang; the fuzz preset)" OFF)
# The binaries are built where they run (scripts/, Dockerfile), so by default they use AVX2/FMA
# (x86-64-v3) when the build machine has them: policy inference is 2-3x faster. OFF for
# portable builds. (Not -march=native: GCC 12's AVX-512 headers trip -Wmaybe-uninitialized.)
option(HETUAV_NATIVE "Compile for x86-64-v3 when the build machine supports AVX2 and FMA" ON)
set(HETUAV_ARCH_FLAGS "")
if(HETUAV_NATIVE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND EXISTS /proc/cpuinfo)
  file(READ /proc/cpuinfo _cpuinfo)
  if(_cpuinfo MATCHES " avx2 " AND _cpuinfo MATCHES " fma ")
    set(HETUAV_ARCH_FLAGS -march=x86-64-v3)
  endif()
endif()
message(STATUS "hetuav: architecture flags '${HETUAV_ARCH_FLAGS}'")

# Warnings live on an interface target that every project target links (never global flags).
add_library(hetuav_warnings INTERFACE)
target_compile_options(hetuav_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(HETUAV_WERROR)
  target_compile_options(hetuav_warnings INTERFACE -Werror)
endif()
# No FMA contraction of scalar code: scenarios and channels stay bit-identical with and without
# the architecture flags (Eigen's explicit FMA kernels are unaffected).
target_compile_options(hetuav_warnings INTERFACE ${HETUAV_ARCH_FLAGS} -ffp-contract=off)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# The executables (not the libraries: an embedding program keeps its own allocator) link
# gperftools' tcmalloc (Debian's libgoogle-perftools-dev): Ipopt allocates and frees its
# vectors at every iteration, and malloc + free were ~17 % of a precode's CPU time with glibc's
# allocator. One-threaded S2DC solves (the service under load, where each request runs on its
# own thread) take 15-17 % less time, two-threaded ones ~4 % (docs/bench-precode.md, "Allocator").
# AUTO: when found; OFF for the sanitizer builds (they bring their own allocator).
set(HETUAV_TCMALLOC AUTO CACHE STRING "Link the executables against tcmalloc_minimal (AUTO, ON, OFF)")
set_property(CACHE HETUAV_TCMALLOC PROPERTY STRINGS AUTO ON OFF)
add_library(hetuav_allocator INTERFACE)
if(NOT HETUAV_TCMALLOC STREQUAL "OFF")
  find_library(HETUAV_TCMALLOC_LIBRARY NAMES tcmalloc_minimal)
  if(HETUAV_TCMALLOC_LIBRARY)
    target_link_libraries(hetuav_allocator INTERFACE ${HETUAV_TCMALLOC_LIBRARY})
    message(STATUS "hetuav: executables use tcmalloc (${HETUAV_TCMALLOC_LIBRARY})")
  elseif(HETUAV_TCMALLOC STREQUAL "ON")
    message(FATAL_ERROR "HETUAV_TCMALLOC=ON but tcmalloc_minimal was not found "
                        "(apt install libgoogle-perftools-dev)")
  else()
    message(STATUS "hetuav: tcmalloc not found, executables use the system allocator "
                   "(apt install libgoogle-perftools-dev)")
  endif()
endif()

set(HETUAV_SCENARIOS_DIR ${PROJECT_SOURCE_DIR}/scenarios)
set(HETUAV_POLICIES_DIR ${PROJECT_SOURCE_DIR}/policies)

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(cli)
add_subdirectory(server)
add_subdirectory(client)
# The trainer needs LibTorch (Debian's libtorch-dev); everything else builds without it.
option(HETUAV_BUILD_TRAIN "Build the trainer (train/) when LibTorch is found" ON)
if(HETUAV_BUILD_TRAIN)
  find_package(Torch QUIET)
  if(Torch_FOUND)
    message(STATUS "hetuav: LibTorch ${Torch_VERSION} found, building train/")
    add_subdirectory(train)
  else()
    message(STATUS "hetuav: LibTorch not found, train/ skipped (apt install libtorch-dev)")
  endif()
endif()
if(HETUAV_BUILD_TESTS OR HETUAV_BUILD_BENCH)
  add_subdirectory(testing)
endif()
add_subdirectory(python)
if(HETUAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(HETUAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
