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
