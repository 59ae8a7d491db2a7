# hetuav::core: the system model, precoders and the environment. No JSON, no HTTP.
add_library(hetuav_core
  # model/: parameters, scenarios, channels, association, RSMA rates, energy, seeds
  src/model/random.cpp
  src/model/params.cpp
  src/model/scenario.cpp
  src/model/channel.cpp
  src/model/association.cpp
  src/model/rates.cpp
  src/model/energy.cpp
  # precoding/: the precoders (S2DC and the baselines) and what they share
  src/precoding/precoding_common.cpp
  src/precoding/codebook.cpp
  src/precoding/mrt.cpp
  src/precoding/zf.cpp
  src/precoding/direct.cpp
  src/precoding/s2dc.cpp
  # nlp/: the smooth NLP builder, the Ipopt adapter and its KKT solver (a sparse LDL^T)
  src/nlp/quad_log_nlp.cpp
  src/nlp/ipopt_solver.cpp
  src/nlp/sparse_ldlt.cpp
  # policy/: actions, observations, the actor's inference
  src/policy/actions.cpp
  src/policy/observation.cpp
  src/policy/actor.cpp
  src/policy/safe_actions.cpp
  # planning/: the episode environment and the planners
  src/planning/environment.cpp
  src/planning/simple_policies.cpp
  src/planning/expert.cpp
  src/planning/sca_planner.cpp
  # runtime/: the worker pool, BLAS threads, process tuning (called, never implied)
  src/runtime/worker_pool.cpp
  src/runtime/blas_threads.cpp
  src/runtime/process_tuning.cpp
)
add_library(hetuav::core ALIAS hetuav_core)
target_include_directories(hetuav_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(hetuav_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(hetuav_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::IPOPT hetuav_warnings)
set_target_properties(hetuav_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Eigen's ABI depends on its alignment settings, which follow -march (16 bytes with SSE, 32 with
# AVX): code built with different flags that shares Eigen objects would free memory with the
# wrong allocator. Fixing them here, for every user of the library (the installed package
# too), keeps the ABI one whatever flags a consumer compiles with.
target_compile_definitions(hetuav_core PUBLIC EIGEN_MAX_ALIGN_BYTES=32
  EIGEN_MAX_STATIC_ALIGN_BYTES=32)

# hetuav_process: what only programs link (the executables, tests and benches; not the installed
# package): the getrusage override and tune_process() at start (core/src/runtime/process_hooks.cpp).
add_library(hetuav_process OBJECT src/runtime/process_hooks.cpp)
target_link_libraries(hetuav_process PUBLIC hetuav_core PRIVATE hetuav_warnings)
