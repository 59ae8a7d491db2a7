# hetuav::core: the system model, precoders and the environment. No JSON, no HTTP.
add_library(hetuav_core
  src/random.cpp
  src/blas_threads.cpp
  src/params.cpp
  src/scenario.cpp
  src/channel.cpp
  src/association.cpp
  src/rates.cpp
  src/energy.cpp
  src/actions.cpp
  src/mrt.cpp
  src/environment.cpp
  src/simple_policies.cpp
  src/expert.cpp
  src/sca_planner.cpp
  src/codebook.cpp
  src/observation.cpp
  src/actor.cpp
  src/worker_pool.cpp
  src/random_problem.cpp
  src/population.cpp
  src/s2dc.cpp
  src/zf.cpp
  src/direct.cpp
  src/precoding_common.cpp
  src/nlp/quad_log_nlp.cpp
  src/nlp/ipopt_solver.cpp
  src/nlp/dense_kkt.cpp
)
add_library(hetuav::core ALIAS hetuav_core)
target_include_directories(hetuav_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(hetuav_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::IPOPT hetuav_warnings)
set_target_properties(hetuav_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Eigen's ABI depends on its alignment settings, which follow -march (16 bytes with SSE, 32 with
# AVX): code built with different flags that shares Eigen objects would free memory with the
# wrong allocator. Fixing them here, for every user of the library (the installed package
# too), keeps the ABI one whatever flags a consumer compiles with.
target_compile_definitions(hetuav_core PUBLIC EIGEN_MAX_ALIGN_BYTES=32
  EIGEN_MAX_STATIC_ALIGN_BYTES=32)
