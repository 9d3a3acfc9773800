# The Python module `dloplan` (docs/python.md): pybind11 and numpy from Debian. Built into
# build/python/dloplan/, so that PYTHONPATH=build/python imports it; installed with the rest.

# Debian's Python, where scripts/setup.sh installs numpy and pytest (a python3 earlier on PATH,
# e.g. pyenv's, may have neither). -DPython_EXECUTABLE=... picks another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "dloplan: no Python module (it needs python3-dev and pybind11-dev; scripts/setup.sh)")
  set(DLOPLAN_PYTHON_MODULE OFF PARENT_SCOPE)
  return()
endif()
set(DLOPLAN_PYTHON_MODULE ON PARENT_SCOPE)
set(DLOPLAN_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)

set(package_dir ${PROJECT_BINARY_DIR}/python/dloplan)
pybind11_add_module(dloplan_python MODULE NO_EXTRAS module.cpp files.cpp planner.cpp rollouts.cpp observe.cpp)
# One file per topic, compiled as one unit (each includes pybind11 and most of the library).
set_target_properties(dloplan_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir}
  UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_link_libraries(dloplan_python PRIVATE dloplan dloplan_render dloplan_warnings)
# dloplan.observe, when the camera pipeline is built (DLOPLAN_PERCEPTION, OpenCV); without it the
# function is there and raises InputError.
if(TARGET dloplan_perception)
  target_link_libraries(dloplan_python PRIVATE dloplan_perception)
endif()
# The package's pure-Python part next to the extension.
add_custom_command(TARGET dloplan_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/dloplan/__init__.py
    ${package_dir}/__init__.py)

set(DLOPLAN_PYTHON_INSTALL_DIR
  ${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages/dloplan
  CACHE STRING "Where cmake --install puts the Python package, relative to the prefix")
install(TARGETS dloplan_python LIBRARY DESTINATION ${DLOPLAN_PYTHON_INSTALL_DIR})
install(FILES dloplan/__init__.py DESTINATION ${DLOPLAN_PYTHON_INSTALL_DIR})
