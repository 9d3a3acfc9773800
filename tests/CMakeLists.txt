find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB_RECURSE DLOPLAN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(NOT DLOPLAN_PERCEPTION)
  list(FILTER DLOPLAN_TEST_SOURCES EXCLUDE REGEX "/perception/")
endif()
# The tests' own sources at -O0 build in less time (gcc: 186 CPU-s against 254 at -O3; under the
# sanitizers, less than half); the library they test and the test support (finite differences,
# the reference Hessian) keep the build's optimization, which is where the tests spend their
# time. scripts/run_tests.sh and the sanitizer build (scripts/run_sanitizers.sh) turn it on.
option(DLOPLAN_TESTS_UNOPTIMIZED "Compile the tests' own *_test.cpp at -O0 (the library keeps its flags)" OFF)

add_library(dloplan_test_support OBJECT support/numdiff.cpp support/reference_hessian.cpp)
add_library(dloplan_test_cases OBJECT ${DLOPLAN_TEST_SOURCES})
foreach(part dloplan_test_support dloplan_test_cases)
  target_include_directories(${part} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${part} PUBLIC dloplan nlohmann_json::nlohmann_json fmt::fmt
    GTest::gtest GTest::gtest_main PRIVATE dloplan_warnings)
endforeach()
target_compile_definitions(dloplan_test_cases PRIVATE
  DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DLOPLAN_CLI="$<TARGET_FILE:dloplan_cli>")
if(DLOPLAN_TESTS_UNOPTIMIZED)
  target_compile_options(dloplan_test_cases PRIVATE -O0)  # after the build type's -O
endif()
# GoogleTest, Eigen and JSON parsed once for all 33 test files, with the test files' own flags.
target_precompile_headers(dloplan_test_cases PRIVATE <gtest/gtest.h> <Eigen/Core> <nlohmann/json.hpp>
  <string> <vector>)
# The executable links the libraries' objects first, then the test support's, then the test
# cases' (the top-level CMakeLists.txt adds the render and perception libraries to them): a
# linker keeps the first copy of each inline function (Eigen's evaluators), and with the tests
# first, their copies at -O0 replaced the library's optimized ones: the sanitizer suite took
# 345 s instead of 167 s (2 cores).
add_executable(dloplan_tests $<TARGET_OBJECTS:dloplan> $<TARGET_OBJECTS:dloplan_render>
  $<$<BOOL:${DLOPLAN_PERCEPTION}>:$<TARGET_OBJECTS:dloplan_perception>>
  $<TARGET_OBJECTS:dloplan_test_support> $<TARGET_OBJECTS:dloplan_test_cases>)
target_link_libraries(dloplan_tests PRIVATE dloplan_test_cases)
add_dependencies(dloplan_tests dloplan_cli)

# 0: one ctest test per GoogleTest test. N > 0: N ctest tests, each one process that runs every
# N-th GoogleTest test (GTEST_TOTAL_SHARDS). A process takes 0.13 s to start (0.4 s under ASan):
# over 500 one-test processes that was half of the Release suite's time (115 s, then 55 s with
# 16 shards) and a third of the sanitizer suite's.
set(DLOPLAN_TEST_SHARDS 0 CACHE STRING "Run the GoogleTest suite as this many sharded processes (0: one per test)")
if(DLOPLAN_TEST_SHARDS GREATER 0)
  math(EXPR last_shard "${DLOPLAN_TEST_SHARDS} - 1")
  foreach(shard RANGE ${last_shard})
    add_test(NAME dloplan_tests_shard_${shard} COMMAND dloplan_tests --gtest_brief=1)
    set_tests_properties(dloplan_tests_shard_${shard} PROPERTIES TIMEOUT 900 LABELS gtest
      ENVIRONMENT "GTEST_TOTAL_SHARDS=${DLOPLAN_TEST_SHARDS};GTEST_SHARD_INDEX=${shard}")
  endforeach()
