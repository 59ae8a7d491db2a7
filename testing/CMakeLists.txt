# hetuav_testing: the fixtures that tests and benches share (random problems and the population
# of independent instances). Never part of core, the service or the installed package.
add_library(hetuav_testing STATIC src/random_problem.cpp src/population.cpp)
target_include_directories(hetuav_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hetuav_testing PUBLIC hetuav::core PRIVATE hetuav_warnings)
