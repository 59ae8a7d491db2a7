# The Python package `hetuav` (python/hetuav): copied into build/python, so that after a build
#   PYTHONPATH=build/python /usr/bin/python3 -c "import hetuav"
# works, and installed into <prefix>/${HETUAV_PYTHON_INSTALL_DIR}.
set(HETUAV_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
  "Where `cmake --install` puts the Python package, relative to the prefix")
file(GLOB _py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hetuav/*.py)
set(_py_built)
foreach(src ${_py_sources})
  get_filename_component(name ${src} NAME)
  set(dst ${PROJECT_BINARY_DIR}/python/hetuav/${name})
  add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src} ${dst}
    DEPENDS ${src} COMMENT "python/hetuav/${name}")
  list(APPEND _py_built ${dst})
endforeach()
add_custom_target(hetuav_python ALL DEPENDS ${_py_built})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/hetuav DESTINATION ${HETUAV_PYTHON_INSTALL_DIR}
  FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

# hetuav._core: core in-process (pybind11 and the headers of Debian's /usr/bin/python3, pinned:
# not whatever python3 comes first on PATH). Built when pybind11 is found (scripts/setup
# installs pybind11-dev and python3-dev).
# Off in the sanitizer presets: an instrumented module cannot load into Debian's interpreter.
option(HETUAV_BUILD_PYTHON_BINDINGS "Build hetuav._core when pybind11 is found" ON)
# The default preset (the tests' build) requires them, so that their tests cannot silently vanish.
option(HETUAV_REQUIRE_PYTHON_BINDINGS "Fail the configuration when the bindings cannot be built"
  OFF)
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The interpreter the bindings are for")
if(HETUAV_BUILD_PYTHON_BINDINGS)
  find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python_FOUND)
    # pybind11 with CMake's FindPython and the interpreter above (its own legacy search would
    # run whatever python3 comes first on PATH).
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG QUIET)
  endif()
endif()
if(HETUAV_BUILD_PYTHON_BINDINGS AND Python_FOUND AND pybind11_FOUND)
  message(STATUS "hetuav: Python bindings for ${Python_EXECUTABLE} (${Python_VERSION})")
  pybind11_add_module(hetuav_core_py MODULE NO_EXTRAS src/bindings.cpp)
  set_target_properties(hetuav_core_py PROPERTIES OUTPUT_NAME _core
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/hetuav)
  target_link_libraries(hetuav_core_py PRIVATE hetuav::api hetuav_warnings)
  target_compile_definitions(hetuav_core_py PRIVATE HETUAV_SCENARIOS_DIR="${HETUAV_SCENARIOS_DIR}")
  install(TARGETS hetuav_core_py LIBRARY DESTINATION ${HETUAV_PYTHON_INSTALL_DIR}/hetuav)
elseif(HETUAV_BUILD_PYTHON_BINDINGS AND HETUAV_REQUIRE_PYTHON_BINDINGS)
  message(FATAL_ERROR "hetuav: the Python bindings need pybind11-dev and python3-dev for "
                      "${Python_EXECUTABLE} (scripts/setup installs them)")
else()
  message(STATUS "hetuav: Python bindings skipped (apt install pybind11-dev python3-dev)")
endif()