else()
  gtest_discover_tests(dloplan_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()

# The HTML animation in a real browser: Debian's chromium driven by playwright-core
# (tests/browser/). The fixture installs node_modules there from the lock file once.
set(DLOPLAN_BROWSER_DIR ${CMAKE_CURRENT_SOURCE_DIR}/browser)
find_program(DLOPLAN_NODE node)
if(NOT DLOPLAN_NODE)
  set(DLOPLAN_NODE node)  # the test fails with ctest's "could not find executable"
endif()
add_test(NAME browser_install COMMAND bash ${DLOPLAN_BROWSER_DIR}/install.sh)
set_tests_properties(browser_install PROPERTIES FIXTURES_SETUP browser_node_modules LABELS browser
  TIMEOUT 600)
add_test(NAME browser_animation
  COMMAND ${DLOPLAN_NODE} ${DLOPLAN_BROWSER_DIR}/animation.test.mjs
    --dloplan $<TARGET_FILE:dloplan_cli> --source ${PROJECT_SOURCE_DIR}
    --work ${CMAKE_CURRENT_BINARY_DIR}/browser)
set_tests_properties(browser_animation PROPERTIES FIXTURES_REQUIRED browser_node_modules LABELS browser
  TIMEOUT 300 REQUIRED_FILES $<TARGET_FILE:dloplan_cli>)

# The installed package from a program outside the project (tests/consumer/): find_package,
# link, run, and the same answer as the installed CLI.
add_test(NAME install_and_consume
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/consumer ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_FLAGS}" "${CMAKE_EXE_LINKER_FLAGS}"
    ${CMAKE_BUILD_TYPE})
set_tests_properties(install_and_consume PROPERTIES TIMEOUT 300 LABELS install
  REQUIRED_FILES $<TARGET_FILE:dloplan_cli>)

# In CI every optional part that the README's set-up installs must be built: a machine without
# pybind11 or MPI would otherwise pass with fewer tests. (The sanitizer and fuzz builds turn both
# off on purpose.) Perception has no such gap: DLOPLAN_PERCEPTION=ON requires OpenCV.
if("$ENV{CI}" STREQUAL "true")
  if(DLOPLAN_PYTHON AND NOT DLOPLAN_PYTHON_MODULE)
    message(FATAL_ERROR "CI: the Python module is not built (pybind11-dev, python3-dev, python3-numpy; scripts/setup.sh)")
  endif()
  if(DLOPLAN_MPI STREQUAL "AUTO" AND NOT DLOPLAN_WITH_MPI)
    message(FATAL_ERROR "CI: MPI is not found (libopenmpi-dev, openmpi-bin; scripts/setup.sh)")
  endif()
endif()

# The Python module through pytest, when it was built (python/).
if(DLOPLAN_PYTHON_MODULE)
  add_test(NAME python_module
    COMMAND ${DLOPLAN_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES TIMEOUT 600 LABELS python
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DLOPLAN_CLI=$<TARGET_FILE:dloplan_cli>;DLOPLAN_SOURCE=${PROJECT_SOURCE_DIR}"
    REQUIRED_FILES $<TARGET_FILE:dloplan_python>)
endif()

# plan under mpirun (docs/scaling.md): byte-identical to one process, when built with MPI.
if(DLOPLAN_WITH_MPI)
  add_test(NAME mpi_plan_equals_single_process
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/run.sh $<TARGET_FILE:dloplan_cli> ${MPIEXEC_EXECUTABLE}
      ${CMAKE_CURRENT_SOURCE_DIR}/mpi/task.json ${CMAKE_CURRENT_BINARY_DIR}/mpi)
  # RUN_SERIAL: its processes oversubscribe the cores already; beside other tests it would crawl.
  set_tests_properties(mpi_plan_equals_single_process PROPERTIES TIMEOUT 120 LABELS mpi RUN_SERIAL TRUE
    REQUIRED_FILES $<TARGET_FILE:dloplan_cli>)
endif()
